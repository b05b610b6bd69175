// The stage level of the structured QP solver: the dense per-stage linear algebra of the
// Riccati recursion (factorisation, backward and forward vector sweeps, the stage residuals)
// for one stage at a time, and the choice of kernels for a stage's sizes (`PickKernels`).
// Generic kernels (Eigen, any size) and fixed-size ones for the sizes swarmpc's MPCs use, the
// latter for the baseline target and for AVX2 + FMA. Part of the translation unit
// riccati_qp_solver.cc (see riccati_simd.h); the interior-point loop calls the kernels through
// the function pointers of `Workspace::Stage`.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cmath>

#include "riccati_simd.h"
#include "riccati_workspace.h"
#include "swarmpc/qp/ocp_qp.h"

namespace swarmpc::riccati {
namespace {

constexpr int SumDim(int a, int b) {
  return a == Eigen::Dynamic || b == Eigen::Dynamic ? Eigen::Dynamic : a + b;
}

/// The dense per-stage linear algebra of the Riccati recursion, for stage sizes known at
/// compile time (NX states, NU inputs, NXN next states; Eigen::Dynamic for any). Fixed sizes
/// let Eigen unroll and vectorise the small products instead of going through its blocked GEMM,
/// whose packing overhead dominates at 12×16 (measured: 2.2 M instructions per iteration on the
/// firefly QP with dynamic sizes). All operands are Maps on the workspace's storage: no copies,
/// no allocation.
template <int NX, int NU, int NXN>
struct StageKernels {
  static constexpr int NW = SumDim(NX, NU);
  template <int R, int C>
  using Mat = Eigen::Map<Eigen::Matrix<double, R, C>>;
  template <int R, int C>
  using CMat = Eigen::Map<const Eigen::Matrix<double, R, C>>;
  template <int R>
  using Vec = Eigen::Map<Eigen::Matrix<double, R, 1>>;
  template <int R>
  using CVec = Eigen::Map<const Eigen::Matrix<double, R, 1>>;

  /// PAB = P'[A B], M = [A B]ᵀPAB (stage 0: only its input block), R̃ = R̄ + M_uu + reg
  /// factored in place (L in Lr), and for k ≥ 1: K = −R̃⁻¹(S̄ + M_ux), P = Q̄ + M_xx + S̃ᵀK.
  static bool Factor(Stage& s, const Stage& next, bool first, double reg, double rel_reg) {
    const int nx = s.nx, nu = s.nu, nxn = s.nxn, nw = nx + nu;
    CMat<NXN, NXN> Pn(next.P.data(), nxn, nxn);
    CMat<NXN, NW> AB(s.AB.data(), nxn, nw);
    Mat<NXN, NW> PAB(s.PAB.data(), nxn, nw);
    Mat<NW, NW> M(s.M.data(), nw, nw);
    // PAB column by column as axpys over P's columns (vectorises over the 12 rows; Eigen's
    // product for these sizes goes through GEMM packing or scalar loops).
    for (int c = 0; c < nw; ++c) {
      auto out = PAB.col(c);
      out.noalias() = Pn.col(0) * AB(0, c);
      for (int i = 1; i < nxn; ++i) out.noalias() += Pn.col(i) * AB(i, c);
    }
    if (!first) {
      // M is symmetric: one triangle of dot products, mirrored.
      for (int c = 0; c < nw; ++c) {
        for (int r = 0; r <= c; ++r) {
          const double v = AB.col(r).dot(PAB.col(c));
          M(r, c) = v;
          M(c, r) = v;
        }
      }
    } else if (nu > 0) {
      M.template bottomRightCorner<NU, NU>(nu, nu).noalias() =
          AB.template rightCols<NU>(nu).transpose().lazyProduct(PAB.template rightCols<NU>(nu));
    }
    if (nu > 0) {
      Mat<NU, NU> L(s.Lr.data(), nu, nu);
      L = CMat<NU, NU>(s.Rb.data(), nu, nu) + M.template bottomRightCorner<NU, NU>(nu, nu);
      L.diagonal().array() += reg + rel_reg * L.diagonal().array().abs();
      Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> llt(s.Lr);
      if (llt.info() != Eigen::Success) return false;
    }
    if (first) return true;
    Mat<NX, NX> P(s.P.data(), nx, nx);
    P = CMat<NX, NX>(s.Qb.data(), nx, nx) + M.template topLeftCorner<NX, NX>(nx, nx);
    if (nu > 0) {
      Mat<NU, NX> K(s.K.data(), nu, nx);
      Mat<NU, NX> St(s.Sb.data(), nu, nx);
      St += M.template bottomLeftCorner<NU, NX>(nu, nx);
      K = St;
      CMat<NU, NU> L(s.Lr.data(), nu, nu);
      L.template triangularView<Eigen::Lower>().solveInPlace(K);
      L.transpose().template triangularView<Eigen::Upper>().solveInPlace(K);
      K = -K;
      P.noalias() += St.transpose().lazyProduct(K);
    }
    for (int a = 0; a < nx; ++a) {
      for (int b = a + 1; b < nx; ++b) {
        const double m = 0.5 * (P(a, b) + P(b, a));
        P(a, b) = m;
        P(b, a) = m;
      }
    }
    return P.allFinite();
  }

