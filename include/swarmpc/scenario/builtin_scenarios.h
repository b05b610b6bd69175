// Scenarios shipped with swarmpc, addressable by name on the command line.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "swarmpc/scenario/scenario_parser.h"

namespace swarmpc {

struct BuiltinScenarioInfo {
  std::string name;
  std::string description;  ///< one line
};

/// All built-ins, in display order.
std::vector<BuiltinScenarioInfo> BuiltinScenarios();
/// The YAML text of a built-in; nullopt for an unknown name.
std::optional<std::string> BuiltinScenarioYaml(const std::string& name);
/// Loads `name_or_path`: a built-in name, else a file path. Throws ScenarioError.
Scenario LoadScenario(const std::string& name_or_path,
                      const std::vector<ScenarioOverride>& overrides = {});

}  // namespace swarmpc
