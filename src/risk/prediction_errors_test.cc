#include "swarmpc/risk/prediction_errors.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <stdexcept>
#include <vector>

#include "swarmpc/common/check.h"
#include "swarmpc/risk/risk_measures.h"

namespace swarmpc {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

// Predictions that encode who made them: the step-l prediction made at tick s is (s, l, 0), and
// the observation at tick t is (0, 0, t), so an error e = (−s, −l, t) names its source tick,
// step and target tick.
std::vector<Vec3> EncodedPrediction(long source, int horizon) {
  std::vector<Vec3> predicted(horizon);
  for (int l = 1; l <= horizon; ++l) predicted[l - 1] = Vec3(source, l, 0.0);
  return predicted;
}
void EncodedUpdate(PredictionErrorTracker& tracker, long tick) {
  tracker.Update(tick, Vec3(0.0, 0.0, tick), EncodedPrediction(tick, tracker.horizon()));
}
// The target ticks of step l's samples, after checking that each came from tick target − l.
std::multiset<long> TargetTicks(const PredictionErrorTracker& tracker, int l) {
  std::multiset<long> targets;
  for (const Vec3& e : tracker.Samples(l)) {
    const long source = static_cast<long>(-e.x());
    const long target = static_cast<long>(e.z());
    EXPECT_EQ(-e.y(), l);
    EXPECT_EQ(target - source, l) << "source " << source << " target " << target;
    targets.insert(target);
  }
  return targets;
}

// A thing at constant acceleration a, predicted at constant velocity from its true state:
// p(t + τ) − p(t) − v(t) τ = ½ a τ², so the step-l error is ½ a (l dt)² at every tick.
TEST(PredictionErrorTrackerTest, ConstantVelocityPredictionOfAcceleratingThing) {
  const double dt = 0.1;
  const int horizon = 5;
  const int capacity = 8;
  const Vec3 p0(1.0, -2.0, 3.0);
  const Vec3 v0(0.5, 0.2, -0.1);
  const Vec3 a(0.4, -0.3, 0.2);
  auto position = [&](double t) -> Vec3 { return p0 + v0 * t + 0.5 * a * t * t; };
  auto velocity = [&](double t) -> Vec3 { return v0 + a * t; };
  PredictionErrorTracker tracker(horizon, capacity);
  std::vector<Vec3> predicted(horizon);
  for (long tick = 0; tick < 30; ++tick) {
    const double t = tick * dt;
    for (int l = 1; l <= horizon; ++l) predicted[l - 1] = position(t) + velocity(t) * (l * dt);
    tracker.Update(tick, position(t), predicted);
    EXPECT_EQ(tracker.last_tick(), tick);
    for (int l = 1; l <= horizon; ++l) {
      // Errors for step l exist from tick l on.
      const long expected = std::clamp<long>(tick - l + 1, 0, capacity);
      ASSERT_EQ(static_cast<long>(tracker.Samples(l).size()), expected) << tick << " " << l;
    }
  }
  for (int l = 1; l <= horizon; ++l) {
    const Vec3 expected = 0.5 * a * (l * dt) * (l * dt);  // step 5: (0.05, −0.0375, 0.025) m
    for (const Vec3& e : tracker.Samples(l)) {
      EXPECT_NEAR((e - expected).norm(), 0.0, 1e-13) << "l " << l;
    }
  }
  EXPECT_NEAR(tracker.Samples(5)[0].x(), 0.05, 1e-13);
  // Fed to the risk measures: every sample is the same, so CVaR along n is nᵀ(½ a (l dt)²).
  RiskSpec spec;
  spec.type = RiskType::kCvar;
  const Vec3 n = a.normalized();
  EXPECT_NEAR(RiskMargin(spec, tracker.Samples(4), n), 0.5 * a.norm() * 0.16, 1e-13);
}

TEST(PredictionErrorTrackerTest, KeepsOnlyTheLastCapacityErrors) {
  PredictionErrorTracker tracker(3, 4);
  for (long tick = 0; tick < 12; ++tick) EncodedUpdate(tracker, tick);
  for (int l = 1; l <= 3; ++l) {
    ASSERT_EQ(tracker.Samples(l).size(), 4u);
    EXPECT_EQ(TargetTicks(tracker, l), (std::multiset<long>{8, 9, 10, 11})) << "l " << l;
  }
  // Before the ring fills: chronological.
  PredictionErrorTracker fresh(3, 4);
  for (long tick = 0; tick < 3; ++tick) EncodedUpdate(fresh, tick);
  ASSERT_EQ(fresh.Samples(1).size(), 2u);
  EXPECT_EQ(fresh.Samples(1)[0].z(), 1.0);
  EXPECT_EQ(fresh.Samples(1)[1].z(), 2.0);
  EXPECT_EQ(TargetTicks(fresh, 2), (std::multiset<long>{2}));
  EXPECT_TRUE(fresh.Samples(3).empty());
}

TEST(PredictionErrorTrackerTest, GapsInTicksMatchOnlyPredictionsForTheObservedTick) {
  PredictionErrorTracker tracker(3, 10);
  for (const long tick : {0L, 1L, 2L}) EncodedUpdate(tracker, tick);
  EXPECT_EQ(TargetTicks(tracker, 1), (std::multiset<long>{1, 2}));
  EXPECT_EQ(TargetTicks(tracker, 2), (std::multiset<long>{2}));
  EXPECT_TRUE(tracker.Samples(3).empty());
  // Ticks 3 and 4 are skipped. At 5 only tick 2's step-3 prediction targets it.
  EncodedUpdate(tracker, 5);
  EXPECT_EQ(TargetTicks(tracker, 1), (std::multiset<long>{1, 2}));
  EXPECT_EQ(TargetTicks(tracker, 2), (std::multiset<long>{2}));
  EXPECT_EQ(TargetTicks(tracker, 3), (std::multiset<long>{5}));
  // At 6: tick 5's step 1; the ring slot of tick 3 still holds tick 0's (stale) prediction,
  // which must not be matched.
  EncodedUpdate(tracker, 6);
  // At 7: ticks 6 (step 1) and 5 (step 2); the slot of tick 4 holds tick 1's.
  EncodedUpdate(tracker, 7);
  EXPECT_EQ(TargetTicks(tracker, 1), (std::multiset<long>{1, 2, 6, 7}));
  EXPECT_EQ(TargetTicks(tracker, 2), (std::multiset<long>{2, 7}));
  EXPECT_EQ(TargetTicks(tracker, 3), (std::multiset<long>{5}));
  // A gap longer than the horizon matches nothing.
  EncodedUpdate(tracker, 20);
  EXPECT_EQ(tracker.Samples(1).size() + tracker.Samples(2).size() + tracker.Samples(3).size(), 7u);
  EncodedUpdate(tracker, 21);
  EXPECT_EQ(TargetTicks(tracker, 1), (std::multiset<long>{1, 2, 6, 7, 21}));
}

TEST(PredictionErrorTrackerTest, NegativeTicksWork) {
  PredictionErrorTracker tracker(4, 5);
  for (long tick = -6; tick <= 1; ++tick) EncodedUpdate(tracker, tick);
  EXPECT_EQ(TargetTicks(tracker, 1), (std::multiset<long>{-3, -2, -1, 0, 1}));
  EXPECT_EQ(TargetTicks(tracker, 4), (std::multiset<long>{-2, -1, 0, 1}));
}

TEST(PredictionErrorTrackerTest, ResetForgetsPredictionsAndErrors) {
  PredictionErrorTracker tracker(3, 4);
  for (long tick = 0; tick < 6; ++tick) EncodedUpdate(tracker, tick);
  ASSERT_EQ(tracker.Samples(1).size(), 4u);
  tracker.Reset();
  EXPECT_EQ(tracker.last_tick(), PredictionErrorTracker::kNoTick);
  for (int l = 1; l <= 3; ++l) EXPECT_TRUE(tracker.Samples(l).empty());
  // Tick 6 would match ticks 3..5's predictions had they been kept.
  EncodedUpdate(tracker, 6);
  for (int l = 1; l <= 3; ++l) EXPECT_TRUE(tracker.Samples(l).empty());
  EncodedUpdate(tracker, 7);
  EXPECT_EQ(TargetTicks(tracker, 1), (std::multiset<long>{7}));
  // Time going back (a restarted run) resets too.
  EncodedUpdate(tracker, 2);
  EXPECT_EQ(tracker.last_tick(), 2);
  for (int l = 1; l <= 3; ++l) EXPECT_TRUE(tracker.Samples(l).empty());
  EncodedUpdate(tracker, 3);
  EXPECT_EQ(TargetTicks(tracker, 1), (std::multiset<long>{3}));
}

TEST(PredictionErrorTrackerTest, SkipsNonFiniteErrors) {
  PredictionErrorTracker tracker(2, 4);
  tracker.Update(0, Vec3::Zero(), std::vector<Vec3>{Vec3(1, 0, 0), Vec3(kNan, 0, 0)});
  // A non-finite observation records nothing but the prediction is stored.
  tracker.Update(1, Vec3(kNan, 0, 0), std::vector<Vec3>{Vec3(2, 0, 0), Vec3(3, 0, 0)});
  EXPECT_TRUE(tracker.Samples(1).empty());
  EXPECT_EQ(tracker.last_tick(), 1);
  // Tick 2: step 1 from tick 1 (2, 0, 0); step 2 from tick 0 is NaN and skipped.
  tracker.Update(2, Vec3(2.5, 0, 0), std::vector<Vec3>{Vec3::Zero(), Vec3::Zero()});
  ASSERT_EQ(tracker.Samples(1).size(), 1u);
  EXPECT_EQ(tracker.Samples(1)[0], Vec3(0.5, 0, 0));
  EXPECT_TRUE(tracker.Samples(2).empty());
}

TEST(PredictionErrorTrackerTest, ValidatesSizes) {
  EXPECT_THROW(PredictionErrorTracker(0, 5), std::invalid_argument);
  EXPECT_THROW(PredictionErrorTracker(3, 0), std::invalid_argument);
  PredictionErrorTracker tracker(3, 7);
  EXPECT_EQ(tracker.horizon(), 3);
  EXPECT_EQ(tracker.capacity(), 7);
  EXPECT_EQ(tracker.last_tick(), PredictionErrorTracker::kNoTick);
  EXPECT_TRUE(tracker.Samples(0).empty());
  EXPECT_TRUE(tracker.Samples(4).empty());
  EXPECT_TRUE(tracker.Samples(-1).empty());
  const std::vector<Vec3> short_prediction(2, Vec3::Zero());
  EXPECT_THROW(tracker.Update(0, Vec3::Zero(), short_prediction), InternalError);
}

}  // namespace
}  // namespace swarmpc
