// The decentralised risk-aware OBCA NLP of one drone (mission §5, Hakobyan & Yang 2021): the
// drone's own OCP with keep-out constraints whose risk is measured on samples of the other
// objects' prediction errors (deterministic, Gaussian chance, CVaR, Wasserstein DR-CVaR), and
// its IPOPT solver.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "swarmpc/common/types.h"
#include "swarmpc/geometry/polytope.h"
#include "swarmpc/nlp/ipopt_nlp_solver.h"
#include "swarmpc/qp/ocp_qp.h"
#include "swarmpc/risk/risk_spec.h"

namespace swarmpc {

/// One keep-out object of the drone: a neighbour's downwash prism or a moving obstacle, the
/// polytope P_l = {q : G (q − c_l) ≤ h} at its predicted position c_l for stage l = 1..N, and
/// samples w_{l,n} of the error of that prediction (the object is actually at c_l + w).
struct RiskKeepOut {
  std::shared_ptr<const Polytope> shape;  ///< (G, h) = (shape->A(), shape->b()), unit rows
  std::vector<Vec3> centers;              ///< N predicted translations c_l [m], l = 1..N
  /// Empty (no samples anywhere), or N lists: samples[l − 1] holds the error samples w_{l,n} [m]
  /// of stage l. A stage with no samples gets the deterministic row (3.5) whatever the risk
  /// type. Samples are clipped to ‖w‖ ≤ `RiskSpec::max_margin` before use.
  std::vector<std::vector<Vec3>> samples;
  double d_min = 0.0;                     ///< required distance [m] ≥ 0
  double slack_l2 = 1e4, slack_l1 = 1e3;  ///< penalty ½ w₂ σ² + w₁ σ, ≥ 0 (both 0: hard)
  bool soft() const { return slack_l2 > 0 || slack_l1 > 0; }
};

/// The NLP of one drone i, horizon N:
///   min  cost of `qp` (its dynamics, quadratic cost and bounds, as in `ObcaNlpEvaluator`)
///        + Σ_{j,l} ½ w₂ σ_{j,l}² + w₁ σ_{j,l}
///   s.t. for every keep-out j and stage l = 1..N, with z = p_l (position = states 0..2), the
///        risk group of `risk.type` (S samples w_n of stage l, α = risk.alpha, θ = risk.theta),
///        each written with its slack σ ≥ 0 on the top row, in metres:
///   kDeterministic (3.5):   (G(z − c) − h)ᵀλ + σ ≥ d_min,  ‖Gᵀλ‖² ≤ 1,  λ ≥ 0.
///   kCvar (sample-average CVaR_α of the loss L_n = d_min − dist(z, P_l + w_n) ≤ 0, Rockafellar–
///     Uryasev, t = −VaR_α; the prototype's top row divided by α):
///       −t + (1/(αS)) Σ_n s_n − σ ≤ 0,
///       (G(z − c − w_n) − h)ᵀλ_n + s_n − t ≥ d_min,  ‖Gᵀλ_n‖² ≤ 1,  λ_n ≥ 0, s_n ≥ 0, t free.
///   kDrCvar (worst CVaR_α over the type-1 Wasserstein ball of radius θ around the samples):
///       (θ/α) λ_θ − t + (1/(αS)) Σ_n s_n − σ ≤ 0,  the same sample rows,
///       ‖Gᵀλ_n‖² − λ_θ² ≤ 0,  0 ≤ λ_θ ≤ 1
///     (equivalent to ‖Gᵀλ_n‖ ≤ 1, ‖Gᵀλ_n‖ ≤ λ_θ: a λ_θ > 1 only loosens the top row, so
///     capping it at 1 drops the S rows ‖Gᵀλ_n‖² ≤ 1). Tightening ≈ CVaR + θ/α.
///   kChance (w ~ N(μ, Σ) fitted to the samples, Σ with the S − 1 denominator, Σ = 0 for
///     S = 1; P(dist ≥ d_min) ≥ 1 − α for the fixed dual λ, κ = Φ⁻¹(1 − α), `NormalQuantile`):
///       (G(z − c − μ) − h)ᵀλ − κ sqrt(λᵀGΣGᵀλ + ε²) + σ ≥ d_min,  ‖Gᵀλ‖² ≤ 1,  λ ≥ 0,
///     the exact smooth form (not a linearisation), ε = `chance_epsilon`: tighter than the
///     Gaussian constraint by at most κε.
/// With all samples zero, kCvar, kDrCvar (θ → 0) and kChance (ε → 0) reduce to kDeterministic.
///
/// `risk.max_margin` caps the tightening: samples are clipped radially to ‖w‖ ≤ max_margin (so
/// the CVaR tightening is ≤ max_margin), and for kChance Σ is scaled down so that
/// ‖μ‖ + κ sqrt(λ_max(Σ)) ≤ max_margin. θ/α of kDrCvar is not capped. `risk.samples` is not
/// used (the count comes from the data).
struct RiskObcaProblem {
  OcpQp qp;
  std::vector<RiskKeepOut> keep_outs;
  RiskSpec risk;
  /// ε of the kChance row [m] > 0: keeps the square root smooth where λᵀGΣGᵀλ = 0 (curvature
  /// ≤ κ/ε); the row is conservative by at most κε.
  double chance_epsilon = 1e-4;
  /// Requires: a valid `qp` with N ≥ 1, nx ≥ 3 states on every stage (the same count), nu ≥ 1
  /// inputs on stages 0..N−1 (the same count), no general rows, S = 0; keep-outs with a shape,
  /// N centers, empty or N sample lists, finite data, d_min and slack weights ≥ 0; α ∈ (0, 1),
  /// θ ≥ 0 finite, max_margin ≥ 0, chance_epsilon > 0.
  bool IsValid(std::string* error) const;
};

/// The risk variables of one keep-out at one stage, and the risk of the solution.
struct RiskObcaGroup {
  /// The type of this group's rows: `RiskSpec::type`, or kDeterministic for a stage without
  /// samples.
  RiskType type = RiskType::kDeterministic;
  int num_samples = 0;                  ///< S of the group (0 for kDeterministic)
  double t = 0.0;                       ///< −VaR_α of the loss [m] (kCvar, kDrCvar)
  double lambda_theta = 0.0;            ///< λ_θ (kDrCvar)
  double slack = 0.0;                   ///< σ [m] (0 when hard)
  std::vector<Eigen::VectorXd> lambda;  ///< λ (one for kDeterministic/kChance, else S)
  std::vector<double> s;                ///< s_n [m] (kCvar, kDrCvar)
  /// max_n d_min − SignedDistance(p_l, P_l + w_n) with exact distances over the stage's
  /// (clipped) samples, whatever the type (the loss at w = 0 without samples) [m]; > 0 when
  /// the object displaced by some observed error would be closer than d_min.
  double max_sample_loss = 0.0;
  /// The group's risk at p_l with exact distances [m] (≤ σ up to the solver tolerance; the
  /// constraint is met when ≤ 0): kDeterministic d_min − dist; kCvar the sample CVaR_α of
  /// the losses; kDrCvar that + θ/α; kChance d_min − (dist(p_l, P_l + μ) − κ sqrt(nᵀΣn + ε²))
  /// with n the separating normal at p_l − μ.
  double risk = 0.0;
};

/// Primal solution of a `RiskObcaProblem` (also a warm-start guess: `RiskObcaEvaluator::Pack`).
struct RiskObcaSolution {
  std::vector<Eigen::VectorXd> x;                  ///< states x_0..x_N (x_0 = x0)
  std::vector<Eigen::VectorXd> u;                  ///< inputs u_0..u_{N−1}
  std::vector<std::vector<RiskObcaGroup>> groups;  ///< [keep-out][l − 1]
  double objective = 0.0;
};

/// The NLP in IPOPT's form. Variables per stage l = 1..N, one block: [x_l, u_{l−1}, one slack
/// per soft state bound of stage l, then per keep-out its group: kDeterministic/kChance
/// [λ (rows of G), σ]; kCvar [t, (s_n, λ_n) for n = 1..S, σ]; kDrCvar [t, λ_θ, (s_n, λ_n)…,
/// σ] (σ only when soft)]. Rows per block: dynamics A x_{l−1} + B u_{l−1} + c − x_l = 0, the
/// slack rows x − s ≤ hi, x + s ≥ lo of each soft state bound, then per keep-out:
/// kDeterministic/kChance [distance row ≥ d_min, norm row ≤ 1]; kCvar/kDrCvar [top row ≤ 0,
/// (sample row ≥ d_min, norm row ≤ 1 resp. ≤ 0) for n = 1..S]. Hard state and input bounds,
/// λ ≥ 0, s ≥ 0, σ ≥ 0 and 0 ≤ λ_θ ≤ 1 are variable bounds. For kDeterministic the layout and
/// the rows are exactly `ObcaNlpEvaluator`'s for one drone with fixed offsets.
///
/// Exact sparse derivatives: the nonlinear terms are the bilinear (G z − b)ᵀλ, the quadratics
/// λᵀGGᵀλ and λ_θ², and the chance row's −κ sqrt(λᵀMλ + ε²), M = GΣGᵀ, whose Hessian
/// −κ (M/r − MλλᵀM/r³), r = sqrt(λᵀMλ + ε²), is the only z-dependent one.
///
/// Immutable after construction (copies the problem, precomputes the sample offsets G(c + w) + h
/// and the fitted μ, Σ). The evaluation functions allocate nothing; the `SparseNlp` that
/// `RiskObcaIpoptSolver` hands to IPOPT, and used by the derivative tests.
class RiskObcaEvaluator final : public SparseNlp {
 public:
  /// `problem` must be valid (`IsValid`); an invalid problem gives an evaluator with no
  /// variables.
  explicit RiskObcaEvaluator(const RiskObcaProblem& problem);
  int num_variables() const override { return n_; }
  int num_constraints() const override { return m_; }
  int jacobian_nonzeros() const { return static_cast<int>(jac_row_.size()); }
  int hessian_nonzeros() const { return static_cast<int>(hess_row_.size()); }
  int horizon() const { return horizon_; }

