#include "swarmpc/qp/ipopt_qp_solver.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <coin/IpIpoptApplication.hpp>
#include <coin/IpSolveStatistics.hpp>
#include <coin/IpTNLP.hpp>
#include <exception>
#include <limits>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "swarmpc/common/log.h"

namespace swarmpc {
namespace {

using Ipopt::Index;
using Ipopt::Number;
using Clock = std::chrono::steady_clock;

constexpr double kInf = std::numeric_limits<double>::infinity();
/// What IPOPT reads as "no bound" (its nlp_lower/upper_bound_inf default to ∓1e19).
constexpr double kIpoptInf = 1e20;

double ToIpopt(double bound) { return std::clamp(bound, -kIpoptInf, kIpoptInf); }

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
  std::vector<Index> jac_row, jac_col, hess_row, hess_col;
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
  Emitter(bool structure, std::vector<Index>* rows, std::vector<Index>* cols,
          std::vector<Number>* values)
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
  std::vector<Index>* rows_;
  std::vector<Index>* cols_;
  std::vector<Number>* values_;
  size_t pos_ = 0;
};

/// The OCP-QP as an IPOPT TNLP: f(z) = ½ zᵀHz + hᵀz, g(z) = J z + g0, all constant.
class OcpQpTnlp final : public Ipopt::TNLP {
 public:
  // --- data of the current solve, filled by the solver ---
  Layout layout;
  std::vector<Number> jac_val, hess_val;  // match layout.jac_* / hess_*
  std::vector<Number> lin;                // h, size n
  std::vector<Number> g0;                 // constant part of g, size m
  std::vector<Number> x_l, x_u, g_l, g_u;
  std::vector<Number> start_x, start_zl, start_zu, start_lambda;
  bool have_start_x = false;
  bool have_start_duals = false;
  std::optional<Clock::time_point> deadline;

  // --- results ---
  bool have_result = false;
  bool budget_hit = false;
  int last_iteration = 0;
  std::vector<Number> res_x, res_zl, res_zu, res_lambda;

