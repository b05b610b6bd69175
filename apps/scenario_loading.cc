#include "scenario_loading.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "cli_common.h"

namespace swarmpc::cli {

std::vector<ScenarioOverride> CollectOverrides(const std::vector<std::string>& sets,
                                               const std::string& controller,
                                               const std::optional<std::uint64_t>& seed) {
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
  // A uint64 end to end (kSeedText refuses a negative or too large value).
  if (seed) overrides.push_back({"simulation.seed", std::to_string(*seed)});
  return overrides;
}

std::string ThreadsOverride(long long threads) {
  if (threads < 0 || threads > 1024) {
    throw UsageError("--threads must be an integer in 0..1024 (0: one per core)");
  }
  return "controller.threads=" + std::to_string(threads);
}

std::string UntilArrivedOverride(double seconds) {
  if (!(seconds >= 0 && std::isfinite(seconds))) {
    throw UsageError("--until-arrived must be a number of seconds >= 0");
  }
  char text[32];
  std::snprintf(text, sizeof(text), "%.17g", seconds);  // the same double back
  return std::string("until_arrived=") + text;
}

}  // namespace swarmpc::cli
