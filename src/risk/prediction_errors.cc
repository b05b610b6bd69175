#include "swarmpc/risk/prediction_errors.h"

#include <algorithm>
#include <cstddef>
#include <cstdlib>
#include <stdexcept>
#include <string>

#include "swarmpc/common/check.h"
#include "swarmpc/common/log.h"

namespace swarmpc {
namespace {

// tick mod h in [0, h), also for negative ticks.
int RingSlot(long tick, int h) {
  const long r = tick % h;
  return static_cast<int>(r < 0 ? r + h : r);
}

}  // namespace

PredictionErrorTracker::PredictionErrorTracker(int horizon, int capacity)
    : horizon_(horizon), capacity_(capacity) {
  if (horizon < 1) {
    throw std::invalid_argument("PredictionErrorTracker: horizon must be >= 1, got " +
                                std::to_string(horizon));
  }
  if (capacity < 1) {
    throw std::invalid_argument("PredictionErrorTracker: capacity must be >= 1, got " +
                                std::to_string(capacity));
  }
  predictions_.assign(static_cast<std::size_t>(horizon) * horizon, Vec3::Zero());
  prediction_ticks_.assign(horizon, kNoTick);
  errors_.assign(static_cast<std::size_t>(horizon) * capacity, Vec3::Zero());
  error_counts_.assign(horizon, 0);
  error_next_.assign(horizon, 0);
}

void PredictionErrorTracker::Update(long tick, const Vec3& observed,
                                    std::span<const Vec3> predicted) {
  SWARMPC_CHECK(predicted.size() == static_cast<std::size_t>(horizon_),
                "PredictionErrorTracker::Update: one prediction per look-ahead step");
  if (last_tick_ != kNoTick && tick <= last_tick_) Reset();
  const int h = horizon_;
  if (observed.allFinite()) {
    for (int l = 1; l <= h; ++l) {
      // kNoTick marks empty slots: a source tick at or below it is never matched (no overflow).
      if (tick <= kNoTick + l) break;
      const long source = tick - l;
      const int slot = RingSlot(source, h);
      if (prediction_ticks_[slot] != source) continue;
      const Vec3 error = observed - predictions_[static_cast<std::size_t>(slot) * h + (l - 1)];
      if (!error.allFinite()) continue;
      const int step = l - 1;
      errors_[static_cast<std::size_t>(step) * capacity_ + error_next_[step]] = error;
      error_next_[step] = error_next_[step] + 1 == capacity_ ? 0 : error_next_[step] + 1;
      error_counts_[step] = std::min(error_counts_[step] + 1, capacity_);
    }
  }
  const int slot = RingSlot(tick, h);
  std::copy(predicted.begin(), predicted.end(),
            predictions_.begin() + static_cast<std::ptrdiff_t>(slot) * h);
  prediction_ticks_[slot] = tick;
  last_tick_ = tick;
}

std::span<const Vec3> PredictionErrorTracker::Samples(int l) const {
  if (l < 1 || l > horizon_) return {};
  const std::size_t step = static_cast<std::size_t>(l - 1);
  return std::span<const Vec3>(errors_.data() + step * capacity_, error_counts_[step]);
}

void PredictionErrorTracker::Reset() {
  std::fill(prediction_ticks_.begin(), prediction_ticks_.end(), kNoTick);
  std::fill(error_counts_.begin(), error_counts_.end(), 0);
  std::fill(error_next_.begin(), error_next_.end(), 0);
  last_tick_ = kNoTick;
}

}  // namespace swarmpc
