// `swarmpc sim`: the world of a scenario (physics, sensing, ground-truth checks, logging) with
// the drones' controllers in other processes. The in-process runner flies it; its controller is
// `RemoteSwarmController`, which publishes what each drone's sensors give and collects the
// commands over DDS.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "node_common.h"
#include "swarmpc/common/log.h"
#include "swarmpc/control/tracking_mpc.h"
#include "swarmpc/distributed/node.h"
#include "swarmpc/scenario/controller_options.h"

namespace swarmpc::distributed {
namespace {

using WallClock = std::chrono::steady_clock;

/// The simulator's end of one drone's links.
struct DroneLink {
  std::string name;
  std::unique_ptr<dds::Writer<dds::DroneStateMsg>> estimate;
  std::unique_ptr<dds::Writer<dds::OdometryMsg>> odom;
  std::unique_ptr<dds::Reader<dds::CommandMsg>> command;
  std::unique_ptr<dds::Reader<dds::PlanMsg>> plan;
  std::unique_ptr<dds::Reader<dds::StatusMsg>> diagnostics;
  bool alive = true;          // answering ticks
  long last_answer = -1;      // tick of its last command
  bool have_command = false;  // `held` is a command it sent
  Input held = Input::Zero();
  int silent_event = -1;  // index into DistributedStats::silent while silent
  long missed = 0;
  // This tick's answer.
  bool answered = false;
  Input answer = Input::Zero();
  std::vector<Vec3> predicted;
  // From its diagnostics.
  long agent_sent = 0, agent_received = 0, agent_rejected = 0;
};

class RemoteSwarmController final : public SwarmController {
 public:
  RemoteSwarmController(const Scenario& scenario, const NodeOptions& options,
                        DistributedStats* stats)
      : scenario_(scenario),
        options_(options),
        stats_(stats),
        participant_(options.dds),
        failsafe_(scenario.vehicle, TrackingMpcOptionsFor(scenario)),
        waitset_(participant_) {
    dt_ = scenario.controller.dt;
    stats_->mode = options.mode;
    stats_->deadline_s = options.deadline_s > 0 ? options.deadline_s : dt_;
    stats_->domain = participant_.domain();
    clock_ = std::make_unique<dds::Writer<dds::ClockMsg>>(participant_, kClockTopic);
    status_ = std::make_unique<dds::Writer<dds::StatusMsg>>(participant_, kStatusTopic);
    agent_status_ = std::make_unique<dds::Reader<dds::StatusMsg>>(participant_, kStatusTopic);
    for (const AgentSpec& a : scenario.agents) {
      DroneLink link;
      link.name = a.name;
      link.estimate =
          std::make_unique<dds::Writer<dds::DroneStateMsg>>(participant_, EstimateTopic(a.name));
      link.odom = std::make_unique<dds::Writer<dds::OdometryMsg>>(participant_, OdomTopic(a.name));
      link.command = std::make_unique<dds::Reader<dds::CommandMsg>>(participant_,
                                                                    CommandTopic(a.name), a.name);
      link.plan =
          std::make_unique<dds::Reader<dds::PlanMsg>>(participant_, PlanTopic(a.name), a.name);
      link.diagnostics =
          std::make_unique<dds::Reader<dds::StatusMsg>>(participant_, DiagnosticsTopic(a.name));
      waitset_.Attach(*link.command);
      waitset_.Attach(*link.plan);
      waitset_.Attach(*link.diagnostics);
      drones_.push_back(std::move(link));
    }
    for (const MovingObstacleSpec& m : scenario.world.moving_obstacles) {
      obstacles_.push_back(
          std::make_unique<dds::Writer<dds::ObstacleMsg>>(participant_, ObstacleTopic(m.name)));
    }
    WaitForAgents();
  }

  std::string name() const override { return scenario_.controller.type; }

  /// Publishes the moving obstacles' motion for tick `tick` (before the drones' estimates).
  void PublishObstacles(long tick, double time, const std::vector<PerceivedMotion>& truth) {
    BeginWallTick(tick);
    const dds::TimeStamp stamp = dds::TimeStamp::FromSeconds(time);
    for (size_t m = 0; m < obstacles_.size() && m < truth.size(); ++m) {
      dds::ObstacleMsg msg;
      msg.name = scenario_.world.moving_obstacles[m].name;
      msg.stamp = stamp;
      msg.position = truth[m].position;
      msg.velocity = truth[m].velocity;
      Count(obstacles_[m]->Write(msg));
    }
  }