  void ResetRun() {
    have_result = false;
    budget_hit = false;
    last_iteration = 0;
  }

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    n = layout.n;
    m = layout.m;
    nnz_jac_g = static_cast<Index>(layout.jac_row.size());
    nnz_h_lag = static_cast<Index>(layout.hess_row.size());
    index_style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Index n, Number* xl, Number* xu, Index m, Number* gl, Number* gu) override {
    if (n != layout.n || m != layout.m) return false;
    std::copy(x_l.begin(), x_l.end(), xl);
    std::copy(x_u.begin(), x_u.end(), xu);
    std::copy(g_l.begin(), g_l.end(), gl);
    std::copy(g_u.begin(), g_u.end(), gu);
    return true;
  }

  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number* z_L, Number* z_U,
                          Index m, bool init_lambda, Number* lambda) override {
    if (n != layout.n || m != layout.m) return false;
    if (init_x) {
      if (have_start_x) {
        std::copy(start_x.begin(), start_x.end(), x);
      } else {
        std::fill(x, x + n, 0.0);
      }
    }
    if ((init_z || init_lambda) && !have_start_duals) return false;
    if (init_z) {
      std::copy(start_zl.begin(), start_zl.end(), z_L);
      std::copy(start_zu.begin(), start_zu.end(), z_U);
    }
    if (init_lambda) std::copy(start_lambda.begin(), start_lambda.end(), lambda);
    return true;
  }

  bool eval_f(Index n, const Number* x, bool, Number& obj_value) override {
    if (n != layout.n) return false;
    double f = 0.0;
    for (Index i = 0; i < n; ++i) f += lin[static_cast<size_t>(i)] * x[i];
    for (size_t e = 0; e < hess_val.size(); ++e) {
      const Index r = layout.hess_row[e];
      const Index c = layout.hess_col[e];
      f += (r == c ? 0.5 : 1.0) * hess_val[e] * x[r] * x[c];
    }
    obj_value = f;
    return true;
  }

  bool eval_grad_f(Index n, const Number* x, bool, Number* grad_f) override {
    if (n != layout.n) return false;
    std::copy(lin.begin(), lin.end(), grad_f);
    for (size_t e = 0; e < hess_val.size(); ++e) {
      const Index r = layout.hess_row[e];
      const Index c = layout.hess_col[e];
      grad_f[r] += hess_val[e] * x[c];
      if (r != c) grad_f[c] += hess_val[e] * x[r];
    }
    return true;
  }

  bool eval_g(Index n, const Number* x, bool, Index m, Number* g) override {
    if (n != layout.n || m != layout.m) return false;
    std::copy(g0.begin(), g0.end(), g);
    for (size_t e = 0; e < jac_val.size(); ++e) {
      g[layout.jac_row[e]] += jac_val[e] * x[layout.jac_col[e]];
    }
    return true;
  }

  bool eval_jac_g(Index n, const Number*, bool, Index m, Index nele_jac, Index* iRow, Index* jCol,
                  Number* values) override {
    if (n != layout.n || m != layout.m || nele_jac != static_cast<Index>(layout.jac_row.size())) {
      return false;
    }
    if (values == nullptr) {
      std::copy(layout.jac_row.begin(), layout.jac_row.end(), iRow);
      std::copy(layout.jac_col.begin(), layout.jac_col.end(), jCol);
    } else {
      std::copy(jac_val.begin(), jac_val.end(), values);
    }
    return true;
  }

  bool eval_h(Index n, const Number*, bool, Number obj_factor, Index, const Number*, bool,
              Index nele_hess, Index* iRow, Index* jCol, Number* values) override {
    if (n != layout.n || nele_hess != static_cast<Index>(layout.hess_row.size())) return false;
    if (values == nullptr) {
      std::copy(layout.hess_row.begin(), layout.hess_row.end(), iRow);
      std::copy(layout.hess_col.begin(), layout.hess_col.end(), jCol);
    } else {
      for (size_t e = 0; e < hess_val.size(); ++e) values[e] = obj_factor * hess_val[e];
    }
    return true;
  }

  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number* z_L,
                         const Number* z_U, Index m, const Number*, const Number* lambda, Number,
                         const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    if (n != layout.n || m != layout.m) return;
    res_x.assign(x, x + n);
    res_zl.assign(z_L, z_L + n);
    res_zu.assign(z_U, z_U + n);
    res_lambda.assign(lambda, lambda + m);
    have_result = true;
  }

  bool intermediate_callback(Ipopt::AlgorithmMode, Index iter, Number, Number, Number, Number,
                             Number, Number, Number, Number, Index, const Ipopt::IpoptData*,
                             Ipopt::IpoptCalculatedQuantities*) override {
    last_iteration = iter;
    if (deadline && Clock::now() > *deadline) {
      budget_hit = true;
      return false;
    }
    return true;
  }
};

