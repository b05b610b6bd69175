// `swarmpc agent`: one drone's on-board computer. Each tick it takes its own state estimate from
// the simulator, broadcasts it, gathers the others' broadcasts and plans (through the injected
// link faults), runs its `DroneController` and publishes its plan and command.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "node_common.h"
#include "swarmpc/common/log.h"
#include "swarmpc/control/controller.h"
#include "swarmpc/distributed/node.h"
#include "swarmpc/scenario/controller_factory.h"
#include "swarmpc/scenario/controller_options.h"

namespace swarmpc::distributed {
namespace {

using WallClock = std::chrono::steady_clock;

WallClock::duration Seconds(double s) {
  return std::chrono::duration_cast<WallClock::duration>(std::chrono::duration<double>(s));
}

/// The plans this drone holds, the last few per sender: the controller asks for the one sent at
/// a given tick (`PlanSource`). O(kept) per query.
class PlanMailbox final : public PlanSource {
 public:
  PlanMailbox(int num_agents, int keep) : keep_(keep), plans_(static_cast<size_t>(num_agents)) {}
  void Add(int sender, long tick, std::vector<Vec3> pos, std::vector<Vec3> vel) {
    std::deque<Entry>& q = plans_[static_cast<size_t>(sender)];
    for (Entry& e : q) {
      if (e.tick == tick) return;  // a duplicate
    }
    q.push_back({tick, std::move(pos), std::move(vel)});
    std::sort(q.begin(), q.end(), [](const Entry& a, const Entry& b) { return a.tick < b.tick; });
    while (static_cast<int>(q.size()) > keep_) q.pop_front();
  }
  bool Sent(int sender, long tick, PlanView* plan) const override {
    if (sender < 0 || static_cast<size_t>(sender) >= plans_.size()) return false;
    for (const Entry& e : plans_[static_cast<size_t>(sender)]) {
      if (e.tick == tick && !e.pos.empty()) {
        *plan = {e.pos, e.vel};
        return true;
      }
    }
    return false;
  }

