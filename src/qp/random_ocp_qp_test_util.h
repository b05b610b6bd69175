// Random, feasible-by-construction OcpQp instances for the QP solver tests.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "swarmpc/qp/ocp_qp.h"

namespace swarmpc::testing {

/// What `RandomOcpQp` generates. Sizes are maxima when `vary_sizes`.
struct RandomOcpQpOptions {
  int horizon = 5;
  int nx = 3;
  int nu = 2;
  int ng = 1;               ///< general rows per stage
  bool vary_sizes = false;  ///< nx_k ∈ [1, nx], nu_k ∈ [1, nu], ng_k ∈ [0, ng] per stage
  bool state_bounds = true;
  bool input_bounds = true;
  double bound_probability = 0.7;  ///< chance that a bound side is finite
  double soft_probability = 0.0;   ///< chance that a state bound / general row is soft
  /// Chance that a hard general row is an equality / that an input has u_lo = u_hi. Together
  /// they are limited to nu_k per stage (none on the last stage), which keeps LICQ.
  double equality_probability = 0.0;
  double fixed_input_probability = 0.0;
  double margin = 0.5;               ///< scale of the reference trajectory's distance to bounds
  double l1_only_probability = 0.2;  ///< chance that a soft row has w_l2 = 0
  double linear_cost_scale = 3.0;    ///< scale of q, r (pulls the optimum onto the bounds)
};

/// The equality-constrained family of trial `trial` (no bounds, no general rows): horizon
/// 0..8, nx 1..6, nu 1..3, sizes varying per stage when `vary_sizes`.
inline RandomOcpQpOptions EqualityOnlyOptions(int trial, bool vary_sizes) {
  return {.horizon = trial % 9,
          .nx = 1 + trial % 6,
          .nu = 1 + trial % 3,
          .ng = 0,
          .vary_sizes = vary_sizes,
          .state_bounds = false,
          .input_bounds = false};
}

/// A random convex OcpQp: stable-ish random dynamics, a jointly PD stage cost [Q Sᵀ; S R],
/// random linear terms, and bounds/general rows placed around a random reference trajectory,
/// so the hard constraints are feasible. Soft rows may be violated by the reference. When
/// `reference` is given it receives that trajectory (x, u only): a feasible point.
inline OcpQp RandomOcpQp(const RandomOcpQpOptions& o, std::mt19937& rng,
                         OcpQpSolution* reference = nullptr) {
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  auto randn = [&](int r, int c) {
    Eigen::MatrixXd m(r, c);
    for (int i = 0; i < r; ++i) {
      for (int j = 0; j < c; ++j) m(i, j) = normal(rng);
    }
    return m;
  };
  auto pick = [&](int hi, int lo) {
    return o.vary_sizes ? lo + static_cast<int>(uniform(rng) * (hi - lo + 1) * 0.9999) : hi;
  };
  const double inf = std::numeric_limits<double>::infinity();
  const int n = o.horizon;
  OcpQp qp;
  qp.stages.resize(static_cast<size_t>(n) + 1);
  std::vector<int> nx(static_cast<size_t>(n) + 1), nu(static_cast<size_t>(n) + 1),
      ng(static_cast<size_t>(n) + 1);
  for (int k = 0; k <= n; ++k) {
    nx[static_cast<size_t>(k)] = pick(o.nx, 1);
    nu[static_cast<size_t>(k)] = k < n ? pick(o.nu, 1) : 0;
    ng[static_cast<size_t>(k)] = pick(o.ng, 0);
  }
  // Reference trajectory.
  std::vector<Eigen::VectorXd> x_ref(static_cast<size_t>(n) + 1), u_ref(static_cast<size_t>(n));
  qp.x0 = randn(nx[0], 1);
  x_ref[0] = qp.x0;
  for (int k = 0; k <= n; ++k) {
    const size_t ks = static_cast<size_t>(k);
    OcpQpStage& st = qp.stages[ks];
    const int nxk = nx[ks];
    const int nuk = nu[ks];
    const int ngk = ng[ks];
    const Eigen::MatrixXd m = randn(nxk + nuk, nxk + nuk);
    const Eigen::MatrixXd w =
        m.transpose() * m / (nxk + nuk) + 0.1 * Eigen::MatrixXd::Identity(nxk + nuk, nxk + nuk);
    const Eigen::MatrixXd w_sym = 0.5 * (w + w.transpose());
    st.Q = w_sym.topLeftCorner(nxk, nxk);
    st.R = w_sym.bottomRightCorner(nuk, nuk);
    st.S = w_sym.bottomLeftCorner(nuk, nxk);
    st.q = o.linear_cost_scale * randn(nxk, 1);
    st.r = o.linear_cost_scale * randn(nuk, 1);
    if (k < n) {
      const int nxn = nx[ks + 1];
      st.A = Eigen::MatrixXd::Identity(nxn, nxk) + 0.3 * randn(nxn, nxk) / std::sqrt(nxk);
      st.B = randn(nxn, nuk);
      st.c = 0.1 * randn(nxn, 1);
      u_ref[ks] = randn(nuk, 1);
      x_ref[ks + 1] = st.A * x_ref[ks] + st.B * u_ref[ks] + st.c;
    } else {
      st.A.resize(0, nxk);
      st.B.resize(0, 0);
      st.c.resize(0);
    }
    auto side = [&](double v, double sign, bool on) {
      if (!on || uniform(rng) > o.bound_probability) return sign * inf;
      return v + sign * o.margin * (0.05 + uniform(rng));
    };
    // A soft row: random weights (not both 0), and its upper side may cut through the reference.
    auto soften = [&](double lo, double* hi, double* w_l2, double* w_l1) {
      *w_l2 = uniform(rng) < o.l1_only_probability ? 0.0 : 10.0 * uniform(rng);
      *w_l1 = uniform(rng) < 0.3 ? 0.0 : 2.0 * uniform(rng);
      if (*w_l2 == 0.0 && *w_l1 == 0.0) *w_l2 = 1.0;
      if (std::isfinite(*hi)) *hi -= o.margin * uniform(rng);
      if (*hi < lo) *hi = lo;
    };
    st.x_lo.resize(nxk);
    st.x_hi.resize(nxk);
    st.x_soft_l2.setZero(nxk);
    st.x_soft_l1.setZero(nxk);
    for (int i = 0; i < nxk; ++i) {
      st.x_lo[i] = side(x_ref[ks][i], -1.0, o.state_bounds);
      st.x_hi[i] = side(x_ref[ks][i], 1.0, o.state_bounds);
      if (uniform(rng) < o.soft_probability) {
        soften(st.x_lo[i], &st.x_hi[i], &st.x_soft_l2[i], &st.x_soft_l1[i]);
      }
    }
    st.u_lo.resize(nuk);
    st.u_hi.resize(nuk);
    // Fixed inputs and equality rows of a stage together use at most nu_k of its input
    // freedom, so the equality constraints stay linearly independent (LICQ).
    int free_inputs = nuk;
    for (int i = 0; i < nuk; ++i) {
      st.u_lo[i] = side(u_ref[ks][i], -1.0, o.input_bounds);
      st.u_hi[i] = side(u_ref[ks][i], 1.0, o.input_bounds);
      if (o.input_bounds && free_inputs > 0 && uniform(rng) < o.fixed_input_probability) {
        st.u_lo[i] = st.u_hi[i] = u_ref[ks][i];
        --free_inputs;
      }
    }
    st.C = randn(ngk, nxk);
    st.D = randn(ngk, nuk);
    st.d_lo.resize(ngk);
    st.d_hi.resize(ngk);
    st.d_soft_l2.setZero(ngk);
    st.d_soft_l1.setZero(ngk);
    const Eigen::VectorXd g_ref = k < n ? Eigen::VectorXd(st.C * x_ref[ks] + st.D * u_ref[ks])
                                        : Eigen::VectorXd(st.C * x_ref[ks]);
    for (int i = 0; i < ngk; ++i) {
      st.d_lo[i] = side(g_ref[i], -1.0, true);
      st.d_hi[i] = side(g_ref[i], 1.0, true);
      if (uniform(rng) < o.soft_probability) {
        soften(st.d_lo[i], &st.d_hi[i], &st.d_soft_l2[i], &st.d_soft_l1[i]);
      } else if (free_inputs > 0 && uniform(rng) < o.equality_probability) {
        st.d_lo[i] = st.d_hi[i] = g_ref[i];
        --free_inputs;
      }
    }
    if (o.soft_probability == 0.0) {
      st.x_soft_l2.resize(0);
      st.x_soft_l1.resize(0);
      st.d_soft_l2.resize(0);
      st.d_soft_l1.resize(0);
    }
  }
  // Stage 0's state bounds are ignored by definition: leave them unbounded.
  qp.stages[0].x_lo.setConstant(-inf);
  qp.stages[0].x_hi.setConstant(inf);
  if (reference != nullptr) {
    *reference = OcpQpSolution{};
    reference->x = x_ref;
    reference->u = u_ref;
    reference->objective = qp.Objective(x_ref, u_ref);
  }
  return qp;
}

}  // namespace swarmpc::testing
