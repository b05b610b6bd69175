// report.html: one self-contained page (no network request of any kind) with an animated 3D
// replay (three.js, bundled and embedded at build time), the metrics table and plots.
#pragma once

#include <string>

#include "swarmpc/io/run_record.h"
#include "swarmpc/report/run_series.h"

namespace swarmpc {

/// The page for `record`. Its data block (JSON, arrays as base64 little-endian typed arrays)
/// holds per tick the true positions (float32), speeds, clearances, solve and step times and
/// rotor saturation, and each drone's predicted horizon as int8 steps of 1 cm from the drone's
/// position (each step clamped to ±1.27 m; error ≤ 0.5 cm otherwise). About 100 bytes per
/// drone per tick plus 3 bytes per horizon point: 32 drones, 60 s at 10 Hz, T = 20 → ~2.6 MB.
std::string RenderHtmlReport(const RunRecord& record, const RunSeries& series);

}  // namespace swarmpc
