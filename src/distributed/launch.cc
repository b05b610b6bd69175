#include "swarmpc/distributed/launch.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "node_common.h"
#include "swarmpc/common/log.h"

extern char** environ;

namespace swarmpc::distributed {
namespace {

using WallClock = std::chrono::steady_clock;

volatile sig_atomic_t g_interrupted = 0;
void OnSignal(int) { g_interrupted = 1; }

/// Starts `argv` with stdout and stderr to `log` (empty: inherited). Returns its pid; throws
/// std::runtime_error when it cannot be started.
pid_t Spawn(const std::vector<std::string>& argv, const std::string& log) {
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (!log.empty()) {
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(),
                                     O_WRONLY | O_CREAT | O_APPEND, 0644);
    posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  }
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0].c_str(), &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    throw std::runtime_error("launch: cannot start " + argv[0] + ": " + std::strerror(rc));
  }
  return pid;
}

std::string Describe(int status) {
  if (WIFEXITED(status)) return "exit code " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return std::string("signal ") + strsignal(WTERMSIG(status));
  return "status " + std::to_string(status);
}

}  // namespace

bool ParseProcessFault(const std::string& text, ProcessFault::Kind kind, ProcessFault* fault) {
  const size_t at = text.rfind('@');
  if (at == std::string::npos || at == 0) return false;
  double t = 0;
  if (!ParseNumber(text.substr(at + 1), &t) || t < 0) return false;
  fault->kind = kind;
  fault->agent = text.substr(0, at);
  fault->time = t;
  return true;
}

void DieWithSupervisor() {
  const char* text = std::getenv(kSupervisorEnv);
  if (text == nullptr) return;
  const long supervisor = std::strtol(text, nullptr, 10);
  if (prctl(PR_SET_PDEATHSIG, SIGTERM) != 0) {
    Log(LogLevel::kWarning,
        std::string("launch child: PR_SET_PDEATHSIG failed: ") + strerror(errno));
  }
  // The supervisor may have died before the request: then this process is already orphaned.
  if (static_cast<long>(getppid()) != supervisor) {
    std::fprintf(stderr, "error: the launch that started this process (pid %ld) is gone\n",
                 supervisor);
    std::_Exit(1);
  }
}

int Launch(const LaunchOptions& options) {
  // Every child inherits it (posix_spawn passes environ) and dies with this process.
  setenv(kSupervisorEnv, std::to_string(getpid()).c_str(), 1);
  struct Child {
    std::string name;  // "sim" or a drone
    pid_t pid = -1;
    bool running = false;
    bool killed_by_us = false;
    int status = 0;
  };
  auto agent_argv = [&](const std::string& drone) {
    std::vector<std::string> a = {options.executable, "agent", options.scenario, "--name", drone};
    a.insert(a.end(), options.common_args.begin(), options.common_args.end());
    a.insert(a.end(), options.agent_args.begin(), options.agent_args.end());
    return a;
  };
  auto log_of = [&](const std::string& drone) {
    return options.log_dir.empty() ? std::string() : options.log_dir + "/" + drone + ".log";
  };

  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  std::vector<Child> children;
  for (const std::string& d : options.drones) {
    Child c;
    c.name = d;
    c.pid = Spawn(agent_argv(d), log_of(d));
    c.running = true;
    children.push_back(c);
  }
  {
    std::vector<std::string> a = {options.executable, "sim", options.scenario};
    a.insert(a.end(), options.common_args.begin(), options.common_args.end());
    a.insert(a.end(), options.sim_args.begin(), options.sim_args.end());
    Child c;
    c.name = "sim";
    c.pid = Spawn(a, "");
    c.running = true;
    children.push_back(c);
  }
  const size_t sim = children.size() - 1;

  // Faults need the simulated time: watch the clock.
  std::unique_ptr<dds::Participant> participant;
  std::unique_ptr<dds::Reader<dds::ClockMsg>> clock;
  if (!options.faults.empty()) {
    participant = std::make_unique<dds::Participant>(options.dds);
    clock = std::make_unique<dds::Reader<dds::ClockMsg>>(*participant, kClockTopic);
  }
  std::vector<char> applied(options.faults.size(), 0);
  double sim_time = -1.0;
  std::vector<dds::ClockMsg> ticks;
  WallClock::time_point sim_ended{};
  bool terminating = false;
  for (;;) {
    for (Child& c : children) {
      if (!c.running) continue;
      int status = 0;
      if (waitpid(c.pid, &status, WNOHANG) == c.pid) {
        c.running = false;
        c.status = status;
        const bool clean = WIFEXITED(status) && WEXITSTATUS(status) == 0;
        if (!clean && !c.killed_by_us) {
          std::fprintf(stderr, "launch: %s%s ended with %s%s\n", c.name == "sim" ? "" : "agent ",
                       c.name.c_str(), Describe(status).c_str(),
                       c.name == "sim" || options.log_dir.empty()
                           ? ""
                           : (" (log: " + log_of(c.name) + ")").c_str());
        }
        if (&c == &children[sim]) sim_ended = WallClock::now();
      }
    }
    if (clock) {
      ticks.clear();
      clock->Take(&ticks);
      for (const dds::ClockMsg& t : ticks) sim_time = std::max(sim_time, t.clock.Seconds());
    }
    for (size_t k = 0; k < options.faults.size(); ++k) {
      const ProcessFault& f = options.faults[k];
      if (applied[k] || sim_time < f.time || !children[sim].running) continue;
      applied[k] = 1;
      for (Child& c : children) {
        if (c.name != f.agent) continue;
        if (f.kind == ProcessFault::Kind::kKill && c.running) {
          c.killed_by_us = true;
          kill(c.pid, SIGKILL);
          std::fprintf(stderr, "launch: killed agent %s at t = %.2f s\n", c.name.c_str(), sim_time);
        } else if (f.kind == ProcessFault::Kind::kRestart && !c.running) {
          c.pid = Spawn(agent_argv(c.name), log_of(c.name));
          c.running = true;
          c.killed_by_us = false;
          std::fprintf(stderr, "launch: restarted agent %s at t = %.2f s\n", c.name.c_str(),
                       sim_time);
        }
      }
    }
    const bool sim_running = children[sim].running;
    bool any = false;
    for (const Child& c : children) any = any || c.running;
    if (!any) break;
    if (g_interrupted && !terminating) {
      terminating = true;
      for (Child& c : children) {
        if (c.running) kill(c.pid, SIGTERM);
      }
    }
    // The agents leave when the simulator says it is done; any left 10 s later are stopped.
    if (!sim_running && !terminating && WallClock::now() - sim_ended > std::chrono::seconds(10)) {
      terminating = true;
      for (Child& c : children) {
        if (!c.running) continue;
        std::fprintf(stderr,
                     "launch: agent %s still running 10 s after the simulator; stopping it\n",
                     c.name.c_str());
        c.killed_by_us = true;
        kill(c.pid, SIGKILL);
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(clock ? 5 : 20));
  }
  const int status = children[sim].status;
  if (g_interrupted) return 130;
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  return 1;
}

}  // namespace swarmpc::distributed
