#include "swarmpc/report/report.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>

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

// The message of the error ReadRunRecord(dir) throws ("" and a test failure when it does not).
std::string ReadRunRecordError(const fs::path& dir) {
  try {
    ReadRunRecord(dir.string());
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  ADD_FAILURE() << "ReadRunRecord(" << dir << ") did not throw";
  return "";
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
  const std::string error = ReadRunRecordError(TempDir("missing"));
  EXPECT_NE(error.find("metrics.json"), std::string::npos) << error;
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

// The built-in `uncooperative` (6 drones, 3 wandering spheres) shortened to 3 s, flown once.
const std::pair<Scenario, RunResult>& UncooperativeRun() {
  static const std::pair<Scenario, RunResult> run = [] {
    Scenario s = LoadScenario("uncooperative", {{"duration", "3"}});
    RunResult r = RunScenario(s);
    return std::make_pair(std::move(s), std::move(r));
  }();
  return run;
}

// Splits one CSV line at commas.
std::vector<std::string> CsvFields(const std::string& line) {
  std::vector<std::string> fields;
  std::stringstream in(line);
  for (std::string f; std::getline(in, f, ',');) fields.push_back(f);
  return fields;
}

// The float32 array stored base64-encoded under `"key":"…"` in the report page.
std::vector<float> PageFloats(const std::string& page, const std::string& key) {
  const std::string marker = "\"" + key + "\":\"";
  const size_t at = page.find(marker);
  if (at == std::string::npos) return {};
  const size_t begin = at + marker.size(), end = page.find('"', begin);
  std::string bytes;
  unsigned buffer = 0;
  int bits = 0;
  for (size_t i = begin; i < end && page[i] != '='; ++i) {
    const char* alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    buffer = buffer << 6 | static_cast<unsigned>(std::strchr(alphabet, page[i]) - alphabet);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      bytes += static_cast<char>((buffer >> bits) & 0xFF);
    }
  }
  std::vector<float> out(bytes.size() / 4);
  std::memcpy(out.data(), bytes.data(), out.size() * 4);
  return out;
}

TEST(MovingObstacleOutputTest, RunnerRecordsEveryObstacleAtEveryTick) {
  const auto& [scenario, result] = UncooperativeRun();
  ASSERT_EQ(scenario.world.moving_obstacles.size(), 3u);
  const int ticks = result.metrics.controller_ticks;
  EXPECT_EQ(ticks, 30);
  ASSERT_EQ(result.moving_obstacles.size(), 3u * ticks);
  for (size_t i = 0; i < result.moving_obstacles.size(); ++i) {
    const MovingObstacleSample& m = result.moving_obstacles[i];
    EXPECT_EQ(m.obstacle, static_cast<int>(i % 3));
    EXPECT_NEAR(m.time, result.ticks[i / 3].time, 1e-12);  // tick-major, at the tick's start
  }
  // Each starts at its first waypoint, and they move: walker-a heads +x at about 1 m/s.
  for (int m = 0; m < 3; ++m) {
    EXPECT_NEAR(
        (result.moving_obstacles[m].position - scenario.world.moving_obstacles[m].path[0]).norm(),
        0.0, 1e-9);
  }
  const MovingObstacleSample& last_a = result.moving_obstacles[3 * (ticks - 1)];
  EXPECT_GT(last_a.position.x() - result.moving_obstacles[0].position.x(), 1.0);
  // Every tick's recorded velocity is the field's true velocity (finite, bounded).
  for (const MovingObstacleSample& m : result.moving_obstacles) {
    EXPECT_TRUE(m.velocity.allFinite());
    EXPECT_LT(m.velocity.norm(), 10.0);
  }
  // Not recorded without the trajectory.
  RunOptions options;
  options.record_trajectory = false;
  Scenario short_run = scenario;
  short_run.duration = 0.3;
  EXPECT_TRUE(RunScenario(short_run, options).moving_obstacles.empty());
}

TEST(MovingObstacleOutputTest, CsvHasOneRowPerObstaclePerTickMatchingTheRun) {
  const auto& [scenario, result] = UncooperativeRun();
  const fs::path dir = TempDir("moving_csv");
  WriteRunOutputs(dir.string(), scenario, result);
  std::ifstream in(dir / "moving_obstacles.csv");
  ASSERT_TRUE(in) << "no moving_obstacles.csv";
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  EXPECT_EQ(line, "time_s,obstacle,name,x,y,z,vx,vy,vz");
  size_t row = 0;
  while (std::getline(in, line)) {
    const std::vector<std::string> f = CsvFields(line);
    ASSERT_EQ(f.size(), 9u) << line;
    ASSERT_LT(row, result.moving_obstacles.size());
    const MovingObstacleSample& m = result.moving_obstacles[row];
    EXPECT_NEAR(std::stod(f[0]), m.time, 1e-9) << line;
    EXPECT_EQ(std::stoi(f[1]), m.obstacle) << line;
    EXPECT_EQ(f[2], scenario.world.moving_obstacles[m.obstacle].name) << line;
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(std::stod(f[3 + c]), m.position[c], 1e-7) << line;
      EXPECT_NEAR(std::stod(f[6 + c]), m.velocity[c], 1e-7) << line;
    }
    ++row;
  }
  EXPECT_EQ(row, 3u * static_cast<size_t>(result.metrics.controller_ticks));
  EXPECT_EQ(row, result.moving_obstacles.size());

  // run.json describes them: name, shape, radius, path, motion parameters.
  const nlohmann::json run = nlohmann::json::parse(Slurp(dir / "run.json"));
  const nlohmann::json& moving = run.at("world").at("moving_obstacles");
  ASSERT_EQ(moving.size(), 3u);
  EXPECT_EQ(moving[1].at("name"), "walker-b");
  EXPECT_EQ(moving[1].at("shape"), "sphere");
  EXPECT_DOUBLE_EQ(moving[1].at("radius_m").get<double>(), 0.5);
  EXPECT_EQ(moving[1].at("path"), nlohmann::json::parse("[[5.0, 0.0, 3.0], [-5.0, 0.0, 3.0]]"));
  EXPECT_DOUBLE_EQ(moving[1].at("speed_m_s").get<double>(), 1.0);
  EXPECT_EQ(moving[1].at("deviation").at("model"), "random-walk");
  EXPECT_DOUBLE_EQ(moving[1].at("deviation").at("sigma").get<double>(), 0.6);

  // A run without moving obstacles into the same directory leaves no stale file behind.
  const Fixture f = MakeFixture();
  WriteRunOutputs(dir.string(), f.scenario, f.result);
  EXPECT_FALSE(fs::exists(dir / "moving_obstacles.csv"));
  EXPECT_TRUE(ReadRunRecord(dir.string()).moving_obstacles.empty());
}

