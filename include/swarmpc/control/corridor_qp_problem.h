// One drone's safe-corridor QP: the `DroneProblem` of `corridor-mpc` (docs/corridor.md).
#pragma once

#include <memory>
#include <vector>

#include "swarmpc/control/corridor_mpc.h"
#include "swarmpc/control/decentralized_mpc.h"
#include "swarmpc/geometry/polytope.h"
#include "swarmpc/qp/ocp_qp.h"

namespace swarmpc {

/// The safe-corridor problem of one drone, built from its `DroneSituation`:
///  1. the reference points p̄_l, l = 1..N: its previous plan shifted by one step (its last
///     point held: plans end in hover), or constant velocity from the measurement without one;
///  2. at each step l, for the K = `max_neighbors` of the 2K sensed neighbours whose
///     references are nearest to p̄_l (z-scaled; a symmetric choice), `PairHalfSpace` between
///     p̄_l and the neighbour's
///     broadcast plan at the same time, reciprocal when both plans were broadcast at the last
///     tick (or neither drone has one: both predicted at constant velocity) and the neighbour is
///     not silent, with the pair radius grown for the time
///     between samples (`InterSampleRadius`) and by the risk margin; a row on p_l;
///  3. for every polytope within reach and step l, the separating plane at the polytope's point
///     closest to p̄_l: n·p_l ≥ n·c + d_min + max_step/2 — p̄_l satisfied it if the previous plan
///     kept d_min + max_step/2 there, and a plan whose samples keep it keeps d_min between them;
///     moving obstacles (non-cooperative) at their predicted positions, tightened by their risk
///     margin;
///  4. the terminal state a hover (velocity, angles and rates within a small band), so that the
///     plan shifted by one step, its last point held, is again a plan of the model;
///  5. the tracking cost (2.9) toward the target, the limits of (2.10); every corridor row has
///     the exact penalty `CorridorSpec::penalty` on its violation: the solution is inside all
///     corridors whenever a plan inside them exists;
///  6. one structured QP, warm-started from the shifted previous solution (a failed warm solve
///     is retried cold).
/// A neighbour whose newest plan was lost (older than this drone's own) is avoided around the
/// last plan held from it, not reciprocally, with R' grown by max_step/2 per tick it is older
/// than one (docs/corridor.md, "What it needs from communication").
class CorridorQpProblem final : public DroneProblem {
 public:
  /// Throws std::invalid_argument for an unknown QP backend or a planner that cannot be built
  /// (`options` must be valid).
  CorridorQpProblem(const VehicleParams& vehicle, const WorldSpec& world,
                    const CorridorMpcOptions& options);
  ~CorridorQpProblem() override;

  const DroneSensing& sensing() const override { return sensing_; }
  const TrackingMpc& tracking() const override { return tracking_; }
  const TrackingMpcOptions& tracking_options() const override { return options_.tracking; }
  bool parallel() const override { return true; }
  std::unique_ptr<DroneProblemData> CreateData() const override;
  DroneSolution Solve(const DroneSituation& situation, DroneProblemData* data) const override;

  const CorridorMpcOptions& options() const { return options_; }
  int rows_per_stage() const {
    return options_.corridor.max_neighbors + obstacle_rows_ + moving_rows_;
  }
  /// The QP last solved in `data` (made by `CreateData`).
  static const OcpQp& LastQp(const DroneProblemData& data);
  /// The largest corridor-row violation [m] of the last solution in `data`.
  static double LastViolation(const DroneProblemData& data);

 private:
  struct Data;
  void ReferencePoints(const DroneSituation& s, Data* d) const;
  void NeighborRows(const DroneSituation& s, int l, Data* d) const;
  void ObstacleRows(const DroneSituation& s, int l, Data* d) const;
  void MovingRows(const DroneSituation& s, int l, Data* d) const;
  DroneSolution SolveQp(Data* d) const;

  CorridorMpcOptions options_;
  TrackingMpc tracking_;
  DroneSensing sensing_;
  std::vector<Polytope> obstacles_;
  std::vector<MovingObstacleSpec> moving_;
  int obstacle_rows_ = 0, moving_rows_ = 0;
  double pair_radius_ = 0.0;        // R' (inter-sample) [m]
  double obstacle_distance_ = 0.0;  // d_min + max_step / 2 [m]
};

}  // namespace swarmpc
