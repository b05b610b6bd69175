// What the drones can know of each other and of the moving obstacles at a control tick: their
// sensing (with noise) and their radio link for plans (with loss and delay).
#pragma once

#include <cstdint>
#include <vector>

#include "swarmpc/common/types.h"

namespace swarmpc {

/// Noise on what a drone perceives of the others and of moving obstacles (its relative
/// sensing), on top of what the other drone broadcasts of itself: independent per observer,
/// observed thing and control tick.
struct ObservationNoiseSpec {
  double position = 0.0;     ///< σ [m]
  double velocity = 0.0;     ///< σ [m/s]
  Vec3 bias = Vec3::Zero();  ///< constant bias on observed positions [m]
  bool active() const { return position > 0 || velocity > 0 || bias.squaredNorm() > 0; }
};

/// The radio link that carries plan messages (`orca.share_plans`): each message from one
/// drone to another is lost independently with probability `loss` and arrives `delay` late.
struct CommunicationSpec {
  double loss = 0.0;   ///< [0, 1)
  double delay = 0.0;  ///< [s] ≥ 0, rounded up to whole control periods
};

/// Position [m] and velocity [m/s] of something perceived, inertial frame.
struct PerceivedMotion {
  Vec3 position = Vec3::Zero();
  Vec3 velocity = Vec3::Zero();
};

/// The per-observer view of the world at one control tick. A drone j broadcasts its own state
/// estimate; drone i perceives it as that estimate plus i's observation noise (σ and bias of
/// `ObservationNoiseSpec`), independent per observer, thing and tick. Moving obstacles are
/// perceived as their true motion plus the same noise: their true motion is stored here but
/// reachable only through the noisy view, so a controller cannot read the simulator's ground
/// truth. Noise values are a pure function of (seed, tick, observer, thing) — a counter-based
/// generator — so the view does not depend on which thread asks or in which order.
/// Default-constructed: perfect sensing and radio, no moving obstacles.
class Perception {
 public:
  Perception() = default;
  Perception(const ObservationNoiseSpec& noise, const CommunicationSpec& link, double control_dt,
             std::uint64_t seed);

  /// Starts control tick `tick` (0, 1, 2, ...): the drones' broadcast states and the moving
  /// obstacles' true motion. Reuses its storage (allocation-free after the first tick).
  void BeginTick(long tick, const std::vector<PerceivedMotion>& broadcast,
                 const std::vector<PerceivedMotion>& moving_truth);

  long tick() const { return tick_; }
  int num_agents() const { return static_cast<int>(broadcast_.size()); }
  int num_moving_obstacles() const { return static_cast<int>(moving_.size()); }
  /// What drone `observer` perceives of drone `other` (≠ observer). O(1).
  PerceivedMotion Agent(int observer, int other) const;
  /// What drone `observer` perceives of moving obstacle `m`. O(1).
  PerceivedMotion MovingObstacle(int observer, int m) const;

  /// Whether the plan message that `sender` broadcast at control tick `sent_tick` reaches
  /// `receiver` (lost with probability `CommunicationSpec::loss`, independently). O(1).
  bool Delivered(int sender, int receiver, long sent_tick) const;
  /// Control ticks a plan message takes to arrive beyond the usual one (the delay rounded up to
  /// whole control periods).
  int delay_ticks() const { return delay_ticks_; }
  bool lossy() const { return link_.loss > 0.0; }

  /// Distributed mode (`swarmpc agent`): drone `other` has gone silent — its process died or its
  /// messages stopped — so it is perceived at its last known state, no longer cooperates, and is
  /// `margin` [m] > 0 more uncertain (growing with its silence). Cleared by `BeginTick`.
  void MarkSilent(int other, double margin);
  /// 0 for a drone that cooperates; else its uncertainty margin [m] (`MarkSilent`).
  double silent_margin(int other) const;

 private:
  PerceivedMotion Noisy(const PerceivedMotion& truth, int observer, std::uint64_t thing) const;

  ObservationNoiseSpec noise_;
  CommunicationSpec link_;
  int delay_ticks_ = 0;
  std::uint64_t seed_ = 0;
  long tick_ = 0;
  std::vector<PerceivedMotion> broadcast_, moving_;
  std::vector<double> silent_;
};

}  // namespace swarmpc
