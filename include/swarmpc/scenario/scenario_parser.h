// Reading scenario files (format version 1) with strict validation.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "swarmpc/scenario/scenario.h"

namespace swarmpc {

/// Bad user input in a scenario: the message names the file, line and key, e.g.
/// "cube.yaml:12: agents[0].goal: inside obstacle 0 (box)".
class ScenarioError : public std::runtime_error {
 public:
  ScenarioError(std::string file, int line, std::string key, const std::string& what);
  const std::string& file() const { return file_; }
  int line() const { return line_; }  ///< 1-based; 0 when not known
  const std::string& key() const { return key_; }

 private:
  std::string file_;
  int line_;
  std::string key_;
};

/// One `--set key.path=value` override, applied to the YAML document before validation.
/// `value` is parsed as YAML (so "[1, 2, 3]" is a list, "0.2" a number).
struct ScenarioOverride {
  std::string key;  ///< dotted path, list items by index: "agents.0.goal", "controller.dt"
  std::string value;
};

/// Every controller `type` the scenario format accepts, in display order: "tracking",
/// "orca-mpc", "orca", "centralized", "centralized-joint", "obca-risk". Whether a type is
/// implemented in this build is the controller factory's business; the parser only rejects names
/// not in this list.
std::vector<std::string> KnownControllerTypes();

/// Parses "key.path=value"; throws ScenarioError (file "--set") when malformed.
ScenarioOverride ParseOverride(const std::string& text);

/// Parses and validates YAML text. `file_name` is used in error messages and as `source`.
/// Throws ScenarioError on any problem: unknown key, wrong type, non-finite number, start or
/// goal inside an obstacle or outside the bounds, overlapping starts, an empty polytope, ...
Scenario ParseScenario(const std::string& yaml_text, const std::string& file_name,
                       const std::vector<ScenarioOverride>& overrides = {});
/// Reads and parses a file (ScenarioError when it cannot be read).
Scenario LoadScenarioFile(const std::string& path,
                          const std::vector<ScenarioOverride>& overrides = {});

}  // namespace swarmpc
