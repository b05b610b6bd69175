#include "swarmpc/nlp/ipopt_qp_solver.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <string>
#include <vector>

#include "swarmpc/common/check.h"
#include "swarmpc/common/log.h"
#include "swarmpc/nlp/ipopt_nlp_solver.h"

namespace swarmpc {
namespace {

using Clock = std::chrono::steady_clock;

constexpr double kInf = std::numeric_limits<double>::infinity();

/// Indices of the NLP's variables and constraints. Depends only on the problem's sizes and on
/// which bounds are finite and which rows soft, summarised in `signature`.
struct Layout {
  std::vector<int> signature;
  int n = 0;                         // variables
  int m = 0;                         // constraints
  std::vector<int> x_off;            // per stage; -1 for stage 0
  std::vector<int> u_off;            // per stage k < N
  std::vector<int> dyn_off;          // per stage k < N: first dynamics row
  std::vector<char> constant_stage;  // stage without decision variables
  // Per stage and state bound i (k ≥ 1): soft slack variable and rows (-1 when absent).
  std::vector<std::vector<int>> sx_var, sx_up, sx_lo;
  // Per stage and general row i: hard row, or soft slack variable and rows (-1 when absent).
  std::vector<std::vector<int>> g_row, sg_var, sg_up, sg_lo;
  // Sparsity (C-style indices): Jacobian of the constraints, lower triangle of the Hessian.
  std::vector<int> jac_row, jac_col, hess_row, hess_col;
};

bool HasFiniteBound(double lo, double hi) { return lo > -kInf || hi < kInf; }

int BoundCode(double lo, double hi, bool soft) {
  return (lo > -kInf ? 1 : 0) | (hi < kInf ? 2 : 0) | (soft ? 4 : 0);
}

bool ConstantStage(const OcpQp& qp, int k) {
  const OcpQpStage& st = qp.stages[static_cast<size_t>(k)];
  const int nu = k < qp.horizon() ? st.nu() : 0;
  return (k == 0 ? 0 : st.nx()) + nu == 0;
}

void ComputeSignature(const OcpQp& qp, std::vector<int>* sig) {
  sig->clear();
  const int n = qp.horizon();
  sig->push_back(n);
  for (int k = 0; k <= n; ++k) {
    const OcpQpStage& st = qp.stages[static_cast<size_t>(k)];
    sig->push_back(st.nx());
    sig->push_back(st.nu());
    sig->push_back(st.ng());
    if (k > 0) {
      for (int i = 0; i < st.nx(); ++i) {
        sig->push_back(BoundCode(st.x_lo[i], st.x_hi[i], st.StateBoundSoft(i)));
      }
    }
    for (int i = 0; i < st.ng(); ++i) {
      sig->push_back(BoundCode(st.d_lo[i], st.d_hi[i], st.GeneralSoft(i)));
    }
  }
}

void BuildLayout(const OcpQp& qp, Layout* lay) {
  const int n_h = qp.horizon();
  const size_t ns = static_cast<size_t>(n_h) + 1;
  lay->x_off.assign(ns, -1);
  lay->u_off.assign(static_cast<size_t>(n_h), -1);
  lay->dyn_off.assign(static_cast<size_t>(n_h), -1);
  lay->constant_stage.assign(ns, 0);
  lay->sx_var.assign(ns, {});
  lay->sx_up.assign(ns, {});
  lay->sx_lo.assign(ns, {});
  lay->g_row.assign(ns, {});
  lay->sg_var.assign(ns, {});
  lay->sg_up.assign(ns, {});
  lay->sg_lo.assign(ns, {});
  int var = 0;
  for (int k = 1; k <= n_h; ++k) {
    lay->x_off[static_cast<size_t>(k)] = var;
    var += qp.stages[static_cast<size_t>(k)].nx();
  }
  for (int k = 0; k < n_h; ++k) {
    lay->u_off[static_cast<size_t>(k)] = var;
    var += qp.stages[static_cast<size_t>(k)].nu();
  }
  int row = 0;
  for (int k = 0; k < n_h; ++k) {
    lay->dyn_off[static_cast<size_t>(k)] = row;
    row += qp.stages[static_cast<size_t>(k) + 1].nx();
  }
  for (int k = 0; k <= n_h; ++k) {
    const size_t ks = static_cast<size_t>(k);
    const OcpQpStage& st = qp.stages[ks];
    lay->constant_stage[ks] = ConstantStage(qp, k) ? 1 : 0;
    const int nx = st.nx();
    const int ng = st.ng();
    lay->sx_var[ks].assign(static_cast<size_t>(nx), -1);
    lay->sx_up[ks].assign(static_cast<size_t>(nx), -1);
    lay->sx_lo[ks].assign(static_cast<size_t>(nx), -1);
    lay->g_row[ks].assign(static_cast<size_t>(ng), -1);
    lay->sg_var[ks].assign(static_cast<size_t>(ng), -1);
    lay->sg_up[ks].assign(static_cast<size_t>(ng), -1);
    lay->sg_lo[ks].assign(static_cast<size_t>(ng), -1);
    if (k > 0) {
      for (int i = 0; i < nx; ++i) {
        const size_t is = static_cast<size_t>(i);
        if (!st.StateBoundSoft(i) || !HasFiniteBound(st.x_lo[i], st.x_hi[i])) continue;
        lay->sx_var[ks][is] = var++;
        if (st.x_hi[i] < kInf) lay->sx_up[ks][is] = row++;
        if (st.x_lo[i] > -kInf) lay->sx_lo[ks][is] = row++;
      }
    }
    if (lay->constant_stage[ks]) continue;
    for (int i = 0; i < ng; ++i) {
      const size_t is = static_cast<size_t>(i);
      if (!HasFiniteBound(st.d_lo[i], st.d_hi[i])) continue;
      if (st.GeneralSoft(i)) {
        lay->sg_var[ks][is] = var++;
        if (st.d_hi[i] < kInf) lay->sg_up[ks][is] = row++;
        if (st.d_lo[i] > -kInf) lay->sg_lo[ks][is] = row++;
      } else {
        lay->g_row[ks][is] = row++;
      }
    }
  }
  lay->n = var;
  lay->m = row;
}

/// Writes sparse entries: appends (row, col, value) while building the structure, otherwise
/// overwrites the values in the same order.
class Emitter {
 public:
  Emitter(bool structure, std::vector<int>* rows, std::vector<int>* cols,
          std::vector<double>* values)
      : structure_(structure), rows_(rows), cols_(cols), values_(values) {
    if (structure_) {
      rows_->clear();
      cols_->clear();
      values_->clear();
    }
  }
  void operator()(int row, int col, double value) {
    if (structure_) {
      rows_->push_back(row);
      cols_->push_back(col);
      values_->push_back(value);
    } else if (pos_ < values_->size()) {
      (*values_)[pos_] = value;
    }
    ++pos_;
  }
  bool consistent() const { return pos_ == values_->size(); }

