// Decentralised MPC (thesis ch. 4, Algorithm 2): every drone solves its own problem from what it
// senses of its neighbours and the obstacles, all drones in parallel. `DecentralizedMpc` owns what
// every such controller shares; a `DroneProblem` says what one drone builds and solves.
#pragma once

#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "swarmpc/common/types.h"
#include "swarmpc/control/controller.h"
#include "swarmpc/control/perception.h"
#include "swarmpc/control/plans.h"
#include "swarmpc/control/tracking_mpc.h"
#include "swarmpc/geometry/world.h"
#include "swarmpc/planning/path_planner.h"
#include "swarmpc/risk/prediction_errors.h"

namespace swarmpc {

/// One control step of the whole swarm (or, from `StepDrone`, of one drone: the other entries
/// are hover thrust and zeros).
struct DecentralizedMpcResult {
  std::vector<Input> wrenches;               ///< absolute commands, always finite
  std::vector<char> fallback;                ///< per drone: the fallback flew
  std::vector<std::vector<Vec3>> predicted;  ///< per drone: x_1..x_N positions of the flown plan
  std::vector<double> solve_times_s;         ///< per drone: its whole step (problem + solve) [s]
  std::vector<int> neighbors;                ///< per drone: neighbours in its problem
  int failures = 0;                          ///< drones on a fallback this step
};

/// What `DecentralizedMpc` gathers for each drone before its problem is built. Fixed for the
/// problem's life.
struct DroneSensing {
  /// Neighbours: of the 3K nearest drones within `sensing_radius` [m] > 0 (k-d tree over the
  /// broadcast positions), the K = `max_neighbors` ≥ 1 that come closest within
  /// `approach_time_s` [s] > 0 at constant velocity as the drone perceives them, most
  /// threatening first (ties: the nearer), or in ascending index with `neighbors_by_index`.
  int max_neighbors = 10;
  double sensing_radius = 10.0;
  double approach_time_s = 2.0;
  bool neighbors_by_index = false;
  /// Neighbours are predicted from the plans they broadcast (lost and delayed as `Perception`
  /// says) instead of by constant velocity.
  bool share_plans = false;
  /// Error samples kept per look-ahead step of each neighbour and moving obstacle watched
  /// (`PredictionErrorTracker`); 0: no error records (deterministic problems).
  int error_samples = 0;
  /// Static obstacles within reach of the horizon, at most `max_obstacles` ≥ 0 nearest first, or
  /// in ascending index with `obstacles_by_index`. The reach is ‖v_max‖ N dt +
  /// `obstacle_distance` + 1 m.
  double obstacle_distance = 0.0;
  int max_obstacles = 0;
  bool obstacles_by_index = false;
  /// Moving obstacles within `sensing_radius`: at most `max_moving` ≥ 0, nearest first; or, with
  /// `moving_by_index`, all in ascending index including those whose distance is not finite (the
  /// problem then sees the non-finite prediction and can refuse to solve).
  int max_moving = 0;
  bool moving_by_index = false;
  /// The coarse path around static obstacles the drones follow (`PathFollower`; may be null) and
  /// the clearance [m] a line of sight to a waypoint needs.
  std::shared_ptr<const PathPlanner> planner;
  double sight_clearance = 0.0;
  /// > 0: the path searches run off the control thread, taken this long [s] after they are
  /// asked for (`PathFollower`, deterministic); 0: in the control step.
  double plan_latency_s = 0.0;
  /// Deadlocks: with `detour`, a stalled drone detours around the neighbours that stand still
  /// on `detour_planner`'s grid (may be null: no detours), keeping `detour_radius` [m] from them
  /// in the metric z-scaled by `detour_z_scale`, else yields by priority along its trail
  /// (docs/corridor.md); without, the ORCA-MPC retreat rule (docs/orca.md).
  bool detour = false;
  std::shared_ptr<const PathPlanner> detour_planner;
  double detour_radius = 0.0;
  double detour_z_scale = 1.0;
};

/// A neighbour of the drone, as predicted for its problem.
struct TrackedNeighbor {
  int id = -1;                     ///< drone index
  std::span<const Vec3> pos, vel;  ///< predicted x_0..x_N [m, m/s]
  /// This drone's past prediction errors of it (null without `DroneSensing::error_samples`).
  const PredictionErrorTracker* errors = nullptr;
  /// 0 for a neighbour that cooperates; else it went silent (distributed mode) and is this much
  /// more uncertain [m] (`Perception::silent_margin`).
  double silent_margin = 0.0;
  /// Ticks since the plan `pos` comes from was broadcast (−1: predicted by constant velocity,
  /// no plan held); with no link delay a plan of the last tick is 1 old.
  long plan_age = -1;
  /// A plan is held but its newest broadcast did not arrive (lost, or the neighbour withdrew
  /// its plan): `pos` comes from an older one.
  bool plan_late = false;
};

/// A moving obstacle the drone senses, predicted by constant velocity from what it perceives.
struct TrackedMovingObstacle {
  int index = -1;                                  ///< into `WorldSpec::moving_obstacles`
  std::span<const Vec3> pos;                       ///< predicted centre c_0..c_N [m]
  const PredictionErrorTracker* errors = nullptr;  ///< as `TrackedNeighbor::errors`
};

/// Everything one drone's problem is built from at a control step.
struct DroneSituation {
  int self = 0;                ///< the drone's index
  int num_agents = 0;          ///< drones in the swarm
  long tick = 0;               ///< control tick
  double time = 0.0;           ///< control time [s]
  State x0 = State::Zero();    ///< its measured state
  Vec3 target = Vec3::Zero();  ///< where it heads (its goal, a waypoint, or a yield point)
  std::span<const TrackedNeighbor> neighbors;
  std::span<const TrackedMovingObstacle> moving;
  /// (signed distance [m], index into `WorldSpec::ObstacleShapes()`) of the static obstacles in
  /// reach.
  std::span<const std::pair<double, int>> obstacles;
  /// Its last flown plan x_0..x_N, u_0..u_{N−1} (made one step ago; `have_plan` false: none).
  bool have_plan = false;
  std::span<const Eigen::VectorXd> plan_x, plan_u;
};

/// A drone problem's mutable per-drone part (its QP or NLP, solver, warm start, scratch), made by
/// `DroneProblem::CreateData` and handed back to every `Solve` of that drone.
class DroneProblemData {
 public:
  virtual ~DroneProblemData() = default;
  /// Whether the next solve may start from the last solution. `DecentralizedMpc` clears it when
  /// the drone's plan is dropped (the brake, a non-finite command).
  bool have_warm = false;
};

/// What one drone's solve gave: on success its plan x_0..x_N and u_0..u_{N−1} (inputs relative
/// to hover), valid until its next `Solve`.
struct DroneSolution {
  bool ok = false;
  const std::vector<Eigen::VectorXd>* x = nullptr;
  const std::vector<Eigen::VectorXd>* u = nullptr;
};

/// One drone's optimisation problem of a decentralised MPC: "given this drone's measured state,
/// its target, its neighbours' predictions and the obstacles in reach, build and solve". The
/// problem itself is shared by all drones and const; what changes per drone lives in its
/// `DroneProblemData`, so drones may solve in parallel.
class DroneProblem {
 public:
  virtual ~DroneProblem() = default;
  /// What the MPC gathers for each drone.
  virtual const DroneSensing& sensing() const = 0;
  /// The model, base QP and LQR brake shared by all drones (also the fallback's).
  virtual const TrackingMpc& tracking() const = 0;
  /// Its options: horizon N, dt, limits.
  virtual const TrackingMpcOptions& tracking_options() const = 0;
  /// Whether drones may solve on several threads (false: one after another on the caller's).
  virtual bool parallel() const = 0;
  /// A fresh per-drone part.
  virtual std::unique_ptr<DroneProblemData> CreateData() const = 0;
  /// Builds and solves drone `situation.self`'s problem in `data` (made by `CreateData`). A
  /// failure (`ok` false) makes the MPC fly its fallback. May throw only on allocation failure.
  virtual DroneSolution Solve(const DroneSituation& situation, DroneProblemData* data) const = 0;
};

/// The decentralised MPC of a swarm of identical drones around one `DroneProblem`. Each control
/// step, for every drone i independently and in parallel:
///  1. neighbours from the k-d tree (`DroneSensing`), predicted from their broadcast plans or by
///     constant velocity; the moving obstacles it senses, by constant velocity; the error records
///     of both for the risk measures; the static obstacles within reach;
///  2. its target: the goal, a waypoint of the coarse path (`PathFollower`), or the point it
///     retreats to when it yields in a deadlock;
///  3. the problem's `Solve`;
///  4. the first input of the plan; or the fallback: the previous plan shifted by one step, for
///     at most N − 1 consecutive steps, then the LQR brake to hover at the measured position.
/// The flown plan is what the drone broadcasts. Each drone reads only the plans broadcast at
/// earlier ticks, so results do not depend on the thread count or order. Never throws in `Step`,
/// never returns a non-finite wrench.
class DecentralizedMpc {
 public:
  /// `threads` ≥ 0 workers (0: one per core; 1 whenever the problem is not `parallel`). Throws
  /// std::invalid_argument for no drones, a null problem or threads < 0.
  DecentralizedMpc(std::shared_ptr<const DroneProblem> problem, const WorldSpec& world,
                   int num_agents, int threads);
  virtual ~DecentralizedMpc();
  DecentralizedMpc(const DecentralizedMpc&) = delete;
  DecentralizedMpc& operator=(const DecentralizedMpc&) = delete;

