#include "swarmpc/qp/ocp_qp.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace swarmpc {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// Relative tolerance of the symmetry check on Q and R.
constexpr double kSymmetryTolerance = 1e-10;

std::string Dims(Eigen::Index rows, Eigen::Index cols) {
  return std::to_string(rows) + "x" + std::to_string(cols);
}

bool Fail(std::string* error, const std::string& message) {
  if (error != nullptr) *error = message;
  return false;
}

std::string Where(int k, const char* field) { return "stage " + std::to_string(k) + ": " + field; }

/// True when every entry is finite. x·0 is NaN exactly for ±inf and NaN; four independent sums
/// without an early exit vectorise (Eigen's allFinite tests entry by entry with a branch: it
/// was 4–6 % of a warm Riccati solve on the benchmark QP, validating ≈ 10 000 numbers).
bool AllFinite(const double* p, Eigen::Index n) {
  double a[4] = {0.0, 0.0, 0.0, 0.0};
  Eigen::Index i = 0;
  for (; i + 4 <= n; i += 4) {
    for (int l = 0; l < 4; ++l) a[l] += p[i + l] * 0.0;
  }
  for (; i < n; ++i) a[0] += p[i] * 0.0;
  return (a[0] + a[1]) + (a[2] + a[3]) == 0.0;
}
template <typename Derived>
bool AllFinite(const Eigen::PlainObjectBase<Derived>& m) {
  return AllFinite(m.data(), m.size());
}

bool CheckMatrix(const Eigen::MatrixXd& m, Eigen::Index rows, Eigen::Index cols, int k,
                 const char* field, std::string* error) {
  if (m.rows() != rows || m.cols() != cols) {
    return Fail(error, Where(k, field) + " is " + Dims(m.rows(), m.cols()) + ", expected " +
                           Dims(rows, cols));
  }
  if (!AllFinite(m)) return Fail(error, Where(k, field) + " is not finite");
  return true;
}

bool CheckVector(const Eigen::VectorXd& v, Eigen::Index size, int k, const char* field,
                 std::string* error) {
  if (v.size() != size) {
    return Fail(error, Where(k, field) + " has size " + std::to_string(v.size()) + ", expected " +
                           std::to_string(size));
  }
  if (!AllFinite(v)) return Fail(error, Where(k, field) + " is not finite");
  return true;
}

bool CheckSymmetric(const Eigen::MatrixXd& m, int k, const char* field, std::string* error) {
  if (m.size() == 0) return true;
  // Square (checked before); one pass over the lower triangle against the upper.
  double scale = 1.0, asym = 0.0;
  const Eigen::Index n = m.rows();
  for (Eigen::Index c = 0; c < n; ++c) {
    scale = std::max(scale, std::abs(m(c, c)));
    for (Eigen::Index r = c + 1; r < n; ++r) {
      scale = std::max(scale, std::max(std::abs(m(r, c)), std::abs(m(c, r))));
      asym = std::max(asym, std::abs(m(r, c) - m(c, r)));
    }
  }
  if (!(asym <= kSymmetryTolerance * scale)) {
    return Fail(error, Where(k, field) + " is not symmetric");
  }
  return true;
}

/// Bounds: size, no NaN, lo ≤ hi, lo < +inf, hi > −inf.
bool CheckBounds(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, Eigen::Index size, int k,
                 const char* field, std::string* error) {
  if (lo.size() != size || hi.size() != size) {
    return Fail(error, Where(k, field) + " bounds have sizes " + std::to_string(lo.size()) +
                           " and " + std::to_string(hi.size()) + ", expected " +
                           std::to_string(size));
  }
  for (Eigen::Index i = 0; i < size; ++i) {
    if (std::isnan(lo[i]) || std::isnan(hi[i])) {
      return Fail(error, Where(k, field) + " bound " + std::to_string(i) + " is NaN");
    }
    if (!(lo[i] <= hi[i]) || lo[i] == kInf || hi[i] == -kInf) {
      return Fail(error, Where(k, field) + " bound " + std::to_string(i) + " is empty: [" +
                             std::to_string(lo[i]) + ", " + std::to_string(hi[i]) + "]");
    }
  }
  return true;
}

