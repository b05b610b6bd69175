// The reproducers of "runs that report false safety or lose results" (issue 19), end to end:
// what the physics step cannot resolve is refused before flying, outputs are whole or refused,
// an interrupt keeps what was flown, seeds stay uint64 from the command line to metrics.json,
// and a `--set` list index never wraps to another drone.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli_test_util.h"

namespace {

using swarmpc::cli::testing::ReadJson;
using swarmpc::cli::testing::Result;
using swarmpc::cli::testing::RunCli;
using swarmpc::cli::testing::SpawnCli;
using swarmpc::cli::testing::TempDir;

void ExpectRefused(const std::string& args, const std::string& key, const std::string& text) {
  SCOPED_TRACE(args);
  const Result r = RunCli(args);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(key), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(text), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("collisions"), std::string::npos) << "flew anyway:\n" << r.output;
}

TEST(TrustworthyRunsCliTest, APlantThePhysicsStepCannotResolveIsRefusedBeforeFlying) {
  // Each of these turned the plant to NaN at t = 0.1 s and exited 0 with "collisions 0".
  const std::string base = "run hexagon-swap --quiet --set duration=3 ";
  ExpectRefused(base + "--set vehicle.motor_time_constant=0.0001", "vehicle.motor_time_constant",
                "shorter than the physics step");
  ExpectRefused(base + "--set vehicle.motor_time_constant=0.0001 --set simulation.rate=100",
                "vehicle.motor_time_constant", "1/rate = 0.01 s");
  ExpectRefused(base + "--set 'vehicle.inertia=[1e-300, 1e-300, 1e-300]'", "vehicle.inertia",
                "each moment must be within");
  // The same for Monte Carlo, which reported P(collision) = 0.
  ExpectRefused(
      "montecarlo hexagon-swap --trials 2 --quiet --set duration=3 "
      "--set vehicle.motor_time_constant=0.0001",
      "vehicle.motor_time_constant", "shorter than the physics step");
}

TEST(TrustworthyRunsCliTest, RunLengthsOutsideTheTickLimitsAreRefused) {
  // Each of these flew 0 ticks and exited 0 (the tick count overflowed an int).
  for (const char* set : {"duration=1e9", "duration=1e308", "duration=1e-300"}) {
    ExpectRefused(std::string("run hexagon-swap --quiet --set ") + set, "duration", "duration");
  }
  ExpectRefused("run hexagon-swap --quiet --set controller.dt=1e300", "duration",
                "shorter than one control period");
}

TEST(TrustworthyRunsCliTest, SeedsAreUint64FromTheCommandLineToTheMetrics) {
  // 2^64 − 1 was clamped to 2^63 − 1 by the signed option type.
  const std::filesystem::path out = TempDir("seed_uint64");
  const Result r =
      RunCli("run single-hover --quiet --set duration=0.2 --seed 18446744073709551615 --out " +
             out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("seed 18446744073709551615"), std::string::npos) << r.output;
  const nlohmann::json metrics = ReadJson(out / "metrics.json");
  EXPECT_EQ(metrics["seed"].get<std::uint64_t>(), 18446744073709551615ULL) << metrics.dump();
  // Out of the type's range, or negative: refused, not wrapped or clamped.
  for (const char* seed : {"18446744073709551616", "-1", "1e3"}) {
    SCOPED_TRACE(seed);
    const Result bad = RunCli(std::string("run single-hover --quiet --seed ") + seed);
    EXPECT_EQ(bad.exit_code, 2) << bad.output;
  }
}

TEST(TrustworthyRunsCliTest, AListIndexPastTheEndNeverWrapsToAnotherDrone) {
  // 2^64 + 1 hit drone 0 (or 1): the goal of another drone moved.
  const Result r =
      RunCli("validate hexagon-swap --set 'agents.18446744073709551617.goal=[1, 1, 1]'");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("agents[18446744073709551617]"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("past the end of the list"), std::string::npos) << r.output;
}

TEST(TrustworthyRunsCliTest, GlobalOptionsGoAnywhereAndUnknownCommandsAreNamed) {
  // -v after the subcommand was an error ("The following arguments were not expected").
  const Result verbose = RunCli("validate single-hover -v");
  EXPECT_EQ(verbose.exit_code, 0) << verbose.output;
  // An unknown command said only "A subcommand is required".
  const Result typo = RunCli("rnu single-hover");
  EXPECT_EQ(typo.exit_code, 2) << typo.output;
  EXPECT_NE(typo.output.find("unknown command 'rnu'; did you mean 'run'?"), std::string::npos)
      << typo.output;
  const Result far = RunCli("-v frobnicate");
  EXPECT_EQ(far.exit_code, 2) << far.output;
  EXPECT_NE(far.output.find("unknown command 'frobnicate' (commands: run, "), std::string::npos)
      << far.output;
}

/// The entries of `dir` whose names start with '.' (staging leftovers).
std::vector<std::string> Hidden(const std::filesystem::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (!name.empty() && name.front() == '.') names.push_back(name);
  }
  return names;
}