 private:
  bool structure_;
  std::vector<int>* rows_;
  std::vector<int>* cols_;
  std::vector<double>* values_;
  size_t pos_ = 0;
};

/// The OCP-QP as a `SparseNlp`: f(z) = ½ zᵀHz + hᵀz, g(z) = J z + g0, all constant.
class OcpQpNlp final : public SparseNlp {
 public:
  Layout layout;
  std::vector<double> jac_val, hess_val;  // match layout.jac_* / hess_*
  std::vector<double> lin;                // h, size n
  std::vector<double> g0;                 // constant part of g, size m
  std::vector<double> x_l, x_u, g_l, g_u;

  int num_variables() const override { return layout.n; }
  int num_constraints() const override { return layout.m; }
  const std::vector<int>& jacobian_rows() const override { return layout.jac_row; }
  const std::vector<int>& jacobian_cols() const override { return layout.jac_col; }
  const std::vector<int>& hessian_rows() const override { return layout.hess_row; }
  const std::vector<int>& hessian_cols() const override { return layout.hess_col; }

  void EvalBounds(double* xl, double* xu, double* gl, double* gu) const override {
    std::copy(x_l.begin(), x_l.end(), xl);
    std::copy(x_u.begin(), x_u.end(), xu);
    std::copy(g_l.begin(), g_l.end(), gl);
    std::copy(g_u.begin(), g_u.end(), gu);
  }