/// Fills the values (and, when `structure`, the sparsity) of the constant QP data.
bool Assemble(const OcpQp& qp, bool structure, OcpQpTnlp* t) {
  const Layout& lay = t->layout;
  const int n_h = qp.horizon();
  const size_t nv = static_cast<size_t>(lay.n);
  const size_t nr = static_cast<size_t>(lay.m);
  t->lin.assign(nv, 0.0);
  t->g0.assign(nr, 0.0);
  t->x_l.assign(nv, -kIpoptInf);
  t->x_u.assign(nv, kIpoptInf);
  t->g_l.assign(nr, -kIpoptInf);
  t->g_u.assign(nr, kIpoptInf);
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
        t->x_l[static_cast<size_t>(uo + i)] = ToIpopt(st.u_lo[i]);
        t->x_u[static_cast<size_t>(uo + i)] = ToIpopt(st.u_hi[i]);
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
          t->x_l[static_cast<size_t>(xo + i)] = ToIpopt(st.x_lo[i]);
          t->x_u[static_cast<size_t>(xo + i)] = ToIpopt(st.x_hi[i]);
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
        t->g_l[static_cast<size_t>(row)] = ToIpopt(st.d_lo[i]);
        t->g_u[static_cast<size_t>(row)] = ToIpopt(st.d_hi[i]);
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
void SetStart(const OcpQp& qp, const OcpQpSolution& sol, bool duals, OcpQpTnlp* t) {
  const Layout& lay = t->layout;
  const int n_h = qp.horizon();
  t->start_x.assign(static_cast<size_t>(lay.n), 0.0);
  t->start_zl.assign(static_cast<size_t>(lay.n), 0.0);
  t->start_zu.assign(static_cast<size_t>(lay.n), 0.0);
  t->start_lambda.assign(static_cast<size_t>(lay.m), 0.0);
  auto set_bound_mult = [t](int var, double lambda) {
    t->start_zu[static_cast<size_t>(var)] = std::max(lambda, 0.0);
    t->start_zl[static_cast<size_t>(var)] = std::max(-lambda, 0.0);
  };
  // Soft row: slack, its bound multiplier μ = w_l2 s + w_l1 − |λ| and the two row multipliers.
  auto set_soft = [&](int sv, int up, int lo, double v, double lo_b, double hi_b, double lambda,
                      double w_l2, double w_l1) {
    const double s = std::max({0.0, lo_b - v, v - hi_b});
    t->start_x[static_cast<size_t>(sv)] = s;
    t->start_zl[static_cast<size_t>(sv)] = std::max(0.0, w_l2 * s + w_l1 - std::abs(lambda));
    if (up >= 0) t->start_lambda[static_cast<size_t>(up)] = std::max(lambda, 0.0);
    if (lo >= 0) t->start_lambda[static_cast<size_t>(lo)] = std::min(lambda, 0.0);
  };
  for (int k = 0; k <= n_h; ++k) {
    const size_t ks = static_cast<size_t>(k);
    const OcpQpStage& st = qp.stages[ks];
    const int nu = k < n_h ? st.nu() : 0;
    const int xo = lay.x_off[ks];
    const int uo = k < n_h ? lay.u_off[ks] : -1;
    const Eigen::VectorXd& xk = sol.x[ks];
    for (int i = 0; k > 0 && i < st.nx(); ++i) {
      t->start_x[static_cast<size_t>(xo + i)] = xk[i];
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
      t->start_x[static_cast<size_t>(uo + i)] = sol.u[ks][i];
      set_bound_mult(uo + i, duals ? sol.lam_u[ks][i] : 0.0);
    }
    if (k < n_h && duals) {
      for (int i = 0; i < sol.pi[ks].size(); ++i) {
        t->start_lambda[static_cast<size_t>(lay.dyn_off[ks] + i)] = sol.pi[ks][i];
      }
    }
    if (lay.constant_stage[ks]) continue;
    Eigen::VectorXd g = st.C * xk;
    if (nu > 0) g += st.D * sol.u[ks];
    for (int i = 0; i < st.ng(); ++i) {
      const size_t is = static_cast<size_t>(i);
      const double lam = duals ? sol.lam_g[ks][i] : 0.0;
      if (const int row = lay.g_row[ks][is]; row >= 0) {
        t->start_lambda[static_cast<size_t>(row)] = lam;
      } else if (const int sv = lay.sg_var[ks][is]; sv >= 0) {
        set_soft(sv, lay.sg_up[ks][is], lay.sg_lo[ks][is], g[i], st.d_lo[i], st.d_hi[i], lam,
                 st.d_soft_l2[i], st.d_soft_l1[i]);
      }
    }
  }
  t->have_start_x = true;
  t->have_start_duals = duals;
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
void ExtractSolution(const OcpQp& qp, const OcpQpTnlp& t, bool from_result, OcpQpSolution* sol) {
  const Layout& lay = t.layout;
  const int n_h = qp.horizon();
  const std::vector<Number>& z = from_result ? t.res_x : t.start_x;
  const bool duals = from_result;
  auto z_at = [&z](int i) { return z.empty() ? 0.0 : z[static_cast<size_t>(i)]; };
  auto bound_mult = [&t](int var) {
    return t.res_zu[static_cast<size_t>(var)] - t.res_zl[static_cast<size_t>(var)];
  };
  auto row_mult = [&t](int row) { return row < 0 ? 0.0 : t.res_lambda[static_cast<size_t>(row)]; };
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
        // IPOPT's own slack (the KKT point it converged to), else the optimal one for x.
        const int sv = lay.sx_var[ks][is];
        sol->slack_x[ks][i] = sv >= 0 && from_result
                                  ? z_at(sv)
                                  : std::max({0.0, st.x_lo[i] - xk[i], xk[i] - st.x_hi[i]});
        if (duals) sol->lam_x[ks][i] = row_mult(lay.sx_up[ks][is]) + row_mult(lay.sx_lo[ks][is]);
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
        const int sv = lay.sg_var[ks][is];
        sol->slack_g[ks][i] = sv >= 0 && from_result
                                  ? z_at(sv)
                                  : std::max({0.0, st.d_lo[i] - g[i], g[i] - st.d_hi[i]});
        if (duals) sol->lam_g[ks][i] = row_mult(lay.sg_up[ks][is]) + row_mult(lay.sg_lo[ks][is]);
      } else if (duals) {
        sol->lam_g[ks][i] = row_mult(lay.g_row[ks][is]);
      }
    }
  }
}

