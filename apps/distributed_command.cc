// `swarmpc sim`, `swarmpc agent`, `swarmpc launch`: the distributed mode (docs/distributed.md).
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <climits>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "cli_common.h"
#include "scenario_loading.h"
#include "swarmpc/control/controller.h"
#include "swarmpc/dds/loopback_probe.h"
#include "swarmpc/distributed/launch.h"
#include "swarmpc/distributed/node.h"
#include "swarmpc/io/run_output.h"
#include "swarmpc/report/report.h"
#include "swarmpc/scenario/builtin_scenarios.h"
#include "swarmpc/scenario/controller_factory.h"

namespace swarmpc::cli {

void PrintReportSummary(const ReportFiles& files);

namespace {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;
using distributed::NodeOptions;
using distributed::TimeMode;

/// Options every distributed process takes (the scenario and its overrides, the clock, DDS).
struct CommonArgs {
  std::string scenario;
  std::string controller;
  std::optional<std::uint64_t> seed;
  std::vector<std::string> sets;
  std::string mode = "lockstep";
  std::optional<int> domain;
  std::string dds_config;  // "", "loopback", "env" or a file
  double peer_timeout = 2.0;
  double deadline = 0.0;
  double startup_timeout = 60.0;

  void Add(CLI::App* app, const std::string& default_dds) {
    dds_config = default_dds;
    app->add_option("scenario", scenario, "Scenario file or built-in name (see `scenarios`)")
        ->required();
    app->add_option("--controller", controller, "Controller type, overrides controller.type");
    app->add_option("--seed", seed, "Random seed, overrides simulation.seed")->check(kSeedText);
    app->add_option("--set", sets, "Override a scenario key: key.path=value (repeatable)");
    app->add_option("--mode", mode,
                    "lockstep (the simulator waits for every command: deterministic) or "
                    "realtime (wall-clock pace; late commands are missed deadlines)");
    app->add_option("--domain", domain, "DDS domain id 0..230 (default: $ROS_DOMAIN_ID or 0)");
    app->add_option(
        "--dds-config", dds_config,
        "loopback (this machine only), env ($CYCLONEDDS_URI) or a Cyclone DDS XML "
        "file (default: " +
            (default_dds.empty() ? std::string("env when set, else loopback") : default_dds) + ")");
    app->add_option("--peer-timeout", peer_timeout,
                    "Lock-step: seconds to wait for a drone's messages of one tick before it "
                    "counts as silent");
    app->add_option("--deadline", deadline,
                    "Real time: seconds after a tick's start by which its command must arrive "
                    "(0: one control period)");
    app->add_option("--startup-timeout", startup_timeout,
                    "Seconds the simulator waits for every agent before the first tick");
  }

  /// The arguments that hand these options on to a child process.
  std::vector<std::string> Forward() const {
    std::vector<std::string> a;
    if (!controller.empty()) a.insert(a.end(), {"--controller", controller});
    if (seed) a.insert(a.end(), {"--seed", std::to_string(*seed)});
    for (const std::string& s : sets) a.insert(a.end(), {"--set", s});
    a.insert(a.end(),
             {"--mode", mode, "--peer-timeout", std::to_string(peer_timeout), "--deadline",
              std::to_string(deadline), "--startup-timeout", std::to_string(startup_timeout)});
    if (domain) a.insert(a.end(), {"--domain", std::to_string(*domain)});
    if (!dds_config.empty()) a.insert(a.end(), {"--dds-config", dds_config});
    return a;
  }

  Scenario Load() const { return LoadScenario(scenario, CollectOverrides(sets, controller, seed)); }

