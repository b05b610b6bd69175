// Online samples of a drone's prediction errors of another thing's motion (docs/risk.md): the
// data the risk-aware collision constraints (`RiskMargin`) learn from.
#pragma once

#include <limits>
#include <span>
#include <vector>

#include "swarmpc/common/types.h"

namespace swarmpc {

/// Prediction errors of one observed thing (a neighbour drone or a moving obstacle), per
/// look-ahead step. Every control tick t the drone predicts the thing's positions for ticks
/// t + 1 … t + H and observes where it is now; the tracker pairs each observation with the
/// predictions made l = 1 … H ticks earlier for this tick and keeps, per l, a rolling buffer of
/// the last `capacity` errors
///   e_l = observed position at tick t − position predicted at tick t − l for tick t   [m].
/// Memory O(H² + H·capacity), all allocated by the constructor; `Update` is O(H) and
/// allocation-free. Not thread-safe (one tracker per observer and observed thing).
class PredictionErrorTracker {
 public:
  /// `last_tick()` before the first `Update` and after `Reset`.
  static constexpr long kNoTick = std::numeric_limits<long>::min();

  /// `horizon` H ≥ 1 look-ahead steps, `capacity` ≥ 1 errors kept per step (e.g.
  /// `RiskSpec::samples`). Throws std::invalid_argument otherwise.
  PredictionErrorTracker(int horizon, int capacity);

  /// Control tick `tick` (> kNoTick; consecutive integers; a gap of g ticks just means that
  /// predictions targeting the skipped ticks are never matched): first records, for every l = 1 … H
  /// whose prediction made at tick − l is stored, the error `observed` − that prediction for this
  /// tick; then stores `predicted` (positions [m] for ticks tick + 1 … tick + H, so
  /// `predicted[l − 1]` is the step-l prediction) as this tick's prediction. Errors with a
  /// non-finite component are not recorded (a non-finite `observed` records nothing).
  /// `predicted.size()` must be H (always-on check: throws `InternalError`). A tick ≤
  /// `last_tick()` (time went back: a restarted run) first calls `Reset()`. O(H), no allocation.
  void Update(long tick, const Vec3& observed, std::span<const Vec3> predicted);

  /// The recorded errors [m] of look-ahead step `l` ∈ [1, H], at most `capacity()` of them: the
  /// last ones recorded, in ring-buffer order (chronological until the buffer first fills,
  /// then rotated; the risk measures ignore the order). Empty for `l` outside [1, H]. Valid
  /// until the next `Update` or `Reset`.
  std::span<const Vec3> Samples(int l) const;

  /// Look-ahead steps H ≥ 1.
  int horizon() const { return horizon_; }
  /// Errors kept per look-ahead step, ≥ 1.
  int capacity() const { return capacity_; }
  /// Tick of the last `Update`, or `kNoTick`.
  long last_tick() const { return last_tick_; }

  /// Forgets all predictions and errors (keeps the memory).
  void Reset();

 private:
  int horizon_;
  int capacity_;
  long last_tick_ = kNoTick;
  /// Ring of the last H ticks' predictions: slot s = tick mod H holds H positions at
  /// [s·H, (s + 1)·H) and the tick that made them in `prediction_ticks_[s]` (kNoTick: empty).
  std::vector<Vec3> predictions_;
  std::vector<long> prediction_ticks_;
  /// Per step l, a ring of `capacity_` errors at [(l − 1)·capacity_, l·capacity_).
  std::vector<Vec3> errors_;
  std::vector<int> error_counts_;  ///< filled entries per step, ≤ capacity_
  std::vector<int> error_next_;    ///< next ring index to write per step
};

}  // namespace swarmpc
