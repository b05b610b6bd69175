// The row level of the structured QP solver: the loops over all constraint rows at once (flat
// arrays of the workspace) — row values and their transposed product per stage, the
// residuals and complementarity measures, the barrier diagonals, the elimination of the row
// unknowns from the Newton system, the row steps with the step to the boundary, the trial
// complementarity and the update. Branch-free over 0/1 masks (see `Workspace`); each loop is
// compiled for the baseline target and for AVX2 + FMA, and `Workspace::avx2` picks (the
// dispatchers at the end). Part of the translation unit riccati_qp_solver.cc (see
// riccati_simd.h).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>

#include "riccati_simd.h"
#include "riccati_workspace.h"

namespace swarmpc::riccati {
namespace {

/// Row values v = a_jᵀ w of stage k into `out` (the rows' segment). O(ng (nx + nu)).
void RowValues(const Stage& s, const Eigen::VectorXd& x, const Eigen::VectorXd& u,
               Eigen::VectorXd* out) {
  int j = s.row_begin;
  double* o = out->data();
  if (s.all_xrows) {
    for (int i = 0; i < s.nx; ++i) o[j + i] = x[i];
    j += s.nx;
  } else {
    for (int i : s.xrow_index) o[j++] = x[i];
  }
  if (s.all_urows) {
    for (int i = 0; i < s.nu; ++i) o[j + i] = u[i];
    j += s.nu;
  } else {
    for (int i : s.urow_index) o[j++] = u[i];
  }
  for (int i = 0; i < s.ng; ++i) {
    double v = 0.0;
    for (int e = s.g_begin[static_cast<size_t>(i)]; e < s.g_begin[static_cast<size_t>(i) + 1];
         ++e) {
      const int c = s.g_col[static_cast<size_t>(e)];
      v += s.g_val[static_cast<size_t>(e)] * (c < s.nx ? x[c] : u[c - s.nx]);
    }
    (*out)[j++] = v;
  }
}

/// Adds Σ_j a_j y_j over stage k's rows to (gx, gu). O(non-zeros of the rows).
void AddRowTranspose(const Stage& s, const Eigen::VectorXd& y, bool with_x, Eigen::VectorXd* gx,
                     Eigen::VectorXd* gu) {
  int j = s.row_begin;
  double *ox = gx->data(), *ou = gu->data();
  const double* yj = y.data() + j;
  if (s.all_xrows) {
    for (int i = 0; i < s.nx; ++i) ox[i] += yj[i];
    j += s.nx;
  } else {
    for (int i : s.xrow_index) ox[i] += y[j++];
  }
  yj = y.data() + j;
  if (s.all_urows) {
    for (int i = 0; i < s.nu; ++i) ou[i] += yj[i];
    j += s.nu;
  } else {
    for (int i : s.urow_index) ou[i] += y[j++];
  }
  for (int i = 0; i < s.ng; ++i, ++j) {
    const double yj = y[j];
    for (int e = s.g_begin[static_cast<size_t>(i)]; e < s.g_begin[static_cast<size_t>(i) + 1];
         ++e) {
      const int c = s.g_col[static_cast<size_t>(e)];
      if (c < s.nx) {
        if (with_x) (*gx)[c] += s.g_val[static_cast<size_t>(e)] * yj;
      } else {
        (*gu)[c - s.nx] += s.g_val[static_cast<size_t>(e)] * yj;
      }
    }
  }
}

// The row kernels below pass 32-byte vectors by value between force-inlined helpers, which
// GCC flags (-Wpsabi) as an ABI change in code compiled without AVX; they are internal
// (unnamed namespace) and always inlined, so no call with that ABI ever exists. (Not popped:
// GCC reports it where the templates are instantiated, at the end of the translation unit.)
#pragma GCC diagnostic ignored "-Wpsabi"

typedef double Double2 __attribute__((vector_size(16)));

/// A row array's entries [j, j + lanes of V) as a V (Double4, Double2, or double for the scalar
/// tails): unaligned, through memcpy. (By reference, not returned: a 32-byte vector passed by
/// value in code compiled without AVX changes the ABI.)
template <typename V>
struct RowLanes {
  V v;
  SWARMPC_KERNEL RowLanes(const double* p, int j) { __builtin_memcpy(&v, p + j, sizeof(V)); }
};
template <typename V>
SWARMPC_KERNEL void StoreLanes(double* p, int j, const V& v) {
  __builtin_memcpy(p + j, &v, sizeof(V));
}

/// Reductions of `RowResidualsImpl` (maxima and sums), per lane of V.
template <typename V>
struct RowMeasuresT {
  V pres{}, dres{}, dscale{}, gap{}, sum{}, zmax{}, all{};
};
struct RowMeasures {
  double pres = 0, dres = 0, dscale = 0, gap = 0, sum = 0, zmax = 0;
};

// Element-wise max and abs for V.
template <typename V>
SWARMPC_KERNEL V MaxV(const V& a, const V& b) {
  return a > b ? a : b;
}
template <typename V>
SWARMPC_KERNEL V AbsV(const V& a) {
  return a < 0.0 ? -a : a;
}

/// Row residuals r_pu, r_pl, r_s and y = z_u − z_l of rows [j, j + lanes of V) of the current
/// iterate, with their measures folded into `m` (see ComputeResiduals; `ps` is the primal
/// scale). Branch-free over the masks (a side without a bound has t = 1, z = 0: its products
/// vanish; a hard row has s = z_s = 0, ρ = σ = 0).
template <typename V>
SWARMPC_KERNEL void RowResidualsBlock(Workspace& w, int j, double ps, RowMeasuresT<V>& m) {
  const V v = RowLanes<V>(w.v.data(), j).v, sl = RowLanes<V>(w.s.data(), j).v;
  const V tu = RowLanes<V>(w.tu.data(), j).v, tl = RowLanes<V>(w.tl.data(), j).v;
  const V zu = RowLanes<V>(w.zu.data(), j).v, zl = RowLanes<V>(w.zl.data(), j).v;
  const V zs = RowLanes<V>(w.zs.data(), j).v;
  const V bscale = RowLanes<V>(w.bound_scale.data(), j).v;
  const V psv = V{} + ps;
  const V row_factor = psv / MaxV(psv, bscale);
  const V ru = RowLanes<V>(w.mhi.data(), j).v * (v - sl - RowLanes<V>(w.hi.data(), j).v + tu);
  const V rl = RowLanes<V>(w.mlo.data(), j).v * (RowLanes<V>(w.lo.data(), j).v - v - sl + tl);
  StoreLanes(w.rpu.data(), j, ru);
  StoreLanes(w.rpl.data(), j, rl);
  m.pres = MaxV(m.pres, MaxV(AbsV(ru), AbsV(rl)) * row_factor);
  const V cu = tu * zu, cl = tl * zl, cs = sl * zs;
  m.gap = MaxV(m.gap, MaxV(cu, MaxV(cl, cs)));
  m.sum += cu + cl + cs;
  m.zmax = MaxV(m.zmax, MaxV(zu, zl));
  const V penalty = RowLanes<V>(w.rho.data(), j).v * sl + RowLanes<V>(w.sig.data(), j).v;
  const V r = RowLanes<V>(w.msoft.data(), j).v * (penalty - zu - zl - zs);
  StoreLanes(w.rs.data(), j, r);
  m.dres = MaxV(m.dres, AbsV(r));
  const V y = zu - zl;
  StoreLanes(w.y.data(), j, y);
  // The dual scale counts the row's net multiplier (an equality row has both z large).
  m.dscale = MaxV(m.dscale, MaxV(penalty, AbsV(y)));
  m.all += ru + rl + r;
}

/// `RowResidualsBlock` over all rows, L at a time with V, then the remaining rows. A NaN
/// anywhere in the rows makes `pres` NaN (the maxima alone would drop it). O(rows).
template <typename V, int L>
SWARMPC_KERNEL RowMeasures RowResidualsImpl(Workspace& w, double ps) {
  const int rows = w.num_rows;
  RowMeasuresT<V> mv;
  RowMeasuresT<double> m;
  int j = 0;
  for (; j + L <= rows; j += L) RowResidualsBlock<V>(w, j, ps, mv);
  for (int q = 0; q < L; ++q) {
    m.pres = std::max(m.pres, mv.pres[q]);
    m.dres = std::max(m.dres, mv.dres[q]);
    m.dscale = std::max(m.dscale, mv.dscale[q]);
    m.gap = std::max(m.gap, mv.gap[q]);
    m.zmax = std::max(m.zmax, mv.zmax[q]);
    m.sum += mv.sum[q];
    m.all += mv.all[q];
  }
  for (; j < rows; ++j) RowResidualsBlock<double>(w, j, ps, m);
  RowMeasures out{m.pres, m.dres, m.dscale, m.gap, m.sum, m.zmax};
  if (!std::isfinite(m.all)) out.pres = std::numeric_limits<double>::quiet_NaN();
  return out;
}

__attribute__((target("avx2,fma"))) RowMeasures RowResidualsAvx2(Workspace& w, double ps) {
  return RowResidualsImpl<Double4, 4>(w, ps);
}
RowMeasures RowResidualsBase(Workspace& w, double ps) {
  return RowResidualsImpl<Double2, 2>(w, ps);
}

/// The rows' barrier diagonals and the reciprocals of the slacks (both depend on the iterate
/// only: computed once per iteration for the two or three Newton solves). O(rows).
SWARMPC_KERNEL void RowDiagonalsImpl(Workspace& w) {
  // Branch-free: a missing side has z = 0, t = 1 (D = 0); a hard row has s = z_s = 0 and gets
  // D_s = 0, E⁻¹ = 0 (the denominators are kept at ≥ 1 there by the 1 − m_soft terms).
  const int rows = w.num_rows;
  const double* __restrict__ tl = w.tl.data(), * __restrict__ tu = w.tu.data(), * __restrict__ zl = w.zl.data(), * __restrict__ zu = w.zu.data();
  const double *__restrict__ sl = w.s.data(), *__restrict__ zs = w.zs.data(),
                             *__restrict__ rho = w.rho.data(), *__restrict__ msoft = w.msoft.data();
  double *__restrict__ Du = w.Du.data(), *__restrict__ Dl = w.Dl.data(),
                       *__restrict__ Ds = w.Ds.data(), *__restrict__ Einv = w.Einv.data(),
                       *__restrict__ d = w.d.data();
  double *__restrict__ tuinv = w.tuinv.data(), *__restrict__ tlinv = w.tlinv.data(),
                       *__restrict__ sinv = w.sinv.data();
  // ivdep: the arrays are distinct (GCC does not apply restrict to these locals, and the
  // run-time alias checks it would need instead exceed its limit).
#pragma GCC ivdep
  for (int j = 0; j < rows; ++j) {
    const double hard = 1.0 - msoft[j];
    const double iu = 1.0 / tu[j], il = 1.0 / tl[j], is = 1.0 / (sl[j] + hard);
    const double du = zu[j] * iu, dl = zl[j] * il, ds = zs[j] * is;
    const double einv = msoft[j] / (rho[j] + du + dl + ds + hard);
    tuinv[j] = iu;
    tlinv[j] = il;
    sinv[j] = is;
    Du[j] = du;
    Dl[j] = dl;
    Ds[j] = ds;
    Einv[j] = einv;
    d[j] = du + dl - (du - dl) * (du - dl) * einv;
  }
}

/// Row elimination of the Newton system for the complementarity target `target` (r_c = t z −
/// target, plus Mehrotra's second-order term Δt Δz of the step in the workspace when
/// `second_order`): g = (z r_p − r_c)/t, f, e. Branch-free (see RowDiagonalsImpl): a missing
/// side has z = r_p = 0 and mask 0, so r_c = g = 0; a hard row has r_s = 0, mask 0 and E⁻¹ = 0,
/// so g_s = 0 and e = g_u − g_l. O(rows).
template <bool kSecondOrder>
SWARMPC_KERNEL void RowEliminationLoop(Workspace& w, double target) {
  const int rows = w.num_rows;
  const double* __restrict__ tl = w.tl.data(), * __restrict__ tu = w.tu.data(), * __restrict__ zl = w.zl.data(), * __restrict__ zu = w.zu.data();
  const double* __restrict__ sl = w.s.data(), * __restrict__ zs = w.zs.data();
  const double *__restrict__ dtl = w.dtl.data(), *__restrict__ dtu = w.dtu.data(),
                             *__restrict__ dzl = w.dzl.data(), *__restrict__ dzu = w.dzu.data(),
                             *__restrict__ dsl = w.ds.data(), *__restrict__ dzs = w.dzs.data();
  const double *__restrict__ mlo = w.mlo.data(), *__restrict__ mhi = w.mhi.data(),
                             *__restrict__ msoft = w.msoft.data();
  const double* __restrict__ rpl = w.rpl.data(), * __restrict__ rpu = w.rpu.data(), * __restrict__ rs = w.rs.data();
  const double *__restrict__ tuinv = w.tuinv.data(), *__restrict__ tlinv = w.tlinv.data(),
                             *__restrict__ sinv = w.sinv.data();
  const double *__restrict__ Du = w.Du.data(), *__restrict__ Dl = w.Dl.data(),
                             *__restrict__ Einv = w.Einv.data();
  double* __restrict__ gl = w.gl.data(), * __restrict__ gu = w.gu.data(), * __restrict__ gs = w.gs.data(), * __restrict__ f = w.f.data(), * __restrict__ e = w.e.data();
  // ivdep: the arrays are distinct (GCC does not apply restrict to these locals, and the
  // run-time alias checks it would need instead exceed its limit).
#pragma GCC ivdep
  for (int j = 0; j < rows; ++j) {
    // (The step is not read without the second-order term: it may be a failed solve's.)
    const double su = kSecondOrder ? dtu[j] * dzu[j] : 0.0;
    const double sl2 = kSecondOrder ? dtl[j] * dzl[j] : 0.0;
    const double ss = kSecondOrder ? dsl[j] * dzs[j] : 0.0;
    const double rcu = mhi[j] * (tu[j] * zu[j] + su - target);
    const double rcl = mlo[j] * (tl[j] * zl[j] + sl2 - target);
    const double rcs = msoft[j] * (sl[j] * zs[j] + ss - target);
    const double guj = (zu[j] * rpu[j] - rcu) * tuinv[j];
    const double glj = (zl[j] * rpl[j] - rcl) * tlinv[j];
    const double gsj = -rcs * sinv[j];
    const double fj = -rs[j] + guj + glj + gsj;
    gu[j] = guj;
    gl[j] = glj;
    gs[j] = gsj;
    f[j] = fj;
    e[j] = guj - glj - (Du[j] - Dl[j]) * fj * Einv[j];
  }
}

SWARMPC_KERNEL void RowEliminationImpl(Workspace& w, double target, bool second_order) {
  if (second_order) {
    RowEliminationLoop<true>(w, target);
  } else {
    RowEliminationLoop<false>(w, target);
  }
}

/// Row steps of rows [j, j + lanes of V) from the row values' step dv, and the smallest step
/// length α = −value/step over their negative steps folded into `alpha`. Branch-free: zero
/// steps for missing sides (m = 0, g = D = 0) and hard slacks (E⁻¹ = 0), and zero steps never
/// limit (a data-dependent sign as a branch was mispredicted a third of the time).
template <typename V>
SWARMPC_KERNEL void RowStepsBlock(Workspace& w, int j, V& alpha) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const V dv = RowLanes<V>(w.dv.data(), j).v;
  const V du = RowLanes<V>(w.Du.data(), j).v, dl = RowLanes<V>(w.Dl.data(), j).v;
  const V ds = (RowLanes<V>(w.f.data(), j).v + (du - dl) * dv) * RowLanes<V>(w.Einv.data(), j).v;
  const V dzs = RowLanes<V>(w.gs.data(), j).v - RowLanes<V>(w.Ds.data(), j).v * ds;
  const V dtu = RowLanes<V>(w.mhi.data(), j).v * (-RowLanes<V>(w.rpu.data(), j).v - dv + ds);
  const V dzu = RowLanes<V>(w.gu.data(), j).v + du * (dv - ds);
  const V dtl = RowLanes<V>(w.mlo.data(), j).v * (-RowLanes<V>(w.rpl.data(), j).v + dv + ds);
  const V dzl = RowLanes<V>(w.gl.data(), j).v - dl * (dv + ds);
  StoreLanes(w.ds.data(), j, ds);
  StoreLanes(w.dzs.data(), j, dzs);
  StoreLanes(w.dtu.data(), j, dtu);
  StoreLanes(w.dzu.data(), j, dzu);
  StoreLanes(w.dtl.data(), j, dtl);
  StoreLanes(w.dzl.data(), j, dzl);
  const V inf = V{} + kInf;
  auto fold = [&](const double* value, const V& step) {
    const V limit = step < 0.0 ? -RowLanes<V>(value, j).v / step : inf;
    alpha = limit < alpha ? limit : alpha;
  };
  fold(w.s.data(), ds);
  fold(w.zs.data(), dzs);
  fold(w.tu.data(), dtu);
  fold(w.zu.data(), dzu);
  fold(w.tl.data(), dtl);
  fold(w.zl.data(), dzl);
}

/// All row steps and the largest α keeping every slack and multiplier non-negative (+inf when
/// no step limits). L rows at a time with V, then the remaining rows. O(rows).
template <typename V, int L>
SWARMPC_KERNEL double RowStepsImpl(Workspace& w) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const int rows = w.num_rows;
  V acc = V{} + kInf;
  int j = 0;
  for (; j + L <= rows; j += L) RowStepsBlock<V>(w, j, acc);
  double alpha = kInf;
  for (int q = 0; q < L; ++q) alpha = std::min(alpha, acc[q]);
  for (; j < rows; ++j) RowStepsBlock<double>(w, j, alpha);
  return alpha;
}

