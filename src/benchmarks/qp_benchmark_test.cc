#include "swarmpc/benchmarks/qp_benchmark.h"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "swarmpc/control/tracking_mpc.h"
#include "swarmpc/dynamics/vehicle.h"

namespace swarmpc {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

bool BitEqual(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) return false;
  for (Eigen::Index i = 0; i < a.size(); ++i) {
    if (std::bit_cast<std::uint64_t>(a.data()[i]) != std::bit_cast<std::uint64_t>(b.data()[i])) {
      return false;
    }
  }
  return true;
}

/// Every field of two QPs, bit for bit (sizes included, so empty and 0-row fields differ).
::testing::AssertionResult QpBitEqual(const OcpQp& a, const OcpQp& b) {
  if (!BitEqual(a.x0, b.x0)) return ::testing::AssertionFailure() << "x0 differs";
  if (a.stages.size() != b.stages.size()) return ::testing::AssertionFailure() << "horizon";
  for (size_t k = 0; k < a.stages.size(); ++k) {
    const OcpQpStage &s = a.stages[k], &t = b.stages[k];
    const std::vector<
        std::pair<const char*, std::pair<const Eigen::MatrixXd*, const Eigen::MatrixXd*>>>
        matrices = {{"A", {&s.A, &t.A}}, {"B", {&s.B, &t.B}}, {"Q", {&s.Q, &t.Q}},
                    {"S", {&s.S, &t.S}}, {"R", {&s.R, &t.R}}, {"C", {&s.C, &t.C}},
                    {"D", {&s.D, &t.D}}};
    for (const auto& [name, m] : matrices) {
      if (!BitEqual(*m.first, *m.second)) {
        return ::testing::AssertionFailure() << "stage " << k << " " << name << " differs";
      }
    }
    const std::vector<
        std::pair<const char*, std::pair<const Eigen::VectorXd*, const Eigen::VectorXd*>>>
        vectors = {{"c", {&s.c, &t.c}},
                   {"q", {&s.q, &t.q}},
                   {"r", {&s.r, &t.r}},
                   {"x_lo", {&s.x_lo, &t.x_lo}},
                   {"x_hi", {&s.x_hi, &t.x_hi}},
                   {"u_lo", {&s.u_lo, &t.u_lo}},
                   {"u_hi", {&s.u_hi, &t.u_hi}},
                   {"d_lo", {&s.d_lo, &t.d_lo}},
                   {"d_hi", {&s.d_hi, &t.d_hi}},
                   {"x_soft_l2", {&s.x_soft_l2, &t.x_soft_l2}},
                   {"x_soft_l1", {&s.x_soft_l1, &t.x_soft_l1}},
                   {"d_soft_l2", {&s.d_soft_l2, &t.d_soft_l2}},
                   {"d_soft_l1", {&s.d_soft_l1, &t.d_soft_l1}}};
    for (const auto& [name, v] : vectors) {
      if (!BitEqual(*v.first, *v.second)) {
        return ::testing::AssertionFailure() << "stage " << k << " " << name << " differs";
      }
    }
  }
  return ::testing::AssertionSuccess();
}

QpBenchmarkSequenceOptions Steps(int steps) {
  QpBenchmarkSequenceOptions o;
  o.steps = steps;
  return o;
}

/// One shared sequence (IPOPT solves cost ~10 ms each at N = 10): N 10, 4 soft half-planes,
/// 45 steps (4.5 s: the drone meets the receding wall and the sliding side wall).
const QpBenchmarkSequence& SoftSequence() {
  static const QpBenchmarkSequence seq = GenerateQpBenchmarkSequence({10, 4, true}, Steps(45));
  return seq;
}

TEST(QpBenchmarkCaseTest, NamesAndStandardCases) {
  EXPECT_EQ((QpBenchmarkCase{20, 4, true}).Name(), "N20-g4-soft");
  EXPECT_EQ((QpBenchmarkCase{40, 4, false}).Name(), "N40-g4-hard");
  EXPECT_EQ((QpBenchmarkCase{10, 0, true}).Name(), "N10-g0");
  const std::vector<QpBenchmarkCase> cases = StandardQpBenchmarkCases({10, 20, 40});
  ASSERT_EQ(cases.size(), 9u);
  EXPECT_EQ(cases[4].Name(), "N20-g4-soft");
  EXPECT_FALSE((QpBenchmarkCase{0, 4, true}).IsValid(nullptr));
  EXPECT_FALSE((QpBenchmarkCase{10, 5, true}).IsValid(nullptr));
  EXPECT_THROW(GenerateQpBenchmarkSequence({10, 5, true}, Steps(1)), std::invalid_argument);
  QpBenchmarkSequenceOptions bad = Steps(1);
  bad.generator = "no-such-backend";
  EXPECT_THROW(GenerateQpBenchmarkSequence({10, 4, true}, bad), std::invalid_argument);
}

