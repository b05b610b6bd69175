// The agent generators of the `agents:` section (circle, sphere, ...) and their errors.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "parser_test_util.h"
#include "swarmpc/scenario/scenario_parser.h"

namespace swarmpc {
namespace {

using namespace swarmpc::testing;  // NOLINT: shared test helpers

/// Expects agent i of `s` to be named d<i+1>, to start `radius` from `center` and to fly to the
/// point opposite its start.
void ExpectAntipodalSwap(const Scenario& s, const Vec3& center, double radius) {
  for (std::size_t i = 0; i < s.agents.size(); ++i) {
    const AgentSpec& a = s.agents[i];
    EXPECT_EQ(a.name, std::string(1, 'd').append(std::to_string(i + 1)));
    EXPECT_NEAR((a.start - center).norm(), radius, 1e-12);
    EXPECT_LT((a.goal - (2.0 * center - a.start)).norm(), 1e-12);
  }
}

TEST(ScenarioParserTest, CircleGeneratorMakesAntipodalGoals) {
  const Scenario s = ParseScenario(AgentList("  - {formation: circle, count: 16, radius: 4,"
                                             " center: [0, 0, 2], swap: antipodal, prefix: d}\n"),
                                   "t.yaml");
  ASSERT_EQ(s.agents.size(), 16u);
  const Vec3 center(0, 0, 2);
  ExpectAntipodalSwap(s, center, 4.0);
  for (std::size_t i = 0; i < s.agents.size(); ++i) {
    const AgentSpec& a = s.agents[i];
    EXPECT_NEAR(a.start.z(), 2.0, 1e-12);
    for (std::size_t j = 0; j < i; ++j) {
      EXPECT_GE((a.start - s.agents[j].start).norm(), 2.0 * s.vehicle.body_radius);
    }
  }
  // Even count: agent k's goal is agent k+8's start.
  EXPECT_LT((s.agents[0].goal - s.agents[8].start).norm(), 1e-12);
  // Neighbours 2·4·sin(π/16) apart.
  EXPECT_NEAR((s.agents[0].start - s.agents[1].start).norm(), 8.0 * std::sin(std::numbers::pi / 16),
              1e-12);
}

TEST(ScenarioParserTest, SphereGeneratorSpreadsPointsAndSwapsAntipodally) {
  const Scenario s =
      ParseScenario(WithAgents("world:\n  bounds: {min: [-10, -10, 0], max: [10, 10, 10]}\n",
                               "  - {formation: sphere, count: 32, radius: 4, center: [0, 0, 5],"
                               " swap: antipodal}\n"),
                    "t.yaml");
  ASSERT_EQ(s.agents.size(), 32u);
  const Vec3 center(0, 0, 5);
  ExpectAntipodalSwap(s, center, 4.0);
  double min_separation = 1e9;
  Vec3 mean = Vec3::Zero();
  for (std::size_t i = 0; i < s.agents.size(); ++i) {
    const AgentSpec& a = s.agents[i];
    mean += a.start / 32.0;
    for (std::size_t j = 0; j < i; ++j) {
      min_separation = std::min(min_separation, (a.start - s.agents[j].start).norm());
    }
  }
  // A Fibonacci lattice of 32 points on r = 4 has neighbours about 4·sqrt(4π/32) ≈ 2.5 m apart.
  EXPECT_GT(min_separation, 1.5);
  EXPECT_LT((mean - center).norm(), 0.2);
}

TEST(ScenarioParserTest, GeneratorsMixWithExplicitAgents) {
  const Scenario s =
      ParseScenario(WithAgents("",
                               "  - {name: lead, start: [8, 8, 1], goal: [-8, -8, 1]}\n"
                               "  - {formation: circle, count: 4, radius: 3, center: [0, 0, 2],"
                               " prefix: ring, phase: 0.5}\n"),
                    "t.yaml");
  ASSERT_EQ(s.agents.size(), 5u);
  EXPECT_EQ(s.agents[0].name, "lead");
  EXPECT_EQ(s.agents[1].name, "ring1");
  EXPECT_EQ(s.agents[4].name, "ring4");
  EXPECT_NEAR(s.agents[1].start.x(), 3 * std::cos(0.5), 1e-12);
  EXPECT_NEAR(s.agents[1].start.y(), 3 * std::sin(0.5), 1e-12);
}

TEST(ScenarioParserTest, GeneratorErrorsPointAtTheGenerator) {
  // 40 Fireflies on a 1 m circle are 0.16 m apart.
  ExpectAgentListErrors({
      {"  - {formation: circle, count: 40, radius: 1, center: [0, 0, 2]}\n", 4, "agents[0]",
       "generated agent d2: overlapping starts: d1 and d2"},
      {"  - {name: d1, start: [9, 9, 1], goal: [8, 8, 1]}\n"
       "  - {formation: circle, count: 3, radius: 2, center: [0, 0, 2]}\n",
       5, "agents[1]", "duplicate agent name 'd1' (also agents[0])"},
      {"  - {formation: circle, count: 3, radius: 20, center: [0, 0, 2]}\n", 4, "agents[0]",
       "generated agent d1: start [20, 0, 2] is outside the world bounds"},
      {"  - {formation: spiral, count: 3, radius: 2, center: [0, 0, 2]}\n", 4,
       "agents[0].formation", "unknown formation"},
      {"  - {formation: circle, count: 3, radius: 2, center: [0, 0, 2],"
       " swap: shift}\n",
       4, "agents[0].swap", "unknown swap"},
      {"  - {formation: circle, count: 3, radius: 2, centre: [0, 0, 2]}\n", 4, "agents[0].centre",
       "did you mean 'center'"},
  });
}

}  // namespace
}  // namespace swarmpc