  /// rdyn = A x + B u + c − x' (k < N); rx = Q x + Sᵀu + q − π_{k−1} + Aᵀπ (k ≥ 1);
  /// ru = R u + S x + r + Bᵀπ; the row terms are added by the caller. `cscale` collects the
  /// size of the cost gradients.
  static void Residual(const OcpQpStage& st, Stage& s, const Stage* prev, const Stage* next,
                       double* cscale) {
    const int nx = s.nx, nu = s.nu;
    if (next != nullptr) {
      s.rdyn.noalias() = s.AB.leftCols(nx) * s.x;
      if (nu > 0) s.rdyn.noalias() += s.AB.rightCols(nu) * s.u;
      s.rdyn += st.c - next->x;
    }
    if (prev != nullptr) {
      s.rx.noalias() = st.Q * s.x;
      if (nu > 0) s.rx.noalias() += st.S.transpose() * s.u;
      s.rx += st.q;
      *cscale = std::max(*cscale, s.rx.lpNorm<Eigen::Infinity>());
      s.rx -= prev->pi;
      if (next != nullptr) s.rx.noalias() += s.AB.leftCols(nx).transpose() * s.pi;
    }
    if (nu > 0) {
      s.ru.noalias() = st.R * s.u;
      s.ru.noalias() += st.S * s.x;
      s.ru += st.r;
      *cscale = std::max(*cscale, s.ru.lpNorm<Eigen::Infinity>());
      if (next != nullptr) s.ru.noalias() += s.AB.rightCols(nu).transpose() * s.pi;
    }
  }

  /// pc = P' c̃ + p', re = g̃_u + Bᵀpc, kk = −R̃⁻¹re, and for k ≥ 1 p = g̃_x + Aᵀpc + Kᵀre.
  static void Backward(Stage& s, const Stage& next, bool first) {
    const int nx = s.nx, nu = s.nu, nxn = s.nxn, nw = nx + nu;
    CMat<NXN, NXN> Pn(next.P.data(), nxn, nxn);
    CMat<NXN, NW> AB(s.AB.data(), nxn, nw);
    Vec<NXN> pc(s.pc.data(), nxn);
    pc = CVec<NXN>(next.p.data(), nxn);
    pc.noalias() += Pn * CVec<NXN>(s.rdyn.data(), nxn);
    if (nu > 0) {
      Vec<NU> re(s.re.data(), nu);
      re = CVec<NU>(s.gu.data(), nu);
      re.noalias() += AB.template rightCols<NU>(nu).transpose() * pc;
      Vec<NU> kk(s.kk.data(), nu);
      kk = -re;
      CMat<NU, NU> L(s.Lr.data(), nu, nu);
      L.template triangularView<Eigen::Lower>().solveInPlace(kk);
      L.transpose().template triangularView<Eigen::Upper>().solveInPlace(kk);
    }
    if (!first) {
      Vec<NX> p(s.p.data(), nx);
      p = CVec<NX>(s.gx.data(), nx);
      p.noalias() += AB.template leftCols<NX>(nx).transpose() * pc;
      if (nu > 0) {
        p.noalias() += CMat<NU, NX>(s.K.data(), nu, nx).transpose() * CVec<NU>(s.re.data(), nu);
      }
    }
  }