TEST(QpBenchmarkHalfPlanesTest, UnitNormalsAndDocumentedMotion) {
  for (double t : {0.0, 3.0, 7.0, 12.0}) {
    const std::vector<PositionHalfPlane> planes = QpBenchmarkHalfPlanes(t);
    ASSERT_EQ(planes.size(), 4u);
    for (const PositionHalfPlane& p : planes) EXPECT_NEAR(p.normal.norm(), 1.0, 1e-15);
    // The start is inside all of them at t = 0 and the goal is cut by the ceiling always.
    if (t == 0.0) {
      for (const PositionHalfPlane& p : planes) {
        EXPECT_LT(p.normal.dot(kQpBenchmarkStart), p.offset);
      }
    }
    EXPECT_GT(planes[2].normal.dot(kQpBenchmarkGoal), planes[2].offset);
  }
  EXPECT_DOUBLE_EQ(QpBenchmarkHalfPlanes(2.0)[0].offset, 1.5 + 1.6);
  EXPECT_DOUBLE_EQ(QpBenchmarkHalfPlanes(20.0)[1].offset, -0.5);
  // The gate stops at t = 7 s.
  EXPECT_TRUE(QpBenchmarkHalfPlanes(7.0)[3].normal.isApprox(QpBenchmarkHalfPlanes(9.0)[3].normal));
}

TEST(QpBenchmarkSequenceTest, InstancesAreTheTrackingQpPlusHalfPlanes) {
  const QpBenchmarkSequence& seq = SoftSequence();
  ASSERT_EQ(seq.instances.size(), 45u);
  TrackingMpcOptions mpc_options;
  mpc_options.horizon = 10;
  const TrackingMpc mpc(FireflyParams(), mpc_options);
  const OcpQp& base = mpc.qp();
  for (size_t i = 0; i < seq.instances.size(); ++i) {
    const OcpQp& qp = seq.instances[i];
    std::string error;
    ASSERT_TRUE(qp.IsValid(&error)) << "step " << i << ": " << error;
    ASSERT_EQ(qp.horizon(), 10);
    EXPECT_EQ(qp.stages[0].ng(), 0);
    for (int k = 0; k <= 10; ++k) {
      const OcpQpStage& st = qp.stages[static_cast<size_t>(k)];
      // The tracking MPC's dynamics, weights and bounds, untouched.
      EXPECT_TRUE(BitEqual(st.A, base.stages[static_cast<size_t>(k)].A));
      EXPECT_TRUE(BitEqual(st.Q, base.stages[static_cast<size_t>(k)].Q));
      EXPECT_TRUE(BitEqual(st.R, base.stages[static_cast<size_t>(k)].R));
      EXPECT_TRUE(BitEqual(st.u_hi, base.stages[static_cast<size_t>(k)].u_hi));
      if (k == 0) continue;
      ASSERT_EQ(st.ng(), 4);
      EXPECT_EQ(st.d_soft_l2, Eigen::VectorXd::Constant(4, 1e4));
      EXPECT_EQ(st.d_soft_l1, Eigen::VectorXd::Constant(4, 1e3));
      EXPECT_TRUE((st.d_lo.array() == -kInf).all());
      EXPECT_TRUE(st.D.isZero());
      const std::vector<PositionHalfPlane> planes =
          QpBenchmarkHalfPlanes(0.1 * static_cast<double>(i) + 0.1 * k);
      for (int j = 0; j < 4; ++j) {
        EXPECT_EQ(st.C.row(j).head<3>().transpose(), planes[static_cast<size_t>(j)].normal);
        EXPECT_TRUE(st.C.row(j).tail<9>().isZero());
        EXPECT_EQ(st.d_hi[j], planes[static_cast<size_t>(j)].offset);
      }
    }
    // Reference: hover at the goal.
    EXPECT_TRUE(qp.stages[3].q.isApprox(-(qp.stages[3].Q.col(0) * kQpBenchmarkGoal.x() +
                                          qp.stages[3].Q.col(1) * kQpBenchmarkGoal.y() +
                                          qp.stages[3].Q.col(2) * kQpBenchmarkGoal.z())));
  }
  EXPECT_EQ(seq.instances[0].x0.head<3>(), kQpBenchmarkStart);
  EXPECT_TRUE(seq.instances[0].x0.tail<9>().isZero());
}

