// `swarmpc montecarlo`: a scenario flown under many seeds in parallel (sim/monte_carlo.h); the
// collision probability with its Wilson interval, makespan, clearance and solve-time spread,
// per risk type of the collision constraints when `--risk` lists several (same seeds: paired).
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli_common.h"
#include "interrupt.h"
#include "output_dir.h"
#include "scenario_loading.h"
#include "swarmpc/control/controller.h"
#include "swarmpc/risk/risk_measures.h"
#include "swarmpc/scenario/builtin_scenarios.h"
#include "swarmpc/scenario/controller_factory.h"
#include "swarmpc/sim/monte_carlo.h"

namespace swarmpc::cli {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

struct MonteCarloArgs {
  std::string scenario;
  long long trials = 0;
  std::string out_dir;
  std::string controller;
  std::optional<std::uint64_t> seed;
  std::vector<std::string> sets;
  long long threads = 0;
  std::vector<std::string> risk;
  bool quiet = false;
  bool force = false;
};

/// One study of the command: the scenario with one risk type, and where its files go.
struct Study {
  std::string risk;  ///< the --risk item, or the scenario's own type without --risk
  Scenario scenario;
  fs::path directory;
  MonteCarloResult result;
};

/// Trials done on stderr, as `run` shows simulated time: a redrawn bar on a terminal, a plain
/// line every 10 % otherwise.
class TrialProgress {
 public:
  TrialProgress(bool enabled, int total)
      : enabled_(enabled), tty_(isatty(fileno(stderr)) != 0), total_(total) {}
  /// `done` trials of this study finished, `offset` before it (earlier risk types).
  void Update(int offset, int done, const std::string& label) {
    if (!enabled_ || total_ <= 0) return;
    const int count = offset + done;
    const int percent = 100 * count / total_;
    if (tty_) {
      const int width = 40, filled = width * percent / 100;
      std::fprintf(stderr, "\r[%s%s] %3d%%  %d / %d trials%s", std::string(filled, '#').c_str(),
                   std::string(width - filled, ' ').c_str(), percent, count, total_, label.c_str());
      if (count >= total_) std::fprintf(stderr, "\n");
    } else if (percent / 10 > last_decile_) {
      last_decile_ = percent / 10;
      std::fprintf(stderr, "progress %d%% (%d / %d trials%s)\n", percent, count, total_,
                   label.c_str());
    }
    std::fflush(stderr);
  }

