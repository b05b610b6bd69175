// swarmpc: the command-line tool. Exit codes: 0 run completed (whatever its outcome),
// 1 the run failed (it diverged: a state or command not finite) or an internal failure,
// 2 bad input (scenario, options).
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "cli_common.h"
#include "interrupt.h"
#include "output_dir.h"
#include "scenario_loading.h"
#include "swarmpc/common/log.h"
#include "swarmpc/common/text.h"
#include "swarmpc/control/controller.h"
#include "swarmpc/io/run_output.h"
#include "swarmpc/report/report.h"
#include "swarmpc/scenario/builtin_scenarios.h"
#include "swarmpc/scenario/controller_factory.h"
#include "swarmpc/scenario/scenario_parser.h"
#include "swarmpc/sim/runner.h"

namespace swarmpc::cli {

namespace {
struct Registration {
  int order;
  CommandSetup setup;
};
std::vector<Registration>& Registry() {
  static std::vector<Registration> registry;
  return registry;
}
}  // namespace

// Defined in report_command.cc: prints where the report files went.
void PrintReportSummary(const ReportFiles& files);

bool RegisterCommand(int order, CommandSetup setup) {
  Registry().push_back({order, std::move(setup)});
  return true;
}

}  // namespace swarmpc::cli

namespace {

using swarmpc::cli::CollectOverrides;
using swarmpc::cli::kExitBadInput;
using swarmpc::cli::kExitInternal;
using swarmpc::cli::kExitOk;
using swarmpc::cli::UsageError;

/// Progress on stderr: a redrawn bar on a terminal, a plain line every 10% otherwise.
class Progress {
 public:
  explicit Progress(bool enabled) : enabled_(enabled), tty_(isatty(fileno(stderr)) != 0) {}
  void Update(double t, double total) {
    if (!enabled_ || total <= 0) return;
    const int percent = static_cast<int>(std::floor(100.0 * t / total + 1e-9));
    if (tty_) {
      const int width = 40, filled = width * percent / 100;
      std::fprintf(stderr, "\r[%s%s] %3d%%  t = %.1f / %.1f s", std::string(filled, '#').c_str(),
                   std::string(width - filled, ' ').c_str(), percent, t, total);
      if (percent >= 100) std::fprintf(stderr, "\n");
    } else if (percent / 10 > last_decile_) {
      last_decile_ = percent / 10;
      std::fprintf(stderr, "progress %d%% (t = %.1f / %.1f s)\n", percent, t, total);
    }
    std::fflush(stderr);
  }
  /// Ends a bar cut short, so that what follows starts on its own line.
  void Finish() {
    if (enabled_ && tty_) std::fprintf(stderr, "\n");
  }

 private:
  bool enabled_, tty_;
  int last_decile_ = -1;
};

std::string FormatOptional(const std::optional<double>& v, const char* unit) {
  if (!v) return "n/a";
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(3);
  s << *v << unit;
  return s.str();
}

void PrintSummary(const swarmpc::RunMetrics& m, const std::string& out_dir) {
  auto row = [](const std::string& key, const std::string& value) {
    std::printf("  %-24s %s\n", key.c_str(), value.c_str());
  };
  char buf[128];
  std::printf("\nswarmpc run: %s (%s controller, %d agent%s, seed %llu)\n", m.scenario.c_str(),
              m.controller.c_str(), m.agents, m.agents == 1 ? "" : "s",
              static_cast<unsigned long long>(m.seed));
  std::snprintf(buf, sizeof buf, "%d / %d%s", m.reached, m.agents, m.all_reached ? " (all)" : "");
  row("reached goal", buf);
  row("makespan", FormatOptional(m.makespan_s, " s"));
  row("collisions", std::to_string(m.collisions));
  row("min agent clearance", FormatOptional(m.min_agent_clearance_m, " m"));
  row("min obstacle clearance", FormatOptional(m.min_obstacle_clearance_m, " m"));
  row("solver failures", std::to_string(m.solver_failures));
  std::snprintf(buf, sizeof buf, "%.2f median, %.2f p95, %.2f max (%ld solves)",
                m.solve_time_ms.p50, m.solve_time_ms.p95, m.solve_time_ms.max,
                m.solve_time_ms.count);
  row("solve time [ms]", buf);
  std::snprintf(buf, sizeof buf, "%.1f s simulated in %.2f s wall (real-time factor %.1f)",
                m.sim_time_s, m.wall_time_s, m.wall_time_s > 0 ? m.sim_time_s / m.wall_time_s : 0);
  row("time", buf);
  row("results", out_dir + "/{metrics.json,trajectory.csv,predictions.csv,run.json}");
}

}  // namespace