  void Compute(const SwarmObservation& observation, std::vector<AgentCommand>* commands,
               ControlStepStats* stats) override {
    const WallClock::time_point start = WallClock::now();
    const long tick = std::lround(observation.time / dt_);
    BeginWallTick(tick);
    const dds::TimeStamp stamp = dds::TimeStamp::FromSeconds(observation.time);
    Count(clock_->Write(dds::ClockMsg{stamp}));
    const size_t n = drones_.size();
    commands->assign(n, AgentCommand{});
    for (size_t i = 0; i < n; ++i) {
      DroneLink& d = drones_[i];
      d.answered = false;
      d.predicted.clear();
      Count(d.estimate->Write({d.name, stamp, observation.agents[i].state}));
      Count(d.odom->Write({d.name, stamp, observation.agents[i].state}));
    }
    const WallClock::time_point published = WallClock::now();
    // Wait for this tick's commands: lock-step until every live agent answered (each may first
    // wait up to the peer timeout for a silent neighbour, so the simulator waits longer);
    // real time until the deadline.
    const double wait_s = options_.mode == TimeMode::kLockStep
                              ? 2.0 * options_.peer_timeout_s + 0.5
                              : (options_.deadline_s > 0 ? options_.deadline_s : dt_);
    const WallClock::time_point deadline =
        (options_.mode == TimeMode::kLockStep ? published : tick_start_) +
        std::chrono::duration_cast<WallClock::duration>(std::chrono::duration<double>(wait_s));
    solve_s_.clear();
    failures_ = 0;
    for (;;) {
      Drain(tick, observation.time, published);
      bool all = true;
      for (const DroneLink& d : drones_) {
        if ((d.alive || options_.mode == TimeMode::kRealTime) && !d.answered) all = false;
      }
      if (all) break;
      const double left = std::chrono::duration<double>(deadline - WallClock::now()).count();
      if (left <= 0) break;
      waitset_.Wait(std::min(left, 0.05));
    }
    for (size_t i = 0; i < n; ++i) {
      DroneLink& d = drones_[i];
      AgentCommand& c = (*commands)[i];
      if (d.answered) {
        c.wrench = d.answer;
        c.predicted_positions = std::move(d.predicted);
        d.held = d.answer;
        d.have_command = true;
        d.last_answer = tick;
        continue;
      }
      ++d.missed;
      const bool silent = options_.mode == TimeMode::kLockStep ||
                          (tick - d.last_answer) * dt_ > options_.silent_after_s;
      if (options_.mode == TimeMode::kRealTime) ++stats_->missed_deadlines;
      if (silent && d.alive) {
        d.alive = false;
        d.silent_event = static_cast<int>(stats_->silent.size());
        stats_->silent.push_back({d.name, observation.time, -1.0});
        Log(LogLevel::kWarning, "sim: agent " + d.name +
                                    " is silent at t = " + std::to_string(observation.time) +
                                    " s; its drone flies the failsafe (brake to hover)");
      }
      if (!silent && d.have_command) {
        c.wrench = d.held;  // a late command: the drone holds the last one it got
      } else {
        // The flight controller's failsafe without commands: the LQR brake to hover at the
        // drone's own estimate.
        c.wrench = failsafe_.FallbackWrench(observation.agents[i].state);
        c.fallback = true;
        ++stats_->failsafe_ticks;
        ++failures_;
      }
    }
    stats->solve_times_s = solve_s_;
    stats->solver_failures = failures_;
    stats->wall_time_s = std::chrono::duration<double>(WallClock::now() - start).count();
  }

