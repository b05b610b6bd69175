#include "swarmpc/risk/risk_measures.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <functional>
#include <limits>
#include <vector>

#include "../common/enum_names.h"

namespace swarmpc {
namespace {

constexpr double kInvSqrt2Pi = 0.39894228040143267794;  // 1/√(2π)
constexpr double kSqrt2Pi = 2.50662827463100050242;     // √(2π)
constexpr double kInvSqrt2 = 0.70710678118654752440;    // 1/√2
// αN within this relative distance of an integer is taken as that integer.
constexpr double kIntegerSnap = 1e-9;

double ClampAlpha(double alpha) {
  if (!(alpha >= kRiskMinAlpha)) return kRiskMinAlpha;  // also NaN
  return alpha > 1.0 ? 1.0 : alpha;
}

double NonNegative(double x) { return x > 0.0 ? x : 0.0; }  // NaN → 0

// Beyond this many samples the scratch is a fresh vector (not kept per thread, so that one big
// call does not pin its memory for the thread's lifetime).
constexpr std::size_t kMaxThreadScratch = 4096;

// Working storage for up to n doubles: on the stack for n ≤ kRiskStackSamples, else a
// per-thread vector that only grows (allocates on a thread's first larger call, then never
// again), and above kMaxThreadScratch a vector of its own.
class Scratch {
 public:
  explicit Scratch(std::size_t n) {
    if (n <= static_cast<std::size_t>(kRiskStackSamples)) {
      data_ = stack_.data();
    } else if (n <= kMaxThreadScratch) {
      thread_local std::vector<double> thread_scratch;
      if (thread_scratch.size() < n) thread_scratch.resize(n);
      data_ = thread_scratch.data();
    } else {
      own_.resize(n);
      data_ = own_.data();
    }
  }
  Scratch(const Scratch&) = delete;
  Scratch& operator=(const Scratch&) = delete;
  double* data() { return data_; }

