#include "scenario_loading.h"

#include <algorithm>

#include "cli_common.h"

namespace swarmpc::cli {

std::vector<ScenarioOverride> CollectOverrides(const std::vector<std::string>& sets,
                                               const std::string& controller,
                                               const std::optional<long long>& seed) {
  std::vector<ScenarioOverride> overrides;
  for (const std::string& s : sets) overrides.push_back(ParseOverride(s));
  if (!controller.empty()) {
    const std::vector<std::string> known = KnownControllerTypes();
    if (std::find(known.begin(), known.end(), controller) == known.end()) {
      std::string list;
      for (const std::string& k : known) list += (list.empty() ? "" : ", ") + k;
      throw UsageError("--controller: unknown controller type '" + controller +
                       "' (known: " + list + ")");
    }
    overrides.push_back({"controller.type", controller});
  }
  if (seed) {
    if (*seed < 0) throw UsageError("--seed must be a non-negative integer");
    overrides.push_back({"simulation.seed", std::to_string(*seed)});
  }
  return overrides;
}

std::string ThreadsOverride(long long threads) {
  if (threads < 0 || threads > 1024) {
    throw UsageError("--threads must be an integer in 0..1024 (0: one per core)");
  }
  return "controller.threads=" + std::to_string(threads);
}

}  // namespace swarmpc::cli
