// Small pieces shared by the distributed simulator and agent (src/distributed/).
#pragma once

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "swarmpc/common/random.h"
#include "swarmpc/dds/messages.h"

namespace swarmpc::distributed {

/// The control tick of a stamp: round(t / dt) (stamps are whole nanoseconds of k·dt).
inline long TickOf(const dds::TimeStamp& stamp, double dt) {
  return std::lround(static_cast<double>(stamp.Nanoseconds()) * 1e-9 / dt);
}

/// Parses a finite decimal number; false (and `*out` untouched) for anything else.
inline bool ParseNumber(const std::string& text, double* out) {
  if (text.empty()) return false;
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text.c_str(), &end);
  if (errno != 0 || end == text.c_str() || *end != '\0' || !std::isfinite(v)) return false;
  *out = v;
  return true;
}

inline bool ParseCount(const std::string& text, long* out) {
  double v = 0;
  if (!ParseNumber(text, &v) || v < 0 || v > 9e15 || v != std::floor(v)) return false;
  *out = static_cast<long>(v);
  return true;
}

/// A uniform number in [0, 1) that is a pure function of its keys.
inline double UniformOf(std::uint64_t seed, std::uint64_t a, std::uint64_t b, std::uint64_t c) {
  return UnitInterval(SplitMix64(seed ^ SplitMix64(a ^ SplitMix64(b ^ SplitMix64(c)))));
}

}  // namespace swarmpc::distributed
