// The ORCA-MPC benchmark harness: its flights really give every drone K neighbours,
// the scenario is the documented sphere, the ratios are computed within the run, and bad
// options are rejected. No timing assertions: timings are the benchmark's output, not a test.
#include "swarmpc/benchmarks/orca_benchmark.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <numbers>
#include <string>
#include <vector>

namespace swarmpc {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// General rows of stage `k` of `qp` that constrain anything (d_lo > −∞ with a non-zero row).
int ActiveRows(const OcpQp& qp, int k) {
  const OcpQpStage& st = qp.stages[static_cast<size_t>(k)];
  int rows = 0;
  for (int r = 0; r < st.ng(); ++r) rows += st.d_lo[r] > -kInf && st.C.row(r).norm() > 0;
  return rows;
}

TEST(OrcaBenchmarkTest, DefaultOptionsAreValid) {
  std::string error;
  EXPECT_TRUE(OrcaBenchmarkOptions{}.IsValid(&error)) << error;
  const OrcaBenchmarkOptions o;
  EXPECT_EQ(o.horizon, 20);
  EXPECT_EQ(o.max_neighbors, 10);
  EXPECT_EQ(o.sizes, (std::vector<int>{16, 64, 256, 1024}));
  EXPECT_EQ(o.threads, (std::vector<int>{1, 2}));
}

TEST(OrcaBenchmarkTest, InvalidOptionsSayWhichField) {
  struct Case {
    void (*edit)(OrcaBenchmarkOptions*);
    const char* field;
  };
  const Case cases[] = {
      {[](OrcaBenchmarkOptions* o) { o->max_neighbors = 0; }, "max_neighbors"},
      {[](OrcaBenchmarkOptions* o) { o->drone_case_agents = 10; }, "drone_case_agents"},
      {[](OrcaBenchmarkOptions* o) { o->drone_case_steps = 0; }, "drone_case_steps"},
      {[](OrcaBenchmarkOptions* o) { o->reference_drones = -1; }, "reference_drones"},
      {[](OrcaBenchmarkOptions* o) { o->reference_drones = 65; }, "reference_drones"},
      {[](OrcaBenchmarkOptions* o) { o->sizes = {}; }, "sizes"},
      {[](OrcaBenchmarkOptions* o) {
         o->sizes = {16, 1};
       },
       "size 1"},
      {[](OrcaBenchmarkOptions* o) { o->threads = {}; }, "threads"},
      {[](OrcaBenchmarkOptions* o) {
         o->threads = {1, -2};
       },
       "thread count -2"},
      {[](OrcaBenchmarkOptions* o) { o->scaling_steps = 0; }, "scaling_steps"},
      {[](OrcaBenchmarkOptions* o) { o->spacing = 0.5; }, "spacing"},
      {[](OrcaBenchmarkOptions* o) { o->spacing = std::nan(""); }, "spacing"},
      {[](OrcaBenchmarkOptions* o) { o->horizon = 0; }, "horizon"},
      {[](OrcaBenchmarkOptions* o) { o->sensing_radius = 0; }, "sensing_radius"},
      {[](OrcaBenchmarkOptions* o) { o->solver = ""; }, "solver"},
  };
  for (const Case& c : cases) {
    OrcaBenchmarkOptions o;
    c.edit(&o);
    std::string error;
    EXPECT_FALSE(o.IsValid(&error)) << c.field;
    EXPECT_NE(error.find(c.field), std::string::npos) << c.field << ": " << error;
  }
  OrcaBenchmarkOptions o;
  o.sizes = {0};
  EXPECT_THROW(RunOrcaBenchmark(o), std::invalid_argument);
  o = OrcaBenchmarkOptions{};
  o.solver = "no-such-backend";
  EXPECT_THROW(RunOrcaBenchmark(o), std::invalid_argument);
}

TEST(OrcaBenchmarkTest, ScenarioIsTheSphereWithConstantAreaPerDrone) {
  const OrcaBenchmarkOptions options;
  for (int n : {16, 64, 256}) {
    SCOPED_TRACE(n);
    const double r = OrcaBenchmarkSphereRadius(options, n);
    EXPECT_NEAR(4.0 * std::numbers::pi * r * r / n, options.spacing * options.spacing, 1e-9);
    const Scenario s = OrcaBenchmarkScenario(options, n, 2);
    ASSERT_EQ(static_cast<int>(s.agents.size()), n);
    EXPECT_EQ(s.controller.type, "orca-mpc");
    EXPECT_EQ(s.controller.horizon, 20);
    EXPECT_EQ(s.controller.threads, 2);
    EXPECT_EQ(s.controller.solver, "riccati");
    EXPECT_EQ(s.controller.orca.max_neighbors, 10);
    const Vec3 center = 0.5 * (s.agents[0].start + s.agents[0].goal);
    double nearest_sum = 0.0;
    for (const AgentSpec& a : s.agents) {
      EXPECT_NEAR((a.start - center).norm(), r, 1e-3);            // on the sphere
      EXPECT_LT((a.start + a.goal - 2.0 * center).norm(), 1e-9);  // antipodal goal
      double nearest = kInf;
      for (const AgentSpec& b : s.agents) {
        if (&a != &b) nearest = std::min(nearest, (a.start - b.start).norm());
      }
      nearest_sum += nearest;
    }
    // The Fibonacci lattice's nearest-neighbour distance is about the spacing.
    const double mean_nearest = nearest_sum / n;
    EXPECT_GT(mean_nearest, 0.8 * options.spacing);
    EXPECT_LT(mean_nearest, 1.3 * options.spacing);
  }
}

TEST(OrcaBenchmarkTest, EveryDroneOfTheDroneCaseHasTenNeighboursInItsProblem) {
  const OrcaBenchmarkOptions options;
  OrcaBenchmarkFlight flight(OrcaBenchmarkScenario(options, options.drone_case_agents, 1));
  ASSERT_EQ(flight.num_agents(), 64);
  ASSERT_EQ(flight.mpc().rows_per_stage(), 10);  // no obstacles: K ORCA rows per stage
  for (int step = 0; step < 4; ++step) {
    SCOPED_TRACE(step);
    const OrcaMpcResult& r = flight.Step();
    EXPECT_EQ(r.failures, 0);
    ASSERT_EQ(r.neighbors.size(), 64u);
    for (int i = 0; i < flight.num_agents(); ++i) {
      EXPECT_EQ(r.neighbors[static_cast<size_t>(i)], 10) << "drone " << i;
      const OcpQp& qp = flight.mpc().last_qp(i);
      ASSERT_EQ(qp.horizon(), 20);
      for (int k = 1; k <= qp.horizon(); ++k) EXPECT_EQ(ActiveRows(qp, k), 10) << i << ", " << k;
    }
    EXPECT_GT(flight.last_step_wall_s(), 0.0);
    EXPECT_GT(flight.last_min_clearance(), 0.0);
  }
  EXPECT_EQ(flight.steps(), 4);
  // The drones move: toward their antipodal goals, through the centre.
  const Scenario& s = flight.scenario();
  const State& x = flight.last_measured()[0];
  EXPECT_LT((Position(x) - s.agents[0].goal).norm(), (s.agents[0].start - s.agents[0].goal).norm());
}

TEST(OrcaBenchmarkTest, SmallRunReportsNeighboursRatiosAndTheReference) {
  OrcaBenchmarkOptions o;
  o.drone_case_agents = 16;
  o.drone_case_steps = 3;
  o.reference_drones = 2;
  o.sizes = {16, 32};
  o.threads = {1, 2};
  o.scaling_steps = 3;
  std::vector<std::string> messages;
  const OrcaBenchmarkResult r =
      RunOrcaBenchmark(o, [&](const std::string& m) { messages.push_back(m); });
  EXPECT_FALSE(messages.empty());

  const OrcaDroneCaseResult& d = r.drone_case;
  EXPECT_EQ(d.agents, 16);
  EXPECT_EQ(d.step_ms.count, 16 * 3);
  EXPECT_EQ(d.neighbors.mean, 10.0);
  EXPECT_EQ(d.min_neighbors, 10);
  EXPECT_EQ(d.full_problems, 48);
  EXPECT_EQ(d.fallbacks, 0);
  EXPECT_EQ(d.qp_ms.count, 48);
  EXPECT_GT(d.qp_iterations.mean, 0.0);
  EXPECT_GT(d.step_ms.p50, 0.0);
  EXPECT_EQ(d.reference_qp_ms.count, 2 * 3);
  EXPECT_EQ(d.candidate_qp_ms_same_problems.count, 2 * 3);
  EXPECT_EQ(d.reference_failures, 0);
  EXPECT_GT(d.reference_speedup, 0.0);
  EXPECT_GT(d.min_clearance_m, 0.0);
  ASSERT_FALSE(d.overrides.empty());
  EXPECT_EQ(d.overrides[0], "agents.0.count=16");

  ASSERT_EQ(r.scaling.size(), 4u);
  const int agents[] = {16, 16, 32, 32}, threads[] = {1, 2, 1, 2};
  for (size_t k = 0; k < r.scaling.size(); ++k) {
    const OrcaScalingRow& row = r.scaling[k];
    EXPECT_EQ(row.agents, agents[k]);
    EXPECT_EQ(row.threads, threads[k]);
    EXPECT_EQ(row.step_wall_ms.count, 3);
    EXPECT_EQ(row.drone_step_ms.count, 3 * row.agents);
    EXPECT_EQ(row.mean_neighbors, 10.0);
    EXPECT_EQ(row.fallbacks, 0);
    EXPECT_GT(row.growth, 0.0);
    EXPECT_GT(row.thread_speedup, 0.0);
  }
  EXPECT_EQ(r.scaling[0].growth, 1.0);
  EXPECT_EQ(r.scaling[1].growth, 1.0);
  EXPECT_EQ(r.scaling[0].thread_speedup, 1.0);
  EXPECT_EQ(r.scaling[2].thread_speedup, 1.0);
  EXPECT_DOUBLE_EQ(r.scaling[3].growth,
                   r.scaling[3].step_wall_ms.p50 / r.scaling[1].step_wall_ms.p50);
  EXPECT_DOUBLE_EQ(r.scaling[3].thread_speedup,
                   r.scaling[2].step_wall_ms.p50 / r.scaling[3].step_wall_ms.p50);
  // The flights do not depend on the thread count (only their speed does).
  EXPECT_EQ(r.scaling[0].min_clearance_m, r.scaling[1].min_clearance_m);

  const nlohmann::json j = nlohmann::json::parse(OrcaBenchmarkJson(r));
  for (const char* key :
       {"options", "target_median_ms", "prototype_step_ms", "drone_case", "scaling"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["drone_case"]["neighbors"]["mean"], 10.0);
  EXPECT_EQ(j["drone_case"]["reference"]["solver"], "ipopt");
  EXPECT_EQ(j["scaling"].size(), 4u);
  EXPECT_EQ(j["scaling"][3]["agents"], 32);
  EXPECT_TRUE(j["scaling"][3]["step_wall_ms"]["median"].is_number());
}

}  // namespace
}  // namespace swarmpc