TEST(QpBenchmarkSequenceTest, ClosedLoopMovesAndHalfPlanesBecomeActive) {
  const QpBenchmarkSequence& seq = SoftSequence();
  EXPECT_EQ(seq.generator_failures, 0);
  int steps_with_active_rows = 0;
  for (size_t i = 0; i < seq.instances.size(); ++i) {
    EXPECT_TRUE(seq.generator_summaries[i].ok()) << "step " << i;
    if (seq.active_rows[i] > 0) ++steps_with_active_rows;
    EXPECT_EQ(seq.active_rows[i],
              CountActiveGeneralRows(seq.instances[i], seq.generator_solutions[i]));
  }
  // The walls are met: many steps have active half-planes, but not all.
  EXPECT_GE(steps_with_active_rows, 10);
  EXPECT_LT(steps_with_active_rows, 45);
  // The drone advanced toward the goal and stayed behind the receding wall (within the soft
  // rows' tiny violation).
  const Eigen::VectorXd& x_last = seq.instances.back().x0;
  EXPECT_GT(x_last[kX], 2.0);
  EXPECT_LT(x_last[kX], QpBenchmarkHalfPlanes(4.4)[0].offset + 1e-3);
  // Every step's x0 differs from the previous one: the state is propagated.
  for (size_t i = 1; i < seq.instances.size(); ++i) {
    EXPECT_FALSE(BitEqual(seq.instances[i].x0, seq.instances[i - 1].x0));
  }
}

TEST(QpBenchmarkSequenceTest, HardHalfPlanesStayFeasible) {
  QpBenchmarkSequenceOptions o = Steps(45);
  o.plant = QpBenchmarkPlant::kLinear;
  const QpBenchmarkSequence seq = GenerateQpBenchmarkSequence({10, 4, false}, o);
  EXPECT_EQ(seq.generator_failures, 0);
  int active = 0;
  for (size_t i = 0; i < seq.instances.size(); ++i) {
    EXPECT_EQ(seq.instances[i].stages[1].d_soft_l2.size(), 0);
    active += seq.active_rows[i] > 0;
  }
  EXPECT_GE(active, 10);
}

TEST(QpBenchmarkSequenceTest, Deterministic) {
  const QpBenchmarkSequence a = GenerateQpBenchmarkSequence({10, 4, true}, Steps(8));
  const QpBenchmarkSequence b = GenerateQpBenchmarkSequence({10, 4, true}, Steps(8));
  ASSERT_EQ(a.instances.size(), 8u);
  for (size_t i = 0; i < 8; ++i) {
    EXPECT_TRUE(QpBitEqual(a.instances[i], b.instances[i])) << "step " << i;
    EXPECT_TRUE(QpBitEqual(a.instances[i], SoftSequence().instances[i])) << "step " << i;
  }
}

TEST(QpBenchmarkShiftTest, ShiftsEveryListByOneStageWhereSizesAgree) {
  OcpQpSolution s;
  for (int k = 0; k <= 3; ++k) s.x.push_back(Eigen::VectorXd::Constant(2, k));
  for (int k = 0; k < 3; ++k) s.u.push_back(Eigen::VectorXd::Constant(1, 10 + k));
  s.lam_g = {Eigen::VectorXd(), Eigen::VectorXd::Constant(1, 1), Eigen::VectorXd::Constant(1, 2),
             Eigen::VectorXd::Constant(1, 3)};
  s.lam_u = {Eigen::VectorXd::Constant(1, 0), Eigen::VectorXd::Constant(1, 1),
             Eigen::VectorXd::Constant(1, 2), Eigen::VectorXd()};
  ShiftOcpQpSolution(Eigen::VectorXd::Constant(2, -1), &s);
  EXPECT_EQ(s.x[0], Eigen::VectorXd::Constant(2, -1));
  EXPECT_EQ(s.x[1], Eigen::VectorXd::Constant(2, 2));
  EXPECT_EQ(s.x[3], Eigen::VectorXd::Constant(2, 3));
  EXPECT_EQ(s.u[0], Eigen::VectorXd::Constant(1, 11));
  EXPECT_EQ(s.u[2], Eigen::VectorXd::Constant(1, 12));
  EXPECT_EQ(s.lam_g[0].size(), 0);
  EXPECT_EQ(s.lam_g[1], Eigen::VectorXd::Constant(1, 2));
  EXPECT_EQ(s.lam_g[3], Eigen::VectorXd::Constant(1, 3));
  EXPECT_EQ(s.lam_u[1], Eigen::VectorXd::Constant(1, 2));
  EXPECT_EQ(s.lam_u[2], Eigen::VectorXd::Constant(1, 2));
  EXPECT_EQ(s.lam_u[3].size(), 0);
}

