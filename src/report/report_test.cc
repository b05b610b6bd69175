#include "swarmpc/report/report.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "swarmpc/io/run_output.h"
#include "swarmpc/io/run_record.h"
#include "swarmpc/report/figures.h"
#include "swarmpc/report/html_report.h"
#include "swarmpc/report/run_series.h"
#include "swarmpc/scenario/builtin_scenarios.h"
#include "swarmpc/sim/runner.h"

namespace swarmpc {
namespace {

namespace fs = std::filesystem;

// Two drones flying towards each other along x at z = 2 past a box, 2 s at 10 Hz.
struct Fixture {
  Scenario scenario;
  RunResult result;
};

Fixture MakeFixture() {
  Fixture f;
  Scenario& s = f.scenario;
  s.name = "two-drones";
  s.source = "test";
  s.duration = 2.0;
  s.vehicle.body_radius = 0.25;
  s.vehicle.rotors = RotorRing(4, 0.2, 0.785, 1);
  s.vehicle.max_rotor_speed = 800;
  s.controller.horizon = 3;
  s.world.obstacles.push_back(
      {ObstacleSpec::Kind::kBox, Polytope::Box(Vec3(0, 3, 2), Vec3(2, 2, 2))});
  s.agents.push_back({"a", Vec3(-2, 0, 2), Vec3(2, 0, 2), 0});
  s.agents.push_back({"b", Vec3(2, 0, 2), Vec3(-2, 0, 2), 0});
  for (int k = 0; k < 20; ++k) {
    TickRecord tick;
    tick.time = 0.1 * k;
    for (int i = 0; i < 2; ++i) {
      TrajectorySample t;
      t.time = 0.1 * k;
      t.agent = i;
      const double x = (i == 0 ? -2 : 2) + (i == 0 ? 1 : -1) * 0.1 * k;
      t.truth.head<3>() = Vec3(x, 0, 2);
      t.truth[kVx] = i == 0 ? 1 : -1;
      t.measured = t.truth;
      t.rotor_speeds = {400, 400, 400, k == 5 ? 800.0 : 500.0};
      for (int h = 1; h <= 3; ++h) t.predicted_positions.push_back(Vec3(x + 0.1 * h, 0.01 * h, 2));
      f.result.trajectory.push_back(t);
      tick.solve_ms.push_back(1.0 + k + i);
    }
    tick.step_wall_ms = 5;
    f.result.ticks.push_back(tick);
  }
  f.result.metrics.scenario = s.name;
  f.result.metrics.controller = "tracking";
  f.result.metrics.agents = 2;
  f.result.metrics.agent_outcomes = {{"a", true, 1.0, 0.1}, {"b", true, 1.0, 0.1}};
  return f;
}

fs::path TempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("swarmpc_report_test_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(RunSeriesTest, ClearancesSpeedsAndSaturationAtEachTick) {
  const Fixture f = MakeFixture();
  const RunSeries s = ComputeRunSeries(MakeRunRecord(f.scenario, f.result));
  ASSERT_EQ(s.num_ticks, 20);
  ASSERT_EQ(s.num_agents, 2);
  // Tick 10: a at x = -1, b at x = 1 → centres 2 m apart, surfaces 2 − 2·0.25 = 1.5 m.
  EXPECT_NEAR(s.min_agent_clearance[10], 1.5, 1e-12);
  // The box spans y ∈ [2, 4] at x ∈ [-1, 1]: a drone on y = 0 under it is 2 m − 0.25 m away.
  EXPECT_NEAR(s.min_obstacle_clearance[10], 1.75, 1e-9);
  EXPECT_NEAR(s.speed[10 * 2], 1.0, 1e-12);
  EXPECT_NEAR(s.rotor_fraction[0], 500.0 / 800.0, 1e-12);
  EXPECT_EQ(s.saturated_count[5], 2);  // a rotor at Ω_max on both drones
  EXPECT_EQ(s.saturated_count[4], 0);
  EXPECT_NEAR(s.solve_ms_max[3], 5.0, 1e-12);
  EXPECT_EQ(s.solve_ms_all.size(), 40u);
}

TEST(RunRecordTest, RoundTripsThroughTheRunFiles) {
  const Fixture f = MakeFixture();
  const fs::path dir = TempDir("roundtrip");
  WriteRunOutputs(dir.string(), f.scenario, f.result);
  const RunRecord r = ReadRunRecord(dir.string());
  EXPECT_EQ(r.scenario, "two-drones");
  EXPECT_EQ(r.rotors, 4);
  ASSERT_EQ(r.agents.size(), 2u);
  EXPECT_EQ(r.agents[1].name, "b");
  EXPECT_NEAR(r.agents[0].shape.radii.x(), 0.25, 1e-12);
  ASSERT_EQ(r.obstacles.size(), 1u);
  EXPECT_EQ(r.obstacles[0].vertices().size(), 8u);
  ASSERT_EQ(r.samples.size(), 40u);
  EXPECT_NEAR(r.samples[21].truth.x(), f.result.trajectory[21].truth.x(), 1e-8);
  ASSERT_EQ(r.samples[21].predicted_positions.size(), 3u);
  EXPECT_NEAR(r.samples[21].predicted_positions[2].y(), 0.03, 1e-9);
  ASSERT_EQ(r.ticks.size(), 20u);
  EXPECT_EQ(r.ticks[3].solve_ms, (std::vector<double>{4.0, 5.0}));
  EXPECT_NE(r.metrics_json.find("\"scenario\": \"two-drones\""), std::string::npos);
}

TEST(RunRecordTest, MissingFileNamesTheFile) {
  const fs::path dir = TempDir("missing");
  try {
    ReadRunRecord(dir.string());
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("metrics.json"), std::string::npos) << e.what();
  }
}

TEST(FiguresTest, WritesEverySvgAndPngAtTheRequestedSize) {
  const Fixture f = MakeFixture();
  const RunRecord r = MakeRunRecord(f.scenario, f.result);
  const fs::path dir = TempDir("figures");
  FigureOptions options;
  options.width_pt = 400;
  options.height_pt = 300;
  options.png_scale = 1.5;
  const auto files = WriteFigures(r, ComputeRunSeries(r), dir.string(), options);
  ASSERT_EQ(files.size(), 2 * FigureNames().size());
  for (const std::string& name : FigureNames()) {
    const std::string png = Slurp(dir / (name + ".png"));
    ASSERT_GT(png.size(), 1000u) << name;
    EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8)) << name;
    // IHDR: big-endian width and height at bytes 16 and 20.
    auto be32 = [&](size_t at) {
      return static_cast<unsigned>(static_cast<unsigned char>(png[at])) << 24 |
             static_cast<unsigned char>(png[at + 1]) << 16 |
             static_cast<unsigned char>(png[at + 2]) << 8 | static_cast<unsigned char>(png[at + 3]);
    };
    EXPECT_EQ(be32(16), 600u) << name;
    EXPECT_EQ(be32(20), 450u) << name;
    const std::string svg = Slurp(dir / (name + ".svg"));
    EXPECT_EQ(svg.rfind("<?xml", 0), 0u) << name;
    EXPECT_NE(svg.find("width=\"400pt\" height=\"300pt\""), std::string::npos) << name;
    EXPECT_GT(svg.size(), 2000u) << name;
  }
}