  /// One control step. `measured[i]` is drone i's own state estimate (broadcast to the others);
  /// `time` [s] the control time. `perception` gives how each drone perceives the others and the
  /// moving obstacles and whether plan messages arrive; nullptr (or one for another swarm size):
  /// every drone sees the broadcast states exactly, every message arrives, no moving obstacles.
  /// Reuses `result`'s storage: after a few steps of a swarm whose surroundings settle, the
  /// step allocates nothing beyond the k-d tree's rebuild.
  void Step(const std::vector<State>& measured, const std::vector<Vec3>& goals, double time,
            const Perception* perception, DecentralizedMpcResult* result);
  DecentralizedMpcResult Step(const std::vector<State>& measured, const std::vector<Vec3>& goals,
                              double time, const Perception* perception = nullptr);

  /// Distributed mode (`swarmpc agent`): one control step of drone `agent` alone at control tick
  /// `tick` (0, 1, ... in step with the simulator), with the others' broadcast plans taken from
  /// `plans` (each reaches this drone as `perception->Delivered` says). `measured` holds every
  /// drone's state as this drone knows it. A neighbour the perception marks silent
  /// (`Perception::MarkSilent`) gets its `TrackedNeighbor::silent_margin`. Fills entry `agent`
  /// of the result; `broadcast` receives the plan this drone broadcasts this tick, valid until
  /// the next call (`broadcast_ok` false: none). The same arithmetic as `Step`: a lock-step
  /// distributed run flies the in-process trajectory.
  DecentralizedMpcResult StepDrone(int agent, long tick, const std::vector<State>& measured,
                                   const std::vector<Vec3>& goals, double time,
                                   const Perception* perception, const PlanSource& plans,
                                   PlanView* broadcast, bool* broadcast_ok);