 private:
  bool enabled_, tty_;
  int total_;
  int last_decile_ = -1;
};

json NumberOrNull(bool present, double value) { return present ? json(value) : json(nullptr); }

json SummaryJson(const Study& study, const std::string& scenario_arg) {
  const MonteCarloSummary& s = study.result.summary;
  const Scenario& sc = study.scenario;
  json j;
  j["format"] = "swarmpc-montecarlo";
  j["version"] = 1;
  j["scenario"] = sc.name;
  j["source"] = sc.source;
  j["scenario_arg"] = scenario_arg;
  j["controller"] = sc.controller.type;
  j["risk"] = study.risk;
  j["agents"] = sc.agents.size();
  j["duration_s"] = sc.duration;
  j["trials"] = s.trials;
  j["completed_trials"] = s.completed_trials;
  j["failed_trials"] = s.failed_trials;
  j["interrupted"] = study.result.interrupted;  // stopped by SIGINT / SIGTERM: trials missing
  j["interrupted_trials"] = s.interrupted_trials;
  j["collision_trials"] = s.collision_trials;
  j["collisions"] = s.collisions;
  // No completed trial, no estimate: never a probability of 0 from trials that all failed.
  const bool estimated = s.completed_trials > 0;
  j["collision_probability"] = NumberOrNull(estimated, s.collision_probability);
  j["ci95_low"] = NumberOrNull(estimated, s.ci95_low);
  j["ci95_high"] = NumberOrNull(estimated, s.ci95_high);
  j["ci_method"] = "wilson";
  j["all_reached_trials"] = s.all_reached_trials;
  const bool has_makespan = s.makespan_s.count > 0;
  j["makespan_s"] = {{"mean", NumberOrNull(has_makespan, s.makespan_s.mean)},
                     {"std", NumberOrNull(has_makespan, s.makespan_s.std)},
                     {"p50", NumberOrNull(has_makespan, s.makespan_s.p50)},
                     {"p95", NumberOrNull(has_makespan, s.makespan_s.p95)},
                     {"max", NumberOrNull(has_makespan, s.makespan_s.max)},
                     {"count", s.makespan_s.count}};
  const bool has_clearance = s.min_clearance_m.count > 0;
  j["min_clearance_m"] = {{"min", NumberOrNull(has_clearance, s.min_clearance_m.min)},
                          {"p5", NumberOrNull(has_clearance, s.min_clearance_m.p5)},
                          {"p50", NumberOrNull(has_clearance, s.min_clearance_m.p50)},
                          {"mean", NumberOrNull(has_clearance, s.min_clearance_m.mean)},
                          {"count", s.min_clearance_m.count}};
  const bool has_solves = s.solves > 0;
  j["solve_time_ms"] = {{"p50", NumberOrNull(has_solves, s.solve_time_p50_ms.p50)},
                        {"p95", NumberOrNull(has_solves, s.solve_time_p95_ms.p50)},
                        {"max", NumberOrNull(has_solves, s.solve_time_max_ms)},
                        {"trial_p50_max", NumberOrNull(has_solves, s.solve_time_p50_ms.max)},
                        {"trial_p95_max", NumberOrNull(has_solves, s.solve_time_p95_ms.max)},
                        {"solves", s.solves}};
  j["solver_failures"] = s.solver_failures;
  j["base_seed"] = sc.simulation.seed;
  json seeds = json::array(), collision_seeds = json::array(), errors = json::array();
  for (const TrialOutcome& t : study.result.trials) {
    seeds.push_back(t.seed);
    if (!t.failed && t.metrics.collisions > 0) collision_seeds.push_back(t.seed);
    if (t.failed) errors.push_back({{"trial", t.trial}, {"seed", t.seed}, {"error", t.error}});
  }
  j["seeds"] = seeds;
  j["collision_seeds"] = collision_seeds;
  j["errors"] = errors;
  j["threads"] = study.result.threads;
  j["wall_time_s"] = study.result.wall_time_s;
  return j;
}

std::string CsvNumber(double v) {
  std::ostringstream s;
  s.precision(9);
  s << v;
  return s.str();
}

std::string CsvOptional(const std::optional<double>& v) { return v ? CsvNumber(*v) : ""; }

std::string CsvText(const std::string& text) {
  if (text.empty()) return "";
  std::string quoted = "\"";
  for (char c : text) {
    if (c == '"')
      quoted += "\"\"";
    else if (c == '\n' || c == '\r')
      quoted += ' ';
    else
      quoted += c;
  }
  return quoted + "\"";
}

void WriteFile(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::trunc);
  out << text;
  out.close();
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

void WriteTrialsCsv(const fs::path& path, const MonteCarloResult& result) {
  std::ostringstream out;
  out << "trial,seed,collisions,all_reached,makespan_s,min_agent_clearance_m,"
         "min_obstacle_clearance_m,solver_failures,solve_ms_p50,solve_ms_p95,sim_time_s,"
         "wall_time_s,error\n";
  for (const TrialOutcome& t : result.trials) {
    const RunMetrics& m = t.metrics;
    out << t.trial << ',' << t.seed << ',';
    if (t.failed) {
      out << ",,,,,,,,,," << CsvText(t.error) << '\n';
      continue;
    }
    const bool solved = m.solve_time_ms.count > 0;
    out << m.collisions << ',' << (m.all_reached ? 1 : 0) << ',' << CsvOptional(m.makespan_s) << ','
        << CsvOptional(m.min_agent_clearance_m) << ',' << CsvOptional(m.min_obstacle_clearance_m)
        << ',' << m.solver_failures << ',' << (solved ? CsvNumber(m.solve_time_ms.p50) : "") << ','
        << (solved ? CsvNumber(m.solve_time_ms.p95) : "") << ',' << CsvNumber(m.sim_time_s) << ','
        << CsvNumber(m.wall_time_s) << ",\n";
  }
  WriteFile(path, out.str());
}

std::string Fixed(bool present, double value, int digits) {
  if (!present) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, value);
  return buf;
}