  /// f(z), ∇f(z) and g(z) (`grad`, `g` must have the sizes n and m).
  double Objective(const double* z) const;
  bool EvalGradient(const double* z, double* grad) const override;
  bool EvalConstraints(const double* z, double* g) const override;
  /// Allocating conveniences of the above (tests).
  double Objective(const Eigen::VectorXd& z) const { return Objective(z.data()); }
  Eigen::VectorXd Gradient(const Eigen::VectorXd& z) const;
  Eigen::VectorXd Constraints(const Eigen::VectorXd& z) const;

  /// Sparsity (row, col) of the constraint Jacobian, and its values at z in the same order.
  const std::vector<int>& jacobian_rows() const override { return jac_row_; }
  const std::vector<int>& jacobian_cols() const override { return jac_col_; }
  void JacobianValues(const double* z, double* values) const;
  /// Lower triangle (row ≥ col, no duplicates) of ∇²(σ_f f + Σ y_r g_r), structure and values.
  const std::vector<int>& hessian_rows() const override { return hess_row_; }
  const std::vector<int>& hessian_cols() const override { return hess_col_; }
  void HessianValues(const double* z, double sigma_f, const double* y, double* values) const;

  /// Variable and row bounds (±inf where none).
  void Bounds(Eigen::VectorXd* z_lo, Eigen::VectorXd* z_hi, Eigen::VectorXd* g_lo,
              Eigen::VectorXd* g_hi) const;
  /// `SparseNlp`: the functions above on IPOPT's arrays (f must be finite).
  void EvalBounds(double* z_lo, double* z_hi, double* g_lo, double* g_hi) const override;
  bool EvalObjective(const double* z, double* f) const override;
  bool EvalJacobian(const double* z, double* values) const override;
  bool EvalHessian(const double* z, double sigma_f, const double* y, double* values) const override;
  /// Largest bound violation of the rows and variables at z [same units as the rows].
  double ConstraintViolation(const Eigen::VectorXd& z) const;
  /// The primal point of `guess`: its states and inputs when their sizes match (else hover at
  /// x0); each group's variables when the guess has a group of the same type and size, else
  /// λ from `ComputePolytopeDual` at p_l − c_l − w_n (− μ for kChance), t = −VaR_α and s_n of
  /// those distances, λ_θ = 1, and the smallest feasible σ.
  Eigen::VectorXd Pack(const RiskObcaSolution& guess) const;
  /// The `RiskObcaSolution` of z, with the exact losses and risks of the groups (allocates).
  void Unpack(const Eigen::VectorXd& z, RiskObcaSolution* solution) const;
  /// A guess holding the drone at x0 with zero inputs (hover).
  RiskObcaSolution HoldGuess() const;
  /// Shifts a primal (size n) or row-dual (size m) vector by one stage in place, part by part:
  /// x_l, u_{l−1}, the state slacks and each keep-out's group of stage l take those of stage
  /// l + 1 where the sizes agree (else they stay); the last stage is kept. For warm starts.
  void ShiftVariables(Eigen::VectorXd* z) const;
  void ShiftRows(Eigen::VectorXd* y) const;
  /// Sizes of every part of the layout, for deciding whether a stored warm start fits.
  const std::vector<int>& layout_signature() const { return signature_; }

