// One drone's soft-ORCA QP (thesis ch. 4, problem (4.1)): the `DroneProblem` of `orca-mpc`.
#pragma once

#include <memory>
#include <vector>

#include "swarmpc/control/decentralized_mpc.h"
#include "swarmpc/control/orca_mpc.h"
#include "swarmpc/geometry/polytope.h"
#include "swarmpc/orca/orca.h"
#include "swarmpc/qp/ocp_qp.h"

namespace swarmpc {

/// The ORCA-MPC problem of one drone, built from its `DroneSituation`:
///  1. own predictions for l = 1..N: its previous plan shifted by one step (constant velocity
///     from the measurement without one);
///  2. for every neighbour and step l, the ORCA half-space of the pair at the predicted relative
///     position and velocities with time horizon max(τ − l·dt, τ_min) (`ComputeOrcaPlane`,
///     reciprocal ½u; the whole avoidance for a silent neighbour, its radius grown by its
///     margin), turned by the right-hand bias, becomes the soft constraint n·v_l ≥ n·point on
///     the predicted velocity v_l (slack cost ½ w₂ s² + w₁ s); a risk margin δ grows the pair's
///     collision set along the line of sight;
///  3. for every polytope within reach, at every step l, the separating plane at the closest
///     point c of the polytope to the predicted position p̄_l: n·p_l ≥ n·c + d_min (soft) — an
///     inner approximation of dist ≥ d_min, so the problem stays a QP; a moving obstacle's at
///     its predicted position, tightened by its risk margin;
///  4. the tracking cost (2.9) toward the target, the input and state limits of (2.10);
///  5. one structured QP (`MakeQpSolver`), warm-started from the shifted previous solution (a
///     failed warm-started solve is retried cold).
/// Rows per stage: K neighbour rows, the static obstacle rows, then the moving obstacle rows
/// (at most `max_obstacles` of each).
class OrcaQpProblem final : public DroneProblem {
 public:
  /// Throws std::invalid_argument for an unknown QP backend or a planner that cannot be built
  /// (`options` must be valid).
  OrcaQpProblem(const VehicleParams& vehicle, const WorldSpec& world,
                const OrcaMpcOptions& options);
  ~OrcaQpProblem() override;

  const DroneSensing& sensing() const override { return sensing_; }
  const TrackingMpc& tracking() const override { return tracking_; }
  const TrackingMpcOptions& tracking_options() const override { return options_.tracking; }
  bool parallel() const override { return true; }
  std::unique_ptr<DroneProblemData> CreateData() const override;
  DroneSolution Solve(const DroneSituation& situation, DroneProblemData* data) const override;

  const OrcaMpcOptions& options() const { return options_; }
  /// General rows per stage of every drone's QP.
  int rows_per_stage() const { return options_.orca.max_neighbors + obstacle_rows_ + moving_rows_; }
  /// The QP last solved in `data` (made by `CreateData`).
  static const OcpQp& LastQp(const DroneProblemData& data);
  /// The largest risk tightening [m] of any row of that QP.
  static double LastMaxMargin(const DroneProblemData& data);

 private:
  struct Data;
  void PredictOwn(const DroneSituation& s, Data* d) const;
  void NeighborRows(const DroneSituation& s, int l, Data* d) const;
  void ObstacleRows(const DroneSituation& s, int l, Data* d) const;
  void MovingRows(const DroneSituation& s, int l, Data* d) const;
  DroneSolution SolveQp(Data* d) const;

  OrcaMpcOptions options_;
  TrackingMpc tracking_;  // the model, the base QP (cost, limits) and the LQR brake
  DroneSensing sensing_;
  std::vector<Polytope> obstacles_;
  std::vector<MovingObstacleSpec> moving_;  // shapes only: their motion is perceived
  int obstacle_rows_ = 0, moving_rows_ = 0;
  OrcaPairShape pair_shape_;
  double cos_bias_ = 1.0, sin_bias_ = 0.0;  // of the right-hand bias
};

}  // namespace swarmpc