TEST(QpBenchmarkDumpTest, RoundTripsBitExactly) {
  OcpQp qp = SoftSequence().instances[20];
  // Make sure the awkward values are there: infinities, negative zero, tiny and huge numbers.
  qp.stages[1].x_lo[0] = -kInf;
  qp.stages[1].x_hi[0] = kInf;
  qp.stages[2].c[0] = -0.0;
  qp.stages[2].c[1] = 4.9406564584124654e-324;
  qp.stages[2].c[2] = 1.7976931348623157e308;
  qp.stages[2].c[3] = 0.1 + 0.2;
  std::stringstream text;
  WriteOcpQpDump(qp, text, "a comment\nover two lines");
  OcpQp back;
  std::string error;
  ASSERT_TRUE(ReadOcpQpDump(text, &back, &error)) << error;
  EXPECT_TRUE(QpBitEqual(qp, back));
  EXPECT_TRUE(std::signbit(back.stages[2].c[0]));
  EXPECT_TRUE(back.IsValid(&error)) << error;
  // The stage-0 empty state bounds and the last stage's empty A stay empty.
  EXPECT_EQ(back.stages[0].x_lo.size(), qp.stages[0].x_lo.size());
  EXPECT_EQ(back.stages.back().A.size(), 0);
}

TEST(QpBenchmarkDumpTest, RejectsMalformedInputWithLineNumbers) {
  std::stringstream text;
  WriteOcpQpDump(SoftSequence().instances[0], text);
  std::string good = text.str();
  OcpQp qp;
  std::string error;
  {
    std::istringstream in("swarmpc-ocp-qp 2\n");
    EXPECT_FALSE(ReadOcpQpDump(in, &qp, &error));
    EXPECT_NE(error.find("version"), std::string::npos) << error;
  }
  {
    std::string bad = good;
    bad.replace(bad.find("x0 12 0"), 7, "x0 12 zz");
    std::istringstream in(bad);
    EXPECT_FALSE(ReadOcpQpDump(in, &qp, &error));
    EXPECT_EQ(error.rfind("line 3: expected a number, got 'zz'", 0), 0u) << error;
  }
  {
    std::istringstream in(good.substr(0, good.size() / 2));
    EXPECT_FALSE(ReadOcpQpDump(in, &qp, &error));
    EXPECT_NE(error.find("line"), std::string::npos);
  }
  {
    std::istringstream in(good + "extra\n");
    EXPECT_FALSE(ReadOcpQpDump(in, &qp, &error));
    EXPECT_NE(error.find("after 'end'"), std::string::npos) << error;
  }
}

TEST(QpBenchmarkDumpTest, WritesOneFilePerInstanceAndTheGeneratorCsv) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / "swarmpc_qp_benchmark_dump_test";
  std::filesystem::remove_all(dir);
  QpBenchmarkSequence seq = SoftSequence();
  seq.instances.resize(3);
  seq.generator_solutions.resize(3);
  seq.generator_summaries.resize(3);
  seq.active_rows.resize(3);
  std::string error;
  ASSERT_TRUE(WriteQpBenchmarkDump(seq, dir.string(), &error)) << error;
  for (int i = 0; i < 3; ++i) {
    std::ifstream in(dir / "N10-g4-soft" / ("step_00" + std::to_string(i) + ".txt"));
    ASSERT_TRUE(in.good()) << i;
    OcpQp qp;
    ASSERT_TRUE(ReadOcpQpDump(in, &qp, &error)) << error;
    EXPECT_TRUE(QpBitEqual(qp, seq.instances[static_cast<size_t>(i)]));
  }
  std::ifstream csv(dir / "N10-g4-soft" / "generator.csv");
  std::string header, row;
  std::getline(csv, header);
  EXPECT_EQ(header, "step,status,iterations,objective,u0_0,u0_1,u0_2,u0_3,active_rows");
  int rows = 0;
  while (std::getline(csv, row)) {
    EXPECT_EQ(row.rfind(std::to_string(rows) + ",solved,", 0), 0u) << row;
    ++rows;
  }
  EXPECT_EQ(rows, 3);
  std::filesystem::remove_all(dir);
}

