// Risk measures of a scalar loss and the tightening of a collision constraint they imply
// (docs/risk.md): value-at-risk, conditional value-at-risk (CVaR) of the empirical and of the
// Gaussian distribution, the worst-case CVaR over a Wasserstein ball, and `RiskMargin`, the
// margin a risk-aware controller adds to a separation constraint.
//
// Convention: a loss L, larger is worse. For a tail fraction α ∈ (0, 1] (α = 0.05: the worst
// 5 %), Rockafellar & Uryasev (2000):
//   CVaR_α(L) = min_t { t + (1/α) E[(L − t)_+] },
// attained at t = VaR_α(L), the (1 − α) quantile of L. CVaR_1 is the mean; CVaR_α → ess sup L
// as α → 0.
#pragma once

#include <optional>
#include <span>
#include <string_view>

#include "swarmpc/common/types.h"
#include "swarmpc/risk/risk_spec.h"

namespace swarmpc {

/// Sample counts up to this use a stack buffer in `EmpiricalCvar`, `EmpiricalVar`,
/// `WassersteinCvar` and `RiskMargin`; up to 4096 a per-thread scratch vector that allocates
/// only when it has to grow (so a steady control loop does not allocate either way); above
/// that a temporary vector.
inline constexpr int kRiskStackSamples = 64;

/// Smallest tail fraction used: every `alpha` argument below is clamped to [kRiskMinAlpha, 1]
/// (NaN counts as kRiskMinAlpha), so that no result is NaN and 1/α stays finite.
inline constexpr double kRiskMinAlpha = 1e-12;

/// Exact CVaR_α of the empirical distribution of `losses` (each of the N finite samples has
/// weight 1/N; non-finite samples are skipped). With the samples sorted in decreasing order
/// L_(1) ≥ … ≥ L_(N), k = ⌊αN⌋ and f = αN − k:
///   CVaR = (L_(1) + … + L_(k) + f·L_(k+1)) / (αN),
/// i.e. the boundary sample gets the partial weight f/N; αN < 1 gives the maximum L_(1), α = 1
/// the mean. αN within 1e-9 (relative) of an integer is rounded to it, so that α = 0.3, N = 10
/// takes exactly three samples. `alpha` ∈ (0, 1], used clamped to [`kRiskMinAlpha`, 1] (NaN:
/// `kRiskMinAlpha`, i.e. the maximum). No finite sample: 0. O(N) (selection on a copy),
/// allocation-free for N ≤ `kRiskStackSamples`. Units: those of the losses.
double EmpiricalCvar(std::span<const double> losses, double alpha);

/// VaR_α of the empirical distribution: the lower (1 − α) quantile, L_(k+1) in the notation of
/// `EmpiricalCvar` (k capped at N − 1), which is the smallest t that attains the
/// Rockafellar–Uryasev minimum. Same handling of `alpha`, non-finite samples and empty input
/// (0) as `EmpiricalCvar`. O(N), allocation-free for N ≤ `kRiskStackSamples`.
double EmpiricalVar(std::span<const double> losses, double alpha);

/// Standard normal density φ(x) = exp(−x²/2)/√(2π) [-].
double NormalPdf(double x);

/// Standard normal quantile Φ⁻¹(p) for p ∈ (0, 1): Acklam's rational approximation (relative
/// error 1.2e-9) refined by one Halley step on Φ(x) = ½ erfc(−x/√2); absolute error below
/// 1e-15·max(1, |x|) over (1e-300, 1 − 1e-16) (at most 1.5 ulp against mpmath on a grid). Computed
/// on the lower half and mirrored, so Φ⁻¹(1 − p) = −Φ⁻¹(p) exactly when 1 − p is exact. p ≤ 0: −∞;
/// p ≥ 1: +∞; NaN: NaN.
double NormalQuantile(double p);

/// CVaR_α of a Gaussian loss N(mean, sigma²): mean + sigma·φ(Φ⁻¹(1 − α))/α (Φ⁻¹(1 − α) is
/// evaluated as −Φ⁻¹(α), exact for small α). `sigma` ≥ 0 (same unit as `mean`), `alpha` ∈
/// (0, 1] (α = 1: the mean).
double GaussianCvar(double mean, double sigma, double alpha);

/// Worst-case CVaR_α over the type-1 Wasserstein ball of radius `theta` around the empirical
/// distribution of the samples ξ_k of a random vector (Euclidean ground metric on an unbounded
/// support), for a loss L(ξ) = aᵀξ + b affine in ξ with ‖a‖ = `lipschitz`, given the samples'
/// losses L(ξ_k) in `losses`:
///   sup_{Q : W₁(Q, P̂_N) ≤ θ} CVaR_α^Q(L) = CVaR_α^{P̂_N}(L) + lipschitz·θ/α.
/// "≤": CVaR_α^Q = min_t E_Q[t + (L − t)_+/α] ≤ E_Q[t + (L − t)_+/α] for every t; the
/// integrand is Lipschitz in ξ with constant ‖a‖/α, so by Kantorovich–Rubinstein duality its
/// expectation exceeds the empirical one by at most θ‖a‖/α (Esfahani & Kuhn 2018, Math.
/// Program. 171:115–166: with equality on Ξ = ℝᵐ); minimising over t gives the right-hand side.
/// "≥": moving the empirical tail mass α by θ/α along a/‖a‖ costs θ and raises the CVaR by
/// exactly ‖a‖θ/α. This is the tightening of Hakobyan & Yang (2021, "Wasserstein
/// distributionally robust motion control for collision avoidance using conditional
/// value-at-risk", IEEE T-RO 2022). For a loss that is only Lipschitz with constant `lipschitz`
/// (not affine) the value is an upper bound. `theta` [unit of ξ] ≥ 0, `lipschitz` [loss unit per
/// unit of ξ] ≥ 0 (negative or NaN: 0), `alpha` ∈ (0, 1]; no finite sample: 0 (no data, no
/// margin).
double WassersteinCvar(std::span<const double> losses, double alpha, double theta,
                       double lipschitz);

/// The tightening δ [m] of a separation constraint nᵀ(p − q) ≥ d under uncertainty of q.
/// q is the predicted position of the other thing (neighbour drone or moving obstacle), n the
/// unit normal of the constraint (pointing from q to p), and the thing's actual position is
/// q + w with w a random error whose samples are `errors` (observed − predicted [m], e.g.
/// `PredictionErrorTracker::Samples`). The actual gap is nᵀ(p − q) − nᵀw, so the constraint's
/// loss is L = d − nᵀ(p − q) + nᵀw and
///   ρ(L) ≤ 0  ⟺  nᵀ(p − q) ≥ d + ρ(nᵀw)
/// for the translation-invariant risk measures ρ below. Returns δ = ρ(nᵀw) clamped to
/// [0, spec.max_margin]:
///  - kDeterministic: 0;
///  - kChance: nᵀμ + Φ⁻¹(1 − α)·√(nᵀΣn), with μ, Σ the sample mean and covariance (N − 1
///    denominator; Σ = 0 for one sample) of the errors: the Gaussian fit's chance constraint
///    P(violation) ≤ α;
///  - kCvar: `EmpiricalCvar` of {nᵀw_k};
///  - kDrCvar: `WassersteinCvar` of {nᵀw_k} with radius spec.theta and Lipschitz constant ‖n‖
///    (1 for a unit normal), i.e. kCvar + θ/α before clamping.
/// Samples with a non-finite component are skipped; no (finite) sample gives 0. A negative or
/// NaN `spec.theta` counts as 0, a negative or NaN `spec.max_margin` as 0; never NaN. O(N),
/// allocation-free for N ≤ `kRiskStackSamples`.
double RiskMargin(const RiskSpec& spec, std::span<const Vec3> errors, const Vec3& normal);

/// The scenario-file name of a risk type: "deterministic", "chance", "cvar", "dr-cvar".
std::string_view RiskTypeName(RiskType type);

/// The risk type named `name` (as `RiskTypeName`, exact match), or nullopt.
std::optional<RiskType> ParseRiskType(std::string_view name);

}  // namespace swarmpc
