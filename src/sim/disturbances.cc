#include "swarmpc/sim/disturbances.h"

#include <cmath>

namespace swarmpc {

WindField::WindField(const WindSpec& spec, std::uint64_t seed) : spec_(spec), rng_(seed) {
  if (spec_.gust_sigma > 0) {
    for (int i = 0; i < 3; ++i) gust_[i] = spec_.gust_sigma * normal_(rng_);
  }
}

void WindField::Step(double dt) {
  if (spec_.gust_sigma <= 0) return;
  // Exact discretisation of the Ornstein–Uhlenbeck process: keeps σ for any dt.
  const double a = std::exp(-dt / spec_.gust_time_constant);
  const double b = spec_.gust_sigma * std::sqrt(1.0 - a * a);
  for (int i = 0; i < 3; ++i) gust_[i] = a * gust_[i] + b * normal_(rng_);
}

StateSensor::StateSensor(const SensorNoiseSpec& spec, std::uint64_t seed)
    : spec_(spec), rng_(seed) {}

State StateSensor::Measure(const State& truth) {
  State x = truth;
  const double sigma[4] = {spec_.position, spec_.velocity, spec_.attitude, spec_.rate};
  for (int group = 0; group < 4; ++group) {
    if (sigma[group] <= 0) continue;
    for (int i = 0; i < 3; ++i) x[3 * group + i] += sigma[group] * normal_(rng_);
  }
  x.head<3>() += spec_.position_bias;
  return x;
}

}  // namespace swarmpc