const char* IpoptStatusName(Ipopt::ApplicationReturnStatus status) {
  switch (status) {
    case Ipopt::Solve_Succeeded:
      return "Solve_Succeeded";
    case Ipopt::Solved_To_Acceptable_Level:
      return "Solved_To_Acceptable_Level";
    case Ipopt::Infeasible_Problem_Detected:
      return "Infeasible_Problem_Detected";
    case Ipopt::Search_Direction_Becomes_Too_Small:
      return "Search_Direction_Becomes_Too_Small";
    case Ipopt::Diverging_Iterates:
      return "Diverging_Iterates";
    case Ipopt::User_Requested_Stop:
      return "User_Requested_Stop";
    case Ipopt::Feasible_Point_Found:
      return "Feasible_Point_Found";
    case Ipopt::Maximum_Iterations_Exceeded:
      return "Maximum_Iterations_Exceeded";
    case Ipopt::Restoration_Failed:
      return "Restoration_Failed";
    case Ipopt::Error_In_Step_Computation:
      return "Error_In_Step_Computation";
    case Ipopt::Maximum_CpuTime_Exceeded:
      return "Maximum_CpuTime_Exceeded";
    case Ipopt::Not_Enough_Degrees_Of_Freedom:
      return "Not_Enough_Degrees_Of_Freedom";
    case Ipopt::Invalid_Problem_Definition:
      return "Invalid_Problem_Definition";
    case Ipopt::Invalid_Option:
      return "Invalid_Option";
    case Ipopt::Invalid_Number_Detected:
      return "Invalid_Number_Detected";
    case Ipopt::Unrecoverable_Exception:
      return "Unrecoverable_Exception";
    case Ipopt::NonIpopt_Exception_Thrown:
      return "NonIpopt_Exception_Thrown";
    case Ipopt::Insufficient_Memory:
      return "Insufficient_Memory";
    case Ipopt::Internal_Error:
      return "Internal_Error";
  }
  return "unknown IPOPT status";
}

}  // namespace

struct IpoptQpSolver::Impl {
  IpoptQpSolverSettings settings;
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app;
  OcpQpTnlp* tnlp = nullptr;  // owned by tnlp_ref
  Ipopt::SmartPtr<Ipopt::TNLP> tnlp_ref;
  bool initialized = false;
  std::string init_error;
  std::vector<int> signature;  // scratch
  OcpQpSolution previous;
  bool has_previous = false;

  QpSummary Solve(const OcpQp& qp, const QpSolverOptions& options, OcpQpSolution* solution);
  void SetOptions(const QpSolverOptions& options, bool warm, bool warm_duals);
};