  bool EvalObjective(const double* x, double* obj_value) const override {
    double f = 0.0;
    for (int i = 0; i < layout.n; ++i) f += lin[static_cast<size_t>(i)] * x[i];
    for (size_t e = 0; e < hess_val.size(); ++e) {
      const int r = layout.hess_row[e];
      const int c = layout.hess_col[e];
      f += (r == c ? 0.5 : 1.0) * hess_val[e] * x[r] * x[c];
    }
    *obj_value = f;
    return true;
  }

  bool EvalGradient(const double* x, double* grad_f) const override {
    std::copy(lin.begin(), lin.end(), grad_f);
    for (size_t e = 0; e < hess_val.size(); ++e) {
      const int r = layout.hess_row[e];
      const int c = layout.hess_col[e];
      grad_f[r] += hess_val[e] * x[c];
      if (r != c) grad_f[c] += hess_val[e] * x[r];
    }
    return true;
  }

  bool EvalConstraints(const double* x, double* g) const override {
    std::copy(g0.begin(), g0.end(), g);
    for (size_t e = 0; e < jac_val.size(); ++e) {
      g[layout.jac_row[e]] += jac_val[e] * x[layout.jac_col[e]];
    }
    return true;
  }

  bool EvalJacobian(const double*, double* values) const override {
    std::copy(jac_val.begin(), jac_val.end(), values);
    return true;
  }