  const RiskObcaProblem& problem() const { return problem_; }

 private:
  struct Group {
    RiskType type = RiskType::kDeterministic;  // effective type
    int nf = 0, num_samples = 0;
    int var = 0, nvar = 0, row = 0, nrow = 0;  // first variable / row, counts
    int lam = -1;                              // kDeterministic / kChance: first λ
    int t = -1, lam_theta = -1, sample = -1;   // CVaR: t, λ_θ, first (s_n, λ_n) pair
    int sigma = -1;                            // slack σ (−1 when hard)
    // Sample offsets b_n = G (c + w_n) + h, one column per sample (kDeterministic /
    // kChance: one column, with w = 0 resp. μ).
    Eigen::MatrixXd offsets;
    Eigen::MatrixXd gsg;  // kChance: G Σ Gᵀ
    Mat3 cov = Mat3::Zero();
    Vec3 mean = Vec3::Zero();
    std::vector<Vec3> samples;  // the clipped samples (for Unpack)
  };
  struct Block {
    int var = 0, row = 0, x = 0, u = 0;
    std::vector<int> sx_state, sx_var, sx_up, sx_lo;
    int nvar = 0, nrow = 0;
  };
  // Calls fn(l, block, stage l − 1, stage l) for l = 1..N.
  template <typename Fn>
  void ForEachStage(Fn&& fn) const;
  // One pass over the Jacobian / Hessian entries, put(row, col, value): the same code builds
  // the structure (at z = 0, y = 0) and the values.
  template <typename Put>
  void VisitJacobian(const double* z, Put&& put) const;
  template <typename Put>
  void VisitHessian(const double* z, double sigma_f, const double* y, Put&& put) const;
  void BuildLayout();
  void PrepareGroup(int j, int l, Group* group) const;