  /// du = K dx + kk, dx' = A dx + B du + c̃, dπ = P' dx' + p'.
  static void Forward(Stage& s, Stage& next, bool first) {
    const int nx = s.nx, nu = s.nu, nxn = s.nxn, nw = nx + nu;
    CMat<NXN, NW> AB(s.AB.data(), nxn, nw);
    Vec<NX> dx(s.dx.data(), nx);
    Vec<NU> du(s.du.data(), nu);
    if (nu > 0) {
      du = CVec<NU>(s.kk.data(), nu);
      if (!first) du.noalias() += CMat<NU, NX>(s.K.data(), nu, nx) * dx;
    }
    Vec<NXN> dxn(next.dx.data(), nxn);
    dxn = CVec<NXN>(s.rdyn.data(), nxn);
    dxn.noalias() += AB.template leftCols<NX>(nx) * dx;
    if (nu > 0) dxn.noalias() += AB.template rightCols<NU>(nu) * du;
    Vec<NXN> dpi(s.dpi.data(), nxn);
    dpi = CVec<NXN>(next.p.data(), nxn);
    dpi.noalias() += CMat<NXN, NXN>(next.P.data(), nxn, nxn) * dxn;
  }
};

// Raw column-major kernels with compile-time sizes (R×C matrices, leading dimension R), free of
// the call and packing overhead of Eigen's products, which dominates at these sizes. Every
// kernel below is force-inlined into the entry points of `FixedStageKernelsFor` (for both
// targets, see riccati_simd.h).

/// out[i] (= 0 or +=) Σ_{k<K} x[k·ldx + i] · a[k] for rows i ∈ [4·q0, R): a sum of K columns
/// of x (R rows each) weighted by a, four rows at a time. The loop over k is innermost, so each
/// four-row block accumulates in one register (an array of accumulators indexed in an outer
/// loop was kept on the stack), and the blocks are independent chains the CPU overlaps.
template <int R, int K, bool kAdd>
SWARMPC_KERNEL void WeightedColumnSum(const double* __restrict__ x, int ldx,
                                      const double* __restrict__ a, double* __restrict__ out,
                                      int q0 = 0) {
  constexpr int Q = R / 4;
  for (int q = q0; q < Q; ++q) {
    Double4 acc = {0.0, 0.0, 0.0, 0.0};
    if (kAdd) __builtin_memcpy(&acc, out + 4 * q, sizeof(acc));
    for (int k = 0; k < K; ++k) {
      Double4 xk;
      __builtin_memcpy(&xk, x + k * ldx + 4 * q, sizeof(xk));
      acc += xk * a[k];
    }
    __builtin_memcpy(out + 4 * q, &acc, sizeof(acc));
  }
  for (int i = 4 * Q; i < R; ++i) {
    double acc = kAdd ? out[i] : 0.0;
    for (int k = 0; k < K; ++k) acc += x[k * ldx + i] * a[k];
    out[i] = acc;
  }
}

/// out(:, c) = Σ_{k<K} x(:, k) a(k, c) for the RB·4 rows [4·q0, 4·(q0 + RB)) of x and out and
/// the CB columns c ∈ [c0, c0 + CB) of a and out (all column-major; leading dimensions ldx,
/// lda, ldo). Register-blocked: RB·CB accumulators, and per k RB vector loads of x and CB
/// broadcasts of a feed RB·CB multiply-adds (a column at a time needs two loads per
/// multiply-add, and these products are bound by loads, not by arithmetic).
template <int RB, int CB, int K>
SWARMPC_KERNEL void BlockProduct(const double* __restrict__ x, int ldx,
                                 const double* __restrict__ a, int lda, double* __restrict__ out,
                                 int ldo, int q0, int c0) {
  Double4 acc[RB][CB];
#pragma GCC unroll 4
  for (int q = 0; q < RB; ++q) {
#pragma GCC unroll 4
    for (int c = 0; c < CB; ++c) acc[q][c] = Double4{0.0, 0.0, 0.0, 0.0};
  }
  for (int k = 0; k < K; ++k) {
    Double4 xk[RB];
#pragma GCC unroll 4
    for (int q = 0; q < RB; ++q) __builtin_memcpy(&xk[q], x + k * ldx + 4 * (q0 + q), 32);
#pragma GCC unroll 4
    for (int c = 0; c < CB; ++c) {
      const double b = a[(c0 + c) * lda + k];
#pragma GCC unroll 4
      for (int q = 0; q < RB; ++q) acc[q][c] += xk[q] * b;
    }
  }
#pragma GCC unroll 4
  for (int q = 0; q < RB; ++q) {
#pragma GCC unroll 4
    for (int c = 0; c < CB; ++c) {
      __builtin_memcpy(out + (c0 + c) * ldo + 4 * (q0 + q), &acc[q][c], 32);
    }
  }
}

template <int R, int C>
SWARMPC_KERNEL void MatVecAdd(const double* __restrict__ a, const double* __restrict__ x,
                              double* __restrict__ y) {  // y += A x, A column-major R×C
  WeightedColumnSum<R, C, true>(a, R, x, y);
}
template <int R, int C>
SWARMPC_KERNEL void MatTVecAdd(const double* __restrict__ a, const double* __restrict__ x,
                               double* __restrict__ y) {  // y += Aᵀ x
  for (int c = 0; c < C; ++c) {
    const double* col = a + c * R;
    double sum = 0.0;
    for (int i = 0; i < R; ++i) sum += col[i] * x[i];
    y[c] += sum;
  }
}
template <int R>
SWARMPC_KERNEL double Dot(const double* a, const double* b) {
  double sum = 0.0;
  for (int i = 0; i < R; ++i) sum += a[i] * b[i];
  return sum;
}

/// `StageKernels` for fixed sizes, written as plain dense loops over compile-time sizes: no
/// branches that depend on the data (mispredicted branches cost more than the flops saved by
/// skipping the zeros of [A B]), inner loops of fixed length that the compiler unrolls and
/// vectorises (3 AVX2 or 6 SSE2 vectors per 12-vector). Same contracts; see there.
/// Per stage: PAB = P'[A B] 12·12·16, M = [A B]ᵀPAB ≈ 16·16·12/2 + 16·12 (as axpys over the
/// rows of [A B], kept transposed in ABt; the lower block triangle), Cholesky 4³/6,
/// G = L⁻¹S̃ 4²·12/2, P = Q̄ + M_xx − GᵀG 12·12·4 (the lower block triangle), K = −L⁻ᵀG
/// 4²·12/2 multiply-adds. With AVX2 at 12/4/12 the same work is register-blocked
/// (`FactorBlocked`).
template <int NX, int NU, int NXN, bool kWide>
struct FixedStageKernels {
  static constexpr int NW = NX + NU;

