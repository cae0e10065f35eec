#pragma once
// The neighbour loop of the time-bin limiter: the smallest time bin among a particle's SPH
// neighbours (gather and scatter, as the force loop sees them). The engine lets no gas
// particle's bin exceed that by more than max_allowed_time_bin's margin (timestep.hpp), and
// wakes sleeping particles whose neighbours now run much faster (Saitoh & Makino 2009).
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "stardag/physics/hydro/neighbours.hpp"

namespace stardag::physics::hydro {

struct LimiterParticles {
  std::span<const double> positions;  // interleaved xyz, inside [0, box) if periodic
  std::span<const double> smoothing_lengths;
  std::span<const std::int64_t> time_bins;
  // For neighbour_signal only: predicted velocities (interleaved xyz) and sound speeds.
  std::span<const double> velocities = {};
  std::span<const double> sound_speeds = {};
};

// What a sleeping particle's neighbours ask of its step: their smallest time bin and the
// largest pair signal velocity c_i + c_j - 3 min(w_ij, 0) (viscosity.hpp) with them now.
struct NeighbourSignal {
  int min_bin;
  double max_signal_velocity;
};

// min over j with 0 < r_ij < max(h_i, h_j) of time_bins[j]; kNoNeighbourBin (timestep.hpp)
// when there is none. Cells farther from i than max(h_i, cell.h_max) are skipped.
int min_neighbour_bin(const LimiterParticles& particles, std::size_t i,
                      const CandidateList& candidates, const std::array<double, 3>& box);

// The same neighbours' smallest bin and largest signal velocity with i (at least 2 c_i).
NeighbourSignal neighbour_signal(const LimiterParticles& particles, std::size_t i,
                                 const CandidateList& candidates, const std::array<double, 3>& box);

// Both, building the list (for tests and occasional callers).
int min_neighbour_bin(const LimiterParticles& particles, std::size_t i,
                      std::span<const CandidateCell> candidates, const std::array<double, 3>& box);
NeighbourSignal neighbour_signal(const LimiterParticles& particles, std::size_t i,
                                 std::span<const CandidateCell> candidates,
                                 const std::array<double, 3>& box);

}  // namespace stardag::physics::hydro
