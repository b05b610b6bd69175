// The colour of each drone in every figure, the HTML replay and the MCAP scene (internal).
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>

namespace swarmpc {

/// 0xRRGGBB of drone `i`: matplotlib's tab10 for the first ten, then hues spread by the golden
/// angle at fixed saturation and lightness.
inline std::uint32_t AgentColorRgb(int i) {
  static const std::uint32_t kTab10[] = {0x1f77b4, 0xff7f0e, 0x2ca02c, 0xd62728, 0x9467bd,
                                         0x8c564b, 0xe377c2, 0x7f7f7f, 0xbcbd22, 0x17becf};
  if (i >= 0 && i < 10) return kTab10[i];
  const double h = std::fmod(i * 137.50776, 360.0) / 60.0, s = 0.65, l = 0.5;
  const double c = (1 - std::fabs(2 * l - 1)) * s, x = c * (1 - std::fabs(std::fmod(h, 2.0) - 1));
  double r = 0, g = 0, b = 0;
  if (h < 1)
    r = c, g = x;
  else if (h < 2)
    r = x, g = c;
  else if (h < 3)
    g = c, b = x;
  else if (h < 4)
    g = x, b = c;
  else if (h < 5)
    r = x, b = c;
  else
    r = c, b = x;
  const double m = l - c / 2;
  auto byte = [&](double v) { return static_cast<std::uint32_t>((v + m) * 255.0 + 0.5); };
  return byte(r) << 16 | byte(g) << 8 | byte(b);
}

/// "#rrggbb" of drone `i`.
inline std::string AgentColorHex(int i) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "#%06x", static_cast<unsigned>(AgentColorRgb(i)));
  return buf;
}

}  // namespace swarmpc