  bool EvalHessian(const double*, double obj_factor, const double*, double* values) const override {
    for (size_t e = 0; e < hess_val.size(); ++e) values[e] = obj_factor * hess_val[e];
    return true;
  }
};

/// Fills the values (and, when `structure`, the sparsity) of the constant QP data.
bool Assemble(const OcpQp& qp, bool structure, OcpQpNlp* t) {
  const Layout& lay = t->layout;
  const int n_h = qp.horizon();
  const size_t nv = static_cast<size_t>(lay.n);
  const size_t nr = static_cast<size_t>(lay.m);
  t->lin.assign(nv, 0.0);
  t->g0.assign(nr, 0.0);
  t->x_l.assign(nv, -kInf);
  t->x_u.assign(nv, kInf);
  t->g_l.assign(nr, -kInf);
  t->g_u.assign(nr, kInf);
  Layout& mlay = t->layout;
  Emitter jac(structure, &mlay.jac_row, &mlay.jac_col, &t->jac_val);
  Emitter hess(structure, &mlay.hess_row, &mlay.hess_col, &t->hess_val);

  for (int k = 0; k <= n_h; ++k) {
    const size_t ks = static_cast<size_t>(k);
    const OcpQpStage& st = qp.stages[ks];
    const int nx = st.nx();
    const int nu = k < n_h ? st.nu() : 0;
    const int xo = lay.x_off[ks];
    const int uo = k < n_h ? lay.u_off[ks] : -1;

    // Cost: Hessian blocks (lower triangle; u_k comes after x_k in z) and linear terms.
    if (k > 0) {
      for (int j = 0; j < nx; ++j) {
        for (int i = j; i < nx; ++i) hess(xo + i, xo + j, 0.5 * (st.Q(i, j) + st.Q(j, i)));
        t->lin[static_cast<size_t>(xo + j)] = st.q[j];
      }
      for (int i = 0; i < nu; ++i) {
        for (int j = 0; j < nx; ++j) hess(uo + i, xo + j, st.S(i, j));
      }
    }
    if (nu > 0) {
      for (int j = 0; j < nu; ++j) {
        for (int i = j; i < nu; ++i) hess(uo + i, uo + j, 0.5 * (st.R(i, j) + st.R(j, i)));
      }
      Eigen::VectorXd r = st.r;
      if (k == 0) r += st.S * qp.x0;
      for (int i = 0; i < nu; ++i) {
        t->lin[static_cast<size_t>(uo + i)] = r[i];
        t->x_l[static_cast<size_t>(uo + i)] = st.u_lo[i];
        t->x_u[static_cast<size_t>(uo + i)] = st.u_hi[i];
      }
    }

    // Dynamics rows A x_k + B u_k + c − x_{k+1} = 0 (x_0 folded into the constant).
    if (k < n_h) {
      const int r0 = lay.dyn_off[ks];
      const int nxn = qp.stages[ks + 1].nx();
      const int xn = lay.x_off[ks + 1];
      Eigen::VectorXd c = st.c;
      if (k == 0) c += st.A * qp.x0;
      for (int i = 0; i < nxn; ++i) {
        const int row = r0 + i;
        if (k > 0) {
          for (int j = 0; j < nx; ++j) jac(row, xo + j, st.A(i, j));
        }
        for (int j = 0; j < nu; ++j) jac(row, uo + j, st.B(i, j));
        jac(row, xn + i, -1.0);
        t->g0[static_cast<size_t>(row)] = c[i];
        t->g_l[static_cast<size_t>(row)] = 0.0;
        t->g_u[static_cast<size_t>(row)] = 0.0;
      }
    }

    // State bounds (stage ≥ 1): hard ones are variable bounds, soft ones rows with a slack.
    if (k > 0) {
      for (int i = 0; i < nx; ++i) {
        const size_t is = static_cast<size_t>(i);
        const int sv = lay.sx_var[ks][is];
        if (!st.StateBoundSoft(i)) {
          t->x_l[static_cast<size_t>(xo + i)] = st.x_lo[i];
          t->x_u[static_cast<size_t>(xo + i)] = st.x_hi[i];
          continue;
        }
        if (sv < 0) continue;
        hess(sv, sv, st.x_soft_l2[i]);
        t->lin[static_cast<size_t>(sv)] = st.x_soft_l1[i];
        t->x_l[static_cast<size_t>(sv)] = 0.0;
        if (const int row = lay.sx_up[ks][is]; row >= 0) {  // x − s ≤ hi
          jac(row, xo + i, 1.0);
          jac(row, sv, -1.0);
          t->g_u[static_cast<size_t>(row)] = st.x_hi[i];
        }
        if (const int row = lay.sx_lo[ks][is]; row >= 0) {  // x + s ≥ lo
          jac(row, xo + i, 1.0);
          jac(row, sv, 1.0);
          t->g_l[static_cast<size_t>(row)] = st.x_lo[i];
        }
      }
    }

    // General rows C x_k + D u_k (C x_0 folded into the constant on stage 0).
    if (lay.constant_stage[ks]) continue;
    const Eigen::VectorXd g_const =
        k == 0 ? Eigen::VectorXd(st.C * qp.x0) : Eigen::VectorXd::Zero(st.ng());
    for (int i = 0; i < st.ng(); ++i) {
      const size_t is = static_cast<size_t>(i);
      auto emit_row = [&](int row) {
        if (k > 0) {
          for (int j = 0; j < nx; ++j) jac(row, xo + j, st.C(i, j));
        }
        for (int j = 0; j < nu; ++j) jac(row, uo + j, st.D(i, j));
        t->g0[static_cast<size_t>(row)] = g_const[i];
      };
      if (const int row = lay.g_row[ks][is]; row >= 0) {
        emit_row(row);
        t->g_l[static_cast<size_t>(row)] = st.d_lo[i];
        t->g_u[static_cast<size_t>(row)] = st.d_hi[i];
        continue;
      }
      const int sv = lay.sg_var[ks][is];
      if (sv < 0) continue;
      hess(sv, sv, st.d_soft_l2[i]);
      t->lin[static_cast<size_t>(sv)] = st.d_soft_l1[i];
      t->x_l[static_cast<size_t>(sv)] = 0.0;
      if (const int row = lay.sg_up[ks][is]; row >= 0) {  // v − s ≤ hi
        emit_row(row);
        jac(row, sv, -1.0);
        t->g_u[static_cast<size_t>(row)] = st.d_hi[i];
      }
      if (const int row = lay.sg_lo[ks][is]; row >= 0) {  // v + s ≥ lo
        emit_row(row);
        jac(row, sv, 1.0);
        t->g_l[static_cast<size_t>(row)] = st.d_lo[i];
      }
    }
  }
  return jac.consistent() && hess.consistent();
}

/// Sizes every field of `sol` for `qp` (no allocation when the sizes already match).
void ShapeSolution(const OcpQp& qp, OcpQpSolution* sol) {
  const int n_h = qp.horizon();
  const size_t ns = static_cast<size_t>(n_h) + 1;
  const size_t nn = static_cast<size_t>(n_h);
  sol->x.resize(ns);
  sol->u.resize(nn);
  sol->pi.resize(nn);
  sol->lam_g.resize(ns);
  sol->lam_x.resize(ns);
  sol->lam_u.resize(nn);
  sol->slack_g.resize(ns);
  sol->slack_x.resize(ns);
  for (size_t k = 0; k < ns; ++k) {
    const OcpQpStage& st = qp.stages[k];
    sol->x[k].resize(st.nx());
    sol->lam_g[k].setZero(st.ng());
    sol->lam_x[k].setZero(st.nx());
    sol->slack_g[k].setZero(st.ng());
    sol->slack_x[k].setZero(st.nx());
    if (k < nn) {
      sol->u[k].resize(st.nu());
      sol->pi[k].setZero(qp.stages[k + 1].nx());
      sol->lam_u[k].setZero(st.nu());
    }
  }
}

bool SizesMatch(const std::vector<Eigen::VectorXd>& list, size_t count,
                const std::vector<int>& sizes) {
  if (list.size() != count) return false;
  for (size_t k = 0; k < count; ++k) {
    if (list[k].size() != sizes[k]) return false;
  }
  return true;
}

/// Whether `sol` can seed a solve of `qp`: primal sizes, and (for `duals`) multiplier sizes.
bool Compatible(const OcpQp& qp, const OcpQpSolution& sol, bool* duals) {
  const int n_h = qp.horizon();
  const size_t ns = static_cast<size_t>(n_h) + 1;
  const size_t nn = static_cast<size_t>(n_h);
  std::vector<int> nx(ns), nu(nn), ng(ns), nx_next(nn);
  for (size_t k = 0; k < ns; ++k) {
    nx[k] = qp.stages[k].nx();
    ng[k] = qp.stages[k].ng();
    if (k < nn) {
      nu[k] = qp.stages[k].nu();
      nx_next[k] = qp.stages[k + 1].nx();
    }
  }
  if (!SizesMatch(sol.x, ns, nx) || !SizesMatch(sol.u, nn, nu)) return false;
  for (const auto& v : sol.x) {
    if (!v.allFinite()) return false;
  }
  for (const auto& v : sol.u) {
    if (!v.allFinite()) return false;
  }
  *duals = SizesMatch(sol.pi, nn, nx_next) && SizesMatch(sol.lam_g, ns, ng) &&
           SizesMatch(sol.lam_x, ns, nx) && SizesMatch(sol.lam_u, nn, nu);
  return true;
}

/// Fills the starting point from `sol` (compatible with `qp`).
void SetStart(const OcpQp& qp, const OcpQpSolution& sol, bool duals, const Layout& lay,
              IpoptNlpStart* start) {
  const int n_h = qp.horizon();
  start->z.setZero(lay.n);
  start->z_lo_mult.setZero(lay.n);
  start->z_hi_mult.setZero(lay.n);
  start->y.setZero(lay.m);
  auto set_bound_mult = [start](int var, double lambda) {
    start->z_hi_mult[var] = std::max(lambda, 0.0);
    start->z_lo_mult[var] = std::max(-lambda, 0.0);
  };
  // Soft row: slack, its bound multiplier μ = w_l2 s + w_l1 − |λ| and the two row multipliers.
  auto set_soft = [&](int sv, int up, int lo, double v, double lo_b, double hi_b, double lambda,
                      double w_l2, double w_l1) {
    const double s = std::max({0.0, lo_b - v, v - hi_b});
    start->z[sv] = s;
    start->z_lo_mult[sv] = std::max(0.0, w_l2 * s + w_l1 - std::abs(lambda));
    if (up >= 0) start->y[up] = std::max(lambda, 0.0);
    if (lo >= 0) start->y[lo] = std::min(lambda, 0.0);
  };
  for (int k = 0; k <= n_h; ++k) {
    const size_t ks = static_cast<size_t>(k);
    const OcpQpStage& st = qp.stages[ks];
    const int nu = k < n_h ? st.nu() : 0;
    const int xo = lay.x_off[ks];
    const int uo = k < n_h ? lay.u_off[ks] : -1;
    const Eigen::VectorXd& xk = sol.x[ks];
    for (int i = 0; k > 0 && i < st.nx(); ++i) {
      start->z[xo + i] = xk[i];
      const double lam = duals ? sol.lam_x[ks][i] : 0.0;
      const size_t is = static_cast<size_t>(i);
      if (const int sv = lay.sx_var[ks][is]; sv >= 0) {
        set_soft(sv, lay.sx_up[ks][is], lay.sx_lo[ks][is], xk[i], st.x_lo[i], st.x_hi[i], lam,
                 st.x_soft_l2[i], st.x_soft_l1[i]);
      } else if (!st.StateBoundSoft(i)) {
        set_bound_mult(xo + i, lam);
      }
    }
    for (int i = 0; i < nu; ++i) {
      start->z[uo + i] = sol.u[ks][i];
      set_bound_mult(uo + i, duals ? sol.lam_u[ks][i] : 0.0);
    }
    if (k < n_h && duals) {
      for (int i = 0; i < sol.pi[ks].size(); ++i) {
        start->y[lay.dyn_off[ks] + i] = sol.pi[ks][i];
      }
    }
    if (lay.constant_stage[ks]) continue;
    Eigen::VectorXd g = st.C * xk;
    if (nu > 0) g += st.D * sol.u[ks];
    for (int i = 0; i < st.ng(); ++i) {
      const size_t is = static_cast<size_t>(i);
      const double lam = duals ? sol.lam_g[ks][i] : 0.0;
      if (const int row = lay.g_row[ks][is]; row >= 0) {
        start->y[row] = lam;
      } else if (const int sv = lay.sg_var[ks][is]; sv >= 0) {
        set_soft(sv, lay.sg_up[ks][is], lay.sg_lo[ks][is], g[i], st.d_lo[i], st.d_hi[i], lam,
                 st.d_soft_l2[i], st.d_soft_l1[i]);
      }
    }
  }
  if (!duals) {
    start->z_lo_mult.resize(0);
    start->z_hi_mult.resize(0);
    start->y.resize(0);
  }
}

/// Evaluates the rows of stages without decision variables into `sol` (optimal slacks and
/// multipliers). Returns false when a hard one is violated by more than `tolerance`.
bool ConstantRows(const OcpQp& qp, double tolerance, OcpQpSolution* sol, std::string* which) {
  bool feasible = true;
  for (int k = 0; k <= qp.horizon(); ++k) {
    if (!ConstantStage(qp, k)) continue;
    const size_t ks = static_cast<size_t>(k);
    const OcpQpStage& st = qp.stages[ks];
    const Eigen::VectorXd g = k == 0 ? Eigen::VectorXd(st.C * qp.x0)
                                     : Eigen::VectorXd(st.C * Eigen::VectorXd::Zero(st.nx()));
    for (int i = 0; i < st.ng(); ++i) {
      const double viol = std::max({0.0, st.d_lo[i] - g[i], g[i] - st.d_hi[i]});
      sol->lam_g[ks][i] = 0.0;
      sol->slack_g[ks][i] = 0.0;
      if (st.GeneralSoft(i)) {
        sol->slack_g[ks][i] = viol;
        if (viol > 0.0) {
          const double mag = st.d_soft_l2[i] * viol + st.d_soft_l1[i];
          sol->lam_g[ks][i] = g[i] > st.d_hi[i] ? mag : -mag;
        }
      } else if (viol > tolerance * std::max(1.0, std::abs(g[i]))) {
        if (feasible && which != nullptr) {
          *which = "hard row " + std::to_string(i) + " of stage " + std::to_string(k) +
                   " depends on no decision variable and is violated by " + std::to_string(viol);
        }
        feasible = false;
      }
    }
  }
  return feasible;
}

/// Copies IPOPT's result (or the starting point) into `sol` in the OcpQpSolution convention.
void ExtractSolution(const OcpQp& qp, const Layout& lay, const IpoptNlpStart& start,
                     const IpoptNlpResult* result, OcpQpSolution* sol) {
  const int n_h = qp.horizon();
  const bool from_result = result != nullptr;
  const Eigen::VectorXd& z = from_result ? result->z : start.z;
  const bool duals = from_result;
  auto z_at = [&z](int i) { return z.size() == 0 ? 0.0 : z[i]; };
  auto bound_mult = [result](int var) { return result->z_hi_mult[var] - result->z_lo_mult[var]; };
  auto row_mult = [result](int row) { return row < 0 ? 0.0 : result->y[row]; };
  // A soft row of value v in [lo, hi]: IPOPT's own slack (the KKT point it converged to) when it
  // has slack variable `sv`, else the optimal one for v; the multiplier of its two rows.
  auto soft_row = [&](double v, double lo, double hi, int sv, int up_row, int lo_row, double* slack,
                      double* lam) {
    *slack = sv >= 0 && from_result ? z_at(sv) : std::max({0.0, lo - v, v - hi});
    if (duals) *lam = row_mult(up_row) + row_mult(lo_row);
  };
  sol->x[0] = qp.x0;
  for (int k = 1; k <= n_h; ++k) {
    const size_t ks = static_cast<size_t>(k);
    for (int i = 0; i < qp.stages[ks].nx(); ++i) sol->x[ks][i] = z_at(lay.x_off[ks] + i);
  }
  for (int k = 0; k < n_h; ++k) {
    const size_t ks = static_cast<size_t>(k);
    for (int i = 0; i < qp.stages[ks].nu(); ++i) {
      sol->u[ks][i] = z_at(lay.u_off[ks] + i);
      sol->lam_u[ks][i] = duals ? bound_mult(lay.u_off[ks] + i) : 0.0;
    }
    for (int i = 0; i < sol->pi[ks].size(); ++i) {
      sol->pi[ks][i] = duals ? row_mult(lay.dyn_off[ks] + i) : 0.0;
    }
  }
  for (int k = 0; k <= n_h; ++k) {
    const size_t ks = static_cast<size_t>(k);
    const OcpQpStage& st = qp.stages[ks];
    const Eigen::VectorXd& xk = sol->x[ks];
    for (int i = 0; i < st.nx(); ++i) {
      const size_t is = static_cast<size_t>(i);
      sol->slack_x[ks][i] = 0.0;
      sol->lam_x[ks][i] = 0.0;
      if (k == 0) continue;
      if (st.StateBoundSoft(i)) {
        soft_row(xk[i], st.x_lo[i], st.x_hi[i], lay.sx_var[ks][is], lay.sx_up[ks][is],
                 lay.sx_lo[ks][is], &sol->slack_x[ks][i], &sol->lam_x[ks][i]);
      } else if (duals) {
        sol->lam_x[ks][i] = bound_mult(lay.x_off[ks] + i);
      }
    }
    if (lay.constant_stage[ks]) continue;
    Eigen::VectorXd g = st.C * xk;
    if (k < n_h && st.nu() > 0) g += st.D * sol->u[ks];
    for (int i = 0; i < st.ng(); ++i) {
      const size_t is = static_cast<size_t>(i);
      sol->slack_g[ks][i] = 0.0;
      sol->lam_g[ks][i] = 0.0;
      if (st.GeneralSoft(i)) {
        soft_row(g[i], st.d_lo[i], st.d_hi[i], lay.sg_var[ks][is], lay.sg_up[ks][is],
                 lay.sg_lo[ks][is], &sol->slack_g[ks][i], &sol->lam_g[ks][i]);
      } else if (duals) {
        sol->lam_g[ks][i] = row_mult(lay.g_row[ks][is]);
      }
    }
  }
}

}  // namespace

struct IpoptQpSolver::Impl {
  explicit Impl(const IpoptQpSolverSettings& s)
      : settings(s),
        ipopt(IpoptNlpSettings{.constant_derivatives = true,
                               .fixed_variables_as_constraints = true,
                               .mehrotra_algorithm = s.mehrotra_algorithm}) {}

