// `swarmpc bench orca`: the decentralised ORCA-MPC controller's per-drone step (horizon 20, 10
// neighbours; target median ≤ 0.5 ms on one core) and the wall time of a whole control step for
// growing swarms and thread counts. A subcommand of `bench` (apps/bench_command.cc).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli_common.h"
#include "swarmpc/benchmarks/orca_benchmark.h"
#include "swarmpc/risk/risk_measures.h"

namespace swarmpc::cli {
namespace {

struct BenchOrcaArgs {
  OrcaBenchmarkOptions options;
  std::string json;
  bool quiet = false;
  bool quick = false;
  bool skip_reference = false;
  std::vector<std::string> risks;
};

void CheckRange(const std::string& flag, long value, long lo, long hi, const std::string& note) {
  if (value < lo || value > hi) {
    throw UsageError(flag + ": " + std::to_string(value) + " is not in " + std::to_string(lo) +
                     ".." + std::to_string(hi) + note);
  }
}

void PrintStatsRow(const char* what, const SampleStats& s) {
  std::printf("  %-30s %9.3f %9.3f %9.3f %9.3f\n", what, s.p50, s.p95, s.mean, s.max);
}

void PrintDroneCase(const OrcaBenchmarkResult& result) {
  const OrcaDroneCaseResult& d = result.drone_case;
  std::printf(
      "\nswarmpc bench orca: ORCA-MPC, horizon %d, K = %d neighbours, %s backend; drones on a "
      "sphere (%.1f m spacing) swap to the antipodal point, closed loop on the nonlinear plant\n",
      d.horizon, d.max_neighbors, result.options.solver.c_str(), result.options.spacing);
  std::printf(
      "\nper drone per control step: %d drones (sphere radius %.2f m), %d steps, 1 thread; %ld "
      "problems, neighbours per problem %.2f mean, %d min, %ld with %d\n",
      d.agents, d.sphere_radius_m, d.steps, d.step_ms.count, d.neighbors.mean, d.min_neighbors,
      d.full_problems, d.max_neighbors);
  std::printf("  %-30s %9s %9s %9s %9s\n", "", "median ms", "p95 ms", "mean ms", "max ms");
  PrintStatsRow("whole step (controller)", d.step_ms);
  PrintStatsRow("  QP solve (shadow solver)", d.qp_ms);
  PrintStatsRow("  neighbour query", d.query_ms);
  PrintStatsRow("  rest: predictions, rows", d.rest_ms);
  std::printf("  QP iterations: %.1f mean, %.0f median, %.0f p95, %.0f max\n", d.qp_iterations.mean,
              d.qp_iterations.p50, d.qp_iterations.p95, d.qp_iterations.max);
  const double median = d.step_ms.p50;
  std::printf(
      "  target: median <= %.1f ms per drone per step: %s (%.3f ms, %.2fx the "
      "target)\n",
      kOrcaTargetMedianMs, median <= kOrcaTargetMedianMs ? "met" : "NOT met", median,
      median / kOrcaTargetMedianMs);
  std::printf("  Python prototype: %.0f ms per step (quoted, not measured here): %.0fx\n",
              kOrcaPrototypeStepMs, median > 0 ? kOrcaPrototypeStepMs / median : 0.0);
  if (d.reference_drones > 0) {
    std::printf(
        "  same-run baseline: %s on the same QPs of %d drone%s (%ld QPs): median %.2f ms, p95 "
        "%.2f ms, %.1f iterations mean, %d failed; %s on them %.3f ms median: %.0fx\n",
        d.reference_solver.c_str(), d.reference_drones, d.reference_drones == 1 ? "" : "s",
        d.reference_qp_ms.count, d.reference_qp_ms.p50, d.reference_qp_ms.p95,
        d.reference_iterations.mean, d.reference_failures, result.options.solver.c_str(),
        d.candidate_qp_ms_same_problems.p50, d.reference_speedup);
  } else {
    std::printf("  same-run baseline: skipped (--skip-reference)\n");
  }
  std::printf("  fallbacks %d of %ld drone-steps, closest drones %.3f m apart (surfaces)\n",
              d.fallbacks, d.step_ms.count, d.min_clearance_m);
}

void PrintRiskCases(const OrcaBenchmarkResult& result) {
  if (result.risk_cases.empty()) return;
  const double base = result.drone_case.step_ms.p50;
  std::printf(
      "\nrisk-aware rows: the same per-drone case, %d samples per look-ahead step, "
      "against the deterministic one above (median %.3f ms)\n",
      RiskSpec().samples, base);
  std::printf("  %-14s %9s %9s %9s %11s %12s %8s\n", "risk", "median ms", "p95 ms", "QP ms",
              "x determ.", "margin p50 m", "target");
  for (const OrcaDroneCaseResult& rc : result.risk_cases) {
    std::printf("  %-14s %9.3f %9.3f %9.3f %11.2f %12.3f %8s\n",
                std::string(RiskTypeName(rc.risk)).c_str(), rc.step_ms.p50, rc.step_ms.p95,
                rc.qp_ms.p50, base > 0 ? rc.step_ms.p50 / base : 0.0, rc.max_margin_m.p50,
                rc.step_ms.p50 <= kOrcaRiskTargetMedianMs ? "met" : "NOT met");
  }
  std::printf("  target: median <= %.1f ms per drone per step\n", kOrcaRiskTargetMedianMs);
}

void PrintScaling(const OrcaBenchmarkResult& result) {
  const OrcaBenchmarkOptions& o = result.options;
  std::printf(
      "\nwall time per control step (OrcaMpc::Step, whole swarm), %d steps from rest; growth = "
      "median / that of %d drones, speed-up = median with %d thread%s / this\n",
      o.scaling_steps, o.sizes.front(), o.threads.front(), o.threads.front() == 1 ? "" : "s");
  std::printf("%7s %7s %8s | %9s %9s | %11s %11s | %10s | %5s | %8s %8s | %s\n", "drones",
              "threads", "radius m", "median ms", "p95 ms", "drone p50", "drone p95", "neighbours",
              "cores", "growth", "speed-up", "fallbacks");
  for (const OrcaScalingRow& r : result.scaling) {
    std::printf(
        "%7d %7d %8.2f | %9.2f %9.2f | %8.3f ms %8.3f ms | %10.2f | %5.2f | %7.2fx %7.2fx | %d\n",
        r.agents, r.threads, r.sphere_radius_m, r.step_wall_ms.p50, r.step_wall_ms.p95,
        r.drone_step_ms.p50, r.drone_step_ms.p95, r.mean_neighbors, r.cores_used, r.growth,
        r.thread_speedup, r.fallbacks);
  }
  std::printf(
      "cores = CPU time / wall time of the steps: a second thread helps only when the "
      "host has a second core free\n");
  std::printf("re-fly a case: swarmpc run sphere-swap-32");
  for (const std::string& s : result.drone_case.overrides) std::printf(" --set %s", s.c_str());
  std::printf("\n");
}

int RunBenchOrca(BenchOrcaArgs args, const CLI::App& app) {
  OrcaBenchmarkOptions& o = args.options;
  auto given = [&app](const char* flag) { return app.count(flag) > 0; };
  if (args.quick) {  // the preset of the tests: seconds, not minutes; explicit flags win
    if (!given("--sizes")) o.sizes = {16};
    if (!given("--threads")) o.threads = {1};
    if (!given("--steps")) o.scaling_steps = 5;
    if (!given("--drone-agents")) o.drone_case_agents = 16;
    if (!given("--drone-steps")) o.drone_case_steps = 5;
    if (!given("--reference-drones")) o.reference_drones = 1;
  }
  if (args.skip_reference) o.reference_drones = 0;
  o.risks.clear();
  for (const std::string& name : args.risks) {
    const std::optional<RiskType> type = ParseRiskType(name);
    if (!type) {
      throw UsageError("--risk: unknown risk type '" + name +
                       "' (known: deterministic, chance, cvar, dr-cvar)");
    }
    o.risks.push_back(*type);
  }
  if (o.sizes.empty()) throw UsageError("--sizes: give at least one swarm size");
  for (int n : o.sizes) CheckRange("--sizes", n, 2, 10000, "");
  if (o.threads.empty()) throw UsageError("--threads: give at least one thread count");
  for (int t : o.threads) CheckRange("--threads", t, 0, 1024, " (0: one per core)");
  CheckRange("--steps", o.scaling_steps, 1, 100000, "");
  CheckRange("--drone-agents", o.drone_case_agents, o.max_neighbors + 1, 10000,
             " (every drone needs " + std::to_string(o.max_neighbors) + " neighbours)");
  CheckRange("--drone-steps", o.drone_case_steps, 1, 100000, "");
  CheckRange("--reference-drones", o.reference_drones, 0, o.drone_case_agents,
             " (at most --drone-agents)");
  std::string error;
  if (!o.IsValid(&error)) throw UsageError("bench orca: " + error);
  // Fail on an unusable output before the run, not after.
  if (!args.json.empty()) {
    std::ofstream probe(args.json, std::ios::app);
    if (!probe) throw UsageError("--json " + args.json + ": cannot write");
  }
  OrcaBenchmarkProgress progress;
  if (!args.quiet) {
    progress = [](const std::string& message) {
      std::fprintf(stderr, "bench orca: %s\n", message.c_str());
    };
  }
  const OrcaBenchmarkResult result = RunOrcaBenchmark(o, progress);
  PrintDroneCase(result);
  PrintRiskCases(result);
  PrintScaling(result);
  if (!args.json.empty()) {
    std::ofstream out(args.json, std::ios::trunc);
    out << OrcaBenchmarkJson(result);
    out.close();
    if (!out) throw UsageError("--json " + args.json + ": cannot write");
    std::printf("results: %s\n", args.json.c_str());
  }
  return kExitOk;
}

}  // namespace

/// Adds `orca` to the `bench` group; the returned runner runs it (call it only when parsed).
CommandRunner AddBenchOrcaCommand(CLI::App* bench) {
  auto args = std::make_shared<BenchOrcaArgs>();
  OrcaBenchmarkOptions& o = args->options;
  CLI::App* orca = bench->add_subcommand(
      "orca",
      "Time the decentralised ORCA-MPC: per drone per step (horizon 20, 10 neighbours) and "
      "the whole control step for growing swarms and thread counts");
  orca->add_option("--sizes", o.sizes, "Swarm sizes of the scaling case, comma-separated")
      ->delimiter(',')
      ->capture_default_str();
  orca->add_option("--threads", o.threads,
                   "Controller thread counts of the scaling case, comma-separated (0: one per "
                   "core)")
      ->delimiter(',')
      ->capture_default_str();
  orca->add_option("--steps", o.scaling_steps, "Control steps per (size, threads), from rest")
      ->capture_default_str();
  orca->add_option("--drone-agents", o.drone_case_agents, "Drones of the per-drone case")
      ->capture_default_str();
  orca->add_option("--drone-steps", o.drone_case_steps, "Control steps of the per-drone case")
      ->capture_default_str();
  orca->add_option("--reference-drones", o.reference_drones,
                   "Drones of the per-drone case whose QPs IPOPT also solves (same-run baseline)")
      ->capture_default_str();
  orca->add_flag("--skip-reference", args->skip_reference, "No IPOPT baseline");
  orca->add_option("--risk", args->risks,
                   "Also fly the per-drone case with these risk types (comma-separated: "
                   "chance, cvar, dr-cvar) against the deterministic one")
      ->delimiter(',');
  orca->add_flag("--quick", args->quick,
                 "Seconds, not minutes: 16 drones, 5 steps, 1 thread, 1 reference drone (flags "
                 "given explicitly win)");
  orca->add_option("--json", args->json, "Write the results as JSON to FILE");
  orca->add_flag("-q,--quiet", args->quiet, "No progress lines on stderr");
  return [orca, args]() -> int {
    try {
      return RunBenchOrca(*args, *orca);
    } catch (const std::invalid_argument& e) {
      throw UsageError(e.what());
    }
  };
}

}  // namespace swarmpc::cli