void PrintStudy(const Study& study, const std::string& results) {
  const MonteCarloSummary& s = study.result.summary;
  const Scenario& sc = study.scenario;
  auto row = [](const std::string& key, const std::string& value) {
    std::printf("  %-24s %s\n", key.c_str(), value.c_str());
  };
  char buf[256];
  std::printf(
      "\nswarmpc montecarlo: %s (%s controller, risk %s, %zu agent%s), %d trials, base "
      "seed %llu\n",
      sc.name.c_str(), sc.controller.type.c_str(), study.risk.c_str(), sc.agents.size(),
      sc.agents.size() == 1 ? "" : "s", s.trials,
      static_cast<unsigned long long>(sc.simulation.seed));
  std::snprintf(buf, sizeof buf, "%d / %d (%ld collision events)", s.collision_trials,
                s.completed_trials, s.collisions);
  row("trials with collisions", buf);
  std::snprintf(buf, sizeof buf, "%.3f [95%% CI %.3f, %.3f] (Wilson)", s.collision_probability,
                s.ci95_low, s.ci95_high);
  row("P(collision)", s.completed_trials > 0 ? buf : "n/a (no trial completed)");
  std::snprintf(buf, sizeof buf, "%d / %d", s.all_reached_trials, s.completed_trials);
  row("all reached", buf);
  const bool has_makespan = s.makespan_s.count > 0;
  row("makespan", has_makespan ? Fixed(true, s.makespan_s.mean, 2) + " s mean, " +
                                     Fixed(true, s.makespan_s.p95, 2) + " s p95, " +
                                     Fixed(true, s.makespan_s.max, 2) + " s max"
                               : "n/a (no trial where all reached)");
  const bool has_clearance = s.min_clearance_m.count > 0;
  row("min clearance", has_clearance ? Fixed(true, s.min_clearance_m.min, 3) + " m min, " +
                                           Fixed(true, s.min_clearance_m.p5, 3) + " m p5, " +
                                           Fixed(true, s.min_clearance_m.p50, 3) + " m median"
                                     : "n/a (one drone, no obstacles)");
  if (s.solves > 0) {
    std::snprintf(buf, sizeof buf, "%.2f median, %.2f p95, %.2f max (%ld solves)",
                  s.solve_time_p50_ms.p50, s.solve_time_p95_ms.p50, s.solve_time_max_ms, s.solves);
    row("solve time [ms]", buf);
  } else {
    row("solve time [ms]", "n/a (no solves)");
  }
  row("solver failures", std::to_string(s.solver_failures));
  if (s.failed_trials > 0) {
    const TrialOutcome* first = nullptr;
    for (const TrialOutcome& t : study.result.trials) {
      if (t.failed) {
        first = &t;
        break;
      }
    }
    row("failed trials", std::to_string(s.failed_trials) + " (trial " +
                             std::to_string(first->trial) + ": " + first->error + ")");
  }
  std::snprintf(buf, sizeof buf, "%d trials in %.2f s wall on %d thread%s", s.trials,
                study.result.wall_time_s, study.result.threads,
                study.result.threads == 1 ? "" : "s");
  row("time", buf);
  row("results", results);
}

