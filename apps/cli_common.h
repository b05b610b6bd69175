// Shared pieces of the command-line tool: exit codes, usage errors, and the registry through
// which each subcommand (one file per command under apps/) adds itself to `swarmpc`.
#pragma once

#include <CLI/CLI.hpp>
#include <charconv>
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <system_error>

namespace swarmpc::cli {

constexpr int kExitOk = 0;
constexpr int kExitInternal = 1;
constexpr int kExitBadInput = 2;

/// Bad input discovered by the CLI itself (not by the scenario parser): exit code 2.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// For `--seed`: a decimal integer 0 .. 2^64 − 1 exactly. CLI11 alone reads "-1" and
/// "18446744073709551616" as 2^64 − 1 into a uint64.
inline const CLI::Validator kSeedText(
    [](std::string& text) -> std::string {
      std::uint64_t value = 0;
      const char* end = text.data() + text.size();
      const auto [ptr, ec] = std::from_chars(text.data(), end, value);
      if (text.empty() || ec != std::errc() || ptr != end) {
        return "'" + text + "' is not an integer in 0..18446744073709551615";
      }
      return "";
    },
    "UINT64");

/// Runs a parsed subcommand and returns the exit code; may throw UsageError, ScenarioError.
using CommandRunner = std::function<int()>;
/// Adds a subcommand (with its options) to `app` and returns what runs it once parsed.
using CommandSetup = std::function<CommandRunner(CLI::App& app)>;

/// Registers a subcommand; `order` sorts the help listing. Call from a namespace-scope
/// initialiser in the command's own file:
///   const bool kRegistered = RegisterCommand(30, [](CLI::App& app) { ... });
bool RegisterCommand(int order, CommandSetup setup);

}  // namespace swarmpc::cli

namespace swarmpc {
struct RunMetrics;
}

namespace swarmpc::cli {

/// Prints the summary `swarmpc run` prints (defined in main.cc).
void PrintRunSummary(const RunMetrics& metrics, const std::string& out_dir);

}  // namespace swarmpc::cli