bool CheckSoftWeights(const Eigen::VectorXd& l2, const Eigen::VectorXd& l1, Eigen::Index size,
                      int k, const char* field, std::string* error) {
  if (l2.size() != l1.size() || (l2.size() != 0 && l2.size() != size)) {
    return Fail(error, Where(k, field) + " soft weights have sizes " + std::to_string(l2.size()) +
                           " and " + std::to_string(l1.size()) + ", expected both 0 or both " +
                           std::to_string(size));
  }
  if (!AllFinite(l2) || !AllFinite(l1) || (l2.size() > 0 && l2.minCoeff() < 0.0) ||
      (l1.size() > 0 && l1.minCoeff() < 0.0)) {
    return Fail(error, Where(k, field) + " soft weights must be finite and non-negative");
  }
  return true;
}

/// Optimal slack of a soft row with value v: the violation of [lo, hi].
double Violation(double v, double lo, double hi) { return std::max({0.0, lo - v, v - hi}); }

double Penalty(double s, double w_l2, double w_l1) { return 0.5 * w_l2 * s * s + w_l1 * s; }

double InfNorm(const Eigen::VectorXd& v) { return v.size() == 0 ? 0.0 : v.cwiseAbs().maxCoeff(); }

/// Accumulates the contributions of one constrained row to the residuals.
struct RowAccumulator {
  OcpQpKkt* kkt;

  /// `soft`: the row is relaxed by the slack `s` (ignored for hard rows).
  void Add(double v, double lo, double hi, double lambda, bool soft, double w_l2, double w_l1,
           double s) {
    if (!soft) s = 0.0;
    const double lp = std::max(lambda, 0.0);
    const double lm = std::max(-lambda, 0.0);
    kkt->primal_residual =
        std::max({kkt->primal_residual, lo - s - v, v - hi - s, soft ? -s : 0.0});
    if (hi < kInf) {
      kkt->complementarity = std::max(kkt->complementarity, lp * std::abs(hi + s - v));
    } else {
      kkt->sign_violation = std::max(kkt->sign_violation, lp);
    }
    if (lo > -kInf) {
      kkt->complementarity = std::max(kkt->complementarity, lm * std::abs(v - lo + s));
    } else {
      kkt->sign_violation = std::max(kkt->sign_violation, lm);
    }
    if (soft) {
      const double mu = w_l2 * s + w_l1 - std::abs(lambda);
      const double mu_s = std::abs(mu * s);
      kkt->complementarity = std::max(kkt->complementarity, mu_s);
      kkt->sign_violation = std::max(kkt->sign_violation, -mu);
      kkt->slack_optimality = std::max({kkt->slack_optimality, -mu, mu_s});
      kkt->dual_scale = std::max(kkt->dual_scale, w_l2 * std::abs(s) + w_l1);
      kkt->primal_scale = std::max(kkt->primal_scale, std::abs(s));
    }
  }
};

/// Optional per-stage vector: empty list or empty entry means "not given" (zeros); otherwise the
/// size must match. Returns false on a size mismatch.
bool OptionalEntry(const std::vector<Eigen::VectorXd>& list, size_t expected_count, int k,
                   Eigen::Index size, const Eigen::VectorXd** entry) {
  *entry = nullptr;
  if (list.empty()) return true;
  if (list.size() != expected_count) return false;
  const Eigen::VectorXd& v = list[static_cast<size_t>(k)];
  if (v.size() == 0) return true;
  if (v.size() != size) return false;
  *entry = &v;
  return true;
}

}  // namespace

void OcpQp::Resize(int horizon, int nx, int nu, int ng) {
  horizon = std::max(horizon, 0);
  nx = std::max(nx, 0);
  nu = std::max(nu, 0);
  ng = std::max(ng, 0);
  x0 = Eigen::VectorXd::Zero(nx);
  stages.assign(static_cast<size_t>(horizon) + 1, OcpQpStage{});
  for (int k = 0; k <= horizon; ++k) {
    OcpQpStage& st = stages[static_cast<size_t>(k)];
    const bool last = k == horizon;
    const int nuk = last ? 0 : nu;
    const int nx_next = last ? 0 : nx;
    st.A = Eigen::MatrixXd::Zero(nx_next, last ? 0 : nx);
    st.B = Eigen::MatrixXd::Zero(nx_next, nuk);
    st.c = Eigen::VectorXd::Zero(nx_next);
    st.Q = Eigen::MatrixXd::Zero(nx, nx);
    st.S = Eigen::MatrixXd::Zero(nuk, nx);
    st.R = Eigen::MatrixXd::Zero(nuk, nuk);
    st.q = Eigen::VectorXd::Zero(nx);
    st.r = Eigen::VectorXd::Zero(nuk);
    st.x_lo = Eigen::VectorXd::Constant(nx, -kInf);
    st.x_hi = Eigen::VectorXd::Constant(nx, kInf);
    st.u_lo = Eigen::VectorXd::Constant(nuk, -kInf);
    st.u_hi = Eigen::VectorXd::Constant(nuk, kInf);
    st.C = Eigen::MatrixXd::Zero(ng, nx);
    st.D = Eigen::MatrixXd::Zero(ng, nuk);
    st.d_lo = Eigen::VectorXd::Constant(ng, -kInf);
    st.d_hi = Eigen::VectorXd::Constant(ng, kInf);
    st.x_soft_l2.resize(0);
    st.x_soft_l1.resize(0);
    st.d_soft_l2.resize(0);
    st.d_soft_l1.resize(0);
  }
}

