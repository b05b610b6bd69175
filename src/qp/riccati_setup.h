// The structured QP solver's workspace set-up: sizing for a problem structure (`Setup`, the
// only place that allocates) and loading a problem's numbers (`LoadData`). Copies and integer
// bookkeeping only. Part of the translation unit riccati_qp_solver.cc, after the stage kernels
// (`Setup` picks each stage's kernels); see riccati_simd.h.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

#include "riccati_stage_kernels.h"
#include "riccati_workspace.h"
#include "swarmpc/qp/ocp_qp.h"

namespace swarmpc::riccati {
namespace {

bool IsFinite(double v) { return std::isfinite(v); }

/// The structure signature of `qp`: sizes per stage, then per row a code of
/// (finite lo, finite hi, soft). Computing it allocates only when `out` must grow.
void ComputeSignature(const OcpQp& qp, std::vector<int>* out) {
  out->clear();
  const int n = qp.horizon();
  out->push_back(n);
  for (int k = 0; k <= n; ++k) {
    const OcpQpStage& st = qp.stages[static_cast<size_t>(k)];
    out->push_back(st.nx());
    out->push_back(st.nu());
    out->push_back(st.ng());
    if (k >= 1) {
      for (int i = 0; i < st.nx(); ++i) {
        out->push_back(static_cast<int>(IsFinite(st.x_lo[i])) |
                       (static_cast<int>(IsFinite(st.x_hi[i])) << 1) |
                       (static_cast<int>(st.StateBoundSoft(i)) << 2));
      }
    }
    for (int i = 0; i < st.nu(); ++i) {
      out->push_back(static_cast<int>(IsFinite(st.u_lo[i])) |
                     (static_cast<int>(IsFinite(st.u_hi[i])) << 1));
    }
    for (int i = 0; i < st.ng(); ++i) {
      out->push_back(static_cast<int>(IsFinite(st.d_lo[i])) |
                     (static_cast<int>(IsFinite(st.d_hi[i])) << 1) |
                     (static_cast<int>(st.GeneralSoft(i)) << 2));
    }
  }
}

/// Sizes the workspace for `qp`'s structure (the only place that allocates), zeroes it and
/// picks each stage's kernels (`avx2`: the AVX2 + FMA ones).
void Setup(const OcpQp& qp, bool avx2, Workspace* w) {
  const int n = qp.horizon();
  w->have_previous = false;
  w->avx2 = avx2;
  w->stages.assign(static_cast<size_t>(n) + 1, Stage{});
  int rows = 0;
  for (int k = 0; k <= n; ++k) {
    const OcpQpStage& st = qp.stages[static_cast<size_t>(k)];
    Stage& s = w->stages[static_cast<size_t>(k)];
    s.nx = st.nx();
    s.nu = st.nu();
    s.ng = st.ng();
    s.nxn = k < n ? qp.stages[static_cast<size_t>(k) + 1].nx() : 0;
    s.row_begin = rows;
    if (k >= 1) {
      for (int i = 0; i < s.nx; ++i) {
        if (IsFinite(st.x_lo[i]) || IsFinite(st.x_hi[i])) s.xrow_index.push_back(i);
      }
    }
    for (int i = 0; i < s.nu; ++i) {
      if (IsFinite(st.u_lo[i]) || IsFinite(st.u_hi[i])) s.urow_index.push_back(i);
    }
    s.n_xrows = static_cast<int>(s.xrow_index.size());
    s.n_urows = static_cast<int>(s.urow_index.size());
    s.all_xrows = s.n_xrows == s.nx;  // (the index lists are increasing)
    s.all_urows = s.n_urows == s.nu;
    rows += s.n_xrows + s.n_urows + s.ng;
    s.x = Eigen::VectorXd::Zero(s.nx);
    s.u = Eigen::VectorXd::Zero(s.nu);
    s.pi = Eigen::VectorXd::Zero(s.nxn);
    s.dx = Eigen::VectorXd::Zero(s.nx);
    s.du = Eigen::VectorXd::Zero(s.nu);
    s.dpi = Eigen::VectorXd::Zero(s.nxn);
    s.rx = Eigen::VectorXd::Zero(s.nx);
    s.ru = Eigen::VectorXd::Zero(s.nu);
    s.rdyn = Eigen::VectorXd::Zero(s.nxn);
    s.gx = Eigen::VectorXd::Zero(s.nx);
    s.gu = Eigen::VectorXd::Zero(s.nu);
    s.Qb = Eigen::MatrixXd::Zero(s.nx, s.nx);
    s.Sb = Eigen::MatrixXd::Zero(s.nu, s.nx);
    s.Rb = Eigen::MatrixXd::Zero(s.nu, s.nu);
    s.AB = Eigen::MatrixXd::Zero(s.nxn, s.nx + s.nu);
    s.PAB = Eigen::MatrixXd::Zero(s.nxn, s.nx + s.nu);
    s.ABt = Eigen::MatrixXd::Zero(s.nx + s.nu, s.nxn);
    s.M = Eigen::MatrixXd::Zero(s.nx + s.nu, s.nx + s.nu);
    s.Lr = Eigen::MatrixXd::Zero(s.nu, s.nu);
    s.Linv = Eigen::VectorXd::Zero(s.nu);
    s.K = Eigen::MatrixXd::Zero(s.nu, s.nx);
    s.Kt = Eigen::MatrixXd::Zero(s.nx, s.nu);
    s.P = Eigen::MatrixXd::Zero(s.nx, s.nx);
    s.p = Eigen::VectorXd::Zero(s.nx);
    s.kk = Eigen::VectorXd::Zero(s.nu);
    s.pc = Eigen::VectorXd::Zero(s.nxn);
    s.re = Eigen::VectorXd::Zero(s.nu);
    s.tmp_x = Eigen::VectorXd::Zero(s.nx);
    s.tmp_u = Eigen::VectorXd::Zero(s.nu);
    s.g_begin.assign(static_cast<size_t>(s.ng) + 1, 0);
    s.g_col.assign(static_cast<size_t>(s.ng) * static_cast<size_t>(s.nx + s.nu), 0);
    s.g_val.assign(s.g_col.size(), 0.0);
    PickKernels(avx2, &s);
  }
  w->num_rows = rows;
  for (Eigen::VectorXd* vec :
       {&w->lo,    &w->bound_scale, &w->hi,  &w->rho, &w->sig, &w->tl,   &w->tu,   &w->zl,
        &w->zu,    &w->s,           &w->zs,  &w->v,   &w->rpl, &w->rpu,  &w->rs,   &w->tuinv,
        &w->tlinv, &w->sinv,        &w->Du,  &w->Dl,  &w->Ds,  &w->Einv, &w->d,    &w->e,
        &w->f,     &w->gl,          &w->gu,  &w->gs,  &w->dv,  &w->dtl,  &w->dtu,  &w->dzl,
        &w->dzu,   &w->ds,          &w->dzs, &w->y,   &w->mlo, &w->mhi,  &w->msoft}) {
    *vec = Eigen::VectorXd::Zero(rows);
  }
  w->has_lo.assign(static_cast<size_t>(rows), 0);
  w->has_hi.assign(static_cast<size_t>(rows), 0);
  w->soft.assign(static_cast<size_t>(rows), 0);
}

/// Copies the numbers of `qp` that change between solves into the workspace (bounds, soft
/// weights, [A B]). O(total rows + Σ nx_{k+1}(nx+nu)).
void LoadData(const OcpQp& qp, Workspace* w) {
  const int n = qp.horizon();
  int pairs = 0;
  for (int k = 0; k <= n; ++k) {
    const OcpQpStage& st = qp.stages[static_cast<size_t>(k)];
    Stage& s = w->stages[static_cast<size_t>(k)];
    if (k < n) {
      s.AB.leftCols(s.nx) = st.A;
      s.AB.rightCols(s.nu) = st.B;
      s.ABt = s.AB.transpose();
    }
    int j = s.row_begin;
    auto load = [&](double lo, double hi, bool soft, double rho, double sig) {
      w->has_lo[static_cast<size_t>(j)] = IsFinite(lo);
      w->has_hi[static_cast<size_t>(j)] = IsFinite(hi);
      w->lo[j] = IsFinite(lo) ? lo : 0.0;
      w->hi[j] = IsFinite(hi) ? hi : 0.0;
      w->bound_scale[j] = std::max(std::abs(w->lo[j]), std::abs(w->hi[j]));
      const bool active = IsFinite(lo) || IsFinite(hi);
      w->soft[static_cast<size_t>(j)] = soft && active;
      w->mlo[j] = IsFinite(lo) ? 1.0 : 0.0;
      w->mhi[j] = IsFinite(hi) ? 1.0 : 0.0;
      w->msoft[j] = soft && active ? 1.0 : 0.0;
      w->rho[j] = soft ? rho : 0.0;
      w->sig[j] = soft ? sig : 0.0;
      pairs += static_cast<int>(IsFinite(lo)) + static_cast<int>(IsFinite(hi)) +
               static_cast<int>(soft && active);
      ++j;
    };
    for (int i : s.xrow_index) {
      const bool soft = st.StateBoundSoft(i);
      load(st.x_lo[i], st.x_hi[i], soft, soft ? st.x_soft_l2[i] : 0.0,
           soft ? st.x_soft_l1[i] : 0.0);
    }
    for (int i : s.urow_index) load(st.u_lo[i], st.u_hi[i], false, 0.0, 0.0);
    int nz = 0;
    for (int i = 0; i < s.ng; ++i) {
      s.g_begin[static_cast<size_t>(i)] = nz;
      for (int c = 0; c < s.nx; ++c) {
        if (st.C(i, c) != 0.0) {
          s.g_col[static_cast<size_t>(nz)] = c;
          s.g_val[static_cast<size_t>(nz++)] = st.C(i, c);
        }
      }
      for (int c = 0; c < s.nu; ++c) {
        if (st.D(i, c) != 0.0) {
          s.g_col[static_cast<size_t>(nz)] = s.nx + c;
          s.g_val[static_cast<size_t>(nz++)] = st.D(i, c);
        }
      }
    }
    s.g_begin[static_cast<size_t>(s.ng)] = nz;
    for (int i = 0; i < s.ng; ++i) {
      const bool soft = st.GeneralSoft(i);
      load(st.d_lo[i], st.d_hi[i], soft, soft ? st.d_soft_l2[i] : 0.0,
           soft ? st.d_soft_l1[i] : 0.0);
    }
  }
  w->num_pairs = pairs;
}

}  // namespace
}  // namespace swarmpc::riccati
