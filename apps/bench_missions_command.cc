// `swarmpc bench missions DIR...`: flies every scenario file of the given directories, each as
// `swarmpc run FILE` would, and tabulates per mission what was reached, how safely, how close to
// the straight-line lower bound, how long drones were stuck, and the controller's step times.
// A subcommand of `bench` (apps/bench_command.cc).
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli_common.h"
#include "scenario_loading.h"
#include "swarmpc/control/controller.h"
#include "swarmpc/scenario/builtin_scenarios.h"
#include "swarmpc/scenario/controller_factory.h"
#include "swarmpc/sim/mission_summary.h"
#include "swarmpc/sim/runner.h"

namespace swarmpc::cli {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct BenchMissionsArgs {
  std::vector<std::string> paths;
  std::string controller;
  std::optional<std::uint64_t> seed;
  std::optional<long long> threads;
  std::vector<std::string> sets;
  std::string json;
  bool quiet = false;
};

struct Mission {
  std::string file;  ///< the path (or built-in name) it was loaded from
  Scenario scenario;
};

/// The scenario files named by `arg`: a directory's *.yaml files sorted by name, a file, or a
/// built-in scenario name.
std::vector<std::string> MissionFiles(const std::string& arg) {
  std::error_code ec;
  if (fs::is_directory(arg, ec)) {
    std::vector<std::string> files;
    for (const fs::directory_entry& e : fs::directory_iterator(arg, ec)) {
      if (e.path().extension() == ".yaml" && e.is_regular_file(ec)) {
        files.push_back(e.path().string());
      }
    }
    if (ec) throw UsageError(arg + ": cannot list the directory: " + ec.message());
    if (files.empty()) throw UsageError(arg + ": no scenario files (*.yaml) in this directory");
    std::sort(files.begin(), files.end(), [](const std::string& a, const std::string& b) {
      return fs::path(a).filename() < fs::path(b).filename();
    });
    return files;
  }
  if (fs::exists(arg, ec) || BuiltinScenarioYaml(arg)) return {arg};
  throw UsageError(arg + ": no such file or directory");
}

/// Loads every mission before any flies: a broken file stops the command, naming the file.
std::vector<Mission> LoadMissions(const BenchMissionsArgs& args) {
  std::vector<std::string> sets = args.sets;
  if (args.threads) sets.push_back(ThreadsOverride(*args.threads));
  const std::vector<ScenarioOverride> overrides =
      CollectOverrides(sets, args.controller, args.seed);
  std::vector<Mission> missions;
  for (const std::string& arg : args.paths) {
    for (const std::string& file : MissionFiles(arg)) {
      Mission m{file, LoadScenario(file, overrides)};
      try {
        MakeController(m.scenario);
      } catch (const std::invalid_argument& e) {
        throw UsageError(m.scenario.source + ": controller: " + e.what());
      }
      missions.push_back(std::move(m));
    }
  }
  return missions;
}

/// One line on stderr, redrawn as the missions fly; silent unless stderr is a terminal.
class MissionProgress {
 public:
  explicit MissionProgress(bool enabled) : enabled_(enabled && isatty(fileno(stderr)) != 0) {}
  void Update(size_t index, size_t count, const std::string& name, double t, double total) {
    if (!enabled_) return;
    const int percent = total > 0 ? static_cast<int>(100.0 * t / total) : 0;
    if (index == last_index_ && percent == last_percent_) return;
    last_index_ = index;
    last_percent_ = percent;
    std::fprintf(stderr, "\r\033[Kbench missions: %zu/%zu %s: t = %.1f / %.1f s", index + 1, count,
                 name.c_str(), t, total);
    std::fflush(stderr);
  }
  void Done() {
    if (!enabled_) return;
    std::fprintf(stderr, "\r\033[K");
    std::fflush(stderr);
  }

 private:
  bool enabled_;
  size_t last_index_ = static_cast<size_t>(-1);
  int last_percent_ = -1;
};

constexpr const char* kNone = "\xe2\x80\x94";  // "—": not measured or not defined

std::string Fixed(const std::optional<double>& v, int digits) {
  if (!v) return kNone;
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, *v);
  return buf;
}

std::string Metres(const std::optional<double>& v) { return v ? Fixed(v, 3) + " m" : kNone; }

/// `text` right-aligned in `width` terminal columns (UTF-8 aware: "—" is one column).
std::string Right(const std::string& text, int width) {
  int columns = 0;
  for (unsigned char c : text) columns += (c & 0xC0) != 0x80;
  return std::string(static_cast<size_t>(std::max(0, width - columns)), ' ') + text;
}

