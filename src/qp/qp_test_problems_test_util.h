// Shared checks and small named problems for the OCP-QP backend tests (IPOPT, Riccati).
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "random_ocp_qp_test_util.h"
#include "swarmpc/qp/ocp_qp.h"
#include "swarmpc/qp/qp_solver.h"

namespace swarmpc::testing {

inline constexpr double kInf = std::numeric_limits<double>::infinity();

inline QpSolverOptions Cold() {
  QpSolverOptions o;
  o.warm_start = false;
  return o;
}

/// For comparisons of primal points: at tolerance 1e-8 an interior point stops about μ/λ away
/// from a weakly active bound (μ ≈ 1e-9), i.e. up to ~1e-5 for small multipliers λ.
inline QpSolverOptions Tight() {
  QpSolverOptions o = Cold();
  o.tolerance = 1e-11;
  return o;
}

inline double MaxAbsDiff(const std::vector<Eigen::VectorXd>& a,
                         const std::vector<Eigen::VectorXd>& b) {
  double d = 0.0;
  for (size_t k = 0; k < std::min(a.size(), b.size()); ++k) {
    if (a[k].size() > 0) d = std::max(d, (a[k] - b[k]).cwiseAbs().maxCoeff());
  }
  return a.size() == b.size() ? d : kInf;
}

inline double Scale(const std::vector<Eigen::VectorXd>& a) {
  double s = 1.0;
  for (const auto& v : a) {
    if (v.size() > 0) s = std::max(s, v.cwiseAbs().maxCoeff());
  }
  return s;
}

/// Whether (x, u) satisfies every hard constraint exactly (soft rows are priced, not checked).
inline bool HardFeasible(const OcpQp& qp, const std::vector<Eigen::VectorXd>& x,
                         const std::vector<Eigen::VectorXd>& u) {
  for (int k = 0; k <= qp.horizon(); ++k) {
    const OcpQpStage& st = qp.stages[static_cast<size_t>(k)];
    const Eigen::VectorXd& xk = x[static_cast<size_t>(k)];
    for (int i = 0; k > 0 && i < st.nx(); ++i) {
      if (!st.StateBoundSoft(i) && (xk[i] < st.x_lo[i] || xk[i] > st.x_hi[i])) return false;
    }
    Eigen::VectorXd g = st.C * xk;
    if (k < qp.horizon()) {
      const Eigen::VectorXd& uk = u[static_cast<size_t>(k)];
      for (int i = 0; i < st.nu(); ++i) {
        if (uk[i] < st.u_lo[i] || uk[i] > st.u_hi[i]) return false;
      }
      g += st.D * uk;
    }
    for (int i = 0; i < st.ng(); ++i) {
      if (!st.GeneralSoft(i) && (g[i] < st.d_lo[i] || g[i] > st.d_hi[i])) return false;
    }
  }
  return true;
}

/// Compares the objective of `sol` with random feasible perturbations: inputs moved and
/// clipped to their box, states re-simulated. Returns how many perturbations were feasible.
inline int CheckAgainstPerturbations(const OcpQp& qp, const OcpQpSolution& sol, std::mt19937& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  const double f = qp.Objective(sol.x, sol.u);
  int feasible = 0;
  for (double scale : {1e-1, 1e-2, 1e-3}) {
    for (int trial = 0; trial < 10; ++trial) {
      std::vector<Eigen::VectorXd> x = sol.x;
      std::vector<Eigen::VectorXd> u = sol.u;
      for (int k = 0; k < qp.horizon(); ++k) {
        const OcpQpStage& st = qp.stages[static_cast<size_t>(k)];
        Eigen::VectorXd& uk = u[static_cast<size_t>(k)];
        for (int i = 0; i < uk.size(); ++i) {
          uk[i] = std::clamp(uk[i] + scale * normal(rng), st.u_lo[i], st.u_hi[i]);
        }
        x[static_cast<size_t>(k) + 1] = st.A * x[static_cast<size_t>(k)] + st.B * uk + st.c;
      }
      if (!HardFeasible(qp, x, u)) continue;
      ++feasible;
      EXPECT_LE(f, qp.Objective(x, u) + 1e-8 * (1.0 + std::abs(f)));
    }
  }
  return feasible;
}

/// Moves every entry of `qp->x0` by `scale` times a draw of `normal`.
inline void PerturbX0(double scale, std::normal_distribution<double>& normal, std::mt19937& rng,
                      OcpQp* qp) {
  for (int i = 0; i < qp->x0.size(); ++i) qp->x0[i] += scale * normal(rng);
}

/// Iterations summed over the re-solves of `RunWarmStartTrials`.
struct WarmStartTotals {
  int cold = 0;
  int warm = 0;
};

/// The warm-start trials of a QP backend: 30 random problems from std::mt19937(6) (horizon
/// 2..11, nx ≤ 6, nu ≤ 3, ng ≤ 1, soft rows in every third), each solved cold, then with x0
/// moved by 1e-3 (normal) solved again cold and warm from the first solution. Expects both
/// re-solves to succeed, the warm one to meet the KKT conditions to 1e-8 and to match the
/// cold inputs to `u_tolerance` · Scale, and, when `warm_never_slower`, to take no more
/// iterations than the cold one.
inline WarmStartTotals RunWarmStartTrials(QpSolver& solver, double u_tolerance,
                                          bool warm_never_slower) {
  std::mt19937 rng(6);
  std::normal_distribution<double> normal(0.0, 1.0);
  WarmStartTotals totals;
  for (int trial = 0; trial < 30; ++trial) {
    const RandomOcpQpOptions o{.horizon = 2 + trial % 10,
                               .nx = 1 + trial % 6,
                               .nu = 1 + trial % 3,
                               .ng = trial % 2,
                               .soft_probability = trial % 3 == 0 ? 0.3 : 0.0};
    const OcpQp qp = RandomOcpQp(o, rng);
    OcpQpSolution previous;
    const QpSummary first = solver.Solve(qp, Cold(), &previous);
    EXPECT_TRUE(first.ok()) << "trial " << trial << ": " << first.BriefReport();
    if (!first.ok()) return totals;
    OcpQp perturbed = qp;
    PerturbX0(1e-3, normal, rng, &perturbed);
    OcpQpSolution cold, warm = previous;
    const QpSummary sc = solver.Solve(perturbed, Cold(), &cold);
    const QpSummary sw = solver.Solve(perturbed, QpSolverOptions{}, &warm);
    EXPECT_TRUE(sc.ok()) << "trial " << trial << ": " << sc.BriefReport();
    EXPECT_TRUE(sw.ok()) << "trial " << trial << ": " << sw.BriefReport();
    if (!sc.ok() || !sw.ok()) return totals;
    if (warm_never_slower) {
      EXPECT_LE(sw.iterations, sc.iterations) << "trial " << trial;
    }
    EXPECT_LT(ComputeKktResiduals(perturbed, warm).MaxRelative(), 1e-8) << "trial " << trial;
    EXPECT_LE(MaxAbsDiff(warm.u, cold.u), u_tolerance * Scale(cold.u)) << "trial " << trial;
    totals.cold += sc.iterations;
    totals.warm += sw.iterations;
  }
  return totals;
}

/// Double integrator (dt = 0.1), |a| ≤ 1, x0 = 0; position at stage 3 ≥ 10 is unreachable.
inline OcpQp UnreachableTarget(bool soft) {
  OcpQp qp;
  qp.Resize(5, 2, 1, 0);
  const double dt = 0.1;
  for (int k = 0; k < 5; ++k) {
    OcpQpStage& st = qp.stages[static_cast<size_t>(k)];
    st.A << 1.0, dt, 0.0, 1.0;
    st.B << 0.5 * dt * dt, dt;
    st.R << 1e-3;
    st.u_lo << -1.0;
    st.u_hi << 1.0;
  }
  for (auto& st : qp.stages) st.Q = 0.1 * Eigen::Matrix2d::Identity();
  qp.stages[3].x_lo[0] = 10.0;
  if (soft) {
    qp.stages[3].x_soft_l2 = Eigen::Vector2d(10.0, 0.0);
    qp.stages[3].x_soft_l1 = Eigen::Vector2d(1.0, 0.0);
  }
  return qp;
}

/// Double integrator tracking p_ref = 5 from rest with |a| ≤ 2 and v ≤ 1.5 (dt = 0.1, N = 30).
inline OcpQp DoubleIntegratorTracking() {
  const int n = 30;
  const double dt = 0.1;
  OcpQp qp;
  qp.Resize(n, 2, 1, 0);
  const Eigen::Vector2d x_ref(5.0, 0.0);
  for (int k = 0; k <= n; ++k) {
    OcpQpStage& st = qp.stages[static_cast<size_t>(k)];
    st.Q = Eigen::Vector2d(10.0, 1.0).asDiagonal();
    if (k == n) st.Q *= 10.0;
    st.q = -st.Q * x_ref;
    st.x_hi[1] = 1.5;
    if (k < n) {
      st.A << 1.0, dt, 0.0, 1.0;
      st.B << 0.5 * dt * dt, dt;
      st.R << 0.1;
      st.u_lo << -2.0;
      st.u_hi << 2.0;
    }
  }
  return qp;
}

}  // namespace swarmpc::testing
