// `swarmpc bench`: the benchmark command group. `bench qp` times the structured QP solver
// against the IPOPT reference on the closed-loop firefly tracking QP sequences;
// `bench orca` (bench_orca_command.cc) times the decentralised ORCA-MPC; `bench missions`
// (bench_missions_command.cc) flies a directory of scenario files and tabulates them.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli_common.h"
#include "swarmpc/benchmarks/qp_benchmark.h"

namespace swarmpc::cli {

// Defined in bench_orca_command.cc: adds `bench orca` to `bench` and returns its runner.
CommandRunner AddBenchOrcaCommand(CLI::App* bench);
// Defined in bench_missions_command.cc.
CommandRunner AddBenchMissionsCommand(CLI::App* bench);
// Defined in distributed_command.cc.
CommandRunner AddBenchDdsCommand(CLI::App* bench);

namespace {

struct BenchQpArgs {
  std::vector<int> horizons = {10, 20, 40};
  std::vector<std::string> cases;
  int steps = 100;
  int passes = 3;
  std::vector<std::string> solvers = {"riccati", "ipopt"};
  std::string generator;
  std::string plant = "nonlinear";
  std::string json;
  std::string dump;
  bool quiet = false;
};

std::string Join(const std::vector<std::string>& items) {
  std::string out;
  for (const std::string& s : items) out += (out.empty() ? "" : ", ") + s;
  return out;
}

void CheckSolver(const std::string& option, const std::string& name) {
  if (!QpSolverAvailable(name)) {
    throw UsageError(option + ": QP backend '" + name +
                     "' is not available in this build (known: ipopt" +
                     std::string(QpSolverAvailable("riccati") ? ", riccati" : "") +
                     "); --solvers ipopt,ipopt exercises the harness with the reference alone");
  }
}

/// The case names ("N20-g4-soft-warm", ...) of `cases` in the order they run.
std::vector<std::string> RunNames(const std::vector<QpBenchmarkCase>& cases) {
  std::vector<std::string> names;
  for (const QpBenchmarkCase& c : cases) {
    for (const char* mode : {"-cold", "-warm"}) names.push_back(c.Name() + mode);
  }
  return names;
}

bool Selected(const std::string& name, const std::vector<std::string>& filters) {
  if (filters.empty()) return true;
  for (const std::string& f : filters) {
    if (name.find(f) != std::string::npos) return true;
  }
  return false;
}

void PrintTable(const std::vector<QpBenchmarkResult>& results, const BenchQpArgs& args) {
  const std::string& cand = args.solvers[0];
  const std::string& ref = args.solvers[1];
  std::printf(
      "\nswarmpc bench qp: %s (swarmpc) vs %s (reference), %d closed-loop steps per case, "
      "generator %s, %s plant\n",
      cand.c_str(), ref.c_str(), args.steps, args.generator.c_str(), args.plant.c_str());
  std::printf("%-18s | %-26s | %-26s | %8s | %9s %9s | %s\n", "", cand.c_str(), ref.c_str(), "",
              "agreement", "", "failures");
  std::printf("%-18s | %6s %9s %9s | %6s %9s %9s | %8s | %9s %9s | %s\n", "case", "iters",
              "median ms", "p95 ms", "iters", "median ms", "p95 ms", "speedup", "max dobj",
              "max du0", "sw/ref");
  for (const QpBenchmarkResult& r : results) {
    std::printf("%-18s | %6.1f %9.3f %9.3f | %6.1f %9.3f %9.3f | %7.1fx | %9.1e %9.1e | %d/%d\n",
                r.name.c_str(), r.candidate.mean_iterations, r.candidate.median_ms,
                r.candidate.p95_ms, r.reference.mean_iterations, r.reference.median_ms,
                r.reference.p95_ms, r.speedup, r.max_objective_rel_diff, r.max_first_input_diff,
                r.candidate.failures, r.reference.failures);
  }
  for (const QpBenchmarkResult& r : results) {
    if (r.candidate.flops_per_iteration > 0) {
      std::printf("%s: %s %.0f flop/iteration, %.3f ms/iteration, %.2f GFlop/s\n", r.name.c_str(),
                  cand.c_str(), r.candidate.flops_per_iteration,
                  r.candidate.mean_ms / std::max(r.candidate.mean_iterations, 1e-9),
                  r.candidate.gflops);
    }
  }
  for (const QpBenchmarkResult& r : results) {
    for (const QpBackendStats* s : {&r.candidate, &r.reference}) {
      for (size_t i = 0; i < s->status.size(); ++i) {
        if (s->status[i] != QpStatus::kSolved) {
          std::printf("warning: %s: %s failed at step %zu: %s\n", r.name.c_str(), s->solver.c_str(),
                      i, ToString(s->status[i]));
        }
      }
    }
    if (r.generator_failures > 0) {
      std::printf("warning: %s: the generator failed %d solves (the braking fallback flew)\n",
                  r.name.c_str(), r.generator_failures);
    }
  }
}

int RunBenchQp(BenchQpArgs args) {
  namespace fs = std::filesystem;
  if (args.horizons.empty()) throw UsageError("--horizons: give at least one horizon");
  for (int n : args.horizons) {
    if (n < 1 || n > 1000) {
      throw UsageError("--horizons: horizon " + std::to_string(n) + " is not in 1..1000");
    }
  }
  if (args.steps < 1) throw UsageError("--steps must be at least 1");
  if (args.passes < 1 || args.passes > 100) throw UsageError("--passes: not in 1..100");
  if (args.solvers.size() != 2) {
    throw UsageError("--solvers takes two backends, the candidate and the reference (e.g. " +
                     std::string("riccati,ipopt), got ") + std::to_string(args.solvers.size()));
  }
  if (args.generator.empty()) args.generator = args.solvers[1];
  CheckSolver("--solvers", args.solvers[0]);
  CheckSolver("--solvers", args.solvers[1]);
  CheckSolver("--generator", args.generator);

  const std::vector<QpBenchmarkCase> all = StandardQpBenchmarkCases(args.horizons);
  std::vector<QpBenchmarkCase> cases;
  for (const QpBenchmarkCase& c : all) {
    const std::vector<std::string> names = RunNames({c});
    if (Selected(names[0], args.cases) || Selected(names[1], args.cases)) cases.push_back(c);
  }
  if (cases.empty()) {
    throw UsageError("--cases: no case matches '" + Join(args.cases) +
                     "' (cases: " + Join(RunNames(all)) + ")");
  }
  // Fail on unusable outputs before the (long) run, not after.
  if (!args.json.empty()) {
    std::ofstream probe(args.json, std::ios::app);
    if (!probe) throw UsageError("--json " + args.json + ": cannot write");
  }
  if (!args.dump.empty()) {
    std::error_code ec;
    fs::create_directories(args.dump, ec);
    if (ec || !fs::is_directory(args.dump)) {
      throw UsageError("--dump " + args.dump + ": cannot create directory" +
                       (ec ? ": " + ec.message() : ""));
    }
  }

  QpBenchmarkSequenceOptions seq_options;
  seq_options.steps = args.steps;
  seq_options.generator = args.generator;
  seq_options.plant =
      args.plant == "linear" ? QpBenchmarkPlant::kLinear : QpBenchmarkPlant::kNonlinear;
  std::vector<QpBenchmarkResult> results;
  for (const QpBenchmarkCase& c : cases) {
    if (!args.quiet) {
      std::fprintf(stderr, "bench qp: %s: generating %d steps with %s\n", c.Name().c_str(),
                   args.steps, args.generator.c_str());
    }
    const QpBenchmarkSequence seq = GenerateQpBenchmarkSequence(c, seq_options);
    if (!args.dump.empty()) {
      std::string error;
      if (!WriteQpBenchmarkDump(seq, args.dump, &error)) throw UsageError("--dump: " + error);
    }
    for (bool warm : {false, true}) {
      const std::string name = c.Name() + (warm ? "-warm" : "-cold");
      if (!Selected(name, args.cases)) continue;
      if (!args.quiet) std::fprintf(stderr, "bench qp: %s: timing\n", name.c_str());
      QpBenchmarkRunOptions run_options;
      run_options.warm_start = warm;
      run_options.candidate_passes = args.passes;
      results.push_back(RunQpBenchmark(seq, args.solvers[0], args.solvers[1], run_options));
    }
  }

  PrintTable(results, args);
  if (!args.json.empty()) {
    std::ofstream out(args.json, std::ios::trunc);
    out << QpBenchmarkJson(results);
    out.close();
    if (!out) throw UsageError("--json " + args.json + ": cannot write");
    std::printf("results: %s\n", args.json.c_str());
  }
  if (!args.dump.empty()) {
    std::printf("instances: %s/<case>/step_*.txt (docs/qp-dump-format.md)\n", args.dump.c_str());
  }
  return kExitOk;
}

const bool kRegistered = RegisterCommand(50, [](CLI::App& app) -> CommandRunner {
  CLI::App* bench = app.add_subcommand("bench", "Benchmarks (see docs/benchmarks.md)");
  bench->require_subcommand(1);
  auto args = std::make_shared<BenchQpArgs>();
  CLI::App* qp = bench->add_subcommand(
      "qp", "Time the structured QP solver against the IPOPT reference on closed-loop MPC QPs");
  qp->add_option("--horizons", args->horizons, "Horizons N, comma-separated")
      ->delimiter(',')
      ->capture_default_str();
  qp->add_option("--cases", args->cases,
                 "Run only cases whose name contains one of these (comma-separated), e.g. "
                 "N20-g4-soft-warm, g4-hard, cold")
      ->delimiter(',');
  qp->add_option("--steps", args->steps, "Closed-loop MPC steps (instances) per case")
      ->capture_default_str();
  qp->add_option("--passes", args->passes,
                 "Passes of the candidate over each sequence (timings over all; the reference "
                 "makes one)")
      ->capture_default_str();
  qp->add_option("--solvers", args->solvers,
                 "Candidate and reference backend, comma-separated (JSON keys swarmpc, ipopt)")
      ->delimiter(',')
      ->capture_default_str();
  qp->add_option("--generator", args->generator,
                 "Backend that flies the closed loop (default: the reference)");
  qp->add_option("--plant", args->plant, "State propagation between steps")
      ->check(CLI::IsMember({"linear", "nonlinear"}))
      ->capture_default_str();
  qp->add_option("--json", args->json, "Write the results as JSON to FILE");
  qp->add_option("--dump", args->dump, "Write every instance to DIR/<case>/ (plain text)");
  qp->add_flag("-q,--quiet", args->quiet, "No progress lines on stderr");
  CommandRunner run_orca = AddBenchOrcaCommand(bench);
  CLI::App* orca = bench->get_subcommand("orca");
  CommandRunner run_dds = AddBenchDdsCommand(bench);
  CLI::App* dds = bench->get_subcommand("dds");
  CommandRunner run_missions = AddBenchMissionsCommand(bench);
  CLI::App* missions = bench->get_subcommand("missions");
  return [qp, args, orca, run_orca, dds, run_dds, missions, run_missions]() -> int {
    if (*qp) {
      try {
        return RunBenchQp(*args);
      } catch (const std::invalid_argument& e) {
        throw UsageError(e.what());
      }
    }
    if (*orca) return run_orca();
    if (*dds) return run_dds();
    if (*missions) return run_missions();
    throw UsageError("bench: give a benchmark (qp, orca, dds, missions)");
  };
});

}  // namespace
}  // namespace swarmpc::cli