TEST(HtmlReportTest, IsOneSelfContainedPageWithTheRunData) {
  const Fixture f = MakeFixture();
  const RunRecord r = MakeRunRecord(f.scenario, f.result);
  const std::string page = RenderHtmlReport(r, ComputeRunSeries(r));
  EXPECT_EQ(page.rfind("<!doctype html>", 0), 0u);
  for (const char* key : {"{{TITLE}}", "{{DATA}}", "{{SCRIPT}}"}) {
    EXPECT_EQ(page.find(key), std::string::npos) << key;
  }
  // ...no external resource is referenced (scripts, styles, images are inline)...
  for (const char* ref : {"<script src", "<link", "<img src=\"http", "@import"}) {
    EXPECT_EQ(page.find(ref), std::string::npos) << ref;
  }
  EXPECT_NE(page.find("default-src 'none'"), std::string::npos);  // and CSP forbids fetching
  EXPECT_NE(page.find("\"horizon_steps\":3"), std::string::npos);
  EXPECT_NE(page.find("\"ticks\":20"), std::string::npos);
  EXPECT_NE(page.find("swarmpcReport"), std::string::npos);  // the bundled script
}

TEST(ReportTest, RegeneratesAllOutputsFromTheRunDirectory) {
  const Fixture f = MakeFixture();
  const fs::path dir = TempDir("regenerate");
  WriteRunOutputs(dir.string(), f.scenario, f.result);
  const ReportFiles files = RegenerateReport(dir.string());
  EXPECT_TRUE(fs::exists(dir / "report.html"));
  EXPECT_EQ(files.html_bytes, static_cast<long>(fs::file_size(dir / "report.html")));
  EXPECT_EQ(files.figures.size(), 2 * FigureNames().size());
  EXPECT_EQ(files.mcap_summary.messages, 1 + 20 * (3 + 2));
  EXPECT_EQ(files.mcap_summary.channels, 6);
  // Same inputs, same bytes.
  const std::string first = Slurp(dir / "report.html");
  RegenerateReport(dir.string());
  EXPECT_EQ(Slurp(dir / "report.html"), first);
}

TEST(RunRecordTest, RunnerRecordsPredictedHorizonsAndTickTimes) {
  const Scenario s = LoadScenario("single-hover", {{"duration", "1"}});
  const RunResult r = RunScenario(s);
  ASSERT_EQ(r.ticks.size(), static_cast<size_t>(r.metrics.controller_ticks));
  ASSERT_EQ(r.trajectory.size(), r.ticks.size());
  long solves = 0;
  for (const TickRecord& t : r.ticks) solves += static_cast<long>(t.solve_ms.size());
  EXPECT_EQ(solves, r.metrics.solve_time_ms.count);
  for (const TrajectorySample& sample : r.trajectory) {
    if (!sample.fallback) {
      EXPECT_EQ(sample.predicted_positions.size(), static_cast<size_t>(s.controller.horizon));
    }
  }
}

}  // namespace
}  // namespace swarmpc