TEST(TrustworthyRunsCliTest, AnOutputDirectoryIsWrittenWholeOrRefusedBeforeFlying) {
  const std::filesystem::path root = TempDir("staged_output");
  const std::filesystem::path out = root / "flight";
  const std::string run = "run single-hover --quiet --set duration=0.5 --out " + out.string();
  Result r = RunCli(run);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(std::filesystem::exists(out / "metrics.json"));
  EXPECT_TRUE(std::filesystem::exists(out / "report.html"));
  EXPECT_NE(r.output.find(out.string() + "/report.html"), std::string::npos)  // final paths
      << r.output;
  EXPECT_TRUE(Hidden(root).empty());

  // A reused directory kept stale files of an earlier run beside the new ones.
  { std::ofstream(out / "comparison.json") << "{}\n"; }
  r = RunCli(run);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("exists and is not empty; pass --force"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("swarmpc run:"), std::string::npos) << "flew anyway:\n" << r.output;
  EXPECT_TRUE(std::filesystem::exists(out / "comparison.json"));  // untouched
  EXPECT_TRUE(std::filesystem::exists(out / "metrics.json"));

  // --force replaces it whole: the stale file goes, nothing is left beside it.
  r = RunCli(run + " --force");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_FALSE(std::filesystem::exists(out / "comparison.json"));
  EXPECT_TRUE(std::filesystem::exists(out / "metrics.json"));
  EXPECT_TRUE(Hidden(root).empty());

  // Not a directory, not writable, not a name: refused before flying (exit 2, not 1 after).
  { std::ofstream(root / "a-file") << "x\n"; }
  for (const std::string& bad :
       {(root / "a-file").string(), std::string("/proc/swarmpc/out"), (root / "..").string()}) {
    SCOPED_TRACE(bad);
    r = RunCli("run single-hover --quiet --set duration=0.5 --out " + bad);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find("--out"), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find("swarmpc run:"), std::string::npos) << r.output;
  }
}

TEST(TrustworthyRunsCliTest, UntilArrivedEndsTheRunOnceEveryDroneIsDone) {
  const std::filesystem::path out = TempDir("until_arrived");
  const Result r = RunCli("run hexagon-swap --quiet --out " + out.string() + " --until-arrived");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json m = ReadJson(out / "metrics.json");
  ASSERT_TRUE(m["all_reached"].get<bool>()) << m.dump();
  const double makespan = m["makespan_s"].get<double>();
  EXPECT_GE(m["sim_time_s"].get<double>(), makespan + 1.0 - 1e-9);
  EXPECT_LT(m["sim_time_s"].get<double>(), makespan + 1.2);
  EXPECT_EQ(RunCli("run hexagon-swap --quiet --until-arrived=-2").exit_code, 2);
}

/// Starts `swarmpc <args>` (output discarded), sends it `sig` after `delay_s`, and returns its
/// exit code (-1 when it died of a signal).
int InterruptedExitCode(const std::vector<std::string>& args, int sig, double delay_s) {
  const pid_t pid = SpawnCli(args, true);
  if (pid < 0) return -2;
  usleep(static_cast<useconds_t>(delay_s * 1e6));
  kill(pid, sig);
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(TrustworthyRunsCliTest, AnInterruptedRunKeepsTheFlightSoFarAndExits130) {
  // SIGINT left an empty directory: nothing of the flight.
  const std::filesystem::path out = TempDir("interrupted_run") / "flight";
  ASSERT_EQ(InterruptedExitCode(
                {"run", "hexagon-swap", "-q", "--set", "duration=3000", "--out", out.string()},
                SIGINT, 1.5),
            130);
  ASSERT_TRUE(std::filesystem::exists(out / "metrics.json")) << "no metrics.json";
  const nlohmann::json m = ReadJson(out / "metrics.json");
  EXPECT_TRUE(m["interrupted"].get<bool>());
  EXPECT_GT(m["sim_time_s"].get<double>(), 0.0);
  EXPECT_LT(m["sim_time_s"].get<double>(), 3000.0);
  EXPECT_TRUE(std::filesystem::exists(out / "report.html"));
}

TEST(TrustworthyRunsCliTest, AnInterruptedStudyKeepsItsFinishedTrialsAndExits130) {
  // SIGINT during montecarlo lost every finished trial.
  const std::filesystem::path out = TempDir("interrupted_study") / "study";
  ASSERT_EQ(InterruptedExitCode({"montecarlo", "hexagon-swap", "-q", "--trials", "100000",
                                 "--threads", "1", "--out", out.string()},
                                SIGTERM, 2.0),
            130);
  ASSERT_TRUE(std::filesystem::exists(out / "summary.json")) << "no summary.json";
  const nlohmann::json s = ReadJson(out / "summary.json");
  EXPECT_TRUE(s["interrupted"].get<bool>());
  const int done = s["trials"].get<int>();
  EXPECT_GE(done, 1);
  EXPECT_EQ(done + s["interrupted_trials"].get<int>(), 100000);
  EXPECT_EQ(s["completed_trials"].get<int>(), done);
  // One row per finished trial in trials.csv.
  std::ifstream csv(out / "trials.csv");
  int rows = -1;  // the header
  for (std::string line; std::getline(csv, line);) ++rows;
  EXPECT_EQ(rows, done);
}

TEST(TrustworthyRunsCliTest, AScenarioNameCannotLeadOutsideRuns) {
  // name: .. wrote runs/.. (the working directory) as the default output.
  for (const char* name : {"..", ".", ".hidden"}) {
    SCOPED_TRACE(name);
    const Result r = RunCli(std::string("validate single-hover --set name=") + name);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find("invalid name"), std::string::npos) << r.output;
  }
}

}  // namespace