IpoptQpSolver::IpoptQpSolver(const IpoptQpSolverSettings& settings)
    : impl_(std::make_unique<Impl>()) {
  impl_->settings = settings;
  try {
    // No console journal: IPOPT has nowhere to print to.
    impl_->app = new Ipopt::IpoptApplication(/*create_console_out=*/false);
    impl_->tnlp = new OcpQpTnlp();
    impl_->tnlp_ref = impl_->tnlp;
    Ipopt::SmartPtr<Ipopt::OptionsList> o = impl_->app->Options();
    bool ok = o->SetIntegerValue("print_level", 0) && o->SetStringValue("sb", "yes") &&
              o->SetStringValue("print_user_options", "no") &&
              o->SetStringValue("linear_solver", "mumps") &&
              o->SetStringValue("hessian_constant", "yes") &&
              o->SetStringValue("jac_c_constant", "yes") &&
              o->SetStringValue("jac_d_constant", "yes") &&
              o->SetNumericValue("bound_relax_factor", 0.0) &&
              o->SetStringValue("fixed_variable_treatment", "make_constraint");
    if (settings.mehrotra_algorithm) {
      ok = ok && o->SetStringValue("mehrotra_algorithm", "yes");
    }
    // Read options from an empty stream: never from an ipopt.opt in the working directory.
    std::istringstream no_options;
    const Ipopt::ApplicationReturnStatus init = impl_->app->Initialize(no_options);
    impl_->initialized = ok && init == Ipopt::Solve_Succeeded;
    if (!impl_->initialized) impl_->init_error = "IPOPT initialisation failed";
  } catch (...) {
    impl_->initialized = false;
    impl_->init_error = "IPOPT initialisation threw";
  }
}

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
  } catch (...) {
    summary = QpSummary{};
    summary.status = QpStatus::kNumericalError;
    summary.message = "unknown exception";
  }
  summary.solve_time_s = std::chrono::duration<double>(Clock::now() - start).count();
  if (!summary.ok() && LogEnabled(LogLevel::kDebug)) {
    Log(LogLevel::kDebug, "IpoptQpSolver: " + summary.BriefReport());
  }
  return summary;
}

void IpoptQpSolver::Impl::SetOptions(const QpSolverOptions& options, bool warm, bool warm_duals) {
  Ipopt::SmartPtr<Ipopt::OptionsList> o = app->Options();
  const double tol = options.tolerance;
  o->SetNumericValue("tol", tol);
  o->SetNumericValue("acceptable_tol", tol);
  o->SetNumericValue("dual_inf_tol", tol);
  o->SetNumericValue("constr_viol_tol", tol);
  o->SetNumericValue("compl_inf_tol", tol);
  o->SetIntegerValue("max_iter", options.max_iterations);
  o->SetStringValue("warm_start_init_point", warm && warm_duals ? "yes" : "no");
  if (warm && warm_duals) {
    o->SetNumericValue("warm_start_bound_push", 1e-6);
    o->SetNumericValue("warm_start_bound_frac", 1e-6);
    o->SetNumericValue("warm_start_slack_bound_push", 1e-6);
    o->SetNumericValue("warm_start_slack_bound_frac", 1e-6);
    o->SetNumericValue("warm_start_mult_bound_push", 1e-6);
    o->SetNumericValue("mu_init", 1e-6);
  } else {
    o->SetNumericValue("mu_init", 0.1);
  }
}

