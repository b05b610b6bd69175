// A mission: vehicle, world, agents, controller and simulator settings (scenario format v1).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "swarmpc/common/types.h"
#include "swarmpc/dynamics/multirotor_model.h"
#include "swarmpc/dynamics/vehicle.h"
#include "swarmpc/geometry/polytope.h"

namespace swarmpc {

/// One drone of the mission.
struct AgentSpec {
  std::string name;
  Vec3 start = Vec3::Zero();  ///< initial position [m], at rest and level
  Vec3 goal = Vec3::Zero();   ///< goal position [m]
  double start_yaw = 0.0;     ///< initial yaw [rad]
};

/// A static obstacle: a convex polytope plus the kind it was written as (for reports).
struct ObstacleSpec {
  enum class Kind { kBox, kPolytope, kHull };
  Kind kind = Kind::kPolytope;
  Polytope shape = Polytope::Box(Vec3::Zero(), Vec3::Ones());
};

/// A non-cooperative moving obstacle (docs/risk.md): a sphere or a convex polytope that heads
/// for the waypoints of its path in turn at a nominal speed, plus a random velocity deviation,
/// and ignores the drones. Drones know its shape; they see its position and velocity only
/// through their sensors (`SimulationSpec::observation_noise`).
struct MovingObstacleSpec {
  enum class Shape { kSphere, kPolytope };
  enum class Deviation { kNone, kRandomWalk, kOrnsteinUhlenbeck };
  std::string name;
  Shape shape = Shape::kSphere;
  double radius = 0.5;  ///< sphere radius [m] > 0
  /// Polytope body about the obstacle's reference point (the origin of its frame); for
  /// `kSphere` its bounding box (reports).
  Polytope body = Polytope::Box(Vec3::Zero(), Vec3::Constant(0.5));
  /// Waypoints [m], ≥ 1; visited in order, then back (ping-pong). The first is the start.
  std::vector<Vec3> path;
  double speed = 0.5;  ///< nominal speed toward the next waypoint [m/s] ≥ 0
  /// Velocity deviation: a random walk (Brownian, σ [m/s per √s], capped at 3σ√τ) or an
  /// Ornstein–Uhlenbeck process (stationary σ [m/s], correlation time τ [s]) per axis.
  Deviation deviation = Deviation::kOrnsteinUhlenbeck;
  double sigma = 0.3;
  double time_constant = 2.0;  ///< τ [s] > 0
  /// Motion stays in the horizontal plane (z deviation off).
  bool planar = true;
};

struct WorldSpec {
  Vec3 bounds_min = Vec3(-10, -10, 0);  ///< axis-aligned flight volume [m]
  Vec3 bounds_max = Vec3(10, 10, 10);
  std::vector<ObstacleSpec> obstacles;
  std::vector<MovingObstacleSpec> moving_obstacles;