TEST(QpBenchmarkRunTest, SameBackendTwiceAgreesAndJsonHasTheFields) {
  QpBenchmarkSequence seq = SoftSequence();
  seq.instances.resize(6);
  std::vector<QpBenchmarkResult> results;
  for (bool warm : {false, true}) {
    QpBenchmarkRunOptions o;
    o.warm_start = warm;
    const QpBenchmarkResult r = RunQpBenchmark(seq, "ipopt", "ipopt", o);
    EXPECT_EQ(r.name, warm ? "N10-g4-soft-warm" : "N10-g4-soft-cold");
    EXPECT_EQ(r.steps, 6);
    // The candidate makes `candidate_passes` (3) timed passes, the reference one; the
    // per-instance lists are the first pass's.
    EXPECT_EQ(r.candidate.solve_ms.size(), 18u);
    EXPECT_EQ(r.reference.solve_ms.size(), 6u);
    for (const QpBackendStats* s : {&r.candidate, &r.reference}) {
      EXPECT_EQ(s->solver, "ipopt");
      ASSERT_EQ(s->iterations.size(), 6u);
      ASSERT_EQ(s->status.size(), 6u);
      EXPECT_EQ(s->failures, 0);
      EXPECT_GT(s->median_ms, 0.0);
      EXPECT_GE(s->p95_ms, s->median_ms);
      EXPECT_GE(s->max_ms, s->p95_ms);
      EXPECT_GT(s->mean_iterations, 0.0);
      EXPECT_EQ(s->flops_per_iteration, 0.0);  // known for the riccati backend only
    }
    EXPECT_EQ(r.compared, 6);
    // The same deterministic backend on the same instances: the same answers.
    EXPECT_LT(r.max_objective_rel_diff, 1e-12);
    EXPECT_LT(r.max_first_input_diff, 1e-12);
    EXPECT_GT(r.speedup, 0.0);
    results.push_back(r);
  }
  // Warm starts help IPOPT (its warm start takes the shifted primal-dual point).
  EXPECT_LT(results[1].candidate.mean_iterations, results[0].candidate.mean_iterations);
  EXPECT_THROW(RunQpBenchmark(seq, "no-such-backend", "ipopt", {}), std::invalid_argument);
  QpBenchmarkRunOptions no_pass;
  no_pass.candidate_passes = 0;
  EXPECT_THROW(RunQpBenchmark(seq, "ipopt", "ipopt", no_pass), std::invalid_argument);

  const nlohmann::json j = nlohmann::json::parse(QpBenchmarkJson(results));
  ASSERT_TRUE(j.contains("cases"));
  ASSERT_EQ(j["cases"].size(), 2u);
  for (const auto& c : j["cases"]) {
    for (const char* key : {"name", "horizon", "constraints_per_stage", "soft", "warm_start",
                            "swarmpc", "ipopt", "speedup"}) {
      EXPECT_TRUE(c.contains(key)) << key;
    }
    for (const char* backend : {"swarmpc", "ipopt"}) {
      for (const char* key : {"median_ms", "p95_ms", "iterations"}) {
        EXPECT_TRUE(c[backend].contains(key)) << backend << "." << key;
        EXPECT_TRUE(c[backend][key].is_number()) << backend << "." << key;
      }
    }
    EXPECT_EQ(c["horizon"], 10);
    EXPECT_EQ(c["constraints_per_stage"], 4);
    EXPECT_EQ(c["soft"], true);
  }
  EXPECT_EQ(j["cases"][0]["warm_start"], false);
  EXPECT_EQ(j["cases"][1]["warm_start"], true);
}

}  // namespace
}  // namespace swarmpc