bool OcpQp::IsValid(std::string* error) const {
  if (stages.empty()) return Fail(error, "no stages (need N + 1 >= 1)");
  const int n = horizon();
  if (x0.size() != stages[0].nx()) {
    return Fail(error, "x0 has size " + std::to_string(x0.size()) +
                           ", stage 0 has nx = " + std::to_string(stages[0].nx()));
  }
  if (!AllFinite(x0)) return Fail(error, "x0 is not finite");
  for (int k = 0; k <= n; ++k) {
    const OcpQpStage& st = stages[static_cast<size_t>(k)];
    const Eigen::Index nx = st.Q.rows();
    const Eigen::Index nu = st.R.rows();
    const Eigen::Index ng = st.C.rows();
    if (!CheckMatrix(st.Q, nx, nx, k, "Q", error)) return false;
    if (!CheckMatrix(st.R, nu, nu, k, "R", error)) return false;
    if (!CheckSymmetric(st.Q, k, "Q", error)) return false;
    if (!CheckSymmetric(st.R, k, "R", error)) return false;
    if (!CheckMatrix(st.S, nu, nx, k, "S", error)) return false;
    if (!CheckVector(st.q, nx, k, "q", error)) return false;
    if (!CheckVector(st.r, nu, k, "r", error)) return false;
    if (k < n) {
      const Eigen::Index nx_next = stages[static_cast<size_t>(k) + 1].nx();
      if (!CheckMatrix(st.A, nx_next, nx, k, "A", error)) return false;
      if (!CheckMatrix(st.B, nx_next, nu, k, "B", error)) return false;
      if (!CheckVector(st.c, nx_next, k, "c", error)) return false;
    } else {
      if (nu != 0) return Fail(error, Where(k, "R") + ": the last stage must have nu = 0");
      if (st.A.size() != 0 || st.B.size() != 0 || st.c.size() != 0) {
        return Fail(error, Where(k, "A, B, c") + " must be empty on the last stage");
      }
    }
    if (k == 0) {
      // Stage 0's state bounds are ignored: only their sizes are checked.
      if ((st.x_lo.size() != 0 && st.x_lo.size() != nx) ||
          (st.x_hi.size() != 0 && st.x_hi.size() != nx)) {
        return Fail(error, Where(k, "x bounds") + " must be empty or of size nx");
      }
      if ((st.x_soft_l2.size() != 0 && st.x_soft_l2.size() != nx) ||
          (st.x_soft_l1.size() != 0 && st.x_soft_l1.size() != nx)) {
        return Fail(error, Where(k, "x soft weights") + " must be empty or of size nx");
      }
    } else {
      if (!CheckBounds(st.x_lo, st.x_hi, nx, k, "x", error)) return false;
      if (!CheckSoftWeights(st.x_soft_l2, st.x_soft_l1, nx, k, "x", error)) return false;
    }
    if (!CheckBounds(st.u_lo, st.u_hi, nu, k, "u", error)) return false;
    if (!CheckMatrix(st.C, ng, nx, k, "C", error)) return false;
    if (!CheckMatrix(st.D, ng, nu, k, "D", error)) return false;
    if (!CheckBounds(st.d_lo, st.d_hi, ng, k, "d", error)) return false;
    if (!CheckSoftWeights(st.d_soft_l2, st.d_soft_l1, ng, k, "d", error)) return false;
  }
  if (error != nullptr) error->clear();
  return true;
}

