// One drone's risk-aware OBCA NLP on IPOPT: the `DroneProblem` of `obca-risk`.
#pragma once

#include <memory>
#include <vector>

#include "swarmpc/control/decentralized_mpc.h"
#include "swarmpc/control/obca_risk_mpc.h"
#include "swarmpc/geometry/polytope.h"
#include "swarmpc/nlp/risk_obca_nlp.h"

namespace swarmpc {

/// The polyhedral risk-aware problem of one drone (docs/risk.md, "Polyhedral formulation"),
/// built from its `DroneSituation`:
///  1. keep-outs (`RiskKeepOut`, all soft): the neighbours' `DownwashPrism`s at their predicted
///     centres with d_min = `agent_margin` and their error samples; the moving obstacles'
///     bodies at their predicted centres with d_min = body radius + `obstacle_margin` — a
///     polytope body as it is, a sphere of radius r as its bounding cube of side 2r
///     (conservative, never less safe) — and their samples; the static obstacles within reach
///     as deterministic rows with the same d_min; neighbours, moving and static obstacles each
///     in ascending index (a stable order keeps the warm start);
///  2. the tracking MPC's QP: cost (2.9) toward the target, limits (2.10), LQR terminal cost,
///     x_0 = the measured state;
///  3. `RiskObcaIpoptSolver`, started from the previous plan shifted by one step (λ from the
///     exact duals at its positions); with `ipopt.warm_start`, from the shifted previous
///     primal-dual solution when the keep-outs are the same things with the same sample counts
///     as last step, and a failed warm-started solve is retried once cold within the budget.
/// A neighbour or moving obstacle perceived as non-finite fails the solve (the fallback flies).
/// IPOPT runs one solve per process at a time (`IpoptProcessLock`): not `parallel`.
class RiskObcaDroneProblem final : public DroneProblem {
 public:
  /// Throws std::invalid_argument for a planner that cannot be built (`options` must be valid).
  RiskObcaDroneProblem(const VehicleParams& vehicle, const WorldSpec& world,
                       const ObcaRiskMpcOptions& options);
  ~RiskObcaDroneProblem() override;

  const DroneSensing& sensing() const override { return sensing_; }
  const TrackingMpc& tracking() const override { return tracking_; }
  const TrackingMpcOptions& tracking_options() const override { return options_.tracking; }
  bool parallel() const override { return false; }
  std::unique_ptr<DroneProblemData> CreateData() const override;
  DroneSolution Solve(const DroneSituation& situation, DroneProblemData* data) const override;

  const ObcaRiskMpcOptions& options() const { return options_; }
  /// The NLP last solved in `data` (made by `CreateData`).
  static const RiskObcaProblem& LastProblem(const DroneProblemData& data);
  /// Whether `data` last solved at `tick`, and then its keep-outs and IPOPT summary.
  static bool SolvedAt(const DroneProblemData& data, long tick, int* keep_outs,
                       RiskObcaSummary* summary);

 private:
  struct Data;
  void AddKeepOuts(const DroneSituation& s, Data* d) const;
  RiskKeepOut& Add(int id, const std::shared_ptr<const Polytope>& shape, double d_min,
                   const PredictionErrorTracker* errors, Data* d) const;
  void SetGuess(const DroneSituation& s, Data* d) const;
  DroneSolution SolveNlp(const DroneSituation& s, bool perceived, Data* d) const;

  ObcaRiskMpcOptions options_;
  TrackingMpc tracking_;  // the model, the base QP (cost, limits) and the LQR brake
  DroneSensing sensing_;
  std::vector<std::shared_ptr<const Polytope>> obstacle_shapes_;
  std::vector<std::shared_ptr<const Polytope>> moving_shapes_;  // bodies about their centre
  std::shared_ptr<const Polytope> prism_;                       // at the origin
};

}  // namespace swarmpc