  template <int R, int C>
  static SWARMPC_KERNEL void Gemv(const double* __restrict__ a, const double* __restrict__ x,
                                  double* __restrict__ y) {
    MatVecAdd<R, C>(a, x, y);
  }

  /// The multirotor's sizes (12 states, 4 inputs) get register-blocked kernels (see
  /// `FactorBlocked`) when compiled for AVX2 (`kWide`: 16 vector registers of 4 doubles; on
  /// SSE2 the 12 accumulators of 4 doubles would spill); other fixed sizes the column-at-a-time
  /// ones.
  static constexpr bool kBlocked = kWide && NX == 12 && NU == 4 && NXN == 12;

  /// Cholesky R̃ = L Lᵀ in place: `l` holds R̃'s lower triangle (column-major NU×NU) and gets
  /// L's, `linv` gets 1/diag(L). False when R̃ is not positive definite.
  static SWARMPC_KERNEL bool Cholesky(double* __restrict__ l, double* __restrict__ linv) {
    for (int j = 0; j < NU; ++j) {
      double d = l[j * NU + j];
      for (int k = 0; k < j; ++k) d -= l[k * NU + j] * l[k * NU + j];
      if (!(d > 0.0) || !std::isfinite(d)) return false;
      d = std::sqrt(d);
      l[j * NU + j] = d;
      const double dinv = 1.0 / d;
      linv[j] = dinv;
      for (int i = j + 1; i < NU; ++i) {
        double v = l[j * NU + i];
        for (int k = 0; k < j; ++k) v -= l[k * NU + i] * l[k * NU + j];
        l[j * NU + i] = v * dinv;
      }
    }
    return true;
  }

  /// The rows' barrier terms of this stage (what Factorize adds to Q̄, R̄, S̄ for the other
  /// kernels) added to M instead: d on the diagonal for the state and input bound rows, d a aᵀ
  /// over each general row's non-zeros, into the entries of M that FactorBlocked computes and
  /// reads (the x columns' block-lower triangle, the u columns; stage 0: M_uu only). The S
  /// part goes in once, as M(x, u) (Factorize adds it to S̄(u, x) once). O(rows + Σ nnz²).
  static SWARMPC_KERNEL void AddRowTerms(const Stage& s, bool first, double* __restrict__ m) {
    const double* __restrict__ d = s.d_rows;
    int j = 0;
    for (int i : s.xrow_index) {  // (stage 0 has none: x_0 is fixed)
      if (!first) m[i * NW + i] += d[j];
      ++j;
    }
    for (int i : s.urow_index) m[(NX + i) * NW + NX + i] += d[j++];
    for (int r = 0; r < s.ng; ++r, ++j) {
      const double dj = d[j];
      const int b = s.g_begin[static_cast<size_t>(r)], e = s.g_begin[static_cast<size_t>(r) + 1];
      for (int p1 = b; p1 < e; ++p1) {
        const int c1 = s.g_col[static_cast<size_t>(p1)];
        const double v1 = dj * s.g_val[static_cast<size_t>(p1)];
        for (int p2 = b; p2 < e; ++p2) {
          const int c2 = s.g_col[static_cast<size_t>(p2)];
          const double v = v1 * s.g_val[static_cast<size_t>(p2)];
          if (c1 >= NX) {
            // u row c1: R (c2 a u) or S (c2 an x, stored as M(c2, c1)); stage 0: R only.
            if (c2 >= NX || !first) m[c1 * NW + c2] += v;
          } else if (c2 < NX && !first && c1 >= 4 * (c2 / 4)) {
            m[c2 * NW + c1] += v;  // M(c1, c2): computed where row c1 ≥ 4·⌊c2/4⌋
          }
        }
      }
    }
  }

