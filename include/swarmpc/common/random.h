// Counter-based random numbers: seeds and uniform draws that are pure functions of their keys,
// so that results do not depend on thread order (SplitMix64, Steele, Lea and Flood 2014).
#pragma once

#include <cstdint>

namespace swarmpc {

/// SplitMix64's output function: a bijective mix of 64 bits.
constexpr std::uint64_t SplitMix64Finalize(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

/// One SplitMix64 step from state `z`: the state advanced by the golden gamma, then mixed.
constexpr std::uint64_t SplitMix64(std::uint64_t z) {
  return SplitMix64Finalize(z + 0x9e3779b97f4a7c15ULL);
}

/// Independent stream seeds from one run seed: stream k of `seed` is SplitMix64's (k + 1)-th
/// output from state `seed`.
constexpr std::uint64_t DeriveSeed(std::uint64_t seed, std::uint64_t stream) {
  return SplitMix64Finalize(seed + 0x9e3779b97f4a7c15ULL * (stream + 1));
}

/// A uniform number in [0, 1) from the top 53 of 64 random bits.
constexpr double UnitInterval(std::uint64_t bits) {
  return static_cast<double>(bits >> 11) * 0x1.0p-53;
}

/// A uniform number in the open interval (0, 1) (safe under a logarithm) from 64 random bits.
constexpr double OpenUnitInterval(std::uint64_t bits) {
  return (static_cast<double>(bits >> 11) + 0.5) * 0x1.0p-53;
}

}  // namespace swarmpc
