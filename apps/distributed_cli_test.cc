// `swarmpc launch`, `sim`, `agent` end to end: real processes on a loopback DDS domain each.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "cli_test_util.h"

namespace swarmpc::cli::testing {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

/// A DDS domain of its own for each test of each process (ctest runs tests in parallel).
std::string Domain(int k) { return std::to_string(1 + (getpid() * 7 + 100 + k) % 200); }

/// The words joined by spaces (GCC 12 warns falsely, -Wrestrict, on chains of `"…" + string`).
std::string Args(std::initializer_list<std::string> words) {
  std::string out;
  for (const std::string& w : words) {
    if (!out.empty()) out += ' ';
    out += w;
  }
  return out;
}

TEST(DistributedCliTest, LaunchHexagonSwapGivesTheInProcessOutcomeAndTrajectory) {
  const fs::path dir = TempDir("launch_hexagon");
  const Result local = RunCli(Args({"run hexagon-swap -q --out", (dir / "local").string()}));
  ASSERT_EQ(local.exit_code, 0) << local.output;
  const Result r = RunCli(
      Args({"launch hexagon-swap -q --domain", Domain(1), "--out", (dir / "launch").string()}));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("reached goal             6 / 6 (all)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("distributed              lockstep"), std::string::npos) << r.output;
  const json a = ReadJson(dir / "local" / "metrics.json");
  const json b = ReadJson(dir / "launch" / "metrics.json");
  for (const char* key : {"all_reached", "reached", "makespan_s", "collisions",
                          "min_agent_clearance_m", "controller", "agents", "seed"}) {
    EXPECT_EQ(a[key], b[key]) << key;
  }
  // Same outputs, and the same trajectory file to the last printed digit.
  for (const char* file : {"trajectory.csv", "predictions.csv", "run.json", "report.html"}) {
    EXPECT_TRUE(fs::exists(dir / "launch" / file)) << file;
  }
  std::ifstream ta(dir / "local" / "trajectory.csv"), tb(dir / "launch" / "trajectory.csv");
  const std::string sa((std::istreambuf_iterator<char>(ta)), {});
  const std::string sb((std::istreambuf_iterator<char>(tb)), {});
  EXPECT_EQ(sa, sb);
  const json d = ReadJson(dir / "launch" / "distributed.json");
  EXPECT_EQ(d["mode"], "lockstep");
  EXPECT_EQ(d["failsafe_ticks"], 0);
  EXPECT_EQ(d["silent_agents"].size(), 0u);
  EXPECT_GT(d["messages_per_s"].get<double>(), 0.0);
  EXPECT_GT(d["latency_ms"]["count"].get<long>(), 0);
  for (const char* drone : {"d1.log", "d2.log", "d3.log", "d4.log", "d5.log", "d6.log"}) {
    std::ifstream log(dir / "launch" / "agents" / drone);
    const std::string text((std::istreambuf_iterator<char>(log)), {});
    EXPECT_NE(text.find("300 ticks, 0 fallbacks"), std::string::npos) << text;
  }
}

TEST(DistributedCliTest, CorridorMpcOverDdsFliesTheInProcessTrajectory) {
  // Each agent process runs the safe-corridor policy on the plans the others publish.
  const fs::path dir = TempDir("launch_corridor");
  const std::string common = " --controller corridor-mpc --set duration=6 -q --out ";
  const Result local = RunCli("run hexagon-swap" + common + (dir / "local").string());
  ASSERT_EQ(local.exit_code, 0) << local.output;
  const Result r =
      RunCli("launch hexagon-swap --domain " + Domain(6) + common + (dir / "launch").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json a = ReadJson(dir / "local" / "metrics.json");
  const json b = ReadJson(dir / "launch" / "metrics.json");
  EXPECT_EQ(b["controller"], "corridor-mpc");
  for (const char* key : {"reached", "collisions", "min_agent_clearance_m", "solver_failures"}) {
    EXPECT_EQ(a[key], b[key]) << key;
  }
  std::ifstream ta(dir / "local" / "trajectory.csv"), tb(dir / "launch" / "trajectory.csv");
  const std::string sa((std::istreambuf_iterator<char>(ta)), {});
  const std::string sb((std::istreambuf_iterator<char>(tb)), {});
  EXPECT_FALSE(sa.empty());
  EXPECT_EQ(sa, sb);
}

TEST(DistributedCliTest, AKilledAgentIsAvoidedAndARestartedOneRejoins) {
  const fs::path dir = TempDir("launch_kill");
  const Result killed =
      RunCli(Args({"launch hexagon-swap -q --peer-timeout 0.5 --kill d3@1 --domain", Domain(2),
                   "--out", (dir / "killed").string()}));
  ASSERT_EQ(killed.exit_code, 0) << killed.output;
  EXPECT_NE(killed.output.find("launch: killed agent d3"), std::string::npos) << killed.output;
  const json m = ReadJson(dir / "killed" / "metrics.json");
  EXPECT_EQ(m["collisions"], 0) << killed.output;
  EXPECT_EQ(m["reached"], 5) << killed.output;  // d3's drone hovers where its agent died
  const json d = ReadJson(dir / "killed" / "distributed.json");
  ASSERT_EQ(d["silent_agents"].size(), 1u);
  EXPECT_EQ(d["silent_agents"][0]["agent"], "d3");
  EXPECT_TRUE(d["silent_agents"][0]["rejoined"].is_null());
  EXPECT_GT(d["failsafe_ticks"].get<long>(), 0);

  const Result back =
      RunCli(Args({"launch hexagon-swap -q --peer-timeout 0.5 --kill d3@1 --restart d3@3 --domain",
                   Domain(3), "--out", (dir / "restarted").string()}));
  ASSERT_EQ(back.exit_code, 0) << back.output;
  EXPECT_NE(back.output.find("launch: restarted agent d3"), std::string::npos) << back.output;
  const json m2 = ReadJson(dir / "restarted" / "metrics.json");
  EXPECT_EQ(m2["collisions"], 0) << back.output;
  EXPECT_EQ(m2["all_reached"], true) << back.output;
  const json d2 = ReadJson(dir / "restarted" / "distributed.json");
  ASSERT_EQ(d2["silent_agents"].size(), 1u);
  EXPECT_GT(d2["silent_agents"][0]["rejoined"].get<double>(), 1.0);
}

// Real time races the wall clock: ctest runs this suite alone (RUN_SERIAL, see CMakeLists.txt).
// How many deadlines a machine misses is its own business; what must hold on any machine is
// that every command is on time or a counted miss, that missing ones never costs a collision,
// and, on a build at full speed, that the swarm gets home.
TEST(RealTimeLaunchCliTest, CountsEveryDeadlineAndStaysSafe) {
  const fs::path dir = TempDir("launch_realtime");
  const Result r = RunCli(Args({"launch hexagon-swap -q --mode realtime --set duration=12 --domain",
                                Domain(4), "--out", dir.string()}));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json m = ReadJson(dir / "metrics.json");
  EXPECT_EQ(m["collisions"], 0) << r.output;
  const json d = ReadJson(dir / "distributed.json");
  EXPECT_EQ(d["mode"], "realtime");
  // 120 ticks at 10 Hz in real time, every command either on time or a counted miss.
  EXPECT_GE(d["wall_time_s"].get<double>(), 12.0);
  const long missed = d["missed_deadlines"].get<long>();
  EXPECT_EQ(d["commands"].get<long>() + missed, 6 * 120);
  EXPECT_EQ(r.output.find("missed by agent") != std::string::npos, missed > 0) << r.output;
#if !defined(__SANITIZE_ADDRESS__)
  // A sanitised agent is 5-10x slower and may miss enough deadlines to fall silent; the
  // failsafe then holds its drone, safely, but not necessarily home in 12 s.
  EXPECT_EQ(m["all_reached"], true) << r.output;
#endif
}

/// The pids of the processes whose parent is `parent` (from /proc/<pid>/stat).
std::vector<pid_t> ChildrenOf(pid_t parent) {
  std::vector<pid_t> out;
  for (const auto& entry : fs::directory_iterator("/proc")) {
    const std::string name = entry.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream stat(entry.path() / "stat");
    std::string line;
    if (!std::getline(stat, line)) continue;
    const size_t close = line.rfind(')');  // "pid (comm) state ppid ..."
    if (close == std::string::npos) continue;
    char state = 0;
    long ppid = 0;
    if (std::sscanf(line.c_str() + close + 1, " %c %ld", &state, &ppid) == 2 && ppid == parent) {
      out.push_back(static_cast<pid_t>(std::stol(name)));
    }
  }
  return out;
}

/// A process that has ended: gone, or a zombie nobody reaped yet.
bool Ended(pid_t pid) {
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(stat, line)) return true;
  const size_t close = line.rfind(')');
  return close != std::string::npos && line.size() > close + 2 && line[close + 2] == 'Z';
}

TEST(DistributedCliTest, AKilledLaunchTakesItsSimulatorAndAgentsWithIt) {
  // SIGKILL of `launch` left the simulator and every agent flying on its DDS domain, and the
  // next launch there failed after 60 s with "agents not ready".
  const fs::path dir = TempDir("launch_killed");
  // Long enough (lock-step: about 20 s of wall time) that children still run 10 s after.
  const pid_t launch = SpawnCli({"launch", "hexagon-swap", "--quiet", "--set", "duration=300",
                                 "--domain", Domain(7), "--out", (dir / "run").string()},
                                false);
  ASSERT_GT(launch, 0);
  // Until the simulator and the six agents run.
  std::vector<pid_t> children;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (std::chrono::steady_clock::now() < until) {
    children = ChildrenOf(launch);
    if (children.size() >= 7) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_GE(children.size(), 7u) << "the launch did not start its processes";
  ASSERT_EQ(kill(launch, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(waitpid(launch, &status, 0), launch);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  std::vector<pid_t> alive = children;
  while (!alive.empty() && std::chrono::steady_clock::now() < deadline) {
    std::erase_if(alive, Ended);
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_TRUE(alive.empty()) << alive.size() << " of " << children.size()
                             << " children outlived their launch";
  for (pid_t pid : alive) kill(pid, SIGKILL);  // do not leave them to the next test
}

TEST(DistributedCliTest, BadInputIsAClearErrorBeforeAnythingStarts) {
  struct Case {
    std::string args, message;
  };
  const Case cases[] = {
      {"launch hexagon-swap --controller centralized",
       "controller type 'centralized' cannot fly one drone per process"},
      {"launch hexagon-swap --mode sometimes", "--mode: 'sometimes' is not lockstep or realtime"},
      {"launch hexagon-swap --kill d9@1", "--kill: no drone 'd9'"},
      {"launch hexagon-swap --kill d3", "--kill: 'd3' is not NAME@T"},
      {"launch hexagon-swap --loss 1.5", "--loss must be in [0, 1]"},
      {"launch hexagon-swap --domain 999", "--domain: 999 is not in 0..230"},
      {"agent hexagon-swap --name d9", "no drone 'd9' in scenario 'hexagon-swap'"},
      {"sim hexagon-swap --dds-config /no/such.xml", "--dds-config: /no/such.xml: no such file"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.args);
    const Result r = RunCli(c.args);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_NE(r.output.find(c.message), std::string::npos) << r.output;
  }
  // A simulator whose agents never come says so and exits non-zero.
  const Result alone = RunCli(Args({"sim hexagon-swap -q --startup-timeout 1 --domain", Domain(5),
                                    "--out", TempDir("sim_alone").string()}));
  EXPECT_EQ(alone.exit_code, 1) << alone.output;
  EXPECT_NE(alone.output.find("agents not ready after 1"), std::string::npos) << alone.output;
}

}  // namespace
}  // namespace swarmpc::cli::testing