  /// `Factor` for 12/4/12. The products are register-blocked (`BlockProduct`): PAB = P'[A B]
  /// in 4-column blocks; of M = [A B]ᵀPAB the x columns' block-lower triangle (rows
  /// 4·⌊c/4⌋ .. 11) and the u columns whole (M_xu, contiguous, and M_uu): the same number of
  /// multiply-adds as the lower triangle, and S̃ᵀ = S̄ᵀ + M_xu comes out as columns. The row
  /// terms go into M (`AddRowTerms`), Q, R, S are read from the problem. Gᵀ = S̃ᵀL⁻ᵀ,
  /// Kᵀ = −Gᵀ... (−K = L⁻ᵀG) and P = Q̄ + M_xx − GᵀG are the usual substitutions done for all 12
  /// columns at once: independent vector operations instead of 12 chains of dependent scalar
  /// ones, with the same rounding. (An explicit R̃⁻¹ instead was less accurate: 3 of 24 random
  /// test problems stalled.) P's upper triangle is mirrored from the lower, so P is exactly
  /// symmetric.
  static SWARMPC_KERNEL bool FactorBlocked(Stage& s, const double* __restrict__ pn,
                                           const double* __restrict__ ab,
                                           const double* __restrict__ abt, double* __restrict__ pab,
                                           double* __restrict__ m, bool first, double reg,
                                           double rel_reg) {
    if (first) {
      BlockProduct<3, 4, 12>(pn, 12, ab, 12, pab, 12, 0, 12);
      BlockProduct<1, 4, 12>(abt, NW, pab, 12, m, NW, 3, 12);
    } else {
      for (int c0 = 0; c0 < NW; c0 += 4) BlockProduct<3, 4, 12>(pn, 12, ab, 12, pab, 12, 0, c0);
      BlockProduct<3, 4, 12>(abt, NW, pab, 12, m, NW, 0, 0);
      BlockProduct<2, 4, 12>(abt, NW, pab, 12, m, NW, 1, 4);
      BlockProduct<1, 4, 12>(abt, NW, pab, 12, m, NW, 2, 8);
      BlockProduct<2, 4, 12>(abt, NW, pab, 12, m, NW, 0, 12);
      BlockProduct<2, 4, 12>(abt, NW, pab, 12, m, NW, 2, 12);
    }
    AddRowTerms(s, first, m);
    double* __restrict__ l = s.Lr.data();
    double* __restrict__ linv = s.Linv.data();
    const double* __restrict__ rb = s.r_src;
    for (int c = 0; c < NU; ++c) {
      for (int r = c; r < NU; ++r) l[c * NU + r] = rb[c * NU + r] + m[(NX + c) * NW + NX + r];
    }
    for (int i = 0; i < NU; ++i) l[i * NU + i] += reg + rel_reg * std::abs(l[i * NU + i]);
    if (!Cholesky(l, linv)) return false;
    if (first) return true;
    // Gᵀ = S̃ᵀL⁻ᵀ with S̃ᵀ = S̄ᵀ + M_xu (12 × 4): column i of Gᵀ is row i of G = L⁻¹S̃, the
    // forward substitution done for all 12 columns of S̃ at once (the same operations as a
    // column at a time, in the same order: identical rounding).
    alignas(32) double gt[NX * NU];
    const double* __restrict__ sb = s.s_src;
    for (int i = 0; i < NU; ++i) {
      for (int r = 0; r < NX; ++r) gt[i * NX + r] = sb[r * NU + i] + m[(NX + i) * NW + r];
    }
    for (int i = 0; i < NU; ++i) {
      for (int q = 0; q < NX / 4; ++q) {
        Double4 v;
        __builtin_memcpy(&v, gt + i * NX + 4 * q, 32);
        for (int k = 0; k < i; ++k) {
          Double4 gk;
          __builtin_memcpy(&gk, gt + k * NX + 4 * q, 32);
          v -= gk * l[k * NU + i];
        }
        v *= linv[i];
        __builtin_memcpy(gt + i * NX + 4 * q, &v, 32);
      }
    }
    // P(:, c) = Q̄(:, c) + M(:, c) − Σ_i Gᵀ(:, i) G(i, c) for the rows of blocks ≥ ⌊c/4⌋.
    double* __restrict__ pk = s.P.data();
    const double* __restrict__ qb = s.q_src;
    Double4 check = {0.0, 0.0, 0.0, 0.0};  // non-finite if any entry is
    for (int c = 0; c < NX; ++c) {
      for (int q = c / 4; q < NX / 4; ++q) {
        Double4 acc, mq;
        __builtin_memcpy(&acc, qb + c * NX + 4 * q, 32);
        __builtin_memcpy(&mq, m + c * NW + 4 * q, 32);
        acc += mq;
        for (int i = 0; i < NU; ++i) {
          Double4 gi;
          __builtin_memcpy(&gi, gt + i * NX + 4 * q, 32);
          acc -= gi * gt[i * NX + c];
        }
        __builtin_memcpy(pk + c * NX + 4 * q, &acc, 32);
        check += acc;
      }
    }
    for (int c = 1; c < NX; ++c) {
      for (int r = 0; r < c; ++r) pk[c * NX + r] = pk[r * NX + c];
    }
    // −K = L⁻ᵀG by backward substitution, on the columns of Gᵀ (all 12 columns of G at once);
    // stored as Kᵀ (for Backward's Kᵀ re) and K (for Forward's K dx).
    double* __restrict__ kt = s.Kt.data();
    for (int i = NU - 1; i >= 0; --i) {
      for (int q = 0; q < NX / 4; ++q) {
        Double4 v;
        __builtin_memcpy(&v, gt + i * NX + 4 * q, 32);
        for (int k = i + 1; k < NU; ++k) {
          Double4 kk;
          __builtin_memcpy(&kk, kt + k * NX + 4 * q, 32);
          v -= kk * l[i * NU + k];
        }
        v *= linv[i];
        __builtin_memcpy(kt + i * NX + 4 * q, &v, 32);
      }
    }
    double* __restrict__ kmat = s.K.data();
    for (int i = 0; i < NU; ++i) {
      for (int r = 0; r < NX; ++r) {
        const double v = -kt[i * NX + r];
        kt[i * NX + r] = v;
        kmat[r * NU + i] = v;
      }
    }
    return std::isfinite(check[0] + check[1] + check[2] + check[3]);
  }

