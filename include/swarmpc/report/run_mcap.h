// A run as an MCAP log for Foxglove Studio and PlotJuggler.
#pragma once

#include <string>

#include "swarmpc/io/run_record.h"
#include "swarmpc/report/run_series.h"

namespace swarmpc {

/// What `WriteRunMcap` wrote.
struct McapSummary {
  long messages = 0;
  int channels = 0;
  int schemas = 0;
};

/// Writes the run to `path` as MCAP with JSON messages (log time = simulated time, from 0 ns).
/// Channels (schema in brackets, `jsonschema` encoding; Foxglove's well-known schemas where
/// one fits):
///   /world/scene      [foxglove.SceneUpdate]   obstacles (triangle lists), flight volume,
///                                               goals — once at t = 0
///   /swarm/poses      [foxglove.PosesInFrame]  every drone's true pose, each tick
///   /swarm/scene      [foxglove.SceneUpdate]   drones (safety shapes) and their predicted
///                                               horizons (line strips), each tick
///   /swarm/metrics    [swarmpc.TickMetrics]    clearances, solve and step times, saturation
///   /agent/NAME/state [swarmpc.AgentState]     measured and true state, command, rotor speeds
/// Frame "world": x, y, z [m], z up. Throws std::runtime_error when the file cannot be written.
McapSummary WriteRunMcap(const RunRecord& record, const RunSeries& series, const std::string& path);

}  // namespace swarmpc