  /// Tells the agents the run is over and gathers their last diagnostics.
  void Finish() {
    for (int k = 0; k < 3; ++k) {
      PublishStatus("done");
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    const WallClock::time_point until = WallClock::now() + std::chrono::milliseconds(300);
    while (WallClock::now() < until) {
      Drain(-1, 0.0, WallClock::now());
      waitset_.Wait(0.05);
    }
    stats_->missed_by_agent.clear();
    for (const DroneLink& d : drones_) {
      stats_->agent_messages_sent += d.agent_sent;
      stats_->agent_messages_received += d.agent_received;
      stats_->rejected_messages +=
          d.agent_rejected + d.command->rejected() + d.plan->rejected() + d.diagnostics->rejected();
      if (d.missed > 0) stats_->missed_by_agent.emplace_back(d.name, d.missed);
    }
    stats_->rejected_messages += agent_status_->rejected();
    stats_->latency_ms = SampleStats::Of(latency_ms_);
    stats_->agent_compute_ms = SampleStats::Of(compute_ms_);
  }

 private:
  void Count(bool ok) {
    if (ok) ++stats_->messages_sent;
  }

  void PublishStatus(const std::string& phase) {
    dds::StatusMsg s;
    s.name = "sim";
    s.message = "swarmpc sim " + scenario_.name;
    s.values = {
        {"phase", phase}, {"scenario", scenario_.name}, {"mode", TimeModeName(options_.mode)}};
    Count(status_->Write(s));
  }

  /// Real time: tick k starts at t₀ + k·dt on the wall clock (sleeps until then).
  void BeginWallTick(long tick) {
    if (tick == wall_tick_) return;
    wall_tick_ = tick;
    if (options_.mode != TimeMode::kRealTime) {
      tick_start_ = WallClock::now();
      return;
    }
    if (tick == 0 || !started_) {
      started_ = true;
      wall_zero_ = WallClock::now() - std::chrono::duration_cast<WallClock::duration>(
                                          std::chrono::duration<double>(tick * dt_));
    }
    tick_start_ = wall_zero_ + std::chrono::duration_cast<WallClock::duration>(
                                   std::chrono::duration<double>(tick * dt_));
    std::this_thread::sleep_until(tick_start_);
  }

  /// Takes everything that arrived: commands and plans for `tick` (older ones are late and
  /// dropped), diagnostics.
  void Drain(long tick, double time, WallClock::time_point published) {
    for (DroneLink& d : drones_) {
      commands_in_.clear();
      d.command->Take(&commands_in_);
      for (const dds::CommandMsg& c : commands_in_) {
        ++stats_->messages_received;
        if (TickOf(c.stamp, dt_) != tick) continue;  // late (real time) or stale
        if (!d.answered) {
          d.answered = true;
          d.answer = c.u;
          ++stats_->commands;
          latency_ms_.push_back(
              1e3 * std::chrono::duration<double>(WallClock::now() - published).count());
        }
        if (!d.alive) {
          d.alive = true;
          if (d.silent_event >= 0)
            stats_->silent[static_cast<size_t>(d.silent_event)].rejoined = time;
          d.silent_event = -1;
          Log(LogLevel::kWarning,
              "sim: agent " + d.name + " rejoined at t = " + std::to_string(time) + " s");
        }
      }
      plans_in_.clear();
      d.plan->Take(&plans_in_);
      for (const dds::PlanMsg& p : plans_in_) {
        ++stats_->messages_received;
        if (TickOf(p.stamp, dt_) != tick || p.pos.size() < 2) continue;
        d.predicted.assign(p.pos.begin() + 1, p.pos.end());
      }
      status_in_.clear();
      d.diagnostics->Take(&status_in_);
      for (const dds::StatusMsg& s : status_in_) {
        ++stats_->messages_received;
        double solve_ms = 0, compute_ms = 0;
        if (ParseNumber(s.Value("solve_ms"), &solve_ms)) solve_s_.push_back(1e-3 * solve_ms);
        if (ParseNumber(s.Value("compute_ms"), &compute_ms)) compute_ms_.push_back(compute_ms);
        if (s.Value("fallback") == "1") ++failures_;
        ParseCount(s.Value("sent"), &d.agent_sent);
        ParseCount(s.Value("received"), &d.agent_received);
        ParseCount(s.Value("rejected"), &d.agent_rejected);
      }
    }
    status_in_.clear();
    agent_status_->Take(&status_in_);
    for (const dds::StatusMsg& s : status_in_) {
      ++stats_->messages_received;
      if (s.name.rfind("agent/", 0) == 0 && s.Value("phase") == "ready") {
        ParseCount(s.Value("peers"), &ready_peers_[s.name.substr(6)]);
      }
    }
  }

  /// Before the first tick: every agent is up and has found all its peers, and every link is
  /// matched (volatile topics drop what is sent before a reader exists).
  void WaitForAgents() {
    const WallClock::time_point until =
        WallClock::now() + std::chrono::duration_cast<WallClock::duration>(
                               std::chrono::duration<double>(options_.startup_timeout_s));
    const long peers = static_cast<long>(drones_.size()) - 1;
    WallClock::time_point last_status{};
    for (;;) {
      if (WallClock::now() - last_status > std::chrono::milliseconds(200)) {
        PublishStatus("waiting");
        last_status = WallClock::now();
      }
      Drain(-1, 0.0, WallClock::now());
      std::vector<std::string> missing;
      for (const DroneLink& d : drones_) {
        const bool ready = ready_peers_.count(d.name) > 0 && ready_peers_[d.name] >= peers;
        if (!ready || d.estimate->matched_readers() < 1 || d.command->matched_writers() < 1 ||
            (options_.mode == TimeMode::kLockStep && d.diagnostics->matched_writers() < 1)) {
          missing.push_back(d.name);
        }
      }
      bool obstacles = true;
      for (const auto& w : obstacles_) obstacles = obstacles && w->matched_readers() >= 1;
      if (missing.empty() && obstacles) break;
      if (WallClock::now() > until) {
        std::string list;
        for (const std::string& m : missing) list += (list.empty() ? "" : ", ") + m;
        throw std::runtime_error("sim: agents not ready after " +
                                 std::to_string(options_.startup_timeout_s) +
                                 " s (missing: " + (list.empty() ? "obstacle readers" : list) +
                                 "); start one `swarmpc agent` per drone on DDS domain " +
                                 std::to_string(participant_.domain()));
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    PublishStatus("running");
    Log(LogLevel::kInfo, "sim: all " + std::to_string(drones_.size()) + " agents ready");
  }

  Scenario scenario_;
  NodeOptions options_;
  DistributedStats* stats_;
  dds::Participant participant_;
  TrackingMpc failsafe_;
  dds::WaitSet waitset_;
  double dt_ = 0.1;
  std::unique_ptr<dds::Writer<dds::ClockMsg>> clock_;
  std::unique_ptr<dds::Writer<dds::StatusMsg>> status_;
  std::unique_ptr<dds::Reader<dds::StatusMsg>> agent_status_;
  std::vector<DroneLink> drones_;
  std::vector<std::unique_ptr<dds::Writer<dds::ObstacleMsg>>> obstacles_;
  std::map<std::string, long> ready_peers_;
  long wall_tick_ = -1;
  bool started_ = false;
  WallClock::time_point wall_zero_{}, tick_start_{};
  std::vector<double> solve_s_, latency_ms_, compute_ms_;
  int failures_ = 0;
  std::vector<dds::CommandMsg> commands_in_;
  std::vector<dds::PlanMsg> plans_in_;
  std::vector<dds::StatusMsg> status_in_;
};

/// Lends the remote controller to the runner (which owns what it is given), so that the
/// simulator can still tell the agents the run is over once the runner is done.
class Lent final : public SwarmController {
 public:
  explicit Lent(SwarmController* c) : c_(c) {}
  std::string name() const override { return c_->name(); }
  void Compute(const SwarmObservation& observation, std::vector<AgentCommand>* commands,
               ControlStepStats* stats) override {
    c_->Compute(observation, commands, stats);
  }

 private:
  SwarmController* c_;
};

}  // namespace

SimResult RunSim(const Scenario& scenario, const NodeOptions& options,
                 const RunOptions& run_options) {
  SimResult result;
  const WallClock::time_point start = WallClock::now();
  auto remote = std::make_unique<RemoteSwarmController>(scenario, options, &result.stats);
  RunOptions ro = run_options;
  ro.make_controller = [&](const Scenario&) {
    return std::unique_ptr<SwarmController>(std::make_unique<Lent>(remote.get()));
  };
  ro.before_control = [&](long tick, double time, const std::vector<PerceivedMotion>& truth) {
    remote->PublishObstacles(tick, time, truth);
  };
  try {
    result.run = RunScenario(scenario, ro);
  } catch (...) {  // a run that diverged: the agents still hear that it is over
    remote->Finish();
    throw;
  }
  remote->Finish();
  result.stats.wall_time_s = std::chrono::duration<double>(WallClock::now() - start).count();
  return result;
}

}  // namespace swarmpc::distributed