  static SWARMPC_KERNEL bool Factor(Stage& s, const Stage& next, bool first, double reg,
                                    double rel_reg) {
    const double* __restrict__ pn = next.P.data();
    const double* __restrict__ ab = s.AB.data();    // NXN × NW, column-major
    const double* __restrict__ abt = s.ABt.data();  // NW × NXN, column-major
    double* __restrict__ pab = s.PAB.data();
    double* __restrict__ m = s.M.data();
    if constexpr (kBlocked) return FactorBlocked(s, pn, ab, abt, pab, m, first, reg, rel_reg);
    // PAB(:, c) = Σ_k P'(:, k) (A B)(k, c). Stage 0 needs only the input columns.
    for (int c = first ? NX : 0; c < NW; ++c) {
      WeightedColumnSum<NXN, NXN, false>(pn, NXN, ab + c * NXN, pab + c * NXN);
    }
    // M(:, c) = Σ_k ABt(:, k) PAB(k, c), lower triangle only (rows ≥ c, rounded down to a
    // whole vector): M is symmetric and what follows reads rows ≥ column only. The entries
    // above are stale and never read.
    for (int c = first ? NX : 0; c < NW; ++c) {
      WeightedColumnSum<NW, NXN, false>(abt, NW, pab + c * NXN, m + c * NW, c / 4);
    }
    // R̃ = R̄ + M_uu + regularisation, factored in place: L (lower) in Lr.
    double* l = s.Lr.data();
    double* linv = s.Linv.data();
    const double* rb = s.Rb.data();
    for (int c = 0; c < NU; ++c) {
      for (int r = 0; r < NU; ++r) l[c * NU + r] = rb[c * NU + r] + m[(NX + c) * NW + NX + r];
    }
    for (int i = 0; i < NU; ++i) l[i * NU + i] += reg + rel_reg * std::abs(l[i * NU + i]);
    if (!Cholesky(l, linv)) return false;
    if (first) return true;
    // G = L⁻¹ S̃ with S̃ = S̄ + M_ux (stored in K), P = Q̄ + M_xx − GᵀG, K = −L⁻ᵀ G.
    double* g = s.K.data();
    const double* sb = s.Sb.data();
    for (int c = 0; c < NX; ++c) {
      for (int i = 0; i < NU; ++i) {
        double v = sb[c * NU + i] + m[c * NW + NX + i];
        for (int k = 0; k < i; ++k) v -= l[k * NU + i] * g[c * NU + k];
        g[c * NU + i] = v * linv[i];
      }
    }
    double* pk = s.P.data();
    const double* qb = s.Qb.data();
    double check = 0.0;  // sums every entry: non-finite if any is
    for (int c = 0; c < NX; ++c) {
      for (int r = 0; r <= c; ++r) {
        // M(c, r) for r ≤ c: the lower triangle.
        const double v = qb[c * NX + r] + m[r * NW + c] - Dot<NU>(g + r * NU, g + c * NU);
        pk[c * NX + r] = v;
        pk[r * NX + c] = v;
        check += v;
      }
    }
    // K = −L⁻ᵀ G, solved for −K (then the sign is folded into the last multiplication).
    for (int c = 0; c < NX; ++c) {
      double kc[NU];
      for (int i = NU - 1; i >= 0; --i) {
        double v = g[c * NU + i];
        for (int k = i + 1; k < NU; ++k) v -= l[i * NU + k] * kc[k];
        kc[i] = v * linv[i];
      }
      for (int i = 0; i < NU; ++i) g[c * NU + i] = -kc[i];
    }
    return std::isfinite(check);
  }

