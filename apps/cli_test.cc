// End-to-end tests of the swarmpc binary: exit codes, messages, outputs.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "cli_test_util.h"

namespace {

using swarmpc::cli::testing::Result;
using swarmpc::cli::testing::RunCli;
using swarmpc::cli::testing::TempDir;

namespace fs = std::filesystem;

fs::path WriteFile(const fs::path& dir, const std::string& name, const std::string& text) {
  const fs::path p = dir / name;
  std::ofstream(p) << text;
  return p;
}

TEST(CliTest, RunWritesMetricsAndTrajectory) {
  const fs::path out = TempDir("run");
  const Result r = RunCli("run single-hover --quiet --set duration=6 --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("reached goal"), std::string::npos) << r.output;
  std::ifstream metrics_file(out / "metrics.json");
  ASSERT_TRUE(metrics_file.good());
  const nlohmann::json m = nlohmann::json::parse(metrics_file);
  for (const char* key :
       {"scenario", "controller", "agents", "sim_time_s", "all_reached", "reached", "makespan_s",
        "collisions", "min_agent_clearance_m", "min_obstacle_clearance_m", "solver_failures",
        "solve_time_ms", "wall_time_s"}) {
    EXPECT_TRUE(m.contains(key)) << key;
  }
  for (const char* key : {"mean", "std", "p50", "p95", "max"}) {
    EXPECT_TRUE(m["solve_time_ms"].contains(key)) << key;
  }
  EXPECT_EQ(m["scenario"], "single-hover");
  EXPECT_EQ(m["controller"], "tracking");
  EXPECT_EQ(m["agents"], 1);
  EXPECT_NEAR(m["sim_time_s"].get<double>(), 6.0, 1e-6);
  EXPECT_TRUE(m["min_agent_clearance_m"].is_null());  // one drone
  std::ifstream csv(out / "trajectory.csv");
  std::string header, line;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("time,agent,meas_x", 0), 0u) << header;
  EXPECT_NE(header.find("true_z"), std::string::npos);
  EXPECT_NE(header.find("cmd_thrust"), std::string::npos);
  EXPECT_NE(header.find("rotor5"), std::string::npos);  // hexacopter
  int rows = 0;
  while (std::getline(csv, line)) ++rows;
  EXPECT_EQ(rows, 60);  // 6 s at 10 Hz, one agent
}

TEST(CliTest, ScenariosListsBuiltinsWithDescriptions) {
  const Result r = RunCli("scenarios");
  ASSERT_EQ(r.exit_code, 0);
  for (const char* name : {"single-hover", "point-to-point", "hexagon-expand"}) {
    EXPECT_NE(r.output.find(name), std::string::npos) << name;
  }
}

TEST(CliTest, ValidateAcceptsAGoodFile) {
  const fs::path dir = TempDir("validate_ok");
  const fs::path f = WriteFile(dir, "ok.yaml",
                               "version: 1\nname: ok\nagents:\n  - {name: a, start: [0, 0, 1], "
                               "goal: [1, 1, 1]}\n");
  const Result r = RunCli("validate " + f.string());
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("ok"), std::string::npos);
}

TEST(CliTest, BadScenarioNamesFileLineAndKeyAndExitsTwo) {
  const fs::path dir = TempDir("validate_bad");
  const fs::path f = WriteFile(dir, "bad.yaml",
                               "version: 1\nname: bad\nagents:\n  - {name: a, start: [0, 0, 1], "
                               "goal: [1, 1, 1]}\n  - {name: b, start: [0, 0, 1], colour: red}\n");
  for (const std::string cmd : {"validate ", "run "}) {
    const Result r = RunCli(cmd + f.string());
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find("bad.yaml:5"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("agents[1]"), std::string::npos) << r.output;
  }
}

TEST(CliTest, BadInputExitsTwo) {
  EXPECT_EQ(RunCli("run no-such-scenario-or-file.yaml").exit_code, 2);
  EXPECT_EQ(RunCli("run single-hover --controller warp-drive").exit_code, 2);
  EXPECT_EQ(RunCli("run single-hover --set duration=-1").exit_code, 2);
  EXPECT_EQ(RunCli("run single-hover --set nonsense").exit_code, 2);
  EXPECT_EQ(RunCli("run single-hover --seed -3").exit_code, 2);
  EXPECT_EQ(RunCli("run").exit_code, 2);
  EXPECT_EQ(RunCli("frobnicate").exit_code, 2);
  const Result r = RunCli("run single-hover --set controller.horizon=abc");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("controller.horizon"), std::string::npos) << r.output;
}

std::string ReadText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

TEST(CliTest, RunThreadsFliesTheOrcaMpcAndDoesNotChangeTheResult) {
  const fs::path two = TempDir("threads2");
  const Result r = RunCli("run hexagon-swap --threads 2 -q --out " + two.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream metrics_file(two / "metrics.json");
  ASSERT_TRUE(metrics_file.good());
  const nlohmann::json m = nlohmann::json::parse(metrics_file);
  EXPECT_EQ(m["scenario"], "hexagon-swap");
  EXPECT_EQ(m["controller"], "orca-mpc");
  EXPECT_EQ(m["agents"], 6);
  EXPECT_NEAR(m["sim_time_s"].get<double>(), 30.0, 1e-6);
  EXPECT_EQ(m["solve_time_ms"]["count"], 6 * 300);  // one solve per drone per tick
  EXPECT_EQ(m["collisions"], 0);
  EXPECT_EQ(m["all_reached"], true);
  // controller.threads: "results are the same for every thread count".
  const fs::path one = TempDir("threads1");
  ASSERT_EQ(RunCli("run hexagon-swap --threads 1 -q --out " + one.string()).exit_code, 0);
  const std::string trajectory = ReadText(two / "trajectory.csv");
  EXPECT_GT(trajectory.size(), 1000u);
  EXPECT_EQ(trajectory, ReadText(one / "trajectory.csv"));
  EXPECT_EQ(ReadText(two / "predictions.csv"), ReadText(one / "predictions.csv"));
}

TEST(CliTest, BadThreadsExitsTwoNamingTheOption) {
  for (const char* bad : {"-1", "2000"}) {
    const Result r = RunCli(std::string("run hexagon-swap -q --threads ") + bad + " --out " +
                            TempDir("threads_bad").string());
    EXPECT_EQ(r.exit_code, 2) << bad << ": " << r.output;
    EXPECT_NE(r.output.find("--threads must be an integer in 0..1024"), std::string::npos)
        << r.output;
    EXPECT_EQ(r.output.find("swarmpc run:"), std::string::npos) << "flew anyway: " << r.output;
  }
  const Result word = RunCli("run hexagon-swap -q --threads two");
  EXPECT_EQ(word.exit_code, 2) << word.output;
  EXPECT_NE(word.output.find("--threads"), std::string::npos) << word.output;
  // The scenario key is checked like every other.
  const Result set = RunCli("run hexagon-swap -q --set controller.threads=-1");
  EXPECT_EQ(set.exit_code, 2) << set.output;
  EXPECT_NE(set.output.find("--set: controller.threads: must be an integer in 0..1024"),
            std::string::npos)
      << set.output;
}

TEST(CliTest, HelpAndVersionExitZero) {
  EXPECT_EQ(RunCli("--help").exit_code, 0);
  const Result v = RunCli("--version");
  EXPECT_EQ(v.exit_code, 0);
  EXPECT_NE(v.output.find("swarmpc"), std::string::npos);
}

}  // namespace
