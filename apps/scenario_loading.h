// Loading the scenario a command flies: a built-in name or a file, with the `--set`,
// `--controller` and `--seed` overrides shared by `run`, `montecarlo` and `validate`.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "swarmpc/scenario/scenario_parser.h"

namespace swarmpc::cli {

/// The overrides of `--set key.path=value` (each, in order), then `--controller TYPE` (when not
/// empty) and `--seed N` (when given), to apply with `LoadScenario`. Throws ScenarioError for a
/// malformed `--set`, UsageError for an unknown controller type.
std::vector<ScenarioOverride> CollectOverrides(const std::vector<std::string>& sets,
                                               const std::string& controller,
                                               const std::optional<std::uint64_t>& seed);

/// The `--set` text of `--threads N` (worker threads of the per-drone controllers, 0: one per
/// core): "controller.threads=N". Throws UsageError unless N is in 0..1024.
std::string ThreadsOverride(long long threads);

/// The `--set` text of `--until-arrived S`: "until_arrived=S". Throws UsageError unless S ≥ 0.
std::string UntilArrivedOverride(double seconds);

}  // namespace swarmpc::cli
