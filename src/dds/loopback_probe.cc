#include "swarmpc/dds/loopback_probe.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <string>
#include <thread>
#include <vector>

#include "swarmpc/dds/bus.h"

namespace swarmpc::dds {
namespace {

using Clock = std::chrono::steady_clock;

constexpr char kPingTopic[] = "rt/swarmpc_probe/ping";
constexpr char kPongTopic[] = "rt/swarmpc_probe/pong";
constexpr int kWarmup = 10;

double Percentile(std::vector<double> values, double p) {
  if (values.empty()) return 0.0;
  const auto k = static_cast<std::size_t>(std::lround(p * static_cast<double>(values.size() - 1)));
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values.end());
  return values[k];
}

}  // namespace

LoopbackProbeResult ProbeLoopback(int domain, int messages, int payload_points) {
  const DdsConfig config{domain, ""};
  Participant pinger(config), echoer(config);
  Writer<PlanMsg> ping_out(pinger, kPingTopic);
  Reader<PlanMsg> ping_in(echoer, kPingTopic, "probe");
  Writer<PlanMsg> pong_out(echoer, kPongTopic);
  Reader<PlanMsg> pong_in(pinger, kPongTopic, "probe");
  WaitSet pinger_wait(pinger), echoer_wait(echoer);
  pinger_wait.Attach(pong_in);
  echoer_wait.Attach(ping_in);

  const auto match_deadline = Clock::now() + std::chrono::seconds(5);
  while (ping_out.matched_readers() < 1 || pong_out.matched_readers() < 1) {
    if (Clock::now() > match_deadline) {
      throw DdsError("ProbeLoopback: ping and pong did not match within 5 s on domain " +
                     std::to_string(domain));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }

  std::atomic<bool> stop{false};
  struct Joiner {  // stops and joins the echo thread however this function is left
    std::atomic<bool>& stop;
    WaitSet& wait;
    std::thread thread;
    ~Joiner() {
      stop = true;
      wait.Trigger();
      if (thread.joinable()) thread.join();
    }
  } echo{stop, echoer_wait, {}};
  echo.thread = std::thread([&] {
    std::vector<PlanMsg> received;
    while (!stop.load()) {
      if (!echoer_wait.Wait(0.5)) continue;
      received.clear();
      ping_in.Take(&received);
      for (const PlanMsg& plan : received) pong_out.Write(plan);
    }
  });

  PlanMsg plan;
  plan.drone = "probe";
  plan.dt = 0.05;
  for (int k = 0; k < std::max(payload_points, 0); ++k) {
    plan.pos.emplace_back(0.1 * k, -0.2 * k, 1.0 + 0.01 * k);
    plan.vel.emplace_back(1.0, 0.5, -0.25 * k);
  }
  std::vector<double> one_way_us;
  one_way_us.reserve(static_cast<std::size_t>(std::max(messages, 0)));
  std::vector<PlanMsg> received;
  Clock::time_point measured_start = Clock::now();
  for (int i = 0; i < kWarmup + std::max(messages, 0); ++i) {
    if (i == kWarmup) measured_start = Clock::now();
    plan.stamp = TimeStamp{i, 0};
    const auto sent = Clock::now();
    if (!ping_out.Write(plan)) break;
    bool answered = false;
    while (!answered) {
      const double waited = std::chrono::duration<double>(Clock::now() - sent).count();
      if (waited > 1.0 || !pinger_wait.Wait(1.0 - waited)) break;
      received.clear();
      pong_in.Take(&received);
      for (const PlanMsg& pong : received) answered = answered || pong.stamp.sec == i;
    }
    if (!answered) break;
    const double rtt_us = std::chrono::duration<double, std::micro>(Clock::now() - sent).count();
    if (i >= kWarmup) one_way_us.push_back(0.5 * rtt_us);
  }
  const double elapsed_s = std::chrono::duration<double>(Clock::now() - measured_start).count();

  LoopbackProbeResult result;
  result.messages = static_cast<int>(one_way_us.size());
  if (result.messages > 0 && elapsed_s > 0.0) {
    result.messages_per_s = 2.0 * result.messages / elapsed_s;
    result.latency_median_us = Percentile(one_way_us, 0.5);
    result.latency_p95_us = Percentile(one_way_us, 0.95);
  }
  return result;
}

}  // namespace swarmpc::dds