 private:
  std::array<double, kRiskStackSamples> stack_;
  std::vector<double> own_;
  double* data_ = nullptr;
};

// Copies the finite values of `losses` to `out`; returns their count.
int CopyFinite(std::span<const double> losses, double* out) {
  int n = 0;
  for (const double l : losses) {
    if (std::isfinite(l)) out[n++] = l;
  }
  return n;
}

// The tail of the empirical distribution of n samples at fraction alpha (already clamped): with
// the samples in decreasing order, `full` samples of weight 1/N and a fraction `fraction` of
// sample `full` (0-based), total weight `mass` = αN (in units of 1/N).
struct TailSplit {
  int full = 0;
  double fraction = 0.0;
  double mass = 0.0;
};

TailSplit SplitTail(int n, double alpha) {
  double mass = alpha * n;
  const double nearest = std::round(mass);
  if (std::abs(mass - nearest) <= kIntegerSnap * std::max(1.0, mass)) mass = nearest;
  TailSplit split;
  split.mass = std::min(mass, static_cast<double>(n));
  split.full = std::min(static_cast<int>(std::floor(split.mass)), n);
  split.fraction = split.mass - split.full;
  return split;
}

// CVaR of data[0..n) (finite, n ≥ 1); reorders the data.
double CvarInPlace(double* data, int n, double alpha) {
  const TailSplit split = SplitTail(n, alpha);
  if (split.full == 0) return *std::max_element(data, data + n);  // αN < 1
  if (split.full >= n) {                                          // α = 1: the mean
    double sum = 0.0;
    for (int i = 0; i < n; ++i) sum += data[i];
    return sum / n;
  }
  // data[full] becomes the (full + 1)-th largest, every value before it ≥ it.
  std::nth_element(data, data + split.full, data + n, std::greater<double>());
  double sum = 0.0;
  for (int i = 0; i < split.full; ++i) sum += data[i];
  if (split.fraction == 0.0) return sum / split.full;
  return (sum + split.fraction * data[split.full]) / split.mass;
}

// VaR of data[0..n) (finite, n ≥ 1); reorders the data.
double VarInPlace(double* data, int n, double alpha) {
  const TailSplit split = SplitTail(n, alpha);
  const int k = std::min(split.full, n - 1);
  std::nth_element(data, data + k, data + n, std::greater<double>());
  return data[k];
}

// Φ⁻¹(p) for p ∈ (0, 0.5]: Acklam's approximation plus one Halley step.
double LowerNormalQuantile(double p) {
  static constexpr double a[] = {-3.969683028665376e+01, 2.209460984245205e+02,
                                 -2.759285104469687e+02, 1.383577518672690e+02,
                                 -3.066479806614716e+01, 2.506628277459239e+00};
  static constexpr double b[] = {-5.447609879822406e+01, 1.615858368580409e+02,
                                 -1.556989798598866e+02, 6.680131188771972e+01,
                                 -1.328068155288572e+01};
  static constexpr double c[] = {-7.784894002430293e-03, -3.223964580411365e-01,
                                 -2.400758277161838e+00, -2.549732539343734e+00,
                                 4.374664141464968e+00,  2.938163982698783e+00};
  static constexpr double d[] = {7.784695709041462e-03, 3.224671290700398e-01,
                                 2.445134137142996e+00, 3.754408661907416e+00};
  constexpr double kLowRegion = 0.02425;
  double x;
  if (p < kLowRegion) {
    const double q = std::sqrt(-2.0 * std::log(p));
    x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1.0);
  } else {
    const double q = p - 0.5;
    const double r = q * q;
    x = (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
        (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1.0);
  }
  // Halley step on f(x) = Φ(x) − p: u = f/f', x ← x − u/(1 + x u/2) (f''/f' = −x).
  const double e = 0.5 * std::erfc(-x * kInvSqrt2) - p;
  const double u = e * kSqrt2Pi * std::exp(0.5 * x * x);
  if (std::isfinite(u)) x -= u / (1.0 + 0.5 * x * u);
  return x;
}

constexpr EnumName<RiskType> kRiskTypeNames[] = {
    {RiskType::kDeterministic, "deterministic"},
    {RiskType::kChance, "chance"},
    {RiskType::kCvar, "cvar"},
    {RiskType::kDrCvar, "dr-cvar"},
};

}  // namespace

double EmpiricalCvar(std::span<const double> losses, double alpha) {
  Scratch scratch(losses.size());
  const int n = CopyFinite(losses, scratch.data());
  if (n == 0) return 0.0;
  return CvarInPlace(scratch.data(), n, ClampAlpha(alpha));
}

double EmpiricalVar(std::span<const double> losses, double alpha) {
  Scratch scratch(losses.size());
  const int n = CopyFinite(losses, scratch.data());
  if (n == 0) return 0.0;
  return VarInPlace(scratch.data(), n, ClampAlpha(alpha));
}

double NormalPdf(double x) { return kInvSqrt2Pi * std::exp(-0.5 * x * x); }

double NormalQuantile(double p) {
  if (std::isnan(p)) return p;
  if (p <= 0.0) return -std::numeric_limits<double>::infinity();
  if (p >= 1.0) return std::numeric_limits<double>::infinity();
  if (p > 0.5) return -LowerNormalQuantile(1.0 - p);  // 1 − p is exact for p ≥ ½
  return LowerNormalQuantile(p);
}

double GaussianCvar(double mean, double sigma, double alpha) {
  const double a = ClampAlpha(alpha);
  if (a >= 1.0) return mean;
  // Φ⁻¹(1 − α) = −Φ⁻¹(α); φ is even.
  return mean + sigma * NormalPdf(NormalQuantile(a)) / a;
}

double WassersteinCvar(std::span<const double> losses, double alpha, double theta,
                       double lipschitz) {
  Scratch scratch(losses.size());
  const int n = CopyFinite(losses, scratch.data());
  if (n == 0) return 0.0;
  const double a = ClampAlpha(alpha);
  return CvarInPlace(scratch.data(), n, a) + NonNegative(lipschitz) * NonNegative(theta) / a;
}

double RiskMargin(const RiskSpec& spec, std::span<const Vec3> errors, const Vec3& normal) {
  if (spec.type == RiskType::kDeterministic || errors.empty()) return 0.0;
  // Projections nᵀw_k of the finite samples.
  Scratch scratch(errors.size());
  double* s = scratch.data();
  int n = 0;
  for (const Vec3& w : errors) {
    const double projection = normal.dot(w);
    if (std::isfinite(projection)) s[n++] = projection;
  }
  if (n == 0) return 0.0;
  const double alpha = ClampAlpha(spec.alpha);
  double delta = 0.0;
  switch (spec.type) {
    case RiskType::kDeterministic:
      return 0.0;
    case RiskType::kChance: {
      // nᵀμ + Φ⁻¹(1 − α) √(nᵀΣn): the mean and variance of the projections are nᵀμ and nᵀΣn.
      double mean = 0.0;
      for (int k = 0; k < n; ++k) mean += s[k];
      mean /= n;
      double sum_sq = 0.0;
      for (int k = 0; k < n; ++k) sum_sq += (s[k] - mean) * (s[k] - mean);
      const double spread = n > 1 ? std::sqrt(sum_sq / (n - 1)) : 0.0;
      delta = spread > 0.0 ? mean - NormalQuantile(alpha) * spread : mean;
      break;
    }
    case RiskType::kCvar:
      delta = CvarInPlace(s, n, alpha);
      break;
    case RiskType::kDrCvar:
      delta = CvarInPlace(s, n, alpha) + normal.norm() * NonNegative(spec.theta) / alpha;
      break;
  }
  if (!(delta > 0.0)) return 0.0;  // also NaN
  return std::min(delta, NonNegative(spec.max_margin));
}

std::string_view RiskTypeName(RiskType type) {
  return NameIn(kRiskTypeNames, type, "deterministic");
}

std::optional<RiskType> ParseRiskType(std::string_view name) {
  return ValueIn(kRiskTypeNames, name);
}

}  // namespace swarmpc