namespace swarmpc::cli {
void PrintRunSummary(const RunMetrics& metrics, const std::string& out_dir) {
  PrintSummary(metrics, out_dir);
}
}  // namespace swarmpc::cli

namespace {

int RunCommand(const std::string& scenario_arg, std::string out_dir, const std::string& controller,
               const std::optional<std::uint64_t>& seed, const std::vector<std::string>& sets,
               bool quiet, bool force) {
  const swarmpc::Scenario scenario =
      swarmpc::LoadScenario(scenario_arg, CollectOverrides(sets, controller, seed));
  // The default runs/NAME is the tool's own: a new run replaces it whole. A directory the user
  // names is replaced only with --force. Either way, before flying, not after.
  const bool default_dir = out_dir.empty();
  if (default_dir) out_dir = "runs/" + scenario.name;
  swarmpc::cli::StagedOutput output(out_dir, force || default_dir);
  Progress progress(!quiet);
  swarmpc::RunOptions options;
  options.progress = [&](double t, double total) { progress.Update(t, total); };
  swarmpc::cli::CatchInterrupts();  // Ctrl-C: finish the tick, write the flight so far
  options.stop_requested = [] { return swarmpc::cli::Interrupted(); };
  swarmpc::RunResult result;
  try {
    result = swarmpc::RunScenario(scenario, options);
  } catch (const std::invalid_argument& e) {  // controller could not be built from the input
    throw UsageError(scenario.source + ": controller: " + e.what());
  } catch (const swarmpc::RunDiverged& e) {  // nothing of the flight can be trusted: no results
    progress.Finish();
    std::fprintf(stderr, "error: %s: %s\n", scenario.source.c_str(), e.what());
    return kExitInternal;
  }
  swarmpc::WriteRunOutputs(output.staging(), scenario, result);
  // The report is built from the files just written, exactly as `swarmpc report` does.
  const swarmpc::ReportFiles report = swarmpc::RegenerateReport(output.staging());
  output.Commit();
  PrintSummary(result.metrics, out_dir);
  swarmpc::cli::PrintReportSummary(output.Relocated(report));
  if (result.metrics.interrupted) {
    progress.Finish();
    std::fprintf(stderr, "interrupted at t = %.1f s of %.1f s: the flight so far is in %s\n",
                 result.metrics.sim_time_s, scenario.duration, out_dir.c_str());
    return swarmpc::cli::kExitInterrupted;
  }
  return kExitOk;
}

int ScenariosCommand() {
  const auto all = swarmpc::BuiltinScenarios();
  const std::vector<std::string> available = swarmpc::AvailableControllerTypes();
  size_t width = 0;
  for (const auto& s : all) width = std::max(width, s.name.size());
  for (const auto& s : all) {
    // Say when a built-in needs a controller this build does not have yet.
    const std::string type = swarmpc::LoadScenario(s.name).controller.type;
    const bool runnable = std::find(available.begin(), available.end(), type) != available.end();
    const std::string note = runnable ? "" : " [needs controller " + type + "]";
    std::printf("%-*s  %s%s\n", static_cast<int>(width), s.name.c_str(), s.description.c_str(),
                note.c_str());
  }
  return kExitOk;
}

int ValidateCommand(const std::string& file, const std::vector<std::string>& sets) {
  const swarmpc::Scenario s = swarmpc::LoadScenario(file, CollectOverrides(sets, "", {}));
  std::printf("%s: ok (%s: %zu agents, %zu obstacles, controller %s, %.1f s)\n", s.source.c_str(),
              s.name.c_str(), s.agents.size(), s.world.obstacles.size(), s.controller.type.c_str(),
              s.duration);
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"swarmpc: safe navigation of drone swarms with model predictive control"};
  app.set_version_flag("--version", std::string("swarmpc ") + SWARMPC_VERSION);
  app.require_subcommand(1);
  // Options a subcommand does not know go to the top level: -v anywhere on the line.
  app.fallthrough();
  bool verbose = false;
  app.add_flag("-v,--verbose", verbose, "Log solver and controller details to stderr");

