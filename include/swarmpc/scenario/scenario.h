// A mission: vehicle, world, agents, controller and simulator settings (scenario format v1).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "swarmpc/common/types.h"
#include "swarmpc/control/centralized_settings.h"
#include "swarmpc/control/corridor_settings.h"
#include "swarmpc/control/orca_settings.h"
#include "swarmpc/control/perception.h"
#include "swarmpc/control/tracking_settings.h"
#include "swarmpc/dynamics/multirotor_model.h"
#include "swarmpc/dynamics/vehicle.h"
#include "swarmpc/geometry/world.h"
#include "swarmpc/risk/risk_spec.h"

namespace swarmpc {

/// One drone of the mission.
struct AgentSpec {
  std::string name;
  Vec3 start = Vec3::Zero();  ///< initial position [m], at rest and level
  Vec3 goal = Vec3::Zero();   ///< goal position [m]
  double start_yaw = 0.0;     ///< initial yaw [rad]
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

/// Controller settings shared by the controller types.
struct ControllerSpec {
  /// `corridor-mpc` (decentralised safe corridors, the default, docs/corridor.md), `orca-mpc`
  /// (decentralised soft ORCA rows, the thesis baseline, docs/orca.md), `orca`, `tracking`,
  /// `centralized`, `centralized-joint`, `obca-risk` (decentralised polyhedral risk-aware,
  /// docs/risk.md).
  std::string type = "corridor-mpc";
  double dt = 0.1;                 ///< control period [s], a multiple of the physics step
  int horizon = 20;                ///< prediction steps T ≥ 1
  std::string solver = "riccati";  ///< QP backend by name (`MakeQpSolver`)
  Discretization discretization = Discretization::kZeroOrderHold;
  /// Stage cost (2.9): diag(Q) over the 12 states, diag(R) over the 4 inputs.
  Eigen::Matrix<double, kNx, 1> q_diag = DefaultStateWeights();
  Input r_diag = DefaultInputWeights();
  MpcLimits limits;
  TerminalCost terminal_cost = TerminalCost::kLqr;
  double solver_time_budget_s = 0.0;  ///< ≤ 0: none
  /// Types `centralized`, `centralized-joint`; `obca-risk` uses its margins, prism and penalty.
  CentralizedSpec centralized;
  /// Types `orca-mpc`, `orca`; `obca-risk` uses sensing_radius, max_neighbors, share_plans.
  OrcaSpec orca;
  /// Type `corridor-mpc`; its derived entries are filled from the vehicle when the controller
  /// is made (`CorridorSpecForVehicle`).
  CorridorSpec corridor;
  RiskSpec risk;  ///< types `orca-mpc`, `corridor-mpc`, `obca-risk` (docs/risk.md)
  /// Worker threads of the per-drone controllers (≥ 0; 0: one per core). Results are the same
  /// for every thread count.
  int threads = 1;
};

/// A complete mission (scenario format version 1, see docs/scenario-format.md).
struct Scenario {
  int version = 1;
  std::string name;
  std::string description;
  std::string source;      ///< file path, or "builtin:<name>"
  double duration = 30.0;  ///< simulated seconds [s] > 0
  /// Stop this long [s] ≥ 0 after every drone has arrived and stayed (within `goal_tolerance`
  /// since), instead of flying the whole `duration`; none: the whole duration.
  std::optional<double> until_arrived_s;
  double goal_tolerance = 0.25;  ///< [m] > 0
  VehicleParams vehicle;
  WorldSpec world;
  std::vector<AgentSpec> agents;
  ControllerSpec controller;
  SimulationSpec simulation;
};

}  // namespace swarmpc
