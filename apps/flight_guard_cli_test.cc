// The refactoring guard: every built-in scenario (and every controller type on a few of them)
// flown for a short time must give the same `trajectory.csv` and `metrics.json` (timings aside),
// bit for bit, as recorded in tests/golden/flights.txt. A change that is meant to change how
// drones fly updates that file (SWARMPC_UPDATE_GOLDEN=1, see tests/golden/README.md) and says
// why in its commit; a change that is not (a refactor) must leave it alone.
//
// The recorded bits are those of a Release build by GCC on x86-64 with the AVX2 + FMA kernels
// of the Riccati solver (chosen at run time); other builds (the sanitizer build at -O1, a CPU
// without AVX2) round differently and skip these tests.
#include <gtest/gtest.h>

#include <cctype>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <ostream>
#include <sstream>
#include <string>
#include <vector>

#include "cli_test_util.h"

namespace swarmpc::cli::testing {
namespace {

const std::filesystem::path kGoldenFile =
    std::filesystem::path(SWARMPC_SOURCE_DIR) / "tests" / "golden" / "flights.txt";

/// One recorded flight: a name, the `swarmpc run` arguments, and the two hashes.
struct GoldenFlight {
  std::string name;
  std::string args;
  std::string trajectory_hash;
  std::string metrics_hash;
};

/// gtest prints a parameter with this (test listings, failure messages).
void PrintTo(const GoldenFlight& flight, std::ostream* os) { *os << "swarmpc run " << flight.args; }

/// tests/golden/flights.txt: `name | run arguments | trajectory hash | metrics hash` per line;
/// `#` starts a comment line.
std::vector<GoldenFlight> ReadGoldenFlights() {
  std::vector<GoldenFlight> flights;
  std::ifstream in(kGoldenFile);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> fields;
    std::stringstream ss(line);
    std::string field;
    while (std::getline(ss, field, '|')) {
      const auto b = field.find_first_not_of(' ');
      const auto e = field.find_last_not_of(' ');
      fields.push_back(b == std::string::npos ? "" : field.substr(b, e - b + 1));
    }
    if (fields.size() != 4) {
      fields.resize(4);
      fields[2] = fields[3] = "malformed line: " + line;
    }
    flights.push_back({fields[0], fields[1], fields[2], fields[3]});
  }
  return flights;
}

/// FNV-1a, 64 bit, as 16 hex digits: enough to tell two byte strings apart in a guard.
std::string Fnv1a64(const std::string& bytes) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 0x100000001b3ULL;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// metrics.json without the fields that measure the machine rather than the flight.
std::string MetricsWithoutTimings(const std::string& text) {
  nlohmann::json j = nlohmann::json::parse(text);
  for (const char* key : {"solve_time_ms", "step_wall_ms", "wall_time_s", "real_time_factor"}) {
    j.erase(key);
  }
  return j.dump(1);
}

bool CpuHasAvx2Fma() {
#if defined(__x86_64__)
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
  return false;
#endif
}

class FlightGuardTest : public ::testing::TestWithParam<GoldenFlight> {};

TEST_P(FlightGuardTest, FliesBitIdenticalToRecording) {
#ifdef SWARMPC_SANITIZED_BUILD
  GTEST_SKIP() << "recorded for the Release build; the sanitizer build rounds differently";
#endif
  if (!CpuHasAvx2Fma()) GTEST_SKIP() << "recorded with the AVX2 + FMA kernels";
  const GoldenFlight& flight = GetParam();
  const std::filesystem::path dir = TempDir("guard_" + flight.name);
  const Result r = RunCli("run " + flight.args + " -q --out " + (dir / "run").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string trajectory = Fnv1a64(ReadFile(dir / "run" / "trajectory.csv"));
  const std::string metrics =
      Fnv1a64(MetricsWithoutTimings(ReadFile(dir / "run" / "metrics.json")));
  if (std::getenv("SWARMPC_UPDATE_GOLDEN") != nullptr) {
    // Prints the line to record; tests/golden/README.md says how to collect them.
    std::printf("GOLDEN %s | %s | %s | %s\n", flight.name.c_str(), flight.args.c_str(),
                trajectory.c_str(), metrics.c_str());
  } else {
    EXPECT_EQ(trajectory, flight.trajectory_hash)
        << flight.name << ": trajectory.csv changed (swarmpc run " << flight.args << ")";
    EXPECT_EQ(metrics, flight.metrics_hash)
        << flight.name << ": metrics.json changed (swarmpc run " << flight.args << ")";
  }
  std::filesystem::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Recorded, FlightGuardTest, ::testing::ValuesIn(ReadGoldenFlights()),
                         [](const ::testing::TestParamInfo<GoldenFlight>& info) {
                           std::string name = info.param.name;
                           for (char& c : name) {
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           }
                           return name;
                         });

TEST(FlightGuardFileTest, CoversEveryBuiltinScenario) {
  const std::vector<GoldenFlight> flights = ReadGoldenFlights();
  ASSERT_FALSE(flights.empty()) << kGoldenFile;
  std::map<std::string, int> covered;
  for (const GoldenFlight& f : flights) {
    EXPECT_EQ(f.trajectory_hash.size(), 16u) << f.name << ": " << f.trajectory_hash;
    EXPECT_EQ(f.metrics_hash.size(), 16u) << f.name << ": " << f.metrics_hash;
    ++covered[f.args.substr(0, f.args.find(' '))];
  }
  for (const auto& entry : std::filesystem::directory_iterator(
           std::filesystem::path(SWARMPC_SOURCE_DIR) / "scenarios")) {
    if (entry.path().extension() != ".yaml") continue;
    EXPECT_GT(covered[entry.path().stem().string()], 0)
        << "built-in " << entry.path().stem() << " has no recorded flight in " << kGoldenFile;
  }
}

}  // namespace
}  // namespace swarmpc::cli::testing