  NodeOptions Node() const {
    NodeOptions o;
    if (mode == "lockstep") {
      o.mode = TimeMode::kLockStep;
    } else if (mode == "realtime") {
      o.mode = TimeMode::kRealTime;
    } else {
      throw UsageError("--mode: '" + mode + "' is not lockstep or realtime");
    }
    int d = 0;
    if (domain) {
      d = *domain;
    } else if (const char* env = std::getenv("ROS_DOMAIN_ID"); env != nullptr && *env != '\0') {
      char* end = nullptr;
      const long v = std::strtol(env, &end, 10);
      if (*end != '\0' || v < 0 || v > 230) {
        throw UsageError(std::string("$ROS_DOMAIN_ID: '") + env + "' is not a domain id 0..230");
      }
      d = static_cast<int>(v);
    }
    if (d < 0 || d > 230) throw UsageError("--domain: " + std::to_string(d) + " is not in 0..230");
    o.dds.domain = d;
    if (dds_config == "loopback") {
      o.dds.xml = dds::DdsConfig::LoopbackXml();
    } else if (dds_config == "env" || dds_config.empty()) {
      o.dds.xml.clear();
    } else {
      std::error_code ec;
      if (!fs::is_regular_file(dds_config, ec)) {
        throw UsageError("--dds-config: " + dds_config + ": no such file (or loopback, env)");
      }
      o.dds.xml = "file://" + fs::absolute(dds_config).string();
    }
    auto positive = [](double v, const char* name) {
      if (!(v > 0) || v > 3600) throw UsageError(std::string(name) + " must be in (0, 3600] s");
    };
    positive(peer_timeout, "--peer-timeout");
    positive(startup_timeout, "--startup-timeout");
    if (!(deadline >= 0) || deadline > 3600) throw UsageError("--deadline must be in [0, 3600] s");
    o.peer_timeout_s = peer_timeout;
    o.deadline_s = deadline;
    o.startup_timeout_s = startup_timeout;
    return o;
  }
};

json StatsJson(const distributed::DistributedStats& s) {
  auto stats = [](const SampleStats& x) {
    return json{
        {"mean", x.mean}, {"p50", x.p50}, {"p95", x.p95}, {"max", x.max}, {"count", x.count}};
  };
  json j;
  j["mode"] = distributed::TimeModeName(s.mode);
  j["domain"] = s.domain;
  j["wall_time_s"] = s.wall_time_s;
  j["messages"] = {{"sim_sent", s.messages_sent},
                   {"sim_received", s.messages_received},
                   {"agents_sent", s.agent_messages_sent},
                   {"agents_received", s.agent_messages_received},
                   {"rejected", s.rejected_messages}};
  const long sent = s.messages_sent + s.agent_messages_sent;
  j["messages_per_s"] = s.wall_time_s > 0 ? static_cast<double>(sent) / s.wall_time_s : 0.0;
  j["latency_ms"] = stats(s.latency_ms);
  j["agent_compute_ms"] = stats(s.agent_compute_ms);
  j["commands"] = s.commands;
  j["deadline_s"] = s.deadline_s;
  j["missed_deadlines"] = s.missed_deadlines;
  json missed = json::object();
  for (const auto& [agent, count] : s.missed_by_agent) missed[agent] = count;
  j["missed_by_agent"] = missed;
  j["failsafe_ticks"] = s.failsafe_ticks;
  json silent = json::array();
  for (const distributed::SilentEvent& e : s.silent) {
    json ev{{"agent", e.agent}, {"since", e.since}};
    ev["rejoined"] = e.rejoined >= 0 ? json(e.rejoined) : json(nullptr);
    silent.push_back(ev);
  }
  j["silent_agents"] = silent;
  return j;
}

void PrintDistributed(const distributed::DistributedStats& s) {
  const long sent = s.messages_sent + s.agent_messages_sent;
  std::printf("  %-24s %s, DDS domain %d\n", "distributed", distributed::TimeModeName(s.mode),
              s.domain);
  std::printf("  %-24s %ld sent (%.0f msg/s), %ld rejected\n", "messages", sent,
              s.wall_time_s > 0 ? static_cast<double>(sent) / s.wall_time_s : 0.0,
              s.rejected_messages);
  std::printf("  %-24s %.2f median, %.2f p95, %.2f max (state published -> command received)\n",
              "latency [ms]", s.latency_ms.p50, s.latency_ms.p95, s.latency_ms.max);
  std::printf("  %-24s %ld missed deadlines, %ld failsafe drone-ticks, %zu silent agent%s\n",
              "health", s.missed_deadlines, s.failsafe_ticks, s.silent.size(),
              s.silent.size() == 1 ? "" : "s");
  if (s.mode == TimeMode::kRealTime && s.missed_deadlines > 0) {
    // Which missed, and the figures that say why: the commands' round trip against the
    // deadline, and how long the agents themselves took.
    std::string list;
    for (const auto& [agent, count] : s.missed_by_agent) {
      list += (list.empty() ? "" : ", ") + agent + " " + std::to_string(count);
    }
    std::printf("  %-24s %s\n", "missed by agent", list.c_str());
    std::printf(
        "  %-24s deadline %.1f ms; round trip p95 %.2f ms, max %.2f ms; agents' own "
        "compute p95 %.2f ms, max %.2f ms\n",
        "why", 1e3 * s.deadline_s, s.latency_ms.p95, s.latency_ms.max, s.agent_compute_ms.p95,
        s.agent_compute_ms.max);
  }
  for (const distributed::SilentEvent& e : s.silent) {
    if (e.rejoined >= 0) {
      std::printf("  %-24s %s silent from t = %.2f s, rejoined at t = %.2f s\n", "",
                  e.agent.c_str(), e.since, e.rejoined);
    } else {
      std::printf("  %-24s %s silent from t = %.2f s\n", "", e.agent.c_str(), e.since);
    }
  }
}

void MakeDirectory(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    throw UsageError("--out " + dir + ": cannot create directory" +
                     (ec ? ": " + ec.message() : ""));
  }
}

int SimCommand(const CommonArgs& common, std::string out_dir, bool quiet) {
  distributed::DieWithSupervisor();  // started by `launch`: end with it
  const Scenario scenario = common.Load();
  const NodeOptions node = common.Node();
  try {
    (void)MakeDroneController(scenario, 0);  // the agents will need it: fail here, clearly
  } catch (const std::invalid_argument& e) {
    throw UsageError(scenario.source + ": controller: " + e.what());
  }
  if (out_dir.empty()) out_dir = "runs/" + scenario.name + "-distributed";
  MakeDirectory(out_dir);
  RunOptions run;
  if (!quiet) {
    run.progress = [last = -1](double t, double total) mutable {
      const int decile = static_cast<int>(10.0 * t / total + 1e-9);
      if (decile > last) {
        last = decile;
        std::fprintf(stderr, "progress %d%% (t = %.1f / %.1f s)\n", 10 * decile, t, total);
      }
    };
  }
  if (!quiet) {
    std::fprintf(stderr, "swarmpc sim: %s, %zu drones, %s, DDS domain %d: waiting for agents\n",
                 scenario.name.c_str(), scenario.agents.size(),
                 distributed::TimeModeName(node.mode), node.dds.domain);
  }
  distributed::SimResult r;
  try {
    r = distributed::RunSim(scenario, node, run);
  } catch (const dds::DdsError& e) {
    std::fprintf(stderr, "error: DDS: %s\n", e.what());
    return kExitInternal;
  } catch (const std::runtime_error& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return kExitInternal;
  }
  WriteRunOutputs(out_dir, scenario, r.run);
  {
    std::ofstream f(fs::path(out_dir) / "distributed.json");
    f << StatsJson(r.stats).dump(2) << "\n";
  }
  PrintRunSummary(r.run.metrics, out_dir);
  PrintDistributed(r.stats);
  std::printf("  %-24s %s/distributed.json\n", "distributed results", out_dir.c_str());
  PrintReportSummary(RegenerateReport(out_dir));
  return kExitOk;
}

int AgentMain(const CommonArgs& common, const std::string& name,
              const distributed::LinkFaults& faults) {
  distributed::DieWithSupervisor();  // started by `launch`: end with it
  const Scenario scenario = common.Load();
  NodeOptions node = common.Node();
  node.faults = faults;
  distributed::AgentResult r;
  try {
    r = distributed::RunAgent(scenario, name, node);
  } catch (const std::invalid_argument& e) {
    throw UsageError(scenario.source + ": " + e.what());
  } catch (const dds::DdsError& e) {
    std::fprintf(stderr, "error: DDS: %s\n", e.what());
    return kExitInternal;
  }
  std::printf(
      "swarmpc agent %s: %ld ticks, %ld fallbacks, %ld messages sent, %ld received, %ld rejected, "
      "%ld dropped by injected faults%s\n",
      name.c_str(), r.ticks, r.fallbacks, r.messages_sent, r.messages_received, r.rejected,
      r.dropped_by_faults, r.sim_finished ? "" : " (the simulator went silent)");
  return r.sim_finished ? kExitOk : 3;
}

std::string SelfExecutable() {
  char buf[PATH_MAX];
  const ssize_t len = readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (len <= 0) throw std::runtime_error("launch: cannot find the swarmpc executable");
  buf[len] = '\0';
  return buf;
}

const bool kSimRegistered = RegisterCommand(60, [](CLI::App& app) -> CommandRunner {
  auto common = std::make_shared<CommonArgs>();
  auto out = std::make_shared<std::string>();
  auto quiet = std::make_shared<bool>(false);
  CLI::App* sim = app.add_subcommand(
      "sim", "Run only the world of a scenario; each drone's controller is a `swarmpc agent`");
  common->Add(sim, "");
  sim->add_option("--out", *out, "Output directory (default runs/<scenario>-distributed)");
  sim->add_flag("-q,--quiet", *quiet, "No progress output");
  return [=]() { return SimCommand(*common, *out, *quiet); };
});

const bool kAgentRegistered = RegisterCommand(61, [](CLI::App& app) -> CommandRunner {
  auto common = std::make_shared<CommonArgs>();
  auto name = std::make_shared<std::string>();
  auto faults = std::make_shared<distributed::LinkFaults>();
  CLI::App* agent = app.add_subcommand("agent", "Fly one drone's controller against `swarmpc sim`");
  common->Add(agent, "");
  agent->add_option("--name", *name, "The drone this agent flies")->required();
  agent->add_option("--loss", faults->loss,
                    "Injected loss probability of every message from other agents, 0..1");
  agent->add_option("--delay", faults->delay_s,
                    "Injected delay of every message from other agents [s]");
  agent->add_option("--fault-seed", faults->seed, "Seed of the injected losses");
  return [=]() { return AgentMain(*common, *name, *faults); };
});

const bool kLaunchRegistered = RegisterCommand(62, [](CLI::App& app) -> CommandRunner {
  auto launch_common = std::make_shared<CommonArgs>();
  auto launch_out = std::make_shared<std::string>();
  auto launch_quiet = std::make_shared<bool>(false);
  auto launch_faults = std::make_shared<distributed::LinkFaults>();
  auto kills = std::make_shared<std::vector<std::string>>();
  auto restarts = std::make_shared<std::vector<std::string>>();
  CLI::App* launch = app.add_subcommand(
      "launch", "Run the simulator and one agent process per drone on this machine");
  launch_common->Add(launch, "loopback");
  launch->add_option("--out", *launch_out,
                     "Output directory (default runs/<scenario>-distributed)");
  launch->add_flag("-q,--quiet", *launch_quiet, "No progress output");
  launch->add_option("--loss", launch_faults->loss, "Injected loss probability at every agent");
  launch->add_option("--delay", launch_faults->delay_s, "Injected delay at every agent [s]");
  launch->add_option("--fault-seed", launch_faults->seed, "Seed of the injected losses");
  launch->add_option("--kill", *kills, "Kill agent NAME at simulated time T: NAME@T (repeatable)");
  launch->add_option("--restart", *restarts,
                     "Restart agent NAME at simulated time T: NAME@T (repeatable)");
  return [=]() -> int {
    const Scenario scenario = launch_common->Load();
    const NodeOptions node = launch_common->Node();  // validates the options before starting
    try {
      (void)MakeDroneController(scenario, 0);
    } catch (const std::invalid_argument& e) {
      throw UsageError(scenario.source + ": controller: " + e.what());
    }
    if (!(launch_faults->loss >= 0 && launch_faults->loss <= 1)) {
      throw UsageError("--loss must be in [0, 1]");
    }
    if (!(launch_faults->delay_s >= 0 && launch_faults->delay_s <= 60)) {
      throw UsageError("--delay must be in [0, 60] s");
    }
    distributed::LaunchOptions lo;
    lo.executable = SelfExecutable();
    lo.scenario = launch_common->scenario;
    lo.common_args = launch_common->Forward();
    if (!launch_common->domain)
      lo.common_args.insert(lo.common_args.end(), {"--domain", std::to_string(node.dds.domain)});
    const std::string out =
        launch_out->empty() ? "runs/" + scenario.name + "-distributed" : *launch_out;
    MakeDirectory(out);
    lo.sim_args = {"--out", out};
    if (*launch_quiet) lo.sim_args.push_back("--quiet");
    lo.agent_args = {"--loss",       std::to_string(launch_faults->loss),
                     "--delay",      std::to_string(launch_faults->delay_s),
                     "--fault-seed", std::to_string(launch_faults->seed)};
    for (const AgentSpec& a : scenario.agents) lo.drones.push_back(a.name);
    lo.log_dir = (fs::path(out) / "agents").string();
    MakeDirectory(lo.log_dir);
    for (const std::string& d : lo.drones) fs::remove(fs::path(lo.log_dir) / (d + ".log"));
    auto add_faults = [&](const std::vector<std::string>& list,
                          distributed::ProcessFault::Kind kind, const char* option) {
      for (const std::string& text : list) {
        distributed::ProcessFault f;
        if (!distributed::ParseProcessFault(text, kind, &f)) {
          throw UsageError(std::string(option) + ": '" + text + "' is not NAME@T");
        }
        if (std::find(lo.drones.begin(), lo.drones.end(), f.agent) == lo.drones.end()) {
          throw UsageError(std::string(option) + ": no drone '" + f.agent + "'");
        }
        lo.faults.push_back(f);
      }
    };
    add_faults(*kills, distributed::ProcessFault::Kind::kKill, "--kill");
    add_faults(*restarts, distributed::ProcessFault::Kind::kRestart, "--restart");
    lo.dds = node.dds;
    if (!*launch_quiet) {
      std::fprintf(stderr,
                   "swarmpc launch: %s: 1 simulator + %zu agents (%s, DDS domain %d), logs in %s\n",
                   scenario.name.c_str(), lo.drones.size(), distributed::TimeModeName(node.mode),
                   node.dds.domain, lo.log_dir.c_str());
    }
    return distributed::Launch(lo);
  };
});

}  // namespace

