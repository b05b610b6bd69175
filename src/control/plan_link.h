// The plan link of the decentralised MPC (decentralized_mpc.cc): the plans drones broadcast, what
// each drone has received of them, its predictions of a neighbour from them, and its records of
// its own prediction errors.
#pragma once

#include <algorithm>
#include <memory>
#include <span>
#include <vector>

#include "swarmpc/common/types.h"
#include "swarmpc/control/perception.h"
#include "swarmpc/control/plans.h"
#include "swarmpc/control/tracking_mpc.h"
#include "swarmpc/risk/prediction_errors.h"

namespace swarmpc::internal {

/// The plans broadcast in one process: those sent at tick s are held until the link delay has
/// passed; those being made now are staged (drone i writes only its own slot) and committed at
/// the end of the step.
class PlanRing final : public PlanSource {
 public:
  void Reset(int num_agents, int horizon) {
    const std::vector<Vec3> plan(static_cast<size_t>(horizon) + 1, Vec3::Zero());
    next_.pos.assign(static_cast<size_t>(num_agents), plan);
    next_.vel = next_.pos;
    next_.ok.assign(static_cast<size_t>(num_agents), 0);
    sent_.assign(1, next_);
    sent_tick_.assign(1, -1);
  }
  /// Holds the broadcasts of the last `delay_ticks` + 1 ticks.
  void SetDelay(int delay_ticks) {
    const size_t ring = static_cast<size_t>(delay_ticks) + 1;
    if (sent_.size() != ring) {
      sent_.resize(ring, next_);
      sent_tick_.resize(ring, -1);
    }
  }
  /// Drone i's broadcast this tick: its plan `x` (x_0..x_N, full states), or none.
  template <class StateVector>
  void Stage(int i, bool ok, const std::vector<StateVector>& x) {
    const size_t is = static_cast<size_t>(i);
    next_.ok[is] = ok;
    if (!ok) return;
    for (size_t k = 0; k < x.size() && k < next_.pos[is].size(); ++k) {
      next_.pos[is][k] = x[k].template head<3>();
      next_.vel[is][k] = x[k].template segment<3>(kVx);
    }
  }
  void Withdraw(int i) { next_.ok[static_cast<size_t>(i)] = 0; }
  /// What drone i staged this tick (before `Commit`).
  bool Staged(int i, PlanView* plan) const {
    const size_t is = static_cast<size_t>(i);
    if (!next_.ok[is]) return false;
    *plan = {next_.pos[is], next_.vel[is]};
    return true;
  }
  /// The staged broadcasts become those sent at `tick`.
  void Commit(long tick) {
    const size_t slot = static_cast<size_t>(tick) % sent_.size();
    std::swap(sent_[slot], next_);
    sent_tick_[slot] = tick;
  }
  bool Sent(int sender, long tick, PlanView* plan) const override {
    if (tick < 0) return false;
    const size_t slot = static_cast<size_t>(tick) % sent_.size();
    const size_t s = static_cast<size_t>(sender);
    if (sent_tick_[slot] != tick || !sent_[slot].ok[s]) return false;
    *plan = {sent_[slot].pos[s], sent_[slot].vel[s]};
    return true;
  }

 private:
  struct Broadcast {
    std::vector<std::vector<Vec3>> pos, vel;
    std::vector<char> ok;
  };
  std::vector<Broadcast> sent_;
  std::vector<long> sent_tick_;
  Broadcast next_;
};

/// A drone's last flown plan x_0..x_N, u_0..u_{N−1} and the fallback it flies when a solve fails
/// (`DecentralizedMpc`).
struct PlanMemory {
  std::vector<Eigen::VectorXd> x, u;
  bool valid = false;
  int consecutive_fallbacks = 0;

