// Helpers of the CLI's end-to-end tests (apps/*_test.cc): run the built binary, scratch dirs.
#pragma once

#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <string>

namespace swarmpc::cli::testing {

struct Result {
  int exit_code = -1;
  std::string output;  // stdout and stderr
};

/// Runs `swarmpc <args>` (the binary under test, SWARMPC_BINARY) and collects its output.
inline Result RunCli(const std::string& args) {
  const std::string command = std::string(SWARMPC_BINARY) + " " + args + " 2>&1";
  Result r;
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return r;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, pipe)) > 0) r.output.append(buf, n);
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

/// An empty scratch directory under the system temp dir, named after the test.
inline std::filesystem::path TempDir(const std::string& name) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("swarmpc_cli_test_" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace swarmpc::cli::testing
