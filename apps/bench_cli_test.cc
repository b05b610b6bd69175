// End-to-end tests of `swarmpc bench qp`: exit codes, the table and the JSON document.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "cli_test_util.h"

namespace {

using swarmpc::cli::testing::Result;
using swarmpc::cli::testing::RunCli;
using swarmpc::cli::testing::TempDir;

namespace fs = std::filesystem;

// ipopt against itself: runs whether or not the structured backend is built.
TEST(BenchCliTest, QpWritesTheTableAndTheJson) {
  const fs::path dir = TempDir("json");
  const fs::path json_path = dir / "qp.json";
  const Result r = RunCli("bench qp --horizons 10 --steps 5 --solvers ipopt,ipopt -q --json " +
                          json_path.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* name : {"N10-g0-cold", "N10-g0-warm", "N10-g4-soft-cold", "N10-g4-soft-warm",
                           "N10-g4-hard-cold", "N10-g4-hard-warm", "speedup", "median ms"}) {
    EXPECT_NE(r.output.find(name), std::string::npos) << name << "\n" << r.output;
  }
  std::ifstream in(json_path);
  ASSERT_TRUE(in.good());
  const nlohmann::json j = nlohmann::json::parse(in);
  ASSERT_TRUE(j.contains("cases"));
  ASSERT_EQ(j["cases"].size(), 6u);
  for (const auto& c : j["cases"]) {
    for (const char* key : {"name", "horizon", "constraints_per_stage", "soft", "warm_start",
                            "swarmpc", "ipopt", "speedup"}) {
      ASSERT_TRUE(c.contains(key)) << key;
    }
    EXPECT_EQ(c["horizon"], 10);
    EXPECT_TRUE(c["soft"].is_boolean());
    EXPECT_TRUE(c["warm_start"].is_boolean());
    EXPECT_TRUE(c["speedup"].is_number());
    for (const char* backend : {"swarmpc", "ipopt"}) {
      for (const char* key : {"median_ms", "p95_ms", "iterations"}) {
        ASSERT_TRUE(c[backend].contains(key)) << backend << "." << key;
        EXPECT_TRUE(c[backend][key].is_number()) << backend << "." << key;
      }
      EXPECT_GT(c[backend]["median_ms"].get<double>(), 0.0);
      EXPECT_EQ(c[backend]["solver"], "ipopt");
      EXPECT_EQ(c[backend]["failures"], 0);
    }
    const int ng = c["constraints_per_stage"];
    EXPECT_TRUE(ng == 0 || ng == 4) << ng;
    EXPECT_LT(c["max_objective_rel_diff"].get<double>(), 1e-9);
  }
  EXPECT_EQ(j["cases"][0]["name"], "N10-g0-cold");
  EXPECT_EQ(j["cases"][3]["name"], "N10-g4-soft-warm");
  EXPECT_EQ(j["cases"][3]["warm_start"], true);
  EXPECT_EQ(j["cases"][3]["soft"], true);
  EXPECT_EQ(j["cases"][5]["soft"], false);
  fs::remove_all(dir);
}

TEST(BenchCliTest, QpCasesFilterAndDump) {
  const fs::path dir = TempDir("dump");
  const Result r = RunCli(
      "bench qp --horizons 10 --steps 2 --solvers ipopt,ipopt -q "
      "--cases g4-hard-warm --dump " +
      (dir / "instances").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("N10-g4-hard-warm"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("N10-g4-hard-cold"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("N10-g0"), std::string::npos) << r.output;
  const fs::path cases = dir / "instances" / "N10-g4-hard";
  EXPECT_TRUE(fs::exists(cases / "step_000.txt"));
  EXPECT_TRUE(fs::exists(cases / "step_001.txt"));
  EXPECT_FALSE(fs::exists(cases / "step_002.txt"));
  EXPECT_TRUE(fs::exists(cases / "generator.csv"));
  std::ifstream in(cases / "step_001.txt");
  std::string first;
  std::getline(in, first);
  EXPECT_EQ(first.rfind("# swarmpc bench qp: case N10-g4-hard, step 1 of 2", 0), 0u) << first;
  fs::remove_all(dir);
}

TEST(BenchCliTest, BadOptionsExitTwo) {
  struct Case {
    const char* args;
    const char* message;
  };
  for (const Case& c : {
           Case{"bench qp --solvers no-such-backend,ipopt", "'no-such-backend' is not available"},
           Case{"bench qp --solvers ipopt", "two backends"},
           Case{"bench qp --solvers ipopt,ipopt --generator nope", "--generator"},
           Case{"bench qp --solvers ipopt,ipopt --horizons 0", "--horizons"},
           Case{"bench qp --solvers ipopt,ipopt --steps 0", "--steps"},
           Case{"bench qp --solvers ipopt,ipopt --passes 0", "--passes"},
           Case{"bench qp --solvers ipopt,ipopt --cases nothing-matches", "N10-g0-cold"},
           Case{"bench qp --solvers ipopt,ipopt --plant wobbly", "--plant"},
           Case{"bench qp --solvers ipopt,ipopt --json /nonexistent-dir/x.json", "--json"},
           Case{"bench", "subcommand"},
       }) {
    const Result r = RunCli(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.message), std::string::npos) << c.args << "\n" << r.output;
  }
}

}  // namespace
