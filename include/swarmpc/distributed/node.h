// The distributed mode (docs/distributed.md): the simulator and every drone's controller in
// processes of their own, talking over DDS with ROS 2 topics and types. `RunSim` is the world;
// `RunAgent` one drone's on-board computer.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "swarmpc/dds/bus.h"
#include "swarmpc/scenario/scenario.h"
#include "swarmpc/sim/runner.h"

namespace swarmpc::distributed {

/// How the simulator's clock runs.
enum class TimeMode {
  /// The simulator steps only when every live agent has answered the tick (deterministic: the
  /// same trajectory as the in-process run for the same seed).
  kLockStep,
  /// The simulator steps at wall-clock pace; a command that has not arrived by its deadline is
  /// a missed deadline (the drone holds its previous command for that period), counted.
  kRealTime,
};
const char* TimeModeName(TimeMode mode);

/// Faults an agent injects on every message it receives from the other agents (states and
/// plans): each is lost with probability `loss`, independently (a pure function of seed,
/// sender, kind and tick), and the rest are held for `delay_s` before the controller sees them.
struct LinkFaults {
  double loss = 0.0;
  double delay_s = 0.0;
  std::uint64_t seed = 1;
  bool active() const { return loss > 0.0 || delay_s > 0.0; }
};

/// Settings of a simulator or agent process.
struct NodeOptions {
  TimeMode mode = TimeMode::kLockStep;
  dds::DdsConfig dds;
  /// Longest wait for every process to show up before the first tick [s].
  double startup_timeout_s = 60.0;
  /// Lock-step: longest wait for one tick's message from one drone [s] before it counts as
  /// silent (the simulator flies its drone's failsafe; the agents stop waiting for it).
  double peer_timeout_s = 2.0;
  /// Real-time: a command must arrive within this of its tick's start [s]; 0: one control
  /// period.
  double deadline_s = 0.0;
  /// A drone unheard for this long [s] is avoided as an uncooperative obstacle at its last
  /// state, its collision radius grown by `silent_growth` [m/s] × the silence, at most
  /// `silent_margin_max` [m].
  double silent_after_s = 0.5;
  double silent_growth = 0.5;
  double silent_margin_max = 1.0;
  /// Agent: injected receive faults.
  LinkFaults faults;
  /// Agent: exit after this long without a tick from the simulator [s].
  double sim_timeout_s = 30.0;
};

/// Topic names (ROS 2 conventions: DDS topic "rt/" + ROS topic). A name is written as a ROS 2
/// token: characters other than letters, digits and `_` become `_` ("walker-a" → walker_a).
std::string EstimateTopic(const std::string& drone);     ///< rt/<drone>/estimate
std::string OdomTopic(const std::string& drone);         ///< rt/<drone>/odom
std::string StateTopic(const std::string& drone);        ///< rt/<drone>/state
std::string CommandTopic(const std::string& drone);      ///< rt/<drone>/cmd
std::string PlanTopic(const std::string& drone);         ///< rt/<drone>/plan
std::string DiagnosticsTopic(const std::string& drone);  ///< rt/<drone>/diagnostics
std::string ObstacleTopic(const std::string& name);      ///< rt/obstacles/<name>/odom
inline constexpr const char* kClockTopic = "rt/clock";
inline constexpr const char* kStatusTopic = "rt/swarmpc/status";

/// A drone whose agent went silent (no command) during the run.
struct SilentEvent {
  std::string agent;
  double since = 0.0;    ///< sim time of the first tick it missed [s]
  double rejoined = -1;  ///< sim time it answered again [s], −1: never
};

/// What the simulator measured of the distributed run (distributed.json).
struct DistributedStats {
  TimeMode mode = TimeMode::kLockStep;
  int domain = 0;
  double wall_time_s = 0.0;
  long messages_sent = 0;            ///< by the simulator
  long messages_received = 0;        ///< by the simulator (valid ones)
  long agent_messages_sent = 0;      ///< by the agents (their last diagnostics)
  long agent_messages_received = 0;  ///< by the agents (their last diagnostics)
  long rejected_messages = 0;        ///< malformed or foreign, simulator and agents
  /// State published → command received, per command that came back [ms].
  SampleStats latency_ms;
  /// Agents' own compute per tick (receive to command) [ms].
  SampleStats agent_compute_ms;
  long commands = 0;          ///< commands received for their tick
  double deadline_s = 0.0;    ///< real-time: the deadline in force [s]
  long missed_deadlines = 0;  ///< real-time: commands late or missing
  std::vector<std::pair<std::string, long>> missed_by_agent;
  long failsafe_ticks = 0;  ///< drone-ticks flown on the simulator's failsafe (silent agent)
  std::vector<SilentEvent> silent;
};

struct SimResult {
  RunResult run;
  DistributedStats stats;
};

/// Runs the world of `scenario` and waits for one agent per drone over DDS; throws
/// std::runtime_error when the agents do not show up within the startup timeout.
SimResult RunSim(const Scenario& scenario, const NodeOptions& options,
                 const RunOptions& run_options = {});

/// What an agent did (printed when it exits).
struct AgentResult {
  long ticks = 0;
  long fallbacks = 0;
  long messages_sent = 0, messages_received = 0, rejected = 0, dropped_by_faults = 0;
  bool sim_finished = false;  ///< the simulator said it was done (else: it went silent)
};

/// Flies drone `name` of `scenario`: subscribes to its estimate and the others' states, plans
/// and the moving obstacles; publishes its state, plan and command each tick. Returns when the
/// simulator says it is done or is silent for `sim_timeout_s`. Throws std::invalid_argument for
/// an unknown drone or a controller type that cannot fly one drone per process.
AgentResult RunAgent(const Scenario& scenario, const std::string& name, const NodeOptions& options);

}  // namespace swarmpc::distributed
