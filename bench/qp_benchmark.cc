// The closed-loop QP benchmark as Google Benchmarks: the firefly tracking QP at
// N = 20 with 4 soft moving half-planes per stage, 100 MPC steps generated once by IPOPT; each
// benchmark iteration solves the next instance of the sequence (wrapping around).
//   build/swarmpc_benchmarks --benchmark_filter=BM_QpSequence --benchmark_repetitions=5
// `swarmpc bench qp` measures the same sequences (and more cases) with per-solve statistics.
#include "swarmpc/benchmarks/qp_benchmark.h"

#include <benchmark/benchmark.h>

#include <algorithm>
#include <memory>
#include <string>

#include "swarmpc/nlp/qp_solvers.h"

namespace swarmpc {
namespace {

const QpBenchmarkSequence& Sequence() {
  static const QpBenchmarkSequence seq = [] {
    QpBenchmarkSequenceOptions options;
    options.steps = 100;
    options.generator = "ipopt";
    return GenerateQpBenchmarkSequence({20, 4, true}, options);
  }();
  return seq;
}

/// Warm: each solve starts from this backend's previous solution shifted by one stage (the
/// first instance of each pass through the sequence is a cold start, as the first MPC step).
/// Cold: warm_start = false and a fresh solution object per solve.
void BM_QpSequence(benchmark::State& state, const std::string& solver_name, bool warm) {
  std::unique_ptr<QpSolver> solver = MakeQpSolver(solver_name);
  if (!solver) {
    state.SkipWithError(("QP backend '" + solver_name + "' is not available").c_str());
    return;
  }
  const QpBenchmarkSequence& seq = Sequence();
  const size_t n = seq.instances.size();
  QpSolverOptions options;
  OcpQpSolution solution;
  bool have_solution = false;
  size_t i = 0;
  long iterations = 0, solves = 0, failures = 0;
  for (auto _ : state) {
    const OcpQp& qp = seq.instances[i];
    // The shift (copying ~5N small vectors) is timed with the solve: the MPC does it too.
    options.warm_start = warm && have_solution && i != 0;
    if (options.warm_start) {
      ShiftOcpQpSolution(qp.x0, &solution);
    } else {
      solution = OcpQpSolution{};
    }
    const QpSummary summary = solver->Solve(qp, options, &solution);
    have_solution = summary.ok();
    iterations += summary.iterations;
    failures += !summary.ok();
    ++solves;
    i = (i + 1) % n;
  }
  state.counters["iterations"] = benchmark::Counter(static_cast<double>(iterations) /
                                                    static_cast<double>(std::max(solves, 1L)));
  state.counters["failures"] = static_cast<double>(failures);
}

BENCHMARK_CAPTURE(BM_QpSequence, riccati_warm, std::string("riccati"), true)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_QpSequence, riccati_cold, std::string("riccati"), false)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_QpSequence, ipopt_warm, std::string("ipopt"), true)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_QpSequence, ipopt_cold, std::string("ipopt"), false)
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace swarmpc