void PrintComparison(const std::vector<Study>& studies, const fs::path& out) {
  const Scenario& sc = studies.front().scenario;
  const int trials = studies.front().result.summary.trials;
  std::printf(
      "\nswarmpc montecarlo: %s (%s controller, %zu agent%s), %d trials per risk type on the "
      "same seeds (base seed %llu)\n",
      sc.name.c_str(), sc.controller.type.c_str(), sc.agents.size(),
      sc.agents.size() == 1 ? "" : "s", trials,
      static_cast<unsigned long long>(sc.simulation.seed));
  std::printf("\n%-14s %13s  %-26s %13s  %-19s  %-21s  %s\n", "risk", "collisions",
              "P(collision) [95% CI]", "all reached", "makespan mean/p95 s",
              "min clearance p5/p50 m", "solve ms p50/p95");
  for (const Study& study : studies) {
    const MonteCarloSummary& s = study.result.summary;
    char collisions[32], probability[64], reached[32];
    std::snprintf(collisions, sizeof collisions, "%d / %d", s.collision_trials, s.completed_trials);
    std::snprintf(probability, sizeof probability, "%.3f [%.3f, %.3f]", s.collision_probability,
                  s.ci95_low, s.ci95_high);
    std::snprintf(reached, sizeof reached, "%d / %d", s.all_reached_trials, s.completed_trials);
    const bool m = s.makespan_s.count > 0, c = s.min_clearance_m.count > 0, t = s.solves > 0;
    const std::string makespan =
        Fixed(m, s.makespan_s.mean, 2) + " / " + Fixed(m, s.makespan_s.p95, 2);
    const std::string clearance =
        Fixed(c, s.min_clearance_m.p5, 3) + " / " + Fixed(c, s.min_clearance_m.p50, 3);
    const std::string solve =
        Fixed(t, s.solve_time_p50_ms.p50, 2) + " / " + Fixed(t, s.solve_time_p95_ms.p50, 2);
    std::printf("%-14s %13s  %-26s %13s  %-19s  %-21s  %s\n", study.risk.c_str(), collisions,
                probability, reached, makespan.c_str(), clearance.c_str(), solve.c_str());
  }
  double wall = 0;
  long failures = 0;
  int failed = 0;
  for (const Study& study : studies) {
    wall += study.result.wall_time_s;
    failures += study.result.summary.solver_failures;
    failed += study.result.summary.failed_trials;
  }
  std::printf(
      "P(collision): trials with a collision / trials, 95%% Wilson interval; solve ms: "
      "median over trials of each trial's median / p95\n");
  std::printf("solver failures %ld, failed trials %d; %d trials in %.2f s wall on %d thread%s\n",
              failures, failed, trials * static_cast<int>(studies.size()), wall,
              studies.front().result.threads, studies.front().result.threads == 1 ? "" : "s");
  std::printf("results: %s/<risk>/{summary.json,trials.csv}, %s\n", out.string().c_str(),
              (out / "comparison.json").string().c_str());
}

/// The `swarmpc run` line that re-flies the first trial with a collision, if any.
std::string ReflyHint(const MonteCarloArgs& args, const Study& study, bool risk_given) {
  for (const TrialOutcome& t : study.result.trials) {
    if (t.failed || t.metrics.collisions == 0) continue;
    std::string line = "swarmpc run " + args.scenario;
    if (!args.controller.empty()) line += " --controller " + args.controller;
    for (const std::string& s : args.sets) line += " --set " + s;
    if (risk_given) line += " --set controller.risk.type=" + study.risk;
    return line + " --seed " + std::to_string(t.seed);
  }
  return "";
}

/// True when there are two or more completed trials and they all measured the same outcome.
bool AllTrialsAlike(const MonteCarloResult& result) {
  const RunMetrics* first = nullptr;
  int completed = 0;
  for (const TrialOutcome& t : result.trials) {
    if (t.failed) continue;
    ++completed;
    const RunMetrics& m = t.metrics;
    if (first == nullptr) {
      first = &m;
    } else if (m.collisions != first->collisions || m.all_reached != first->all_reached ||
               m.reached != first->reached || m.makespan_s != first->makespan_s ||
               m.min_agent_clearance_m != first->min_agent_clearance_m ||
               m.min_obstacle_clearance_m != first->min_obstacle_clearance_m ||
               m.solver_failures != first->solver_failures) {
      return false;
    }
  }
  return completed >= 2;
}

std::vector<std::string> CheckRiskList(const std::vector<std::string>& items) {
  std::vector<std::string> risks;
  for (const std::string& item : items) {
    if (!ParseRiskType(item)) {
      throw UsageError("--risk: unknown risk type '" + item +
                       "' (known: deterministic, chance, cvar, dr-cvar)");
    }
    if (std::find(risks.begin(), risks.end(), item) != risks.end()) {
      throw UsageError("--risk: '" + item + "' is listed twice");
    }
    risks.push_back(item);
  }
  return risks;
}