QpSummary IpoptQpSolver::Impl::Solve(const OcpQp& qp, const QpSolverOptions& options,
                                     OcpQpSolution* solution) {
  QpSummary summary;
  summary.status = QpStatus::kNumericalError;
  if (solution == nullptr) {
    summary.message = "solution is null";
    return summary;
  }
  std::string error;
  if (!options.IsValid(&error)) {
    summary.message = "invalid options: " + error;
    return summary;
  }
  if (!qp.IsValid(&error)) {
    summary.message = "invalid problem: " + error;
    return summary;
  }
  if (!initialized) {
    summary.message = init_error;
    return summary;
  }

  // Starting point: the passed solution, else the previous one.
  bool warm = false;
  bool warm_duals = false;
  const OcpQpSolution* seed = nullptr;
  if (options.warm_start) {
    if (Compatible(qp, *solution, &warm_duals)) {
      seed = solution;
    } else if (has_previous && Compatible(qp, previous, &warm_duals)) {
      seed = &previous;
    }
    warm = seed != nullptr;
  }
  if (settings.mehrotra_algorithm) warm_duals = false;

  // Structure (only when the sizes or the bound pattern changed) and values.
  OcpQpTnlp& t = *tnlp;
  ComputeSignature(qp, &signature);
  const bool rebuild = signature != t.layout.signature;
  if (rebuild) {
    BuildLayout(qp, &t.layout);
    t.layout.signature = signature;
  }
  if (!Assemble(qp, rebuild, &t)) {
    t.layout.signature.clear();
    summary.message = "internal error: inconsistent sparsity structure";
    return summary;
  }
  if (warm) {
    SetStart(qp, *seed, warm_duals, &t);  // reads `seed` before `solution` is overwritten
  } else {
    t.have_start_x = false;
    t.have_start_duals = false;
    t.start_x.clear();
  }
  ShapeSolution(qp, solution);

  std::string constant_violation;
  const bool constants_feasible =
      ConstantRows(qp, options.tolerance, solution, &constant_violation);
  Ipopt::ApplicationReturnStatus status = Ipopt::Solve_Succeeded;
  bool ran_ipopt = false;
  if (!constants_feasible) {
    summary.status = QpStatus::kInfeasible;
    summary.message = constant_violation;
  } else if (t.layout.n > 0) {
    SetOptions(options, warm, warm_duals);
    t.ResetRun();
    t.deadline.reset();
    if (options.time_budget_s > 0.0 && std::isfinite(options.time_budget_s)) {
      t.deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                      std::chrono::duration<double>(options.time_budget_s));
    }
    {
      std::lock_guard lock(IpoptProcessLock());
      status = app->OptimizeTNLP(tnlp_ref);
    }
    ran_ipopt = true;
  }
  ExtractSolution(qp, t, ran_ipopt && t.have_result, solution);
  solution->objective = qp.Objective(solution->x, solution->u);

  const OcpQpKkt kkt = ComputeKktResiduals(qp, *solution);
  summary.primal_residual = kkt.primal_residual;
  summary.dual_residual = kkt.dual_residual;
  summary.duality_gap = kkt.complementarity;
  summary.objective = solution->objective;
  if (ran_ipopt) {
    summary.iterations = t.last_iteration;
    Ipopt::SmartPtr<Ipopt::SolveStatistics> stats = app->Statistics();
    if (Ipopt::IsValid(stats)) summary.iterations = stats->IterationCount();
    summary.message = std::string("IPOPT ") + IpoptStatusName(status);
    switch (status) {
      case Ipopt::Solve_Succeeded:
        summary.status = QpStatus::kSolved;
        break;
      case Ipopt::Solved_To_Acceptable_Level:
      case Ipopt::Search_Direction_Becomes_Too_Small:
        // Accepted only when the referee agrees.
        summary.status =
            kkt.MaxRelative() <= options.tolerance ? QpStatus::kSolved : QpStatus::kNumericalError;
        break;
      case Ipopt::Infeasible_Problem_Detected:
        summary.status = QpStatus::kInfeasible;
        break;
      case Ipopt::Maximum_Iterations_Exceeded:
        summary.status = QpStatus::kMaxIterations;
        break;
      case Ipopt::Maximum_CpuTime_Exceeded:
        summary.status = QpStatus::kTimeBudgetExceeded;
        break;
      case Ipopt::User_Requested_Stop:
        summary.status = t.budget_hit ? QpStatus::kTimeBudgetExceeded : QpStatus::kNumericalError;
        break;
      default:
        summary.status = QpStatus::kNumericalError;
        break;
    }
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

std::mutex& IpoptProcessLock() {
  static std::mutex mutex;
  return mutex;
}

}  // namespace swarmpc
