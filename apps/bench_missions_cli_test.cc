// End-to-end tests of `swarmpc bench missions`: the table, the JSON document, the options it
// shares with `run`, and the errors on bad input. The missions are the two tiny ones under
// tests/data/missions/ (two drones each, 10 s).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "cli_test_util.h"

namespace {

using swarmpc::cli::testing::ReadJson;
using swarmpc::cli::testing::Result;
using swarmpc::cli::testing::RunCli;
using swarmpc::cli::testing::TempDir;

namespace fs = std::filesystem;

const std::string kMissions = SWARMPC_SOURCE_DIR "/tests/data/missions";

TEST(BenchMissionsCliTest, FliesEveryFileOfTheDirectoryInNameOrder) {
  const fs::path dir = TempDir("missions_json");
  const fs::path json_path = dir / "missions.json";
  const Result r = RunCli("bench missions " + kMissions + " --json " + json_path.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* text :
       {"swarmpc bench missions: 2 missions", "crossing-pair", "pillar-pass", "2/2",
        "total: 2 missions, 2 all reached, 2 collision free, 2 deadlock free", "min clearance",
        "deadlock"}) {
    EXPECT_NE(r.output.find(text), std::string::npos) << text << "\n" << r.output;
  }
  EXPECT_LT(r.output.find("crossing-pair"), r.output.find("pillar-pass")) << r.output;
  // stderr is no terminal here: no progress line.
  EXPECT_EQ(r.output.find("t = "), std::string::npos) << r.output;

  const nlohmann::json j = ReadJson(json_path);
  ASSERT_EQ(j["missions"].size(), 2u);
  EXPECT_EQ(j["missions"][0]["name"], "crossing-pair");
  EXPECT_EQ(j["missions"][1]["name"], "pillar-pass");
  for (const nlohmann::json& m : j["missions"]) {
    EXPECT_EQ(m["controller"], "orca-mpc");
    EXPECT_EQ(m["agents"], 2);
    EXPECT_EQ(m["reached"], 2);
    EXPECT_EQ(m["all_reached"], true);
    EXPECT_EQ(m["agent_collisions"], 0);
    EXPECT_EQ(m["obstacle_collisions"], 0);
    EXPECT_EQ(m["collisions"], 0);
    ASSERT_TRUE(m["makespan_s"].is_number()) << m;
    EXPECT_GT(m["makespan_s"].get<double>(), 0.0);
    EXPECT_LT(m["makespan_s"].get<double>(), 10.0);
    EXPECT_GE(m["makespan_ratio"].get<double>(), 1.0);
    EXPECT_NEAR(m["makespan_ratio"].get<double>(),
                m["makespan_s"].get<double>() / m["lower_bound_s"].get<double>(), 1e-12);
    EXPECT_GT(m["min_agent_clearance_m"].get<double>(), 0.0);
    EXPECT_EQ(m["step_ms"]["count"], 2 * 100);  // two drones, 100 ticks of 0.1 s
    EXPECT_GT(m["step_ms"]["median"].get<double>(), 0.0);
    EXPECT_LE(m["step_ms"]["median"].get<double>(), m["step_ms"]["p99"].get<double>());
    EXPECT_LE(m["step_ms"]["p99"].get<double>(), m["step_ms"]["max"].get<double>());
    EXPECT_EQ(m["deadlock_s"], 0.0);
    EXPECT_EQ(m["deadlocked_agents"], 0);
    EXPECT_EQ(m["sim_time_s"], 10.0);
  }
  // crossing-pair: 1.6 m along x at 1.5 m/s; pillar-pass: 2 m along x.
  EXPECT_NEAR(j["missions"][0]["lower_bound_s"].get<double>(), 1.6 / 1.5, 1e-12);
  EXPECT_NEAR(j["missions"][1]["lower_bound_s"].get<double>(), 2.0 / 1.5, 1e-12);
  EXPECT_TRUE(j["missions"][0]["min_obstacle_clearance_m"].is_null());  // no obstacles
  EXPECT_GT(j["missions"][1]["min_obstacle_clearance_m"].get<double>(), 0.0);
  EXPECT_EQ(j["missions"][1]["file"], kMissions + "/pillar-pass.yaml");

  const nlohmann::json& t = j["totals"];
  EXPECT_EQ(t["missions"], 2);
  EXPECT_EQ(t["all_reached"], 2);
  EXPECT_EQ(t["collision_free"], 2);
  EXPECT_EQ(t["deadlock_free"], 2);
  EXPECT_EQ(t["worst_min_agent_clearance_m"].get<double>(),
            std::min(j["missions"][0]["min_agent_clearance_m"].get<double>(),
                     j["missions"][1]["min_agent_clearance_m"].get<double>()));
  EXPECT_EQ(t["worst_min_obstacle_clearance_m"], j["missions"][1]["min_obstacle_clearance_m"]);
  EXPECT_GE(t["worst_makespan_ratio"].get<double>(), 1.0);
  EXPECT_EQ(j["stall_criterion"]["speed_mps"], 0.05);
  EXPECT_EQ(j["stall_criterion"]["min_duration_s"], 2.0);
  fs::remove_all(dir);
}

// A mission flies exactly as `swarmpc run FILE` flies it, and the same each time.
TEST(BenchMissionsCliTest, AMissionFliesAsRunFliesIt) {
  const fs::path dir = TempDir("missions_as_run");
  const std::string file = kMissions + "/pillar-pass.yaml";
  const Result run = RunCli("run " + file + " -q --out " + (dir / "run").string());
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const nlohmann::json metrics = ReadJson(dir / "run" / "metrics.json");
  for (const char* name : {"a.json", "b.json"}) {
    const Result r = RunCli("bench missions " + file + " -q --json " + (dir / name).string());
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  const nlohmann::json a = ReadJson(dir / "a.json")["missions"][0];
  const nlohmann::json b = ReadJson(dir / "b.json")["missions"][0];
  for (const char* key : {"makespan_s", "min_agent_clearance_m", "min_obstacle_clearance_m",
                          "reached", "collisions"}) {
    EXPECT_EQ(a[key], metrics[key]) << key;
    EXPECT_EQ(a[key], b[key]) << key;
  }
  EXPECT_EQ(a["step_ms"]["count"], metrics["solve_time_ms"]["count"]);
  fs::remove_all(dir);
}

TEST(BenchMissionsCliTest, OverridesApplyToEveryMission) {
  const fs::path dir = TempDir("missions_overrides");
  const fs::path json_path = dir / "m.json";
  // 1 s is too short for anyone to arrive: no makespan, no ratio.
  const Result r = RunCli("bench missions " + kMissions +
                          " --controller orca --threads 2 --seed 3 --set duration=1 --json " +
                          json_path.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("0/2"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("\xe2\x80\x94"), std::string::npos) << r.output;  // "—"
  EXPECT_NE(r.output.find("0 all reached"), std::string::npos) << r.output;
  const nlohmann::json j = ReadJson(json_path);
  ASSERT_EQ(j["missions"].size(), 2u);
  for (const nlohmann::json& m : j["missions"]) {
    EXPECT_EQ(m["controller"], "orca");
    EXPECT_EQ(m["sim_time_s"], 1.0);
    EXPECT_EQ(m["reached"], 0);
    EXPECT_TRUE(m["makespan_s"].is_null());
    EXPECT_TRUE(m["makespan_ratio"].is_null());
  }
  EXPECT_EQ(j["totals"]["all_reached"], 0);
  EXPECT_EQ(j["options"]["controller"], "orca");
  EXPECT_EQ(j["options"]["threads"], 2);
  EXPECT_EQ(j["options"]["seed"], 3);
  EXPECT_EQ(j["options"]["set"], nlohmann::json::array({"duration=1"}));
  fs::remove_all(dir);
}

TEST(BenchMissionsCliTest, BadInputExitsTwoNamingTheFile) {
  const fs::path dir = TempDir("missions_errors");
  fs::create_directories(dir / "empty");
  fs::create_directories(dir / "broken");
  fs::copy_file(kMissions + "/crossing-pair.yaml", dir / "broken" / "a-good.yaml");
  {
    std::ifstream in(kMissions + "/pillar-pass.yaml");
    std::string text{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
    text.replace(text.find("duration: 10"), 12, "duration: -1");
    std::ofstream(dir / "broken" / "b-bad.yaml") << text;
  }
  std::ofstream(dir / "empty" / "notes.txt") << "not a scenario\n";
  struct Case {
    std::string args;
    std::string message;
  };
  for (const Case& c : {
           Case{"bench missions " + (dir / "missing").string(),
                (dir / "missing").string() + ": no such file or directory"},
           Case{"bench missions " + (dir / "empty").string(), "no scenario files (*.yaml)"},
           Case{"bench missions " + (dir / "broken").string(), "b-bad.yaml:4: duration"},
           Case{"bench missions " + kMissions + " --controller nope", "--controller"},
           Case{"bench missions " + kMissions + " --threads -1", "--threads"},
           Case{"bench missions " + kMissions + " --set nokey", "--set"},
           Case{"bench missions " + kMissions + " --json /nonexistent-dir/x.json", "--json"},
           Case{"bench missions", "paths"},
       }) {
    const Result r = RunCli(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.message), std::string::npos) << c.args << "\n" << r.output;
    // Nothing flew: a mission that does not load is no skipped row.
    EXPECT_EQ(r.output.find("swarmpc bench missions:"), std::string::npos) << r.output;
  }
  fs::remove_all(dir);
}

}  // namespace
