// Random processes of the world: wind gusts and sensor noise. Deterministic for a given seed.
#pragma once

#include <cstdint>
#include <random>

#include "swarmpc/common/random.h"
#include "swarmpc/common/types.h"
#include "swarmpc/scenario/scenario.h"

namespace swarmpc {

/// Wind = mean + gust, each gust axis a first-order Gauss–Markov process
/// ġ = −g/T_c + σ √(2/T_c) ξ (stationary standard deviation σ), discretised exactly.
class WindField {
 public:
  WindField(const WindSpec& spec, std::uint64_t seed);
  void Step(double dt);
  Vec3 velocity() const { return spec_.mean + gust_; }
  bool active() const { return spec_.mean.squaredNorm() > 0 || spec_.gust_sigma > 0; }

 private:
  WindSpec spec_;
  Vec3 gust_ = Vec3::Zero();
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
};

/// Adds white Gaussian noise to a true 12-state: what the drone's estimator would report.
class StateSensor {
 public:
  StateSensor(const SensorNoiseSpec& spec, std::uint64_t seed);
  State Measure(const State& truth);

 private:
  SensorNoiseSpec spec_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
};

}  // namespace swarmpc
