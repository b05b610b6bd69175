// `swarmpc launch`: the simulator and one agent process per drone on this machine, supervised
// (docs/distributed.md).
#pragma once

#include <string>
#include <vector>

#include "swarmpc/distributed/node.h"

namespace swarmpc::distributed {

/// A fault `launch` injects at a simulated time (tests, demonstrations).
struct ProcessFault {
  enum class Kind { kKill, kRestart };
  Kind kind = Kind::kKill;
  std::string agent;  ///< drone name
  double time = 0.0;  ///< simulated time [s] at which it happens
};

/// Parses "NAME@T" (e.g. "d3@2.5"); false for anything else.
bool ParseProcessFault(const std::string& text, ProcessFault::Kind kind, ProcessFault* fault);

struct LaunchOptions {
  std::string executable;  ///< the swarmpc binary the children run
  std::string scenario;    ///< scenario file or built-in name, as given
  /// Arguments handed to the simulator and every agent after the scenario (--set, --seed,
  /// --controller, --mode, --domain, --dds-config, timeouts).
  std::vector<std::string> common_args;
  std::vector<std::string> sim_args;    ///< to the simulator only (--out, --quiet)
  std::vector<std::string> agent_args;  ///< to every agent only (--loss, --delay)
  std::vector<std::string> drones;      ///< one agent process each
  std::string log_dir;                  ///< the agents' stdout and stderr: <log_dir>/<drone>.log
  std::vector<ProcessFault> faults;
  dds::DdsConfig dds;  ///< for watching the clock (faults)
};

/// The environment variable through which `Launch` gives its children its pid.
inline constexpr const char* kSupervisorEnv = "SWARMPC_SUPERVISOR_PID";

/// For a child of `Launch` (the simulator, an agent): asks the kernel to send this process
/// SIGTERM when its supervisor dies (PR_SET_PDEATHSIG), so that a `launch` killed with SIGKILL
/// leaves no simulator or agent flying on its DDS domain; exits at once (code 1) if the
/// supervisor is already gone. Does nothing for a process started by hand (no kSupervisorEnv).
void DieWithSupervisor();

/// Starts the processes, applies the faults, waits for the simulator and then for the agents
/// (terminating any that outlive it by 10 s). Returns the simulator's exit code (or 1 when it
/// died of a signal). Prints one line per process that ended abnormally. The children get
/// kSupervisorEnv and die with this process (`DieWithSupervisor`).
int Launch(const LaunchOptions& options);

}  // namespace swarmpc::distributed