/// `swarmpc bench dds`: the DDS layer's own round trip on this machine (dds/loopback_probe.h),
/// for plans of the horizon's size against empty ones in the same run.
CommandRunner AddBenchDdsCommand(CLI::App* bench) {
  auto messages = std::make_shared<int>(2000);
  auto points = std::make_shared<int>(21);
  auto domain = std::make_shared<int>(0);
  auto runs = std::make_shared<int>(3);
  CLI::App* dds_cmd = bench->add_subcommand(
      "dds", "Time the DDS layer: a ping-pong of plan messages between two participants");
  dds_cmd->add_option("--messages", *messages, "Round trips per run")->capture_default_str();
  dds_cmd->add_option("--points", *points, "Points per plan (horizon + 1)")->capture_default_str();
  dds_cmd->add_option("--runs", *runs, "Runs of each case (medians are printed)")
      ->capture_default_str();
  dds_cmd->add_option("--domain", *domain, "DDS domain id 0..230")->capture_default_str();
  return [=]() -> int {
    if (*messages < 10 || *messages > 1000000)
      throw UsageError("--messages must be in 10..1000000");
    if (*points < 0 || *points > 10000) throw UsageError("--points must be in 0..10000");
    if (*runs < 1 || *runs > 100) throw UsageError("--runs must be in 1..100");
    if (*domain < 0 || *domain > 230) throw UsageError("--domain must be in 0..230");
    auto median = [](std::vector<double> v) {
      std::sort(v.begin(), v.end());
      return v[v.size() / 2];
    };
    struct Case {
      const char* name;
      int points;
      std::vector<double> rate, p50, p95;
    };
    std::vector<Case> cases = {{"empty plan", 0, {}, {}, {}}, {"plan", *points, {}, {}, {}}};
    for (int r = 0; r < *runs; ++r) {
      for (Case& c : cases) {  // interleaved: the machine's load hits both alike
        const dds::LoopbackProbeResult p = dds::ProbeLoopback(*domain, *messages, c.points);
        c.rate.push_back(p.messages_per_s);
        c.p50.push_back(p.latency_median_us);
        c.p95.push_back(p.latency_p95_us);
      }
    }
    std::printf(
        "swarmpc bench dds: %d round trips x %d runs, domain %d (in-process participants)\n",
        *messages, *runs, *domain);
    std::printf("  %-16s %8s %14s %14s\n", "case", "points", "msg/s", "latency us p50/p95");
    for (const Case& c : cases) {
      std::printf("  %-16s %8d %14.0f %8.1f / %.1f\n", c.name, c.points, median(c.rate),
                  median(c.p50), median(c.p95));
    }
    std::printf("  plan / empty latency ratio (p50): %.2f\n",
                median(cases[1].p50) / median(cases[0].p50));
    return kExitOk;
  };
}

}  // namespace swarmpc::cli