  /// The obstacles' polytopes, in order.
  std::vector<Polytope> ObstacleShapes() const {
    std::vector<Polytope> shapes;
    shapes.reserve(obstacles.size());
    for (const ObstacleSpec& o : obstacles) shapes.push_back(o.shape);
    return shapes;
  }
};

/// Gaussian noise on the measured state (σ per component group). Zero = perfect sensing.
struct SensorNoiseSpec {
  double position = 0.0;  ///< [m]
  double velocity = 0.0;  ///< [m/s]
  double attitude = 0.0;  ///< [rad]
  double rate = 0.0;      ///< [rad/s]
  /// `noise: realistic`: an onboard estimator fusing motion capture or RTK-GNSS with an IMU
  /// (σ 2 cm, 5 cm/s, 0.3°, 0.6°/s).
  static SensorNoiseSpec Realistic() { return {0.02, 0.05, 0.005, 0.01}; }
  Vec3 position_bias = Vec3::Zero();  ///< constant bias on the measured position [m]
};

/// Noise on what a drone perceives of the others and of moving obstacles (its relative
/// sensing), on top of what the other drone broadcasts of itself: independent per observer,
/// observed thing and control tick.
struct ObservationNoiseSpec {
  double position = 0.0;     ///< σ [m]
  double velocity = 0.0;     ///< σ [m/s]
  Vec3 bias = Vec3::Zero();  ///< constant bias on observed positions [m]
  bool active() const { return position > 0 || velocity > 0 || bias.squaredNorm() > 0; }
};

/// The radio link that carries plan messages (`orca.share_plans`): each message from one
/// drone to another is lost independently with probability `loss` and arrives `delay` late.
struct CommunicationSpec {
  double loss = 0.0;   ///< [0, 1)
  double delay = 0.0;  ///< [s] ≥ 0, rounded up to whole control periods
};

/// Wind: a constant mean plus gusts (first-order Gauss–Markov per axis).
struct WindSpec {
  Vec3 mean = Vec3::Zero();         ///< [m/s], inertial frame
  double gust_sigma = 0.0;          ///< stationary standard deviation of the gusts [m/s], ≥ 0
  double gust_time_constant = 2.0;  ///< correlation time of the gusts [s], > 0
};

/// Simulator (plant) settings.
struct SimulationSpec {
  double rate = 1000.0;    ///< physics rate [Hz], ≥ 100
  std::uint64_t seed = 1;  ///< seeds every random process of the run
  bool rotor_dynamics =
      true;           ///< first-order rotor-speed lag (else rotors reach setpoints at once)
  bool drag = false;  ///< linear drag on the air-relative velocity
  WindSpec wind;
  SensorNoiseSpec noise;
  ObservationNoiseSpec observation_noise;
  CommunicationSpec communication;
};

/// Limits of the linear MPC (mission §2): symmetric boxes |·| ≤ limit.
struct MpcLimits {
  Vec3 velocity = Vec3(1.5, 1.5, 0.5);      ///< [m/s]
  double angle = 0.3;                       ///< roll, pitch and yaw [rad]
  double rate = 0.5;                        ///< body rates [rad/s]
  Input input = Input(2.0, 1.0, 1.0, 1.0);  ///< thrust deviation from hover [N], moments [N m]
};

/// Weight on the last predicted state of an MPC.
enum class TerminalCost { kLqr, kStage };

/// Settings of the centralised OBCA MPC (types `centralized`, `centralized-joint`; thesis ch. 3,
/// docs/centralized.md). Margins are added to the keep-out sets: a drone's centre keeps
/// `body radius + obstacle_margin` from every obstacle and `agent_margin` from every
/// neighbour's downwash prism.
struct CentralizedSpec {
  /// `sqp`: per-drone sequential convex QPs on the QP backend `ControllerSpec::solver` (fast
  /// path); `ipopt`: problem (3.6) as one IPOPT NLP. `centralized-joint` always uses IPOPT.
  std::string method = "sqp";
  int sqp_iterations = 3;          ///< SQP iterations per control step, ≥ 1
  double sqp_tolerance = 1e-3;     ///< [m] stop when no predicted position moves more, > 0
  double obstacle_margin = 0.2;    ///< [m] ≥ 0, added to the body radius
  double agent_margin = 0.25;      ///< [m] ≥ 0, distance kept from neighbours' prisms
  int prism_sides = 8;             ///< downwash prism: regular n-gon, n ≥ 3
  double prism_radius = 0.5;       ///< [m] > 0, circumradius of the n-gon
  double prism_half_height = 1.0;  ///< [m] > 0, the prism spans ±half_height about the drone
  double collision_l2 = 1e4;       ///< penalty ½ w s² on a keep-out violation s [m], ≥ 0
  double collision_l1 = 1e3;       ///< penalty w s, ≥ 0 (exact once larger than the multiplier)
};

/// Settings of the decentralised ORCA controllers (types `orca-mpc`, `orca`; thesis ch. 4,
/// docs/orca.md). Every drone is a sphere of radius body radius + `agent_margin` / 2 for its
/// neighbours, stretched by `z_scale` vertically (the downwash ellipsoid): two drones keep
/// their centres out of {d : d_x² + d_y² + (d_z / z_scale)² < R²}, R = 2 body radius +
/// agent_margin.
struct OrcaSpec {
  double tau = 2.0;      ///< ORCA time horizon τ [s] > 0 (step l of the MPC uses τ − l·dt)
  double tau_min = 0.5;  ///< floor of τ − l·dt [s], 0 < tau_min ≤ tau
  double agent_margin = 0.4;     ///< [m] ≥ 0, added to the two body radii
  double z_scale = 1.5;          ///< ≥ 1; vertical stretch of the collision ellipsoid
  double sensing_radius = 10.0;  ///< [m] > 0; neighbours farther away are not seen
  int max_neighbors = 10;  ///< K ≥ 1; only the K nearest sensed neighbours constrain a drone
  /// Drones broadcast their predicted plans; neighbours use them instead of constant-velocity
  /// predictions (Algorithm 2 with communication).
  bool share_plans = false;
  /// Penalty ½ w₂ s² + w₁ s on an ORCA violation s [m/s] (soft constraints, both ≥ 0, not both
  /// 0): keeps the QP feasible when plant mismatch or noise causes slight overlap.
  double slack_l2 = 1e4, slack_l1 = 1e3;
  double obstacle_margin = 0.2;  ///< [m] ≥ 0; d_min to polytopes = body radius + margin
  /// Polytopes whose half-spaces enter one drone's QP: the nearest ones within reach, ≤ this.
  int max_obstacles = 6;
  /// Deadlock breaking: every ORCA normal is turned by this angle [rad] about the vertical
  /// (counter-clockwise seen from above), so that both drones of a pair dodge to their right.
  /// 0 ≤ bias < 0.5; 0 disables it.
  double right_hand_bias = 0.1;
  double planner_resolution = 0.25;  ///< [m] > 0, cell of the global path planner's grid
};

/// How collision constraints treat the uncertainty of the others' motion (docs/risk.md).
enum class RiskType {
  kDeterministic,  ///< predictions are taken as exact (the thesis's controllers)
  kChance,         ///< Gaussian chance constraint: P(violation) ≤ alpha
  kCvar,           ///< sample-average CVaR_alpha of the constraint violation ≤ 0
  kDrCvar,         ///< worst CVaR_alpha over a Wasserstein ball of radius theta ≤ 0
};

/// Risk-aware collision constraints learnt online: every drone keeps, per neighbour and moving
/// obstacle, the last `samples` errors of its own predictions of it per look-ahead step.
struct RiskSpec {
  RiskType type = RiskType::kDeterministic;
  double alpha = 0.05;      ///< CVaR tail fraction, chance violation probability; (0, 1)
  double theta = 0.001;     ///< Wasserstein radius [m] ≥ 0 (`dr-cvar`)
  int samples = 10;         ///< N ≥ 1 error samples per look-ahead step
  double max_margin = 1.0;  ///< [m] ≥ 0, cap on the tightening of one constraint
};

/// Controller settings shared by the controller types.
struct ControllerSpec {
  /// `orca-mpc` (decentralised, the default), `orca`, `tracking`, `centralized`,
  /// `centralized-joint`, `obca-risk` (decentralised polyhedral risk-aware, docs/risk.md).
  std::string type = "orca-mpc";
  double dt = 0.1;                 ///< control period [s], a multiple of the physics step
  int horizon = 20;                ///< prediction steps T ≥ 1
  std::string solver = "riccati";  ///< QP backend by name (`MakeQpSolver`)
  Discretization discretization = Discretization::kZeroOrderHold;
  /// Stage cost (2.9): diag(Q) over the 12 states, diag(R) over the 4 inputs.
  Eigen::Matrix<double, kNx, 1> q_diag =
      (Eigen::Matrix<double, kNx, 1>() << 3, 3, 3, 1.4, 1.4, 1, 0.1, 0.1, 0.1, 1, 1, 0.1)
          .finished();
  Input r_diag = Input(5, 6.5, 6.5, 6.5);
  MpcLimits limits;
  TerminalCost terminal_cost = TerminalCost::kLqr;
  double solver_time_budget_s = 0.0;  ///< ≤ 0: none
  /// Types `centralized`, `centralized-joint`; `obca-risk` uses its margins, prism and penalty.
  CentralizedSpec centralized;
  /// Types `orca-mpc`, `orca`; `obca-risk` uses sensing_radius, max_neighbors, share_plans.
  OrcaSpec orca;
  RiskSpec risk;  ///< types `orca-mpc`, `obca-risk` (docs/risk.md)
  /// Worker threads of the per-drone controllers (≥ 0; 0: one per core). Results are the same
  /// for every thread count.
  int threads = 1;
};

/// A complete mission (scenario format version 1, see docs/scenario-format.md).
struct Scenario {
  int version = 1;
  std::string name;
  std::string description;
  std::string source;            ///< file path, or "builtin:<name>"
  double duration = 30.0;        ///< simulated seconds [s] > 0
  double goal_tolerance = 0.25;  ///< [m] > 0
  VehicleParams vehicle;
  WorldSpec world;
  std::vector<AgentSpec> agents;
  ControllerSpec controller;
  SimulationSpec simulation;
};

}  // namespace swarmpc
