// Helpers of the scenario parser's tests: parse a document and look at the error it raises.
#pragma once

#include <gtest/gtest.h>

#include <functional>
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

/// The document "version: 1", "name: t", then `header` (whole lines), then `agents:` and its
/// list items `agents`. `header` starts on line 3.
inline std::string WithAgents(const std::string& header, const std::string& agents) {
  return "version: 1\nname: t\n" + header + "agents:\n" + agents;
}

/// The one valid agent item most tests use.
inline constexpr const char* kOneAgent = "  - {name: a, start: [0, 0, 1], goal: [1, 1, 1]}\n";

/// `WithAgents(header, kOneAgent)`.
inline std::string OneAgent(const std::string& header) { return WithAgents(header, kOneAgent); }

/// `WithAgents("", agents)`: the agents' list items start on line 4.
inline std::string AgentList(const std::string& agents) { return WithAgents("", agents); }

/// A document that must fail to parse, and where and how (as `ExpectError`'s arguments).
struct ErrorCase {
  std::string text;  ///< the document, or what `ExpectErrors`' `document_of` makes of it
  int line = -1;
  std::string key;
  std::string message;
  std::vector<ScenarioOverride> overrides = {};
  std::string file = "t.yaml";
};

/// `ExpectError` for every case, with the document `document_of(text)`, each traced by its
/// position in `cases` and its key.
inline void ExpectErrors(const std::function<std::string(const std::string&)>& document_of,
                         const std::vector<ErrorCase>& cases) {
  for (size_t i = 0; i < cases.size(); ++i) {
    const ErrorCase& c = cases[i];
    SCOPED_TRACE("case " + std::to_string(i) + " (" + c.key + ")");
    ExpectError(document_of(c.text), c.line, c.key, c.message, c.overrides, c.file);
  }
}

/// `ExpectErrors` of cases whose text is the whole document.
inline void ExpectErrors(const std::vector<ErrorCase>& cases) {
  ExpectErrors([](const std::string& text) { return text; }, cases);
}

/// `ExpectErrors` of cases whose text is the header of `OneAgent`.
inline void ExpectHeaderErrors(const std::vector<ErrorCase>& cases) {
  ExpectErrors(OneAgent, cases);
}

/// `ExpectErrors` of cases whose text is the agent list of `AgentList`.
inline void ExpectAgentListErrors(const std::vector<ErrorCase>& cases) {
  ExpectErrors(AgentList, cases);
}

/// A `--set` assignment that must fail, and the key and message of its error.
struct SetErrorCase {
  std::string assignment;
  std::string key;
  std::string message;
};

/// Expects `yaml`, with each case's assignment as its only override, to fail with the case's
/// key and message, reported at line 0 of "--set".
inline void ExpectSetErrors(const std::string& yaml, const std::vector<SetErrorCase>& cases) {
  for (const SetErrorCase& c : cases) {
    SCOPED_TRACE(c.assignment);
    ExpectError(yaml, 0, c.key, c.message, {ParseOverride(c.assignment)}, "--set");
  }
}

}  // namespace swarmpc::testing