TEST(MovingObstacleOutputTest, RunRecordRoundTripsThemAndTheReportShowsThem) {
  const auto& [scenario, result] = UncooperativeRun();
  const fs::path dir = TempDir("moving_record");
  WriteRunOutputs(dir.string(), scenario, result);
  const RunRecord r = ReadRunRecord(dir.string());
  ASSERT_EQ(r.moving_obstacles.size(), 3u);
  for (int m = 0; m < 3; ++m) {
    const MovingObstacleSpec &got = r.moving_obstacles[m],
                             &want = scenario.world.moving_obstacles[m];
    EXPECT_EQ(got.name, want.name);
    EXPECT_EQ(got.shape, MovingObstacleSpec::Shape::kSphere);
    EXPECT_DOUBLE_EQ(got.radius, want.radius);
    ASSERT_EQ(got.path.size(), want.path.size());
    EXPECT_EQ(got.path[1], want.path[1]);
    EXPECT_EQ(got.deviation, MovingObstacleSpec::Deviation::kRandomWalk);
    EXPECT_DOUBLE_EQ(got.time_constant, want.time_constant);
  }
  ASSERT_EQ(r.moving_samples.size(), result.moving_obstacles.size());
  for (size_t i = 0; i < r.moving_samples.size(); ++i) {
    EXPECT_EQ(r.moving_samples[i].obstacle, result.moving_obstacles[i].obstacle);
    EXPECT_NEAR(r.moving_samples[i].time, result.moving_obstacles[i].time, 1e-9);
    EXPECT_NEAR((r.moving_samples[i].position - result.moving_obstacles[i].position).norm(), 0.0,
                1e-7);
    EXPECT_NEAR((r.moving_samples[i].velocity - result.moving_obstacles[i].velocity).norm(), 0.0,
                1e-7);
  }

  // The page carries their shapes and paths, and their positions per tick ([K][M][3] float32).
  const RunSeries series = ComputeRunSeries(r);
  const std::string page = RenderHtmlReport(r, series);
  EXPECT_NE(page.find("\"moving_obstacles\":[{\"color\":\"#c2185b\",\"name\":\"walker-a\","),
            std::string::npos);
  EXPECT_NE(page.find("\"shape\":{\"radius\":0.5,\"type\":\"sphere\"}"), std::string::npos);
  const std::vector<float> position = PageFloats(page, "moving_position");
  ASSERT_EQ(position.size(), static_cast<size_t>(series.num_ticks) * 3 * 3);
  for (size_t i = 0; i < r.moving_samples.size(); ++i) {
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(position[3 * i + c], r.moving_samples[i].position[c], 1e-5);
    }
  }

  // The MCAP scene has them (one entity per obstacle per tick in the existing messages), and
  // the trajectory figures draw their traces dashed.
  const ReportFiles files = RegenerateReport(dir.string());
  EXPECT_EQ(files.mcap_summary.messages, 1 + series.num_ticks * (3 + 6));
  const std::string mcap = Slurp(dir / "run.mcap");
  size_t entities = 0;
  for (size_t at = mcap.find("moving/walker-c"); at != std::string::npos;
       at = mcap.find("moving/walker-c", at + 1)) {
    ++entities;
  }
  EXPECT_EQ(entities, static_cast<size_t>(series.num_ticks));
  EXPECT_NE(mcap.find("moving_path/walker-c"), std::string::npos);
  for (const char* figure : {"top_view.svg", "trajectories_3d.svg"}) {
    EXPECT_NE(Slurp(dir / "figures" / figure).find("stroke-dasharray"), std::string::npos)
        << figure;
  }
}