  RiskObcaProblem problem_;
  bool valid_ = false;
  int horizon_ = 0, nx_ = 0, nu_ = 0;
  double kappa_ = 0.0;                      // Φ⁻¹(1 − α)
  std::vector<Block> blocks_;               // [l − 1]
  std::vector<std::vector<Group>> groups_;  // [l − 1][keep-out]
  // Lower-triangle pairs (r ≥ c) of GGᵀ that are nonzero, per keep-out, with the values.
  struct Pair {
    int r, c;
    double v;
  };
  std::vector<std::vector<Pair>> ggt_;
  int n_ = 0, m_ = 0;
  std::vector<int> jac_row_, jac_col_, hess_row_, hess_col_;
  std::vector<int> signature_;
};

/// IPOPT settings of `RiskObcaIpoptSolver` (as `ObcaIpoptOptions`).
struct RiskObcaIpoptOptions {
  double tolerance = 1e-6;   ///< IPOPT `tol` (and acceptable_tol ×100), > 0
  int max_iterations = 300;  ///< > 0
  double time_budget_s = 0;  ///< wall-time budget per solve [s]; ≤ 0: none
  /// Start from the stored (and possibly shifted) previous primal-dual solution when its
  /// layout matches; otherwise from the guess passed in `solution` (or hover at x0).
  bool warm_start = true;
  /// Barrier parameter of a warm-started solve (see `ObcaIpoptOptions::warm_mu_init`).
  double warm_mu_init = 1e-4;
  /// IPOPT `bound_relax_factor` (≥ 0; IPOPT's default 1e-8): IPOPT relaxes every bound by
  /// this much (relative). λ ≥ −1e-8 on a far face with residual r_k (e.g. −100 m for a
  /// large box) buys the distance row 1e-8·|r_k|, so the returned positions may violate a hard
  /// keep-out by ~1e-6 m; 0 makes the bounds exact.
  double bound_relax_factor = 1e-8;
  /// IPOPT's derivative checker: "none", "first-order", "second-order" (tests).
  std::string derivative_test = "none";
  /// When non-empty, IPOPT writes its log there (print level `file_print_level`); the library
  /// never prints to the console.
  std::string output_file;
  int file_print_level = 5;
  bool IsValid(std::string* error) const;
};

/// How a solve of the risk NLP ended.
struct RiskObcaSummary {
  NlpStatus status = NlpStatus::kNumericalError;
  int iterations = 0;
  double objective = 0.0;
  double constraint_violation = 0.0;
  double solve_time_s = 0.0;  ///< wall time of `Solve` [s]
  bool warm_started = false;  ///< started from the stored primal-dual solution
  int num_variables = 0, num_constraints = 0, jacobian_nonzeros = 0, hessian_nonzeros = 0;
  std::string message;
  bool ok() const { return status == NlpStatus::kSolved; }
  std::string BriefReport() const;
};

/// Solves a `RiskObcaProblem` with IPOPT 3.11 (MUMPS, exact Hessian) on `IpoptNlpSolver`. Never
/// throws and never prints; serialised process-wide with every other IPOPT solve
/// (`IpoptProcessLock`: MUMPS keeps static state). Keeps the last primal-dual solution for warm
/// starts; `ShiftWarmStart` moves it one stage forward (the shifted previous solution of the next
/// MPC step).
class RiskObcaIpoptSolver {
 public:
  RiskObcaIpoptSolver();
  ~RiskObcaIpoptSolver();
  RiskObcaIpoptSolver(const RiskObcaIpoptSolver&) = delete;
  RiskObcaIpoptSolver& operator=(const RiskObcaIpoptSolver&) = delete;

  /// Solves; `solution` is both the fallback initial guess (when there is no stored warm start
  /// that fits) and the output (written whenever IPOPT returned a finite point).
  RiskObcaSummary Solve(const RiskObcaProblem& problem, const RiskObcaIpoptOptions& options,
                        RiskObcaSolution* solution);
  /// Shifts the stored primal-dual solution by one stage (no-op without one).
  void ShiftWarmStart();
  void ResetWarmStart();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace swarmpc