// The row loops for both instruction sets (see FixedStageKernelsFor), picked by w.avx2.
__attribute__((target("avx2,fma"))) void RowDiagonalsAvx2(Workspace& w) { RowDiagonalsImpl(w); }
void RowDiagonalsBase(Workspace& w) { RowDiagonalsImpl(w); }
void ComputeRowDiagonals(Workspace* w) { w->avx2 ? RowDiagonalsAvx2(*w) : RowDiagonalsBase(*w); }
__attribute__((target("avx2,fma"))) void RowEliminationAvx2(Workspace& w, double target,
                                                            bool second_order) {
  RowEliminationImpl(w, target, second_order);
}
void RowEliminationBase(Workspace& w, double target, bool second_order) {
  RowEliminationImpl(w, target, second_order);
}
__attribute__((target("avx2,fma"))) double RowStepsAvx2(Workspace& w) {
  return RowStepsImpl<Double4, 4>(w);
}
double RowStepsBase(Workspace& w) { return RowStepsImpl<Double2, 2>(w); }

/// Mean complementarity after a step of length α along the current direction. O(rows).
/// Sides without a bound have z = 0 and zero steps, hard rows s = z_s = 0: they add nothing.
SWARMPC_KERNEL double MuAfterStepImpl(const Workspace& w, double alpha) {
  double sum = 0.0;
  const int rows = w.num_rows;
  const double *tu = w.tu.data(), *zu = w.zu.data(), *tl = w.tl.data(), *zl = w.zl.data();
  const double *dtu = w.dtu.data(), *dzu = w.dzu.data(), *dtl = w.dtl.data(), *dzl = w.dzl.data();
  const double *s = w.s.data(), *zs = w.zs.data(), *ds = w.ds.data(), *dzs = w.dzs.data();
  for (int j = 0; j < rows; ++j) {
    sum += (tu[j] + alpha * dtu[j]) * (zu[j] + alpha * dzu[j]) +
           (tl[j] + alpha * dtl[j]) * (zl[j] + alpha * dzl[j]) +
           (s[j] + alpha * ds[j]) * (zs[j] + alpha * dzs[j]);
  }
  return sum / w.num_pairs;
}
__attribute__((target("avx2,fma"))) double MuAfterStepAvx2(const Workspace& w, double alpha) {
  return MuAfterStepImpl(w, alpha);
}
double MuAfterStepBase(const Workspace& w, double alpha) { return MuAfterStepImpl(w, alpha); }
double MuAfterStep(const Workspace& w, double alpha) {
  if (w.num_pairs == 0) return 0.0;
  return w.avx2 ? MuAfterStepAvx2(w, alpha) : MuAfterStepBase(w, alpha);
}