TEST(MovingObstacleOutputTest, PolytopeBodyRoundTripsAboutItsReferencePoint) {
  Fixture f = MakeFixture();
  MovingObstacleSpec box;
  box.name = "crate";
  box.shape = MovingObstacleSpec::Shape::kPolytope;
  box.body = Polytope::Box(Vec3::Zero(), Vec3(1, 0.5, 0.4), 0.3);
  box.radius = 0.5 * Vec3(1, 0.5, 0.4).norm();
  box.path = {Vec3(0, -2, 2)};
  box.deviation = MovingObstacleSpec::Deviation::kNone;
  f.scenario.world.moving_obstacles.push_back(box);
  for (int k = 0; k < 20; ++k) {
    f.result.moving_obstacles.push_back({0.1 * k, 0, Vec3(0.05 * k, -2, 2), Vec3(0.5, 0, 0)});
  }
  const fs::path dir = TempDir("moving_polytope");
  WriteRunOutputs(dir.string(), f.scenario, f.result);
  const RunRecord r = ReadRunRecord(dir.string());
  ASSERT_EQ(r.moving_obstacles.size(), 1u);
  const MovingObstacleSpec& got = r.moving_obstacles[0];
  EXPECT_EQ(got.shape, MovingObstacleSpec::Shape::kPolytope);
  EXPECT_EQ(got.deviation, MovingObstacleSpec::Deviation::kNone);
  ASSERT_EQ(got.body.vertices().size(), 8u);
  for (const Vec3& v : box.body.vertices()) EXPECT_NEAR(got.body.SignedDistance(v), 0.0, 1e-9);
  EXPECT_NEAR(got.body.center().norm(), 0.0, 1e-9);  // about the reference point
  ASSERT_EQ(r.moving_samples.size(), 20u);
  EXPECT_NEAR(r.moving_samples[7].position.x(), 0.35, 1e-9);
  // The page gets the mesh; the MCAP scene a triangle list per tick.
  const RunSeries series = ComputeRunSeries(r);
  const std::string page = RenderHtmlReport(r, series);
  EXPECT_NE(page.find("\"name\":\"crate\""), std::string::npos);
  EXPECT_NE(page.find("\"type\":\"polytope\""), std::string::npos);
  const ReportFiles files = RegenerateReport(dir.string());
  EXPECT_EQ(files.mcap_summary.messages, 1 + 20 * (3 + 2));
  // A CSV row naming another obstacle than run.json does is an error naming the line.
  {
    std::ofstream out(dir / "moving_obstacles.csv", std::ios::app);
    out << "2,0,barrel,0,0,0,0,0,0\n";
  }
  const std::string error = ReadRunRecordError(dir);
  EXPECT_NE(error.find("moving_obstacles.csv:22"), std::string::npos) << error;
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
