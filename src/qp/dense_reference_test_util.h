// Dense, exact reference solutions of small OcpQp instances for the QP solver tests.
//
// `BuildDenseQp` writes an OcpQp in full-space dense form; three solvers then give exact
// (rounding-level) primal-dual solutions, independent of every backend:
//   SolveEqualityConstrained — the dense KKT system, ignoring all inequality rows;
//   SolveByEnumeration       — tries every active set (small problems only);
//   SolvePrimalActiveSet     — a primal active-set method from a feasible point.
// `ToOcpQpSolution` maps a dense solution back to the `OcpQpSolution` sign convention, so
// `ComputeKktResiduals` applies to it.
#pragma once

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "swarmpc/qp/ocp_qp.h"

namespace swarmpc::testing {

/// min ½ zᵀHz + hᵀz + constant  s.t.  E z = e,  lo ≤ G z + g0 ≤ hi  (±inf allowed).
/// z = [x_1 .. x_N, u_0 .. u_{N−1}, s]: one slack per soft row with a finite bound. Row k of the
/// dynamics block is A x_k + B u_k − x_{k+1} = −c_k (stage 0: −c_0 − A_0 x0), so its multiplier
/// is π_k. Soft rows become v − s ≤ hi, v + s ≥ lo and s ≥ 0.
struct DenseQp {
  enum class RowKind { kStateBound, kInputBound, kGeneral, kSlack };
  struct RowOrigin {
    RowKind kind;
    int stage;
    int index;
  };
  Eigen::MatrixXd H;
  Eigen::VectorXd h;
  double constant = 0.0;
  Eigen::MatrixXd E;
  Eigen::VectorXd e;
  Eigen::MatrixXd G;
  Eigen::VectorXd g0, lo, hi;
  std::vector<RowOrigin> origin;                 ///< per row of G
  std::vector<int> x_off, u_off;                 ///< variable offsets (x_off[0] = -1)
  std::vector<std::vector<int>> sx_var, sg_var;  ///< slack of soft state bound / general row
  int n() const { return static_cast<int>(H.rows()); }
};

/// A dense primal-dual solution: H z + h + Eᵀν + Gᵀλ = 0, λ > 0 at an active upper bound.
struct DenseSolution {
  bool ok = false;
  Eigen::VectorXd z, nu, lambda;
  int systems_solved = 0;  ///< KKT systems factorised (cost measure)
};

inline DenseQp BuildDenseQp(const OcpQp& qp) {
  const double inf = std::numeric_limits<double>::infinity();
  const int n_h = qp.horizon();
  const size_t ns = static_cast<size_t>(n_h) + 1;
  DenseQp d;
  d.x_off.assign(ns, -1);
  d.u_off.assign(static_cast<size_t>(n_h), -1);
  d.sx_var.assign(ns, {});
  d.sg_var.assign(ns, {});
  int n = 0;
  for (int k = 1; k <= n_h; ++k) {
    d.x_off[static_cast<size_t>(k)] = n;
    n += qp.stages[static_cast<size_t>(k)].nx();
  }
  for (int k = 0; k < n_h; ++k) {
    d.u_off[static_cast<size_t>(k)] = n;
    n += qp.stages[static_cast<size_t>(k)].nu();
  }
  auto finite_side = [&](double l, double u) { return l > -inf || u < inf; };
  for (int k = 0; k <= n_h; ++k) {
    const OcpQpStage& st = qp.stages[static_cast<size_t>(k)];
    d.sx_var[static_cast<size_t>(k)].assign(static_cast<size_t>(st.nx()), -1);
    d.sg_var[static_cast<size_t>(k)].assign(static_cast<size_t>(st.ng()), -1);
    for (int i = 0; k > 0 && i < st.nx(); ++i) {
      if (st.StateBoundSoft(i) && finite_side(st.x_lo[i], st.x_hi[i])) {
        d.sx_var[static_cast<size_t>(k)][static_cast<size_t>(i)] = n++;
      }
    }
    for (int i = 0; i < st.ng(); ++i) {
      if (st.GeneralSoft(i) && finite_side(st.d_lo[i], st.d_hi[i])) {
        d.sg_var[static_cast<size_t>(k)][static_cast<size_t>(i)] = n++;
      }
    }
  }
  d.H.setZero(n, n);
  d.h.setZero(n);
  int n_dyn = 0;
  for (int k = 0; k < n_h; ++k) n_dyn += qp.stages[static_cast<size_t>(k) + 1].nx();
  d.E.setZero(n_dyn, n);
  d.e.setZero(n_dyn);
  std::vector<Eigen::VectorXd> rows;
  std::vector<double> g0, lo, hi;
  auto add_row = [&](const Eigen::VectorXd& row, double offset, double l, double u,
                     DenseQp::RowKind kind, int k, int i) {
    rows.push_back(row);
    g0.push_back(offset);
    lo.push_back(l);
    hi.push_back(u);
    d.origin.push_back({kind, k, i});
  };
  int dyn_row = 0;
  for (int k = 0; k <= n_h; ++k) {
    const size_t ks = static_cast<size_t>(k);
    const OcpQpStage& st = qp.stages[ks];
    const int nx = st.nx();
    const int nu = k < n_h ? st.nu() : 0;
    const int xo = d.x_off[ks];
    const int uo = k < n_h ? d.u_off[ks] : -1;
    // Cost.
    if (k == 0) {
      d.constant += 0.5 * qp.x0.dot(st.Q * qp.x0) + st.q.dot(qp.x0);
    } else {
      d.H.block(xo, xo, nx, nx) += st.Q;
      d.h.segment(xo, nx) += st.q;
    }
    if (nu > 0) {
      d.H.block(uo, uo, nu, nu) += st.R;
      d.h.segment(uo, nu) += st.r;
      if (k == 0) {
        d.h.segment(uo, nu) += st.S * qp.x0;
      } else {
        d.H.block(uo, xo, nu, nx) += st.S;
        d.H.block(xo, uo, nx, nu) += st.S.transpose();
      }
    }
    // Dynamics.
    if (k < n_h) {
      const int nxn = qp.stages[ks + 1].nx();
      if (k > 0) d.E.block(dyn_row, xo, nxn, nx) = st.A;
      if (nu > 0) d.E.block(dyn_row, uo, nxn, nu) = st.B;
      d.E.block(dyn_row, d.x_off[ks + 1], nxn, nxn) = -Eigen::MatrixXd::Identity(nxn, nxn);
      d.e.segment(dyn_row, nxn) = -st.c;
      if (k == 0) d.e.segment(dyn_row, nxn) -= st.A * qp.x0;
      dyn_row += nxn;
    }
    auto soft_rows = [&](const Eigen::VectorXd& row, double offset, double l, double u, int sv,
                         double w_l2, double w_l1, DenseQp::RowKind kind, int i) {
      d.H(sv, sv) += w_l2;
      d.h(sv) += w_l1;
      Eigen::VectorXd with_s = row;
      if (u < inf) {
        with_s(sv) = -1.0;
        add_row(with_s, offset, -inf, u, kind, k, i);
      }
      if (l > -inf) {
        with_s(sv) = 1.0;
        add_row(with_s, offset, l, inf, kind, k, i);
      }
      Eigen::VectorXd s_row = Eigen::VectorXd::Zero(n);
      s_row(sv) = 1.0;
      add_row(s_row, 0.0, 0.0, inf, DenseQp::RowKind::kSlack, k, sv);
    };
    // State bounds.
    for (int i = 0; k > 0 && i < nx; ++i) {
      if (!finite_side(st.x_lo[i], st.x_hi[i])) continue;
      Eigen::VectorXd row = Eigen::VectorXd::Zero(n);
      row(xo + i) = 1.0;
      if (st.StateBoundSoft(i)) {
        soft_rows(row, 0.0, st.x_lo[i], st.x_hi[i], d.sx_var[ks][static_cast<size_t>(i)],
                  st.x_soft_l2[i], st.x_soft_l1[i], DenseQp::RowKind::kStateBound, i);
      } else {
        add_row(row, 0.0, st.x_lo[i], st.x_hi[i], DenseQp::RowKind::kStateBound, k, i);
      }
    }
    // Input bounds.
    for (int i = 0; i < nu; ++i) {
      if (!finite_side(st.u_lo[i], st.u_hi[i])) continue;
      Eigen::VectorXd row = Eigen::VectorXd::Zero(n);
      row(uo + i) = 1.0;
      add_row(row, 0.0, st.u_lo[i], st.u_hi[i], DenseQp::RowKind::kInputBound, k, i);
    }
    // General rows.
    for (int i = 0; i < st.ng(); ++i) {
      if (!finite_side(st.d_lo[i], st.d_hi[i])) continue;
      Eigen::VectorXd row = Eigen::VectorXd::Zero(n);
      double offset = 0.0;
      if (k == 0) {
        offset = st.C.row(i).dot(qp.x0);
      } else {
        row.segment(xo, nx) = st.C.row(i).transpose();
      }
      if (nu > 0) row.segment(uo, nu) = st.D.row(i).transpose();
      if (st.GeneralSoft(i)) {
        soft_rows(row, offset, st.d_lo[i], st.d_hi[i], d.sg_var[ks][static_cast<size_t>(i)],
                  st.d_soft_l2[i], st.d_soft_l1[i], DenseQp::RowKind::kGeneral, i);
      } else {
        add_row(row, offset, st.d_lo[i], st.d_hi[i], DenseQp::RowKind::kGeneral, k, i);
      }
    }
  }
  const int m = static_cast<int>(rows.size());
  d.G.setZero(m, n);
  d.g0.resize(m);
  d.lo.resize(m);
  d.hi.resize(m);
  for (int r = 0; r < m; ++r) {
    d.G.row(r) = rows[static_cast<size_t>(r)].transpose();
    d.g0[r] = g0[static_cast<size_t>(r)];
    d.lo[r] = lo[static_cast<size_t>(r)];
    d.hi[r] = hi[static_cast<size_t>(r)];
  }
  return d;
}

namespace internal {

/// Solves the KKT system of min ½zᵀHz + hᵀz s.t. E z = e, G_W z = b_W. Returns false when it
/// is singular. λ_W follows H z + h + Eᵀν + G_Wᵀλ_W = 0.
inline bool SolveEqp(const DenseQp& d, const std::vector<int>& active, const Eigen::VectorXd& b,
                     Eigen::VectorXd* z, Eigen::VectorXd* nu, Eigen::VectorXd* lambda_w) {
  const int n = d.n();
  const int me = static_cast<int>(d.E.rows());
  const int ma = static_cast<int>(active.size());
  const int dim = n + me + ma;
  Eigen::MatrixXd k = Eigen::MatrixXd::Zero(dim, dim);
  Eigen::VectorXd rhs(dim);
  k.topLeftCorner(n, n) = d.H;
  k.block(n, 0, me, n) = d.E;
  k.block(0, n, n, me) = d.E.transpose();
  rhs.head(n) = -d.h;
  rhs.segment(n, me) = d.e;
  for (int a = 0; a < ma; ++a) {
    k.block(n + me + a, 0, 1, n) = d.G.row(active[static_cast<size_t>(a)]);
    k.block(0, n + me + a, n, 1) = d.G.row(active[static_cast<size_t>(a)]).transpose();
    rhs(n + me + a) = b(a);
  }
  if (dim == 0) {
    z->resize(0);
    nu->resize(0);
    lambda_w->resize(0);
    return true;
  }
  Eigen::FullPivLU<Eigen::MatrixXd> lu(k);
  lu.setThreshold(1e-11);
  if (!lu.isInvertible()) return false;
  const Eigen::VectorXd sol = lu.solve(rhs);
  if (!((k * sol - rhs).cwiseAbs().maxCoeff() <= 1e-9 * (1.0 + rhs.cwiseAbs().maxCoeff()))) {
    return false;
  }
  *z = sol.head(n);
  *nu = sol.segment(n, me);
  *lambda_w = sol.tail(ma);
  return true;
}

inline double Tol(double v) { return 1e-9 * (1.0 + std::abs(v)); }

/// Marks `*s` solved at (z, ν) with multiplier lw[a] on row active[a] and 0 on the other of the
/// `m` rows.
inline void SetActiveSetSolution(const Eigen::VectorXd& z, const Eigen::VectorXd& nu, int m,
                                 const std::vector<int>& active, const Eigen::VectorXd& lw,
                                 DenseSolution* s) {
  s->ok = true;
  s->z = z;
  s->nu = nu;
  s->lambda = Eigen::VectorXd::Zero(m);
  for (size_t a = 0; a < active.size(); ++a) {
    s->lambda[active[a]] = lw[static_cast<Eigen::Index>(a)];
  }
}

}  // namespace internal

/// Exact solution of the equality-constrained part (inequality rows ignored).
inline DenseSolution SolveEqualityConstrained(const DenseQp& d) {
  DenseSolution s;
  Eigen::VectorXd lw;
  s.ok = internal::SolveEqp(d, {}, Eigen::VectorXd(), &s.z, &s.nu, &lw);
  s.lambda = Eigen::VectorXd::Zero(d.G.rows());
  s.systems_solved = 1;
  return s;
}

/// Exact solution by enumerating active sets (each row inactive, at its lower or at its upper
/// bound; rows with lo = hi always active) by increasing size, until the KKT conditions hold.
/// For convex problems with a unique solution, the first KKT point is the optimum. Stops after
/// `max_systems` factorisations (then ok = false).
inline DenseSolution SolveByEnumeration(const DenseQp& d, int max_systems = 200000) {
  const double inf = std::numeric_limits<double>::infinity();
  const int m = static_cast<int>(d.G.rows());
  const int n = d.n();
  const int me = static_cast<int>(d.E.rows());
  DenseSolution best;
  std::vector<int> always, optional;
  for (int r = 0; r < m; ++r) {
    if (d.lo[r] == d.hi[r]) {
      always.push_back(r);
    } else {
      optional.push_back(r);
    }
  }
  const int free_dims = n - me - static_cast<int>(always.size());
  // side[r]: 0 inactive, -1 lower, +1 upper.
  std::vector<int> side(static_cast<size_t>(m), 0);
  for (int r : always) side[static_cast<size_t>(r)] = 2;
  auto check = [&]() -> bool {
    std::vector<int> active;
    std::vector<double> bounds;
    for (int r = 0; r < m; ++r) {
      const int sd = side[static_cast<size_t>(r)];
      if (sd == 0) continue;
      active.push_back(r);
      bounds.push_back((sd == -1 ? d.lo[r] : d.hi[r]) - d.g0[r]);
    }
    Eigen::VectorXd b = Eigen::Map<Eigen::VectorXd>(bounds.data(), bounds.size());
    Eigen::VectorXd z, nu, lw;
    ++best.systems_solved;
    if (!internal::SolveEqp(d, active, b, &z, &nu, &lw)) return false;
    const Eigen::VectorXd v = d.G * z + d.g0;
    for (int r = 0; r < m; ++r) {
      if (side[static_cast<size_t>(r)] != 0) continue;
      if (v[r] < d.lo[r] - internal::Tol(d.lo[r]) || v[r] > d.hi[r] + internal::Tol(d.hi[r])) {
        return false;
      }
    }
    const double scale = 1.0 + (lw.size() ? lw.cwiseAbs().maxCoeff() : 0.0);
    for (size_t a = 0; a < active.size(); ++a) {
      const int sd = side[static_cast<size_t>(active[a])];
      if (sd == 1 && lw[static_cast<Eigen::Index>(a)] < -1e-9 * scale) return false;
      if (sd == -1 && lw[static_cast<Eigen::Index>(a)] > 1e-9 * scale) return false;
    }
    internal::SetActiveSetSolution(z, nu, m, active, lw, &best);
    return true;
  };
  // Recursively choose `count` active rows among optional[from..] (with sides).
  auto recurse = [&](auto&& self, size_t from, int count) -> bool {
    if (best.systems_solved >= max_systems) return false;
    if (count == 0) return check();
    for (size_t j = from; j < optional.size(); ++j) {
      const int r = optional[j];
      for (int sd : {-1, 1}) {
        if ((sd == -1 && d.lo[r] == -inf) || (sd == 1 && d.hi[r] == inf)) continue;
        side[static_cast<size_t>(r)] = sd;
        if (self(self, j + 1, count - 1)) return true;
        side[static_cast<size_t>(r)] = 0;
      }
    }
    return false;
  };
  const int max_active = std::min(std::max(free_dims, 0), static_cast<int>(optional.size()));
  for (int count = 0; count <= max_active; ++count) {
    if (recurse(recurse, 0, count)) return best;
  }
  best.ok = false;
  return best;
}

/// Primal active-set method (Nocedal & Wright, Algorithm 16.3) from a feasible `z_start`.
/// Requires a positive definite reduced Hessian on every working set (e.g. R PD and w_l2 > 0
/// on soft rows). Exact at termination.
inline DenseSolution SolvePrimalActiveSet(const DenseQp& d, const Eigen::VectorXd& z_start,
                                          int max_iterations = 1000) {
  const double inf = std::numeric_limits<double>::infinity();
  const int m = static_cast<int>(d.G.rows());
  const int me = static_cast<int>(d.E.rows());
  DenseSolution out;
  Eigen::VectorXd z = z_start;
  std::vector<int> side(static_cast<size_t>(m), 0);
  std::vector<int> working;
  auto try_add = [&](int r, int sd) {
    std::vector<int> w = working;
    w.push_back(r);
    Eigen::VectorXd zz, nn, ll;
    if (!internal::SolveEqp(d, w, Eigen::VectorXd::Zero(static_cast<Eigen::Index>(w.size())), &zz,
                            &nn, &ll)) {
      return false;
    }
    working = w;
    side[static_cast<size_t>(r)] = sd;
    return true;
  };
  const Eigen::VectorXd v0 = d.G * z + d.g0;
  for (int r = 0; r < m; ++r) {
    if (d.lo[r] == d.hi[r]) {
      try_add(r, 2);
    } else if (d.hi[r] < inf && std::abs(v0[r] - d.hi[r]) <= internal::Tol(d.hi[r])) {
      try_add(r, 1);
    } else if (d.lo[r] > -inf && std::abs(v0[r] - d.lo[r]) <= internal::Tol(d.lo[r])) {
      try_add(r, -1);
    }
  }
  for (int it = 0; it < max_iterations; ++it) {
    // Step p minimising the model on the working set: KKT with rhs −(Hz + h), zero rows.
    DenseQp step = d;
    step.h = d.H * z + d.h;
    step.e = Eigen::VectorXd::Zero(me);
    Eigen::VectorXd p, nu, lw;
    ++out.systems_solved;
    if (!internal::SolveEqp(step, working,
                            Eigen::VectorXd::Zero(static_cast<Eigen::Index>(working.size())), &p,
                            &nu, &lw)) {
      return out;
    }
    const double z_scale = 1.0 + z.cwiseAbs().maxCoeff();
    if (p.cwiseAbs().maxCoeff() <= 1e-12 * z_scale) {
      // Multipliers at z: H z + h + Eᵀν + G_Wᵀλ = 0.
      int worst = -1;
      double worst_value = 0.0;
      const double scale = 1.0 + (lw.size() ? lw.cwiseAbs().maxCoeff() : 0.0);
      for (size_t a = 0; a < working.size(); ++a) {
        const int sd = side[static_cast<size_t>(working[a])];
        const double l = lw[static_cast<Eigen::Index>(a)];
        const double wrong = sd == 1 ? -l : (sd == -1 ? l : 0.0);
        if (wrong > 1e-10 * scale && wrong > worst_value) {
          worst_value = wrong;
          worst = static_cast<int>(a);
        }
      }
      if (worst < 0) {
        internal::SetActiveSetSolution(z, nu, m, working, lw, &out);
        return out;
      }
      side[static_cast<size_t>(working[static_cast<size_t>(worst)])] = 0;
      working.erase(working.begin() + worst);
      continue;
    }
    double alpha = 1.0;
    int block = -1;
    int block_side = 0;
    const Eigen::VectorXd v = d.G * z + d.g0;
    const Eigen::VectorXd gp = d.G * p;
    for (int r = 0; r < m; ++r) {
      if (side[static_cast<size_t>(r)] != 0) continue;
      if (gp[r] > 1e-14 && d.hi[r] < inf) {
        const double a = (d.hi[r] - v[r]) / gp[r];
        if (a < alpha) {
          alpha = std::max(a, 0.0);
          block = r;
          block_side = 1;
        }
      } else if (gp[r] < -1e-14 && d.lo[r] > -inf) {
        const double a = (d.lo[r] - v[r]) / gp[r];
        if (a < alpha) {
          alpha = std::max(a, 0.0);
          block = r;
          block_side = -1;
        }
      }
    }
    z += alpha * p;
    if (block >= 0) {
      working.push_back(block);
      side[static_cast<size_t>(block)] = block_side;
    }
  }
  return out;
}

/// The dense point z of a candidate (x, u) with the optimal slacks s = max(0, lo − v, v − hi):
/// feasible for the dense QP when (x, u) satisfies the dynamics and the hard constraints.
inline Eigen::VectorXd DensePoint(const OcpQp& qp, const DenseQp& d,
                                  const std::vector<Eigen::VectorXd>& x,
                                  const std::vector<Eigen::VectorXd>& u) {
  Eigen::VectorXd z = Eigen::VectorXd::Zero(d.n());
  const int n_h = qp.horizon();
  for (int k = 0; k <= n_h; ++k) {
    const size_t ks = static_cast<size_t>(k);
    const OcpQpStage& st = qp.stages[ks];
    if (k > 0) z.segment(d.x_off[ks], st.nx()) = x[ks];
    Eigen::VectorXd g = st.C * x[ks];
    if (k < n_h) {
      z.segment(d.u_off[ks], st.nu()) = u[ks];
      g += st.D * u[ks];
    }
    for (int i = 0; i < st.nx(); ++i) {
      const int sv = d.sx_var[ks][static_cast<size_t>(i)];
      if (sv >= 0) z[sv] = std::max({0.0, st.x_lo[i] - x[ks][i], x[ks][i] - st.x_hi[i]});
    }
    for (int i = 0; i < st.ng(); ++i) {
      const int sv = d.sg_var[ks][static_cast<size_t>(i)];
      if (sv >= 0) z[sv] = std::max({0.0, st.d_lo[i] - g[i], g[i] - st.d_hi[i]});
    }
  }
  return z;
}

/// Maps a dense solution to the OcpQpSolution convention (slacks are the dense slacks).
inline OcpQpSolution ToOcpQpSolution(const OcpQp& qp, const DenseQp& d, const DenseSolution& s) {
  const int n_h = qp.horizon();
  const size_t ns = static_cast<size_t>(n_h) + 1;
  OcpQpSolution sol;
  sol.x.resize(ns);
  sol.u.resize(static_cast<size_t>(n_h));
  sol.pi.resize(static_cast<size_t>(n_h));
  sol.lam_x.resize(ns);
  sol.lam_u.resize(static_cast<size_t>(n_h));
  sol.lam_g.resize(ns);
  sol.slack_g.resize(ns);
  sol.slack_x.resize(ns);
  sol.x[0] = qp.x0;
  int dyn_row = 0;
  for (int k = 0; k <= n_h; ++k) {
    const size_t ks = static_cast<size_t>(k);
    const OcpQpStage& st = qp.stages[ks];
    if (k > 0) sol.x[ks] = s.z.segment(d.x_off[ks], st.nx());
    sol.lam_x[ks].setZero(st.nx());
    sol.lam_g[ks].setZero(st.ng());
    sol.slack_x[ks].setZero(st.nx());
    sol.slack_g[ks].setZero(st.ng());
    for (int i = 0; i < st.nx(); ++i) {
      const int sv = d.sx_var[ks][static_cast<size_t>(i)];
      if (sv >= 0) sol.slack_x[ks][i] = s.z[sv];
    }
    for (int i = 0; i < st.ng(); ++i) {
      const int sv = d.sg_var[ks][static_cast<size_t>(i)];
      if (sv >= 0) sol.slack_g[ks][i] = s.z[sv];
    }
    if (k < n_h) {
      sol.u[ks] = s.z.segment(d.u_off[ks], st.nu());
      sol.lam_u[ks].setZero(st.nu());
      const int nxn = qp.stages[ks + 1].nx();
      sol.pi[ks] = s.nu.segment(dyn_row, nxn);
      dyn_row += nxn;
    }
  }
  for (int r = 0; r < static_cast<int>(d.origin.size()); ++r) {
    const DenseQp::RowOrigin& o = d.origin[static_cast<size_t>(r)];
    const size_t ks = static_cast<size_t>(o.stage);
    switch (o.kind) {
      case DenseQp::RowKind::kStateBound:
        sol.lam_x[ks][o.index] += s.lambda[r];
        break;
      case DenseQp::RowKind::kInputBound:
        sol.lam_u[ks][o.index] += s.lambda[r];
        break;
      case DenseQp::RowKind::kGeneral:
        sol.lam_g[ks][o.index] += s.lambda[r];
        break;
      case DenseQp::RowKind::kSlack:
        break;
    }
  }
  sol.objective = qp.Objective(sol.x, sol.u);
  return sol;
}

/// A dense reference solution of an OcpQp: its dense form, the dense solution and, when that
/// is ok, the same in the OcpQpSolution convention.
struct DenseReference {
  DenseQp dense;
  DenseSolution dense_solution;
  OcpQpSolution solution;  ///< empty unless dense_solution.ok
  bool ok() const { return dense_solution.ok; }
};

/// Solves `qp` in dense form with `solve` (a function of the DenseQp returning a DenseSolution:
/// SolveEqualityConstrained, SolveByEnumeration, or a lambda around SolvePrimalActiveSet).
template <typename DenseSolver>
DenseReference SolveDense(const OcpQp& qp, const DenseSolver& solve) {
  DenseReference r;
  r.dense = BuildDenseQp(qp);
  r.dense_solution = solve(r.dense);
  if (r.dense_solution.ok) r.solution = ToOcpQpSolution(qp, r.dense, r.dense_solution);
  return r;
}

/// `SolveDense` with `SolveEqualityConstrained` (inequality rows ignored).
inline DenseReference EqualityConstrainedReference(const OcpQp& qp) {
  return SolveDense(qp, [](const DenseQp& d) { return SolveEqualityConstrained(d); });
}

/// `SolveDense` with `SolveByEnumeration` (small problems only).
inline DenseReference EnumerationReference(const OcpQp& qp) {
  return SolveDense(qp, [](const DenseQp& d) { return SolveByEnumeration(d); });
}

}  // namespace swarmpc::testing