  IpoptQpSolverSettings settings;
  IpoptNlpSolver ipopt;
  OcpQpNlp nlp;
  IpoptNlpStart start;
  std::vector<int> signature;  // scratch
  OcpQpSolution previous;
  bool has_previous = false;

  QpSummary Solve(const OcpQp& qp, const QpSolverOptions& options, OcpQpSolution* solution);
};

IpoptQpSolver::IpoptQpSolver(const IpoptQpSolverSettings& settings)
    : impl_(std::make_unique<Impl>(settings)) {}

IpoptQpSolver::~IpoptQpSolver() = default;

QpSummary IpoptQpSolver::Solve(const OcpQp& qp, const QpSolverOptions& options,
                               OcpQpSolution* solution) {
  const Clock::time_point start = Clock::now();
  QpSummary summary;
  try {
    summary = impl_->Solve(qp, options, solution);
  } catch (const std::exception& e) {
    summary = QpSummary{};
    summary.status = QpStatus::kNumericalError;
    summary.message = std::string("exception: ") + e.what();
  }
  summary.solve_time_s = std::chrono::duration<double>(Clock::now() - start).count();
  if (!summary.ok() && LogEnabled(LogLevel::kDebug)) {
    Log(LogLevel::kDebug, "IpoptQpSolver: " + summary.BriefReport());
  }
  return summary;
}

QpSummary IpoptQpSolver::Impl::Solve(const OcpQp& qp, const QpSolverOptions& options,
                                     OcpQpSolution* solution) {
  QpSummary summary;
  summary.status = QpStatus::kNumericalError;
  if (solution == nullptr) {
    summary.message = "solution is null";
    return summary;
  }
  if (FailsValidation(options, "invalid options: ", &summary.message) ||
      FailsValidation(qp, "invalid problem: ", &summary.message)) {
    return summary;
  }

  // Starting point: the passed solution, else the previous one.
  bool warm_duals = false;
  const OcpQpSolution* seed = nullptr;
  if (options.warm_start) {
    if (Compatible(qp, *solution, &warm_duals)) {
      seed = solution;
    } else if (has_previous && Compatible(qp, previous, &warm_duals)) {
      seed = &previous;
    }
  }
  if (settings.mehrotra_algorithm) warm_duals = false;

  // Structure (only when the sizes or the bound pattern changed) and values.
  ComputeSignature(qp, &signature);
  const bool rebuild = signature != nlp.layout.signature;
  if (rebuild) {
    BuildLayout(qp, &nlp.layout);
    nlp.layout.signature = signature;
  }
  if (!Assemble(qp, rebuild, &nlp)) {
    nlp.layout.signature.clear();
    summary.message = "internal error: inconsistent sparsity structure";
    return summary;
  }
  if (seed != nullptr) {
    // Reads `seed` before `solution` is overwritten.
    SetStart(qp, *seed, warm_duals, nlp.layout, &start);
  } else {
    start = IpoptNlpStart{};
  }
  ShapeSolution(qp, solution);

  std::string constant_violation;
  const bool constants_feasible =
      ConstantRows(qp, options.tolerance, solution, &constant_violation);
  IpoptNlpResult result;
  const bool ran_ipopt = constants_feasible && nlp.layout.n > 0;
  if (!constants_feasible) {
    summary.status = QpStatus::kInfeasible;
    summary.message = constant_violation;
  } else if (ran_ipopt) {
    IpoptNlpOptions io;
    io.tolerance = options.tolerance;
    io.acceptable_tolerance = options.tolerance;
    io.unscaled_tolerances = true;
    io.max_iterations = options.max_iterations;
    io.time_budget_s = options.time_budget_s;
    io.warm_mu_init = 1e-6;
    io.bound_relax_factor = 0.0;
    result = ipopt.Solve(nlp, start, io);
  }
  ExtractSolution(qp, nlp.layout, start, ran_ipopt && result.has_point ? &result : nullptr,
                  solution);
  solution->objective = qp.Objective(solution->x, solution->u);

  const OcpQpKkt kkt = ComputeKktResiduals(qp, *solution);
  summary.primal_residual = kkt.primal_residual;
  summary.dual_residual = kkt.dual_residual;
  summary.duality_gap = kkt.complementarity;
  summary.objective = solution->objective;
  if (ran_ipopt) {
    summary.iterations = result.iterations;
    summary.message = result.message;
    // IPOPT's acceptable stops are accepted only when the referee agrees.
    summary.status = !result.acceptable                       ? result.status
                     : kkt.MaxRelative() <= options.tolerance ? QpStatus::kSolved
                                                              : QpStatus::kNumericalError;
  } else if (constants_feasible) {
    summary.status = QpStatus::kSolved;
    summary.message = "no decision variables";
  }
  if (summary.ok() && !std::isfinite(summary.objective)) {
    summary.status = QpStatus::kNumericalError;
    summary.message += "; non-finite objective";
  }
  previous = *solution;
  has_previous = true;
  return summary;
}

}  // namespace swarmpc
