#pragma once
// Glass initial conditions: particles uniform on average but without a lattice's planes and
// preferred directions (White 1996, who made them with Gadget's gravity of reversed sign).
// SPH on a lattice keeps the lattice's anisotropy: a stretched lattice with only one particle
// plane per kernel radius transmits a pressure gradient wrongly (docs/hydro.md), and a blast
// runs faster along the axes than along the diagonals. Glass starts avoid both, as SWIFT's and
// Gadget's test problems do.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "stardag/config.hpp"
#include "stardag/snapshot.hpp"

namespace stardag::ics::detail {

struct GlassSettings {
  // Kernel support of the relaxation in mean spacings: 2.2545 holds 48 neighbours, the
  // default of hydro.neighbours and of Gadget-2.
  double support = 2.2545;
  std::size_t iterations = 200;
  // Larger glasses are tiles of at most this many particles per axis repeated, as SWIFT tiles
  // its 64^3 glass cube: the relaxation costs per particle, and SPH cannot tell a repeat 32
  // spacings away.
  std::size_t largest_tile = 32;
  std::uint64_t seed = 1;
};

// The settings for a generator's glass: its kernel holds hydro.neighbours, seed ics.seed.
GlassSettings glass_settings(const Config& config);

// Fails on `key` unless `count` particles along an axis span two kernel supports, as a
// periodic glass needs.
void check_glass_axis(const Config& config, const GlassSettings& settings, std::size_t count,
                      const std::string& key);

// A periodic glass of counts[0] x counts[1] x counts[2] particles in the box
// [0, counts * spacing) per axis: one particle at random in each lattice cell (stratified, so
// the start has no large-scale fluctuation), then relaxed by the kernel's repulsion with
// damping (glass.cpp); along an axis whose count has a divisor between two kernel supports
// and largest_tile, a tile of that many is relaxed and repeated. Positions lie in [0, side)
// per axis. Deterministic for any thread count. Every side must hold at least two kernel
// supports (about 5 spacings).
std::vector<std::array<double, 3>> glass(std::array<std::size_t, 3> counts, double spacing,
                                         const GlassSettings& settings = {});

// Writes glass(counts, spacing, settings) shifted by origin into particles first, first + 1,
// ... of the store, kept below the box's far faces (a shifted position can round onto them).
void fill_glass(ParticleStore& store, std::size_t first, std::array<std::size_t, 3> counts,
                double spacing, std::array<double, 3> origin, std::array<double, 3> box,
                const GlassSettings& settings);

}  // namespace stardag::ics::detail