  static SWARMPC_KERNEL void Residual(const OcpQpStage& st, Stage& s, const Stage* prev,
                                      const Stage* next, double* cscale) {
    // w = [x; u] contiguous for the products with [A B].
    double w[NW];
    for (int i = 0; i < NX; ++i) w[i] = s.x[i];
    for (int i = 0; i < NU; ++i) w[NX + i] = s.u[i];
    if (next != nullptr) {
      double* r = s.rdyn.data();
      for (int i = 0; i < NXN; ++i) r[i] = st.c[i] - next->x[i];
      Gemv<NXN, NW>(s.AB.data(), w, r);
    }
    double cmax = *cscale;
    // [A B]ᵀ π in one product with ABt.
    double abt_pi[NW] = {};
    if (next != nullptr) Gemv<NW, NXN>(s.ABt.data(), s.pi.data(), abt_pi);
    if (prev != nullptr) {
      double* r = s.rx.data();
      for (int i = 0; i < NX; ++i) r[i] = st.q[i];
      MatVecAdd<NX, NX>(st.Q.data(), w, r);
      MatTVecAdd<NU, NX>(st.S.data(), w + NX, r);
      for (int i = 0; i < NX; ++i) cmax = std::max(cmax, std::abs(r[i]));
      for (int i = 0; i < NX; ++i) r[i] += abt_pi[i] - prev->pi[i];
    }
    double* r = s.ru.data();
    for (int i = 0; i < NU; ++i) r[i] = st.r[i];
    MatVecAdd<NU, NU>(st.R.data(), w + NX, r);
    MatVecAdd<NU, NX>(st.S.data(), w, r);
    for (int i = 0; i < NU; ++i) cmax = std::max(cmax, std::abs(r[i]));
    for (int i = 0; i < NU; ++i) r[i] += abt_pi[NX + i];
    *cscale = cmax;
  }

  /// kk = −R̃⁻¹ re by the two triangular solves with L (linv = 1 / diag(L)).
  static SWARMPC_KERNEL void SolveR(const double* l, const double* linv, const double* re,
                                    double* kk) {
    for (int i = 0; i < NU; ++i) {
      double v = re[i];
      for (int k = 0; k < i; ++k) v -= l[k * NU + i] * kk[k];
      kk[i] = v * linv[i];
    }
    for (int i = NU - 1; i >= 0; --i) {
      double v = kk[i];
      for (int k = i + 1; k < NU; ++k) v -= l[i * NU + k] * kk[k];
      kk[i] = v * linv[i];
    }
    for (int i = 0; i < NU; ++i) kk[i] = -kk[i];
  }

  static SWARMPC_KERNEL void Backward(Stage& s, const Stage& next, bool first) {
    double* pc = s.pc.data();
    for (int i = 0; i < NXN; ++i) pc[i] = next.p[i];
    MatVecAdd<NXN, NXN>(next.P.data(), s.rdyn.data(), pc);
    // [A B]ᵀ pc: the first NX entries are Aᵀpc, the last NU are Bᵀpc.
    double abt_pc[NW] = {};
    Gemv<NW, NXN>(s.ABt.data(), pc, abt_pc);
    double* re = s.re.data();
    for (int i = 0; i < NU; ++i) re[i] = s.gu[i] + abt_pc[NX + i];
    SolveR(s.Lr.data(), s.Linv.data(), re, s.kk.data());
    if (!first) {
      double* p = s.p.data();
      for (int i = 0; i < NX; ++i) p[i] = s.gx[i] + abt_pc[i];
      if constexpr (kBlocked) {
        WeightedColumnSum<NX, NU, true>(s.Kt.data(), NX, re, p);  // Kᵀ re from Kᵀ's columns
      } else {
        MatTVecAdd<NU, NX>(s.K.data(), re, p);
      }
    }
  }