struct Totals {
  int missions = 0, all_reached = 0, collision_free = 0, deadlock_free = 0;
  std::optional<double> worst_agent_clearance, worst_obstacle_clearance, worst_ratio;
  double worst_step_p99_ms = 0.0, wall_time_s = 0.0;
};

void TakeMin(std::optional<double>* worst, const std::optional<double>& v) {
  if (v && (!*worst || *v < **worst)) *worst = v;
}

Totals Total(const std::vector<MissionSummary>& rows, double wall_time_s) {
  Totals t;
  t.missions = static_cast<int>(rows.size());
  t.wall_time_s = wall_time_s;
  for (const MissionSummary& r : rows) {
    t.all_reached += r.all_reached;
    t.collision_free += r.agent_collisions + r.obstacle_collisions == 0;
    t.deadlock_free += r.deadlock_s == 0.0;
    TakeMin(&t.worst_agent_clearance, r.min_agent_clearance_m);
    TakeMin(&t.worst_obstacle_clearance, r.min_obstacle_clearance_m);
    if (r.makespan_ratio && (!t.worst_ratio || *r.makespan_ratio > *t.worst_ratio)) {
      t.worst_ratio = r.makespan_ratio;
    }
    t.worst_step_p99_ms = std::max(t.worst_step_p99_ms, r.step_ms.p99);
  }
  return t;
}

void PrintTable(const std::vector<MissionSummary>& rows, const Totals& t,
                const StallCriterion& stall) {
  size_t width = 7;
  for (const MissionSummary& r : rows) width = std::max(width, r.name.size());
  const int w = static_cast<int>(width);
  std::printf("\nswarmpc bench missions: %d mission%s\n", t.missions, t.missions == 1 ? "" : "s");
  std::printf("%-*s %6s %7s %11s %8s %6s %17s %23s %8s\n", w, "", "", "", "collisions", "makespan",
              "/ lb", "min clearance [m]", "step [ms]", "deadlock");
  std::printf("%-*s %6s %7s %5s %5s %8s %6s %8s %8s %7s %7s %7s %8s\n", w, "mission", "agents",
              "reached", "d-d", "d-o", "[s]", "", "drones", "obst.", "median", "p99", "max", "[s]");
  for (const MissionSummary& r : rows) {
    const std::string reached = std::to_string(r.reached) + "/" + std::to_string(r.agents);
    std::printf("%-*s %6d %7s %5d %5d %s %s %s %s %7.2f %7.2f %7.2f %8.1f\n", w, r.name.c_str(),
                r.agents, reached.c_str(), r.agent_collisions, r.obstacle_collisions,
                Right(Fixed(r.makespan_s, 2), 8).c_str(),
                Right(Fixed(r.makespan_ratio, 2), 6).c_str(),
                Right(Fixed(r.min_agent_clearance_m, 3), 8).c_str(),
                Right(Fixed(r.min_obstacle_clearance_m, 3), 8).c_str(), r.step_ms.p50,
                r.step_ms.p99, r.step_ms.max, r.deadlock_s);
  }
  std::printf(
      "total: %d missions, %d all reached, %d collision free, %d deadlock free; worst min "
      "clearance %s to drones, %s to obstacles; %.1f s wall\n",
      t.missions, t.all_reached, t.collision_free, t.deadlock_free,
      Metres(t.worst_agent_clearance).c_str(), Metres(t.worst_obstacle_clearance).c_str(),
      t.wall_time_s);
  std::printf(
      "/ lb: makespan over its lower bound, max over drones and axes of |goal - start| / "
      "controller.limits.velocity\n"
      "step: the controller's solve times, per drone per tick for the per-drone controllers\n"
      "deadlock: time during which some drone away from its goal moved slower than %.2f m/s "
      "for more than %.1f s\n",
      stall.speed, stall.min_duration);
}

json Optional(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }

json MissionJson(const Mission& mission, const MissionSummary& r) {
  return {{"name", r.name},
          {"file", mission.file},
          {"controller", r.controller},
          {"agents", r.agents},
          {"reached", r.reached},
          {"all_reached", r.all_reached},
          {"agent_collisions", r.agent_collisions},
          {"obstacle_collisions", r.obstacle_collisions},
          {"collisions", r.agent_collisions + r.obstacle_collisions},
          {"makespan_s", Optional(r.makespan_s)},
          {"lower_bound_s", r.lower_bound_s},
          {"makespan_ratio", Optional(r.makespan_ratio)},
          {"min_agent_clearance_m", Optional(r.min_agent_clearance_m)},
          {"min_obstacle_clearance_m", Optional(r.min_obstacle_clearance_m)},
          {"step_ms",
           {{"median", r.step_ms.p50},
            {"p95", r.step_ms.p95},
            {"p99", r.step_ms.p99},
            {"max", r.step_ms.max},
            {"mean", r.step_ms.mean},
            {"count", r.step_ms.count}}},
          {"deadlock_s", r.deadlock_s},
          {"deadlocked_agents", r.deadlocked_agents},
          {"solver_failures", r.solver_failures},
          {"sim_time_s", r.sim_time_s},
          {"wall_time_s", r.wall_time_s}};
}

