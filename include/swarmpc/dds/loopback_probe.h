// A quick measurement of the DDS layer on this machine: a ping-pong of PlanMsg between two
// participants of this process (`swarmpc bench dds`).
#pragma once

namespace swarmpc::dds {

/// Figures of one `ProbeLoopback` run.
struct LoopbackProbeResult {
  /// Messages delivered per second over the run (each round trip delivers two: ping and pong;
  /// a ping-pong is latency-bound, so this is not the bus's streaming throughput).
  double messages_per_s = 0.0;
  /// One-way latency [µs], estimated as half of each round trip: median and 95th percentile.
  double latency_median_us = 0.0, latency_p95_us = 0.0;
  /// Round trips completed (less than asked when an answer did not come within 1 s).
  int messages = 0;
};

/// Sends `messages` plans of `payload_points` points (≥ 0) from one participant to a second
/// one, which echoes each back on another topic from its own thread, on DDS domain `domain`
/// (0..230, configured as `DdsConfig{domain}`: $CYCLONEDDS_URI or loopback). Both participants
/// live in this process, so Cyclone delivers in-process (serialising every sample, but not
/// through the UDP sockets). Ten unmeasured round trips come first. Throws DdsError when the
/// participants cannot be created or do not match within 5 s.
LoopbackProbeResult ProbeLoopback(int domain, int messages, int payload_points);

}  // namespace swarmpc::dds
