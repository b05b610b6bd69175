// The data level of the structured QP solver (`RiccatiQpSolver`): the workspace every solve
// reads and writes. The stage kernels (riccati_stage_kernels.h), the row kernels
// (riccati_row_kernels.h), the set-up (riccati_setup.h) and the interior-point loop
// (riccati_qp_solver.cc) work on this layout.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "swarmpc/qp/ocp_qp.h"
#include "swarmpc/qp/riccati_qp_solver.h"

namespace swarmpc {

/// Everything `Solve` touches, sized once per problem structure.
///
/// Rows: every constraint row of every stage lives in flat arrays indexed by j; stage k's rows
/// are j ∈ [row_begin[k], row_begin[k+1]) as [state rows | input rows | general rows]. A side
/// of a row without a finite bound has mask 0 (its t = 1, z = 0 and all its terms vanish).
struct RiccatiQpSolver::Workspace {
  struct Stage {
    int nx = 0, nu = 0, nxn = 0, ng = 0;
    int row_begin = 0, n_xrows = 0, n_urows = 0;
    // Every state (input) component has a row, in order: the row loops copy whole vectors.
    bool all_xrows = false, all_urows = false;
    std::vector<int> xrow_index, urow_index;  // which state / input component each row bounds
    // Iterate and step.
    Eigen::VectorXd x, u, pi, dx, du, dpi;
    // Residuals: stationarity (x and u parts), dynamics; Newton right-hand side.
    Eigen::VectorXd rx, ru, rdyn, gx, gu;
    // Barrier-augmented Hessian blocks, dynamics [A B], Riccati factors.
    Eigen::MatrixXd Qb, Sb, Rb, AB, ABt, PAB, M, Lr, K, P;
    Eigen::VectorXd Linv;  // 1 / diag(L) (fixed-size kernels: multiplications, not divisions)
    Eigen::MatrixXd Kt;    // Kᵀ (nx × nu), the blocked 12/4/12 kernels only
    // The blocked kernels read Q, R, S of the problem and the rows' barrier diagonals d
    // themselves (no Q̄, R̄, S̄ copies per iteration); set by Factorize.
    bool blocked = false;
    const double *q_src = nullptr, *r_src = nullptr, *s_src = nullptr, *d_rows = nullptr;
    Eigen::VectorXd p, kk, pc, re, tmp_x, tmp_u;
    // General rows as sparse lists (rebuilt from C, D every solve; capacity set at setup):
    // row i's entries are g_col/g_val[g_begin[i] .. g_begin[i+1]), column c < nx is x_c,
    // c ≥ nx is u_{c−nx}. ORCA planes and obstacle planes touch 3 of 16 columns.
    std::vector<int> g_begin, g_col;
    std::vector<double> g_val;
    // Dense kernels for this stage's sizes (riccati_stage_kernels.h, `PickKernels`).
    void (*residual)(const OcpQpStage&, Stage&, const Stage*, const Stage*, double*) = nullptr;
    bool (*factor)(Stage&, const Stage&, bool, double, double) = nullptr;
    void (*backward)(Stage&, const Stage&, bool) = nullptr;
    void (*forward)(Stage&, Stage&, bool) = nullptr;
  };

  // Structure signature (sizes and bound / soft patterns) the workspace was built for.
  std::vector<int> signature;
  std::vector<int> new_signature;  // scratch for the next problem's signature
  std::vector<Stage> stages;
  int num_rows = 0;
  int num_pairs = 0;  // complementarity pairs: finite sides + soft slacks

  // Row data (flat over all stages).
  Eigen::VectorXd lo, hi, rho, sig;
  Eigen::VectorXd bound_scale;  // max(|lo|, |hi|) over the finite sides
  std::vector<unsigned char> has_lo, has_hi, soft;
  // The same as 0/1 doubles, for the branch-free row loops. Invariants they rely on: a side
  // without a finite bound keeps t = 1, z = 0 and zero steps; a hard row keeps s = z_s = 0.
  Eigen::VectorXd mlo, mhi, msoft;
  // Row iterates.
  Eigen::VectorXd tl, tu, zl, zu, s, zs;
  // Row residuals and eliminated quantities.
  Eigen::VectorXd v, rpl, rpu, rs, tuinv, tlinv, sinv, Du, Dl, Ds, Einv, d, e, f, gl, gu, gs;
  // Row steps (the predictor's are overwritten by the corrector's: Mehrotra's second-order
  // term reads them before that).
  Eigen::VectorXd dv, dtl, dtu, dzl, dzu, ds, dzs;
  // Per-row scratch for the transposed row product.
  Eigen::VectorXd y;

  // Scales and measures of the current iterate.
  bool have_previous = false;  // the iterate in the workspace is a previous solve's result
  bool avx2 = false;           // the AVX2 + FMA kernels are in use
  double primal_res = 0, dual_res = 0, gap_max = 0, mu = 0;
  double primal_scale = 1, dual_scale = 1, cost_scale = 1, z_max = 0;
};

namespace riccati {

using Workspace = RiccatiQpSolver::Workspace;
using Stage = Workspace::Stage;

}  // namespace riccati
}  // namespace swarmpc