std::string BenchJson(const BenchMissionsArgs& args, const std::vector<Mission>& missions,
                      const std::vector<MissionSummary>& rows, const Totals& t,
                      const StallCriterion& stall) {
  json j;
  j["options"] = {{"controller", args.controller.empty() ? json(nullptr) : json(args.controller)},
                  {"seed", args.seed ? json(*args.seed) : json(nullptr)},
                  {"threads", args.threads ? json(*args.threads) : json(nullptr)},
                  {"set", args.sets}};
  j["stall_criterion"] = {{"speed_mps", stall.speed}, {"min_duration_s", stall.min_duration}};
  json list = json::array();
  for (size_t i = 0; i < rows.size(); ++i) list.push_back(MissionJson(missions[i], rows[i]));
  j["missions"] = list;
  j["totals"] = {{"missions", t.missions},
                 {"all_reached", t.all_reached},
                 {"collision_free", t.collision_free},
                 {"deadlock_free", t.deadlock_free},
                 {"worst_min_agent_clearance_m", Optional(t.worst_agent_clearance)},
                 {"worst_min_obstacle_clearance_m", Optional(t.worst_obstacle_clearance)},
                 {"worst_makespan_ratio", Optional(t.worst_ratio)},
                 {"worst_step_p99_ms", t.worst_step_p99_ms},
                 {"wall_time_s", t.wall_time_s}};
  return j.dump(2) + "\n";
}

int RunBenchMissions(const BenchMissionsArgs& args) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  const std::vector<Mission> missions = LoadMissions(args);
  // Fail on an unusable output before the (long) flights, not after.
  if (!args.json.empty()) {
    std::ofstream probe(args.json, std::ios::app);
    if (!probe) throw UsageError("--json " + args.json + ": cannot write");
  }
  const StallCriterion stall;
  MissionProgress progress(!args.quiet);
  std::vector<MissionSummary> rows;
  for (size_t i = 0; i < missions.size(); ++i) {
    const Scenario& scenario = missions[i].scenario;
    RunOptions options;  // as `swarmpc run`: the trajectory is recorded (the deadlock needs it)
    options.progress = [&](double t, double total) {
      progress.Update(i, missions.size(), scenario.name, t, total);
    };
    RunResult result;
    try {
      result = RunScenario(scenario, options);
    } catch (const std::invalid_argument& e) {
      throw UsageError(scenario.source + ": controller: " + e.what());
    }
    rows.push_back(SummarizeMission(scenario, result, stall));
  }
  progress.Done();
  const Totals totals = Total(rows, std::chrono::duration<double>(Clock::now() - start).count());
  PrintTable(rows, totals, stall);
  if (!args.json.empty()) {
    std::ofstream out(args.json, std::ios::trunc);
    out << BenchJson(args, missions, rows, totals, stall);
    out.close();
    if (!out) throw UsageError("--json " + args.json + ": cannot write");
    std::printf("results: %s\n", args.json.c_str());
  }
  return kExitOk;
}

}  // namespace

/// Adds `missions` to the `bench` group; the returned runner runs it (call it only when parsed).
CommandRunner AddBenchMissionsCommand(CLI::App* bench) {
  auto args = std::make_shared<BenchMissionsArgs>();
  CLI::App* cmd = bench->add_subcommand(
      "missions",
      "Fly every scenario file (*.yaml) of the given directories as `swarmpc run` would and "
      "tabulate reached, collisions, makespan against its lower bound, clearances, step times "
      "and deadlock time");
  cmd->add_option("paths", args->paths,
                  "Directories of scenario files (flown sorted by name), scenario files or "
                  "built-in names")
      ->required();
  cmd->add_option("--controller", args->controller,
                  "Controller type for every mission, overrides controller.type");
  cmd->add_option("--seed", args->seed, "Random seed for every mission, overrides simulation.seed")
      ->check(kSeedText);
  cmd->add_option("--set", args->sets,
                  "Override a scenario key in every mission: key.path=value (repeatable)");
  cmd->add_option("--threads", args->threads,
                  "Worker threads of per-drone controllers (0: one per core), overrides "
                  "controller.threads; results do not depend on it");
  cmd->add_option("--json", args->json, "Write the results as JSON to FILE");
  cmd->add_flag("-q,--quiet", args->quiet, "No progress line on stderr");
  return [args]() -> int { return RunBenchMissions(*args); };
}

}  // namespace swarmpc::cli
