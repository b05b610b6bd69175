// Built-in scenarios: the embedded copies of scenarios/*.yaml, addressable by name.
#include "swarmpc/scenario/builtin_scenarios.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <string_view>

#include "embedded_scenarios.h"

namespace swarmpc {
namespace {

/// Display order of the well-known built-ins, simplest first; any other embedded file follows
/// by name.
constexpr std::array<std::string_view, 8> kDisplayOrder = {
    "single-hover", "point-to-point", "hexagon-expand", "cube-demo",
    "hexagon-swap", "rectangle-swap", "head-on",        "triangle-teams",
};

std::size_t DisplayRank(std::string_view name) {
  return static_cast<std::size_t>(std::find(kDisplayOrder.begin(), kDisplayOrder.end(), name) -
                                  kDisplayOrder.begin());
}

/// The one-line `description:` of an embedded file (empty when it has none).
std::string DescriptionOf(const char* yaml) {
  try {
    const YAML::Node root = YAML::Load(yaml);
    if (root.IsMap()) {
      const YAML::Node description = root["description"];
      if (description.IsDefined() && description.IsScalar()) return description.Scalar();
    }
  } catch (const YAML::Exception&) {
    // A broken built-in is reported by LoadScenario; the listing just shows no description.
  }
  return "";
}

std::vector<BuiltinScenarioInfo> MakeBuiltinList() {
  std::vector<BuiltinScenarioInfo> list;
  for (int i = 0; i < internal::kNumEmbeddedScenarios; ++i) {
    const internal::EmbeddedScenario& embedded = internal::kEmbeddedScenarios[i];
    list.push_back({embedded.name, DescriptionOf(embedded.yaml)});
  }
  std::stable_sort(list.begin(), list.end(),
                   [](const BuiltinScenarioInfo& a, const BuiltinScenarioInfo& b) {
                     const std::size_t rank_a = DisplayRank(a.name);
                     const std::size_t rank_b = DisplayRank(b.name);
                     return rank_a != rank_b ? rank_a < rank_b : a.name < b.name;
                   });
  return list;
}

}  // namespace

std::vector<BuiltinScenarioInfo> BuiltinScenarios() {
  static const std::vector<BuiltinScenarioInfo> list = MakeBuiltinList();
  return list;
}

std::optional<std::string> BuiltinScenarioYaml(const std::string& name) {
  for (int i = 0; i < internal::kNumEmbeddedScenarios; ++i) {
    if (name == internal::kEmbeddedScenarios[i].name) return internal::kEmbeddedScenarios[i].yaml;
  }
  return std::nullopt;
}

Scenario LoadScenario(const std::string& name_or_path,
                      const std::vector<ScenarioOverride>& overrides) {
  if (std::optional<std::string> yaml = BuiltinScenarioYaml(name_or_path)) {
    return ParseScenario(*yaml, "builtin:" + name_or_path, overrides);
  }
  try {
    return LoadScenarioFile(name_or_path, overrides);
  } catch (const ScenarioError& error) {
    // A bare word that is neither a built-in nor a file: list the built-ins.
    if (error.line() == 0 && error.file() == name_or_path &&
        name_or_path.find_first_of("/.") == std::string::npos) {
      std::string names;
      for (const BuiltinScenarioInfo& info : BuiltinScenarios()) {
        names += (names.empty() ? "" : ", ") + info.name;
      }
      throw ScenarioError(name_or_path, 0, "",
                          "neither a built-in scenario nor a file; built-ins: " + names);
    }
    throw;
  }
}

}  // namespace swarmpc