double OcpQp::Objective(const std::vector<Eigen::VectorXd>& x,
                        const std::vector<Eigen::VectorXd>& u) const {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const int n = horizon();
  if (n < 0 || x.size() != static_cast<size_t>(n) + 1 || u.size() != static_cast<size_t>(n)) {
    return nan;
  }
  double f = 0.0;
  for (int k = 0; k <= n; ++k) {
    const OcpQpStage& st = stages[static_cast<size_t>(k)];
    const Eigen::VectorXd& xk = x[static_cast<size_t>(k)];
    if (xk.size() != st.nx()) return nan;
    f += 0.5 * xk.dot(st.Q * xk) + st.q.dot(xk);
    Eigen::VectorXd g = st.C * xk;
    if (k < n) {
      const Eigen::VectorXd& uk = u[static_cast<size_t>(k)];
      if (uk.size() != st.nu()) return nan;
      f += uk.dot(st.S * xk) + 0.5 * uk.dot(st.R * uk) + st.r.dot(uk);
      g += st.D * uk;
    }
    if (k > 0) {
      for (int i = 0; i < st.nx(); ++i) {
        if (st.StateBoundSoft(i)) {
          f += Penalty(Violation(xk[i], st.x_lo[i], st.x_hi[i]), st.x_soft_l2[i], st.x_soft_l1[i]);
        }
      }
    }
    for (int i = 0; i < st.ng(); ++i) {
      if (st.GeneralSoft(i)) {
        f += Penalty(Violation(g[i], st.d_lo[i], st.d_hi[i]), st.d_soft_l2[i], st.d_soft_l1[i]);
      }
    }
  }
  return f;
}

double OcpQpKkt::MaxAbsolute() const {
  return std::max({primal_residual, dual_residual, complementarity, sign_violation});
}

double OcpQpKkt::MaxRelative() const {
  const double ps = std::max(1.0, primal_scale);
  const double ds = std::max(1.0, dual_scale);
  return std::max(
      {primal_residual / ps, dual_residual / ds, complementarity / (ps * ds), sign_violation / ds});
}