void CheckDirectory(const fs::path& dir) {
  std::error_code ec;  // fail before flying, not after
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) {
    throw UsageError("--out " + dir.string() + ": cannot create directory" +
                     (ec ? ": " + ec.message() : ""));
  }
}

int RunMonteCarloCommand(const MonteCarloArgs& args) {
  if (args.trials < 1 || args.trials > 100000) {
    throw UsageError("--trials: " + std::to_string(args.trials) + " is not in 1..100000");
  }
  if (args.threads < 0 || args.threads > 1024) {
    throw UsageError("--threads: " + std::to_string(args.threads) +
                     " is not in 0..1024 (0: one per core)");
  }
  const std::vector<std::string> risks = CheckRiskList(args.risk);
  const Scenario scenario =
      LoadScenario(args.scenario, CollectOverrides(args.sets, args.controller, args.seed));
  const bool risk_given = !risks.empty();
  const std::string& type = scenario.controller.type;
  if (risk_given && type != "orca-mpc" && type != "corridor-mpc" && type != "obca-risk") {
    std::fprintf(stderr,
                 "warning: --risk: controller type '%s' does not use controller.risk (only "
                 "orca-mpc, corridor-mpc and obca-risk do); the risk types will fly alike\n",
                 scenario.controller.type.c_str());
  }
  const fs::path out =
      args.out_dir.empty() ? fs::path("runs/montecarlo-" + scenario.name) : fs::path(args.out_dir);
  // Written whole or not at all, as `run` does: the default directory is replaced by the next
  // study of the scenario, a named one only with --force.
  StagedOutput output(out.string(), args.force || args.out_dir.empty());
  const fs::path work = output.staging();

  std::vector<Study> studies;
  if (risk_given) {
    for (const std::string& r : risks) {
      Study study{r, scenario, work / r, {}};
      study.scenario.controller.risk.type = *ParseRiskType(r);
      studies.push_back(std::move(study));
    }
  } else {
    studies.push_back(
        {std::string(RiskTypeName(scenario.controller.risk.type)), scenario, work, {}});
  }
  // Fail before flying: the controller must build (bad options are bad input, exit 2) and the
  // directories must exist.
  for (const Study& study : studies) {
    try {
      Scenario probe = study.scenario;
      probe.controller.threads = 1;
      MakeController(probe);
    } catch (const std::invalid_argument& e) {
      throw UsageError(scenario.source + ": controller: " + e.what());
    }
    CheckDirectory(study.directory);
  }

  const int trials = static_cast<int>(args.trials);
  TrialProgress progress(!args.quiet, trials * static_cast<int>(studies.size()));
  CatchInterrupts();  // Ctrl-C: the trials done are kept, written and summarised
  for (size_t i = 0; i < studies.size(); ++i) {
    Study& study = studies[i];
    MonteCarloOptions options;
    options.trials = trials;
    options.base_seed = scenario.simulation.seed;
    options.threads = static_cast<int>(args.threads);
    const int offset = static_cast<int>(i) * trials;
    const std::string label = risk_given ? ", " + study.risk : "";
    options.progress = [&progress, offset, label](int done, int) {
      progress.Update(offset, done, label);
    };
    options.stop_requested = [] { return Interrupted(); };
    study.result = RunMonteCarlo(study.scenario, options);
    // The trials a stop cut short or never began are not part of the study.
    std::erase_if(study.result.trials, [](const TrialOutcome& t) { return t.interrupted; });
    if (i == 0 && AllTrialsAlike(study.result)) {
      std::fprintf(stderr,
                   "note: all %d trials measured the same: no random process of %s changed "
                   "the flight (sensor noise, wind gusts, ...; try --set "
                   "simulation.noise=realistic)\n",
                   static_cast<int>(study.result.trials.size()), scenario.name.c_str());
    }
    WriteTrialsCsv(study.directory / "trials.csv", study.result);
    WriteFile(study.directory / "summary.json", SummaryJson(study, args.scenario).dump(2) + "\n");
  }

  if (risk_given) {
    json comparison;
    comparison["format"] = "swarmpc-montecarlo-comparison";
    comparison["version"] = 1;
    comparison["scenario"] = scenario.name;
    comparison["controller"] = scenario.controller.type;
    comparison["trials"] = trials;
    comparison["base_seed"] = scenario.simulation.seed;
    json rows = json::array();
    for (const Study& study : studies) {
      json row = SummaryJson(study, args.scenario);
      for (const char* key : {"format", "version", "seeds"}) row.erase(key);  // once, above
      row["directory"] = study.risk;
      rows.push_back(row);
    }
    json seeds = json::array();
    for (const TrialOutcome& t : studies.front().result.trials) seeds.push_back(t.seed);
    comparison["seeds"] = seeds;
    comparison["risks"] = rows;
    WriteFile(work / "comparison.json", comparison.dump(2) + "\n");
  }
  output.Commit();

  if (!args.quiet) {
    if (risk_given) {
      PrintComparison(studies, out);
    } else {
      PrintStudy(studies.front(), out.string() + "/{summary.json,trials.csv}");
    }
    for (const Study& study : studies) {
      const std::string hint = ReflyHint(args, study, risk_given);
      if (hint.empty()) continue;
      const std::string which = risk_given ? " (" + study.risk + ")" : "";
      std::printf("re-fly a collision%s: %s\n", which.c_str(), hint.c_str());
    }
  }
  if (Interrupted()) {
    int done = 0;
    for (const Study& study : studies) done += static_cast<int>(study.result.trials.size());
    std::fprintf(stderr, "interrupted: %d of %d trials done, written to %s (interrupted: true)\n",
                 done, trials * static_cast<int>(studies.size()), out.string().c_str());
    return kExitInterrupted;
  }
  // A failed trial (a diverged plant, a broken controller) leaves the study incomplete: the
  // files are written, and the exit code says so.
  for (const Study& study : studies) {
    for (const TrialOutcome& t : study.result.trials) {
      if (!t.failed) continue;
      std::fprintf(stderr, "error: %d of %d trials failed%s; the first: trial %d, seed %llu: %s\n",
                   study.result.summary.failed_trials, study.result.summary.trials,
                   risk_given ? (" (" + study.risk + ")").c_str() : "", t.trial,
                   static_cast<unsigned long long>(t.seed), t.error.c_str());
      return kExitInternal;
    }
  }
  return kExitOk;
}