/// The step of length α on the row iterates. Missing sides and hard slacks have zero steps:
/// they stay at t = 1, z = 0 and s = 0. O(rows).
SWARMPC_KERNEL void StepRowsImpl(Workspace& w, double alpha) {
  const int rows = w.num_rows;
  double* __restrict__ val[6] = {w.tu.data(), w.zu.data(), w.tl.data(),
                                 w.zl.data(), w.s.data(),  w.zs.data()};
  const double* __restrict__ step[6] = {w.dtu.data(), w.dzu.data(), w.dtl.data(),
                                        w.dzl.data(), w.ds.data(),  w.dzs.data()};
  for (int a = 0; a < 6; ++a) {
    double* __restrict__ v = val[a];
    const double* __restrict__ d = step[a];
    // ivdep: distinct arrays (see RowDiagonalsImpl).
#pragma GCC ivdep
    for (int j = 0; j < rows; ++j) v[j] += alpha * d[j];
  }
}
__attribute__((target("avx2,fma"))) void StepRowsAvx2(Workspace& w, double alpha) {
  StepRowsImpl(w, alpha);
}
void StepRowsBase(Workspace& w, double alpha) { StepRowsImpl(w, alpha); }

// Dispatch by `Workspace::avx2` for the loops above without their own dispatcher.
RowMeasures RowResiduals(Workspace& w, double ps) {
  return w.avx2 ? RowResidualsAvx2(w, ps) : RowResidualsBase(w, ps);
}
void RowElimination(Workspace& w, double target, bool second_order) {
  if (w.avx2) {
    RowEliminationAvx2(w, target, second_order);
  } else {
    RowEliminationBase(w, target, second_order);
  }
}
double RowSteps(Workspace& w) { return w.avx2 ? RowStepsAvx2(w) : RowStepsBase(w); }
void StepRows(Workspace& w, double alpha) {
  if (w.avx2) {
    StepRowsAvx2(w, alpha);
  } else {
    StepRowsBase(w, alpha);
  }
}

}  // namespace
}  // namespace swarmpc::riccati