  void Reset(int horizon) {
    x.assign(static_cast<size_t>(horizon) + 1, State::Zero());
    u.assign(static_cast<size_t>(horizon), Input::Zero());
    valid = false;
    consecutive_fallbacks = 0;
  }
  /// One step's outcome. Solved: adopt (`*sol_x`, `*sol_u`) and fly its first input. Failed: fly
  /// the previous plan shifted by one step (what the neighbours were told to expect) for at most
  /// N − 1 consecutive failures, then the LQR brake to hover at `x0` (the plan is dropped). The
  /// wrench is absolute: u_eq + the input clipped to ±`u_max`. `predicted` gets the flown plan's
  /// x_1..x_N positions (empty on the brake). Returns whether a plan is flown (it may be
  /// broadcast). O(N).
  bool Fly(bool solved, const std::vector<Eigen::VectorXd>* sol_x,
           const std::vector<Eigen::VectorXd>* sol_u, const TrackingMpc& tracking,
           const Input& u_max, const State& x0, Input* wrench, std::vector<Vec3>* predicted) {
    const size_t n = u.size();
    predicted->clear();
    if (solved) {
      x = *sol_x;
      u = *sol_u;
      valid = true;
      consecutive_fallbacks = 0;
    } else {
      ++consecutive_fallbacks;
      if (!valid || consecutive_fallbacks >= static_cast<int>(n)) {
        valid = false;
        *wrench = tracking.FallbackWrench(x0);
        return false;
      }
      for (size_t k = 0; k < n; ++k) {
        x[k] = x[k + 1];
        if (k + 1 < n) u[k] = u[k + 1];
      }
      u[n - 1].setZero();
    }
    *wrench = tracking.model().u_eq + Input(u[0]).cwiseMax(-u_max).cwiseMin(u_max);
    for (size_t k = 1; k <= n; ++k) predicted->push_back(x[k].head<3>());
    return true;
  }
};

/// A plan a drone received from neighbour `id`, sent at tick `sent`.
struct ReceivedPlan {
  int id = -1;
  long sent = -1;
  std::vector<Vec3> pos, vel;
};

/// The newest plan a drone has received from each of at most `capacity` neighbours (the stalest
/// is evicted to make room: bounded memory per drone).
class PlanInbox {
 public:
  /// Drone `receiver` is about to predict neighbour j at tick `tick`: takes j's plan broadcast
  /// at `newest_sent` when it reaches the receiver (`perception`'s loss; nullptr: it does), and
  /// returns the newest plan held of j if at most `horizon` ticks old, else nullptr. O(capacity +
  /// N).
  const ReceivedPlan* Update(int receiver, int j, long tick, long newest_sent, int horizon,
                             int capacity, const PlanSource& source, const Perception* perception) {
    ReceivedPlan* stored = Find(j);
    PlanView b;
    if (source.Sent(j, newest_sent, &b) &&
        (perception == nullptr || perception->Delivered(j, receiver, newest_sent))) {
      if (stored == nullptr) {
        if (plans_.size() >= static_cast<size_t>(capacity)) {
          stored = &*std::min_element(
              plans_.begin(), plans_.end(),
              [](const ReceivedPlan& x, const ReceivedPlan& y) { return x.sent < y.sent; });
        } else {
          plans_.emplace_back();
          stored = &plans_.back();
        }
        stored->id = j;
      }
      stored->sent = newest_sent;
      stored->pos.assign(b.pos.begin(), b.pos.end());
      stored->vel.assign(b.vel.begin(), b.vel.end());
    }
    if (stored != nullptr && tick - stored->sent <= horizon) return stored;
    return nullptr;
  }

 private:
  ReceivedPlan* Find(int id) {
    for (ReceivedPlan& p : plans_) {
      if (p.id == id) return &p;
    }
    return nullptr;
  }
  std::vector<ReceivedPlan> plans_;
};

/// Predictions x_0..x_N of a neighbour perceived as `seen`: from `plan` (received `tick − sent`
/// steps ago, its state l + age is the prediction for step l, extrapolated at its last velocity
/// past its end), else constant velocity. `vel` may be null. O(N).
inline void PredictNeighbor(const PerceivedMotion& seen, const ReceivedPlan* plan, long tick,
                            int horizon, double dt, std::vector<Vec3>* pos,
                            std::vector<Vec3>* vel) {
  (*pos)[0] = seen.position;
  if (vel != nullptr) (*vel)[0] = seen.velocity;
  const long age = plan != nullptr ? tick - plan->sent : 0;
  for (int l = 1; l <= horizon; ++l) {
    const size_t ls = static_cast<size_t>(l);
    if (plan != nullptr) {
      const long idx = std::min<long>(l + age, horizon);
      const Vec3& v = plan->vel[static_cast<size_t>(idx)];
      (*pos)[ls] = plan->pos[static_cast<size_t>(idx)] + (l + age - idx) * dt * v;
      if (vel != nullptr) (*vel)[ls] = v;
    } else {
      (*pos)[ls] = seen.position + (l * dt) * seen.velocity;
      if (vel != nullptr) (*vel)[ls] = seen.velocity;
    }
  }
}

/// A drone's records of its own prediction errors of the things it watches: neighbour j (id j)
/// or moving obstacle m (id n + m).
class ErrorRecords {
 public:
  /// The error buffer of thing `id` (created when new), stamped with `tick`. Things not seen for
  /// more than `horizon` ticks are dropped first, so the list holds only what the drone has
  /// been watching. The buffers stay where they are (pointers stay valid until dropped). O(T)
  /// for T things.
  PredictionErrorTracker* For(int id, long tick, int horizon, int samples) {
    for (size_t k = 0; k < things_.size();) {
      if (tick - things_[k]->last_tick > horizon && things_[k]->id != id) {
        things_[k] = std::move(things_.back());
        things_.pop_back();
      } else {
        ++k;
      }
    }
    for (const std::unique_ptr<Thing>& t : things_) {
      if (t->id == id) {
        t->last_tick = tick;
        return &t->errors;
      }
    }
    things_.push_back(
        std::make_unique<Thing>(Thing{id, tick, PredictionErrorTracker(horizon, samples)}));
    return &things_.back()->errors;
  }

 private:
  struct Thing {
    int id = -1;
    long last_tick = 0;
    PredictionErrorTracker errors;
  };
  std::vector<std::unique_ptr<Thing>> things_;
};

}  // namespace swarmpc::internal