  std::string scenario_arg, out_dir, controller;
  std::optional<std::uint64_t> seed;
  std::optional<long long> threads;
  std::vector<std::string> sets;
  bool quiet = false;
  CLI::App* run = app.add_subcommand("run", "Fly a scenario in closed loop and write its results");
  run->add_option("scenario", scenario_arg, "Scenario file or built-in name (see `scenarios`)")
      ->required();
  run->add_option("--out", out_dir, "Output directory (default runs/<scenario name>)");
  run->add_option("--controller", controller, "Controller type, overrides controller.type");
  run->add_option("--seed", seed, "Random seed, overrides simulation.seed")
      ->check(swarmpc::cli::kSeedText);
  run->add_option("--set", sets, "Override a scenario key: key.path=value (repeatable)");
  run->add_option("--threads", threads,
                  "Worker threads of per-drone controllers (0: one per core), overrides "
                  "controller.threads; results do not depend on it");
  run->add_flag("-q,--quiet", quiet, "No progress output");
  std::optional<double> until_arrived;
  run->add_option("--until-arrived", until_arrived,
                  "Stop S seconds (default 1) after every drone has arrived and stayed, "
                  "overrides until_arrived")
      ->expected(0, 1)
      ->default_str("1");
  bool force = false;
  run->add_flag("--force", force,
                "Replace an --out directory that is not empty (whole: nothing of it is kept)");

  CLI::App* scenarios = app.add_subcommand("scenarios", "List the built-in scenarios");
  std::string validate_file;
  std::vector<std::string> validate_sets;
  CLI::App* validate = app.add_subcommand("validate", "Check a scenario file and exit");
  validate->add_option("file", validate_file, "Scenario file or built-in name")->required();
  validate->add_option("--set", validate_sets, "Override a scenario key: key.path=value");

  // Commands in their own files (apps/*_command.cc), in their registered order.
  auto registry = swarmpc::cli::Registry();
  std::stable_sort(registry.begin(), registry.end(),
                   [](const auto& a, const auto& b) { return a.order < b.order; });
  std::vector<swarmpc::cli::CommandRunner> runners;
  std::vector<CLI::App*> registered;
  for (const auto& r : registry) {
    const size_t before = app.get_subcommands({}).size();
    runners.push_back(r.setup(app));
    const auto subs = app.get_subcommands({});
    registered.push_back(subs.size() > before ? subs.back() : nullptr);
  }

  // An unknown command by name, with the nearest one, instead of "A subcommand is required".
  for (int a = 1; a < argc; ++a) {
    const std::string word = argv[a];
    if (word.empty() || word.front() == '-') continue;  // the top level's flags
    std::vector<std::string> names;
    for (const CLI::App* sub : app.get_subcommands({})) names.push_back(sub->get_name());
    if (std::find(names.begin(), names.end(), word) != names.end()) break;
    const std::string nearest = swarmpc::NearestName(word, names, 3);
    std::string hint, list;
    if (!nearest.empty()) hint.append("; did you mean '").append(nearest).append("'?");
    for (const std::string& n : names) list.append(list.empty() ? "" : ", ").append(n);
    std::fprintf(stderr, "error: unknown command '%s'%s (commands: %s; see swarmpc --help)\n",
                 word.c_str(), hint.c_str(), list.c_str());
    return kExitBadInput;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? kExitOk : kExitBadInput;
  }

  swarmpc::SetLogSink(
      [](swarmpc::LogLevel level, std::string_view message) {
        static const char* kNames[] = {"debug", "info", "warning", "error"};
        std::fprintf(stderr, "[%s] %.*s\n", kNames[static_cast<int>(level)],
                     static_cast<int>(message.size()), message.data());
      },
      verbose ? swarmpc::LogLevel::kDebug : swarmpc::LogLevel::kWarning);

  try {
    if (*run) {
      if (threads) sets.push_back(swarmpc::cli::ThreadsOverride(*threads));
      if (until_arrived) sets.push_back(swarmpc::cli::UntilArrivedOverride(*until_arrived));
      return RunCommand(scenario_arg, out_dir, controller, seed, sets, quiet, force);
    }
    if (*scenarios) return ScenariosCommand();
    if (*validate) return ValidateCommand(validate_file, validate_sets);
    for (size_t i = 0; i < runners.size(); ++i) {
      if (registered[i] != nullptr && *registered[i]) return runners[i]();
    }
  } catch (const swarmpc::ScenarioError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return kExitBadInput;
  } catch (const UsageError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return kExitBadInput;
  } catch (const swarmpc::RunDiverged& e) {  // a flight of the distributed mode
    std::fprintf(stderr, "error: %s\n", e.what());
    return kExitInternal;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "internal error: %s\n", e.what());
    return kExitInternal;
  }
  return kExitInternal;
}