  static SWARMPC_KERNEL void Forward(Stage& s, Stage& next, bool first) {
    double w[NW];
    for (int i = 0; i < NX; ++i) w[i] = first ? 0.0 : s.dx[i];
    double* du = w + NX;
    for (int i = 0; i < NU; ++i) du[i] = s.kk[i];
    if (!first) MatVecAdd<NU, NX>(s.K.data(), w, du);
    for (int i = 0; i < NU; ++i) s.du[i] = du[i];
    double* dxn = next.dx.data();
    for (int i = 0; i < NXN; ++i) dxn[i] = s.rdyn[i];
    Gemv<NXN, NW>(s.AB.data(), w, dxn);
    double* dpi = s.dpi.data();
    for (int i = 0; i < NXN; ++i) dpi[i] = next.p[i];
    MatVecAdd<NXN, NXN>(next.P.data(), dxn, dpi);
  }
};

/// The entry points of `FixedStageKernels` for one instruction set: the baseline (SSE2) and
/// AVX2 + FMA (the same source, compiled for the wider vectors; chosen at run time by
/// `PickKernels` when the CPU has both). Rounding differs between the two in the last bits.
template <int NX, int NU, int NXN>
struct FixedStageKernelsFor {
  using K = FixedStageKernels<NX, NU, NXN, false>;
  using W = FixedStageKernels<NX, NU, NXN, true>;
  static bool Factor(Stage& s, const Stage& next, bool first, double reg, double rel_reg) {
    return K::Factor(s, next, first, reg, rel_reg);
  }
  static void Residual(const OcpQpStage& st, Stage& s, const Stage* prev, const Stage* next,
                       double* cscale) {
    K::Residual(st, s, prev, next, cscale);
  }
  static void Backward(Stage& s, const Stage& next, bool first) { K::Backward(s, next, first); }
  static void Forward(Stage& s, Stage& next, bool first) { K::Forward(s, next, first); }

  __attribute__((target("avx2,fma"))) static bool FactorAvx2(Stage& s, const Stage& next,
                                                             bool first, double reg,
                                                             double rel_reg) {
    return W::Factor(s, next, first, reg, rel_reg);
  }
  __attribute__((target("avx2,fma"))) static void ResidualAvx2(const OcpQpStage& st, Stage& s,
                                                               const Stage* prev, const Stage* next,
                                                               double* cscale) {
    W::Residual(st, s, prev, next, cscale);
  }
  __attribute__((target("avx2,fma"))) static void BackwardAvx2(Stage& s, const Stage& next,
                                                               bool first) {
    W::Backward(s, next, first);
  }
  __attribute__((target("avx2,fma"))) static void ForwardAvx2(Stage& s, Stage& next, bool first) {
    W::Forward(s, next, first);
  }
};

/// True when the CPU runs AVX2 and FMA (checked once).
bool CpuHasAvx2Fma() {
  static const bool has = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return has;
}

using FactorFn = bool (*)(Stage&, const Stage&, bool, double, double);
using BackwardFn = void (*)(Stage&, const Stage&, bool);
using ForwardFn = void (*)(Stage&, Stage&, bool);

/// The kernels for a stage's sizes: specialised for the sizes swarmpc's MPCs use (the 12-state
/// multirotor with 4 inputs; 6-state point-mass models with 3), dynamic otherwise.
template <int NX, int NU, int NXN>
bool Pick(Stage& s, bool avx2, FactorFn* f, BackwardFn* b, ForwardFn* fw) {
  if (s.nx != NX || s.nu != NU || s.nxn != NXN) return false;
  using K = FixedStageKernelsFor<NX, NU, NXN>;
  s.blocked = avx2 && FixedStageKernels<NX, NU, NXN, true>::kBlocked;
  *f = avx2 ? &K::FactorAvx2 : &K::Factor;
  *b = avx2 ? &K::BackwardAvx2 : &K::Backward;
  *fw = avx2 ? &K::ForwardAvx2 : &K::Forward;
  s.residual = avx2 ? &K::ResidualAvx2 : &K::Residual;
  return true;
}

void PickKernels(bool avx2, Stage* s) {
  if (Pick<12, 4, 12>(*s, avx2, &s->factor, &s->backward, &s->forward)) return;
  if (Pick<6, 3, 6>(*s, avx2, &s->factor, &s->backward, &s->forward)) return;
  constexpr int D = Eigen::Dynamic;
  s->factor = &StageKernels<D, D, D>::Factor;
  s->backward = &StageKernels<D, D, D>::Backward;
  s->forward = &StageKernels<D, D, D>::Forward;
  s->residual = &StageKernels<D, D, D>::Residual;
}

}  // namespace
}  // namespace swarmpc::riccati
