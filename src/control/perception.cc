#include "swarmpc/control/perception.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "swarmpc/common/random.h"

namespace swarmpc {
namespace {

/// Kinds of random draws, so that the streams never overlap.
constexpr std::uint64_t kAgentStream = 1, kObstacleStream = 2, kLinkStream = 3;

}  // namespace

Perception::Perception(const ObservationNoiseSpec& noise, const CommunicationSpec& link,
                       double control_dt, std::uint64_t seed)
    : noise_(noise), link_(link), seed_(SplitMix64(seed ^ 0x70657263657074ULL)) {
  // Messages of tick t are used at t + 1 (every drone solves at once); a delay of d seconds
  // adds ceil(d / dt) ticks (a tiny tolerance keeps d = k dt at k).
  delay_ticks_ = control_dt > 0 ? static_cast<int>(std::ceil(link.delay / control_dt - 1e-9)) : 0;
  if (delay_ticks_ < 0) delay_ticks_ = 0;
}

void Perception::BeginTick(long tick, const std::vector<PerceivedMotion>& broadcast,
                           const std::vector<PerceivedMotion>& moving_truth) {
  tick_ = tick;
  broadcast_.assign(broadcast.begin(), broadcast.end());
  moving_.assign(moving_truth.begin(), moving_truth.end());
  silent_.assign(broadcast_.size(), 0.0);
}

void Perception::MarkSilent(int other, double margin) {
  if (other < 0 || other >= num_agents()) return;
  silent_[static_cast<size_t>(other)] = std::max(margin, 1e-9);
}

double Perception::silent_margin(int other) const {
  if (other < 0 || static_cast<size_t>(other) >= silent_.size()) return 0.0;
  return silent_[static_cast<size_t>(other)];
}

PerceivedMotion Perception::Noisy(const PerceivedMotion& truth, int observer,
                                  std::uint64_t thing) const {
  if (!noise_.active()) return truth;
  PerceivedMotion seen = truth;
  seen.position += noise_.bias;
  // Six normals from three Box–Muller pairs, keyed by (seed, tick, observer, thing, pair).
  const std::uint64_t key = SplitMix64(
      seed_ ^ SplitMix64(static_cast<std::uint64_t>(tick_) ^
                         SplitMix64(static_cast<std::uint64_t>(observer) ^ SplitMix64(thing))));
  double z[6];
  for (int pair = 0; pair < 3; ++pair) {
    const std::uint64_t a = SplitMix64(key + 2 * static_cast<std::uint64_t>(pair));
    const std::uint64_t b = SplitMix64(key + 2 * static_cast<std::uint64_t>(pair) + 1);
    const double r = std::sqrt(-2.0 * std::log(OpenUnitInterval(a)));
    const double phi = 2.0 * std::numbers::pi * OpenUnitInterval(b);
    z[2 * pair] = r * std::cos(phi);
    z[2 * pair + 1] = r * std::sin(phi);
  }
  for (int k = 0; k < 3; ++k) {
    seen.position[k] += noise_.position * z[k];
    seen.velocity[k] += noise_.velocity * z[3 + k];
  }
  return seen;
}

PerceivedMotion Perception::Agent(int observer, int other) const {
  const PerceivedMotion& truth = broadcast_[static_cast<size_t>(other)];
  return Noisy(truth, observer, (kAgentStream << 60) ^ static_cast<std::uint64_t>(other));
}

PerceivedMotion Perception::MovingObstacle(int observer, int m) const {
  const PerceivedMotion& truth = moving_[static_cast<size_t>(m)];
  return Noisy(truth, observer, (kObstacleStream << 60) ^ static_cast<std::uint64_t>(m));
}

bool Perception::Delivered(int sender, int receiver, long sent_tick) const {
  if (link_.loss <= 0.0) return true;
  const std::uint64_t key = SplitMix64(
      seed_ ^ SplitMix64((kLinkStream << 60) ^
                         SplitMix64(static_cast<std::uint64_t>(sent_tick) ^
                                    SplitMix64(static_cast<std::uint64_t>(sender) ^
                                               SplitMix64(static_cast<std::uint64_t>(receiver))))));
  return OpenUnitInterval(key) >= link_.loss;
}

}  // namespace swarmpc
