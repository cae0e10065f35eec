#pragma once
// Counter-based random numbers: a pure function of a key (a particle ID) and a stream, so a
// particle draws the same numbers whatever the threads, ranks or order of evaluation.
#include <cstdint>

namespace stardag {

// Steele, Lea & Flood (2014)'s SplitMix64 finaliser: a bijection of 64-bit words whose
// outputs for consecutive inputs pass BigCrush.
constexpr std::uint64_t mix64(std::uint64_t z) {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// Uniform in [0, 1) with 53 random bits, for (key, stream).
constexpr double counter_uniform(std::uint64_t key, std::uint64_t stream) {
  const std::uint64_t bits = mix64(mix64(key) ^ mix64(stream + 0x632be59bd9b4e019ULL));
  return static_cast<double>(bits >> 11) * 0x1.0p-53;
}

}  // namespace stardag