OcpQpKkt ComputeKktResiduals(const OcpQp& qp, const OcpQpSolution& sol) {
  OcpQpKkt kkt;
  auto fail = [&kkt]() {
    kkt.primal_residual = kkt.dual_residual = kkt.complementarity = kkt.sign_violation =
        kkt.slack_optimality = kInf;
    kkt.sizes_ok = false;
    return kkt;
  };
  if (!qp.IsValid(nullptr)) return fail();
  const int n = qp.horizon();
  const size_t n_stages = static_cast<size_t>(n) + 1;
  if (sol.x.size() != n_stages || sol.u.size() != static_cast<size_t>(n)) return fail();
  for (int k = 0; k <= n; ++k) {
    const OcpQpStage& st = qp.stages[static_cast<size_t>(k)];
    if (sol.x[static_cast<size_t>(k)].size() != st.nx()) return fail();
    if (k < n && sol.u[static_cast<size_t>(k)].size() != st.nu()) return fail();
  }

  RowAccumulator rows{&kkt};
  auto scale_p = [&kkt](const Eigen::VectorXd& v) {
    kkt.primal_scale = std::max(kkt.primal_scale, InfNorm(v));
  };
  auto scale_d = [&kkt](const Eigen::VectorXd& v) {
    kkt.dual_scale = std::max(kkt.dual_scale, InfNorm(v));
  };

  kkt.primal_residual = InfNorm(sol.x[0] - qp.x0);
  scale_p(qp.x0);
  for (int k = 0; k <= n; ++k) {
    const size_t ks = static_cast<size_t>(k);
    const OcpQpStage& st = qp.stages[ks];
    const int nx = st.nx();
    const int nu = k < n ? st.nu() : 0;
    const int ng = st.ng();
    const Eigen::VectorXd& xk = sol.x[ks];
    const Eigen::VectorXd no_input;
    const Eigen::VectorXd& uk = k < n ? sol.u[ks] : no_input;

    const Eigen::VectorXd* pi_k = nullptr;     // multiplier of x_{k+1} = A x_k + ...
    const Eigen::VectorXd* pi_prev = nullptr;  // multiplier of x_k = A x_{k-1} + ...
    const Eigen::VectorXd* lam_x = nullptr;
    const Eigen::VectorXd* lam_u = nullptr;
    const Eigen::VectorXd* lam_g = nullptr;
    const Eigen::VectorXd* slack_g = nullptr;
    const Eigen::VectorXd* slack_x = nullptr;
    const size_t nn = static_cast<size_t>(n);
    if (k < n && !OptionalEntry(sol.pi, nn, k, qp.stages[ks + 1].nx(), &pi_k)) return fail();
    if (k > 0 && !OptionalEntry(sol.pi, nn, k - 1, nx, &pi_prev)) return fail();
    if (!OptionalEntry(sol.lam_x, n_stages, k, nx, &lam_x)) return fail();
    if (!OptionalEntry(sol.lam_g, n_stages, k, ng, &lam_g)) return fail();
    if (!OptionalEntry(sol.slack_g, n_stages, k, ng, &slack_g)) return fail();
    if (!OptionalEntry(sol.slack_x, n_stages, k, nx, &slack_x)) return fail();
    if (k < n && !OptionalEntry(sol.lam_u, nn, k, nu, &lam_u)) return fail();

    // Dynamics defect.
    if (k < n) {
      const Eigen::VectorXd ax = st.A * xk;
      const Eigen::VectorXd bu = st.B * uk;
      const Eigen::VectorXd& x_next = sol.x[ks + 1];
      kkt.primal_residual = std::max(kkt.primal_residual, InfNorm(ax + bu + st.c - x_next));
      scale_p(ax);
      scale_p(bu);
      scale_p(st.c);
      scale_p(x_next);
      scale_p(uk);
    }

    // Rows: state bounds (k ≥ 1), input bounds, general rows.
    if (k > 0) {
      for (int i = 0; i < nx; ++i) {
        const bool soft = st.StateBoundSoft(i);
        const double s = slack_x ? (*slack_x)[i] : Violation(xk[i], st.x_lo[i], st.x_hi[i]);
        rows.Add(xk[i], st.x_lo[i], st.x_hi[i], lam_x ? (*lam_x)[i] : 0.0, soft,
                 soft ? st.x_soft_l2[i] : 0.0, soft ? st.x_soft_l1[i] : 0.0, s);
      }
    }
    for (int i = 0; i < nu; ++i) {
      rows.Add(uk[i], st.u_lo[i], st.u_hi[i], lam_u ? (*lam_u)[i] : 0.0, false, 0.0, 0.0, 0.0);
    }
    const Eigen::VectorXd cx = st.C * xk;
    const Eigen::VectorXd du = nu > 0 ? Eigen::VectorXd(st.D * uk) : Eigen::VectorXd::Zero(ng);
    const Eigen::VectorXd g = cx + du;
    scale_p(cx);
    scale_p(du);
    for (int i = 0; i < ng; ++i) {
      const bool soft = st.GeneralSoft(i);
      const double s = slack_g ? (*slack_g)[i] : Violation(g[i], st.d_lo[i], st.d_hi[i]);
      rows.Add(g[i], st.d_lo[i], st.d_hi[i], lam_g ? (*lam_g)[i] : 0.0, soft,
               soft ? st.d_soft_l2[i] : 0.0, soft ? st.d_soft_l1[i] : 0.0, s);
    }

    // Stationarity in x_k (k ≥ 1; x_0 is fixed).
    if (k > 0) {
      Eigen::VectorXd grad = Eigen::VectorXd::Zero(nx);
      auto add = [&](const Eigen::VectorXd& term) {
        grad += term;
        scale_d(term);
      };
      add(st.Q * xk);
      add(st.q);
      if (nu > 0) add(st.S.transpose() * uk);
      if (k < n && pi_k) add(st.A.transpose() * *pi_k);
      if (pi_prev) add(-*pi_prev);
      if (lam_x) add(*lam_x);
      if (lam_g) add(st.C.transpose() * *lam_g);
      kkt.dual_residual = std::max(kkt.dual_residual, InfNorm(grad));
    }
    // Stationarity in u_k.
    if (k < n) {
      Eigen::VectorXd grad = Eigen::VectorXd::Zero(nu);
      auto add = [&](const Eigen::VectorXd& term) {
        grad += term;
        scale_d(term);
      };
      add(st.R * uk);
      add(st.S * xk);
      add(st.r);
      if (pi_k) add(st.B.transpose() * *pi_k);
      if (lam_u) add(*lam_u);
      if (lam_g) add(st.D.transpose() * *lam_g);
      kkt.dual_residual = std::max(kkt.dual_residual, InfNorm(grad));
    }
  }
  return kkt;
}

void ShiftOcpQpSolution(const Eigen::VectorXd& x0, OcpQpSolution* solution) {
  auto shift = [](std::vector<Eigen::VectorXd>* list) {
    std::vector<Eigen::VectorXd>& v = *list;
    for (size_t k = 0; k + 1 < v.size(); ++k) {
      if (v[k].size() == v[k + 1].size()) v[k] = v[k + 1];
    }
  };
  shift(&solution->x);
  shift(&solution->u);
  shift(&solution->pi);
  shift(&solution->lam_g);
  shift(&solution->lam_x);
  shift(&solution->lam_u);
  shift(&solution->slack_g);
  shift(&solution->slack_x);
  if (!solution->x.empty() && solution->x[0].size() == x0.size()) solution->x[0] = x0;
}

}  // namespace swarmpc
