// The README's library example: fly a built-in scenario and print its outcome.
#include <cstdio>

#include "swarmpc/swarmpc.h"

int main() {
  swarmpc::Scenario scenario = swarmpc::LoadScenario("point-to-point", {{"simulation.seed", "7"}});
  swarmpc::RunResult result = swarmpc::RunScenario(scenario);
  const swarmpc::RunMetrics& m = result.metrics;
  std::printf("reached %d/%d, collisions %d, median solve %.2f ms\n", m.reached, m.agents,
              m.collisions, m.solve_time_ms.p50);
  return m.all_reached && m.collisions == 0 ? 0 : 1;
}