 private:
  struct Entry {
    long tick;
    std::vector<Vec3> pos, vel;
  };
  int keep_;
  std::vector<std::deque<Entry>> plans_;
};

/// A message from another agent held back by the injected delay.
struct Held {
  long release_tick = 0;               // lock-step: visible from this tick on
  WallClock::time_point release_wall;  // real time: visible from then on
  bool is_plan = false;
  int sender = 0;
  long tick = 0;
  State state = State::Zero();
  std::vector<Vec3> pos, vel;
};

/// What this drone last heard from another.
struct Peer {
  std::string name;
  std::unique_ptr<dds::Reader<dds::DroneStateMsg>> state;
  std::unique_ptr<dds::Reader<dds::PlanMsg>> plan;
  bool expected = true;     // lock-step: wait for its messages each tick
  long state_arrived = -1;  // newest tick of a state message that arrived (or was lost)
  long plan_arrived = -1;   // likewise for plans
  long known_tick = -1;     // tick of `known` (−1: never heard)
  State known = State::Zero();
};

enum MessageKind : std::uint64_t { kStateMessage = 1, kPlanMessage = 2 };

}  // namespace

AgentResult RunAgent(const Scenario& scenario, const std::string& name,
                     const NodeOptions& options) {
  int self = -1;
  for (size_t i = 0; i < scenario.agents.size(); ++i) {
    if (scenario.agents[i].name == name) self = static_cast<int>(i);
  }
  if (self < 0) {
    std::string list;
    for (const AgentSpec& a : scenario.agents) list += (list.empty() ? "" : ", ") + a.name;
    throw std::invalid_argument("no drone '" + name + "' in scenario '" + scenario.name +
                                "' (drones: " + list + ")");
  }
  const LinkFaults& faults = options.faults;
  if (!(faults.loss >= 0 && faults.loss <= 1) || !(faults.delay_s >= 0) ||
      !std::isfinite(faults.delay_s)) {
    throw std::invalid_argument("link faults: loss must be in [0, 1] and delay >= 0");
  }
  std::unique_ptr<DroneController> controller = MakeDroneController(scenario, self);
  const int n = static_cast<int>(scenario.agents.size());
  const size_t is = static_cast<size_t>(self);
  const double dt = scenario.controller.dt;
  const bool lockstep = options.mode == TimeMode::kLockStep;
  const bool share_plans = SharesPlans(scenario);
  const long delay_ticks = static_cast<long>(std::ceil(faults.delay_s / dt - 1e-9));

  dds::Participant participant(options.dds);
  dds::WaitSet waitset(participant);
  dds::Reader<dds::DroneStateMsg> estimate(participant, EstimateTopic(name), name);
  dds::Reader<dds::StatusMsg> sim_status(participant, kStatusTopic);
  dds::Writer<dds::DroneStateMsg> state_out(participant, StateTopic(name));
  dds::Writer<dds::CommandMsg> command_out(participant, CommandTopic(name));
  dds::Writer<dds::PlanMsg> plan_out(participant, PlanTopic(name));
  dds::Writer<dds::StatusMsg> diagnostics_out(participant, DiagnosticsTopic(name));
  dds::Writer<dds::StatusMsg> status_out(participant, kStatusTopic);
  waitset.Attach(estimate);
  waitset.Attach(sim_status);
  std::vector<Peer> peers(static_cast<size_t>(n));
  for (int j = 0; j < n; ++j) {
    Peer& p = peers[static_cast<size_t>(j)];
    p.name = scenario.agents[static_cast<size_t>(j)].name;
    if (j == self) continue;
    p.state =
        std::make_unique<dds::Reader<dds::DroneStateMsg>>(participant, StateTopic(p.name), p.name);
    waitset.Attach(*p.state);
    if (share_plans) {
      p.plan = std::make_unique<dds::Reader<dds::PlanMsg>>(participant, PlanTopic(p.name), p.name);
      waitset.Attach(*p.plan);
    }
  }
  const std::vector<MovingObstacleSpec>& movers = scenario.world.moving_obstacles;
  std::vector<std::unique_ptr<dds::Reader<dds::ObstacleMsg>>> obstacle_in;
  std::vector<PerceivedMotion> obstacle_seen(movers.size());
  std::vector<long> obstacle_tick(movers.size(), -1);
  for (const MovingObstacleSpec& m : movers) {
    obstacle_in.push_back(std::make_unique<dds::Reader<dds::ObstacleMsg>>(
        participant, ObstacleTopic(m.name), m.name));
    waitset.Attach(*obstacle_in.back());
  }

  AgentResult result;
  auto count = [&](bool ok) {
    if (ok) ++result.messages_sent;
  };
  auto publish_status = [&](const std::string& phase, long peers_found) {
    dds::StatusMsg s;
    s.name = "agent/" + name;
    s.hardware_id = name;
    s.message = "swarmpc agent " + name;
    s.values = {{"phase", phase}, {"peers", std::to_string(peers_found)}};
    count(status_out.Write(s));
  };

  Perception perception = PerceptionFor(scenario);
  // Held: the plans of the injected and the scenario's link delay, and the newest two.
  PlanMailbox mailbox(n, static_cast<int>(delay_ticks) + perception.delay_ticks() + 3);
  std::deque<Held> held;
  SwarmObservation observation;
  observation.agents.resize(static_cast<size_t>(n));
  for (int j = 0; j < n; ++j) {
    observation.agents[static_cast<size_t>(j)].goal = scenario.agents[static_cast<size_t>(j)].goal;
  }
  std::vector<PerceivedMotion> broadcast(static_cast<size_t>(n));
  std::vector<dds::DroneStateMsg> states_in;
  std::vector<dds::PlanMsg> plans_in;
  std::vector<dds::StatusMsg> status_in;
  std::vector<dds::ObstacleMsg> obstacles_in;
  std::vector<dds::DroneStateMsg> estimates_in;
  AgentCommand command;
  ControlStepStats stats;
  std::vector<Vec3> plan_pos, plan_vel;

  // Whether the simulator said the run is over.
  auto sim_done = [&] {
    status_in.clear();
    sim_status.Take(&status_in);
    for (const dds::StatusMsg& s : status_in) {
      ++result.messages_received;
      if (s.name == "sim" && s.Value("phase") == "done") result.sim_finished = true;
    }
    return result.sim_finished;
  };
  // Whether the injected faults lose peer j's message of `kind` stamped at tick t (counted).
  auto lost_to_faults = [&](int j, MessageKind kind, long t) {
    const bool lost = faults.loss > 0 && UniformOf(faults.seed, static_cast<std::uint64_t>(j), kind,
                                                   static_cast<std::uint64_t>(t)) < faults.loss;
    if (lost) ++result.dropped_by_faults;
    return lost;
  };
  // Takes the others' states and plans as they come off the wire, through the injected faults.
  auto receive = [&](WallClock::time_point now, long tick) {
    for (int j = 0; j < n; ++j) {
      if (j == self) continue;
      Peer& p = peers[static_cast<size_t>(j)];
      states_in.clear();
      result.messages_received += p.state->Take(&states_in);
      for (dds::DroneStateMsg& m : states_in) {
        const long t = TickOf(m.stamp, dt);
        p.state_arrived = std::max(p.state_arrived, t);
        if (t >= tick) p.expected = true;  // it is back
        if (lost_to_faults(j, kStateMessage, t)) continue;
        held.push_back({t + delay_ticks, now + Seconds(faults.delay_s), false, j, t, m.x, {}, {}});
      }
      if (!p.plan) continue;
      plans_in.clear();
      result.messages_received += p.plan->Take(&plans_in);
      for (dds::PlanMsg& m : plans_in) {
        const long t = TickOf(m.stamp, dt);
        p.plan_arrived = std::max(p.plan_arrived, t);
        if (lost_to_faults(j, kPlanMessage, t)) continue;
        held.push_back({t + delay_ticks, now + Seconds(faults.delay_s), true, j, t, State::Zero(),
                        std::move(m.pos), std::move(m.vel)});
      }
    }
    for (size_t m = 0; m < obstacle_in.size(); ++m) {
      obstacles_in.clear();
      obstacle_in[m]->Take(&obstacles_in);
      for (const dds::ObstacleMsg& o : obstacles_in) {
        ++result.messages_received;
        const long t = TickOf(o.stamp, dt);
        if (t >= obstacle_tick[m]) {
          obstacle_tick[m] = t;
          obstacle_seen[m] = {o.position, o.velocity};
        }
      }
    }
  };
  // Messages whose injected delay is over become what this drone knows.
  auto release = [&](WallClock::time_point now, long tick) {
    for (auto it = held.begin(); it != held.end();) {
      const bool due = lockstep ? it->release_tick <= tick : it->release_wall <= now;
      if (!due) {
        ++it;
        continue;
      }
      Peer& p = peers[static_cast<size_t>(it->sender)];
      if (it->is_plan) {
        mailbox.Add(it->sender, it->tick, std::move(it->pos), std::move(it->vel));
      } else if (it->tick > p.known_tick) {
        p.known_tick = it->tick;
        p.known = it->state;
      }
      it = held.erase(it);
    }
  };

  // Start-up: say "ready" (with how many peers' state writers are matched) until the first
  // estimate arrives.
  const WallClock::time_point start = WallClock::now();
  WallClock::time_point last_heard = start;
  WallClock::time_point last_status{};
  long tick = -1;
  while (true) {
    const WallClock::time_point now = WallClock::now();
    if (sim_done()) break;
    estimates_in.clear();
    estimate.Take(&estimates_in);
    long newest = -1;
    State own = State::Zero();
    for (const dds::DroneStateMsg& m : estimates_in) {
      ++result.messages_received;
      const long t = TickOf(m.stamp, dt);
      if (t > newest) {
        newest = t;
        own = m.x;
      }
    }
    if (newest <= tick) {
      // No new tick yet: keep the peers' messages moving, say we are here, mind the timeout.
      receive(now, tick);
      if (tick < 0 && now - last_status > std::chrono::milliseconds(200)) {
        long found = 0;
        for (const Peer& p : peers) {
          if (p.state && p.state->matched_writers() > 0) ++found;
        }
        publish_status("ready", found);
        last_status = now;
      }
      if (now - last_heard > Seconds(options.sim_timeout_s)) {
        Log(LogLevel::kWarning, "agent " + name + ": no tick from the simulator for " +
                                    std::to_string(options.sim_timeout_s) + " s; exiting");
        break;
      }
      waitset.Wait(0.05);
      continue;
    }
    last_heard = now;
    tick = newest;
    const WallClock::time_point tick_start = now;
    const dds::TimeStamp stamp = dds::TimeStamp::FromSeconds(tick * dt);
    // Broadcast this drone's estimate: what its neighbours know of it.
    count(state_out.Write({name, stamp, own}));
    // Lock-step: wait for every expected peer's state of this tick and plan of the last one
    // (or their loss), and the moving obstacles of this tick; a peer that stays silent for the
    // peer timeout is no longer waited for.
    const WallClock::time_point until = tick_start + Seconds(options.peer_timeout_s);
    for (;;) {
      receive(WallClock::now(), tick);
      if (!lockstep) break;
      bool all = true;
      for (int j = 0; j < n; ++j) {
        const Peer& p = peers[static_cast<size_t>(j)];
        if (j == self || !p.expected) continue;
        if (p.state_arrived < tick || (share_plans && tick > 0 && p.plan_arrived < tick - 1)) {
          all = false;
        }
      }
      for (long t : obstacle_tick) all = all && t >= tick;
      if (all) break;
      if (WallClock::now() >= until) {
        for (int j = 0; j < n; ++j) {
          Peer& p = peers[static_cast<size_t>(j)];
          if (j == self || !p.expected) continue;
          if (p.state_arrived < tick || (share_plans && tick > 0 && p.plan_arrived < tick - 1)) {
            p.expected = false;
            Log(LogLevel::kWarning,
                "agent " + name + ": " + p.name + " is silent at tick " + std::to_string(tick));
          }
        }
        break;
      }
      waitset.Wait(std::chrono::duration<double>(until - WallClock::now()).count());
    }
    release(WallClock::now(), tick);

    // What this drone knows: its own estimate; each other drone's newest broadcast, moved on
    // at its velocity to this tick; a drone unheard for `silent_after_s` is held at its last
    // state (moved on for at most that long), not moving, and marked silent.
    const double time = tick * dt;
    observation.time = time;
    observation.agents[is].state = own;
    std::vector<double> silent_margin(static_cast<size_t>(n), 0.0);
    for (int j = 0; j < n; ++j) {
      if (j == self) continue;
      const Peer& p = peers[static_cast<size_t>(j)];
      State x = p.known;
      double age = std::numeric_limits<double>::infinity();
      if (p.known_tick < 0) {
        x.setZero();
        x.segment<3>(kX) = scenario.agents[static_cast<size_t>(j)].start;  // the mission plan
      } else {
        age = (tick - p.known_tick) * dt;
      }
      if (age > 0) {
        const bool silent = age > options.silent_after_s;
        const double moved = std::min(age, options.silent_after_s);
        if (std::isfinite(moved)) x.segment<3>(kX) += moved * x.segment<3>(kVx);
        if (silent) {
          x.segment<3>(kVx).setZero();
          silent_margin[static_cast<size_t>(j)] =
              std::min(options.silent_margin_max,
                       options.silent_growth * (std::isfinite(age) ? age : options.silent_after_s));
        }
      }
      observation.agents[static_cast<size_t>(j)].state = x;
    }
    for (int j = 0; j < n; ++j) {
      const State& x = observation.agents[static_cast<size_t>(j)].state;
      broadcast[static_cast<size_t>(j)] = {Position(x), Velocity(x)};
    }
    perception.BeginTick(tick, broadcast, obstacle_seen);
    for (int j = 0; j < n; ++j) {
      if (silent_margin[static_cast<size_t>(j)] > 0) {
        perception.MarkSilent(j, silent_margin[static_cast<size_t>(j)]);
      }
    }
    observation.perception = perception;

    command = AgentCommand{};
    stats = ControlStepStats{};
    controller->Compute(tick, observation, mailbox, &command, &stats, &plan_pos, &plan_vel);
    if (!command.wrench.allFinite()) {  // never send a NaN
      command.wrench = Input(scenario.vehicle.hover_thrust(), 0, 0, 0);
      command.fallback = true;
    }
    ++result.ticks;
    if (command.fallback) ++result.fallbacks;
    dds::PlanMsg plan;
    plan.drone = name;
    plan.stamp = stamp;
    plan.dt = dt;
    plan.pos = plan_pos;
    plan.vel = plan_vel;
    count(plan_out.Write(plan));
    const double compute_ms =
        1e3 * std::chrono::duration<double>(WallClock::now() - tick_start).count();
    long rejected = estimate.rejected() + sim_status.rejected();
    for (const Peer& p : peers) {
      if (p.state) rejected += p.state->rejected();
      if (p.plan) rejected += p.plan->rejected();
    }
    for (const auto& r : obstacle_in) rejected += r->rejected();
    result.rejected = rejected;
    dds::StatusMsg diag;
    diag.name = "agent/" + name;
    diag.hardware_id = name;
    diag.level = command.fallback ? 1 : 0;
    diag.message = command.fallback ? "fallback" : "ok";
    const double solve_ms = stats.solve_times_s.empty() ? 0.0 : 1e3 * stats.solve_times_s[0];
    diag.values = {{"tick", std::to_string(tick)},
                   {"solve_ms", std::to_string(solve_ms)},
                   {"compute_ms", std::to_string(compute_ms)},
                   {"fallback", command.fallback ? "1" : "0"},
                   {"sent", std::to_string(result.messages_sent + 2)},
                   {"received", std::to_string(result.messages_received)},
                   {"rejected", std::to_string(rejected)},
                   {"dropped", std::to_string(result.dropped_by_faults)}};
    count(diagnostics_out.Write(diag));
    count(command_out.Write({name, stamp, command.wrench}));
  }
  result.rejected = estimate.rejected() + sim_status.rejected();
  for (const Peer& p : peers) {
    if (p.state) result.rejected += p.state->rejected();
    if (p.plan) result.rejected += p.plan->rejected();
  }
  for (const auto& r : obstacle_in) result.rejected += r->rejected();
  return result;
}

}  // namespace swarmpc::distributed