const bool kRegistered = RegisterCommand(30, [](CLI::App& app) -> CommandRunner {
  auto args = std::make_shared<MonteCarloArgs>();
  CLI::App* cmd = app.add_subcommand(
      "montecarlo",
      "Fly a scenario under many seeds in parallel: collision probability with its 95% "
      "interval, makespan, clearance and solve-time spread");
  cmd->add_option("scenario", args->scenario, "Scenario file or built-in name (see `scenarios`)")
      ->required();
  cmd->add_option("--trials", args->trials, "Number of trials, 1..100000")->required();
  cmd->add_option("--out", args->out_dir,
                  "Output directory (default runs/montecarlo-<scenario name>)");
  cmd->add_option("--controller", args->controller, "Controller type, overrides controller.type");
  cmd->add_option("--seed", args->seed,
                  "Base seed, overrides simulation.seed: trial k flies with seed "
                  "DeriveSeed(base, k)")
      ->check(kSeedText);
  cmd->add_option("--set", args->sets, "Override a scenario key: key.path=value (repeatable)");
  cmd->add_option("--threads", args->threads,
                  "Trials run at once, 0..1024 (0: one per core); each trial flies its "
                  "controller on one thread; results do not depend on it")
      ->capture_default_str();
  cmd->add_option("--risk", args->risk,
                  "Risk types to compare on the same seeds, comma-separated: deterministic, "
                  "chance, cvar, dr-cvar (sets controller.risk.type)")
      ->delimiter(',');
  cmd->add_flag("-q,--quiet", args->quiet, "No progress and no summary (files only)");
  cmd->add_flag("--force", args->force,
                "Replace an --out directory that is not empty (whole: nothing of it is kept)");
  return [args]() -> int { return RunMonteCarloCommand(*args); };
});

}  // namespace
}  // namespace swarmpc::cli
