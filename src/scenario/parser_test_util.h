// Helpers of the scenario parser's tests: parse a document and look at the error it raises.
#pragma once

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "swarmpc/scenario/scenario_parser.h"

namespace swarmpc::testing {

struct ErrorInfo {
  bool thrown = false;
  std::string file, key, what;
  int line = -1;
};

inline ErrorInfo ParseError(const std::string& yaml,
                            const std::vector<ScenarioOverride>& overrides = {}) {
  ErrorInfo info;
  try {
    ParseScenario(yaml, "t.yaml", overrides);
  } catch (const ScenarioError& e) {
    info = {true, e.file(), e.key(), e.what(), e.line()};
  }
  return info;
}

/// Asserts that `yaml` fails at `line` / `key` with `message` in what().
inline void ExpectError(const std::string& yaml, int line, const std::string& key,
                        const std::string& message,
                        const std::vector<ScenarioOverride>& overrides = {},
                        const std::string& file = "t.yaml") {
  const ErrorInfo e = ParseError(yaml, overrides);
  ASSERT_TRUE(e.thrown) << "no ScenarioError for:\n" << yaml;
  EXPECT_EQ(e.file, file) << e.what;
  EXPECT_EQ(e.line, line) << e.what;
  EXPECT_EQ(e.key, key) << e.what;
  EXPECT_NE(e.what.find(message), std::string::npos) << "'" << message << "' not in: " << e.what;
}

inline std::string WithAgents(const std::string& header, const std::string& agents) {
  return "version: 1\nname: t\n" + header + "agents:\n" + agents;
}

}  // namespace swarmpc::testing