  int num_agents() const { return num_agents_; }
  /// Control steps so far (the tick of the next `Step`).
  long tick() const { return tick_; }
  const DroneProblem& problem() const { return *problem_; }
  /// Drone `agent`'s part of the problem, as its last `Solve` left it.
  const DroneProblemData& data(int agent) const;

 private:
  struct Drone;
  struct Shared;
  struct Inputs;  // one step's measurements, goals, time, perception, plans and tick
  void Reset(DecentralizedMpcResult* result) const;
  bool Prepare(const std::vector<State>& measured, const std::vector<Vec3>& goals,
               const Perception** perception);
  void StepOne(int i, const Inputs& in, DecentralizedMpcResult* result);
  void SenseNeighbors(int i, const Inputs& in);
  void SenseObstacles(int i, const Inputs& in);
  void Fly(int i, const DroneSolution& solution, const State& x0, DecentralizedMpcResult* result);
  void Brake(int i, const State& x0, DecentralizedMpcResult* result);

  int num_agents_ = 0;
  std::shared_ptr<const DroneProblem> problem_;
  std::unique_ptr<Shared> shared_;
  std::vector<std::unique_ptr<Drone>> drones_;
  long tick_ = 0;  // control steps so far (the plan messages' time stamps)
};

/// `mpc` as the swarm controller `name`: every drone's `Step` each control period.
std::unique_ptr<SwarmController> MakeDecentralizedSwarmController(
    std::string name, std::unique_ptr<DecentralizedMpc> mpc);
/// Drone `agent` of `mpc` as the distributed mode's controller `name` (`StepDrone`).
std::unique_ptr<DroneController> MakeDecentralizedDroneController(
    std::string name, std::unique_ptr<DecentralizedMpc> mpc, int agent);

}  // namespace swarmpc
