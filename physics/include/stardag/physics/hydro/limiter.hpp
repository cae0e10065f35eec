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
  // For neighbour_signal only: predicted velocities (interleaved xyz) and sound speeds, and
  // which neighbours give signals: with step_begins, only those whose step began at
  // source_tick (whose force loop ran then); without, all.
  std::span<const double> velocities = {};
  std::span<const double> sound_speeds = {};
  std::span<const std::int64_t> step_begins = {};
  std::int64_t source_tick = 0;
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
// The same over a packed list (PackedCandidates::pack with the force loop's reach for a
// group holding i), which also bounds the group: see lowest_packed_bin.
int min_neighbour_bin(const LimiterParticles& particles, std::size_t i,
                      const PackedCandidates& candidates, const std::array<double, 3>& box);
// The smallest time bin in a packed list: a lower bound of min_neighbour_bin for every
// particle of the group it was packed for (std::int64_t maximum if the list is empty).
std::int64_t lowest_packed_bin(const LimiterParticles& particles,
                               const PackedCandidates& candidates);

// The same neighbours' smallest bin and the largest signal velocity of i with those that give
// signals (see LimiterParticles; at least 2 c_i).
NeighbourSignal neighbour_signal(const LimiterParticles& particles, std::size_t i,
                                 const CandidateList& candidates, const std::array<double, 3>& box);

// Bounds for a chunk of targets (its particles in the box centre +- half_width, the largest
// h among them h_max) over the candidates j that can be a neighbour of any of them, i.e.
// those within max(h_j, h_max) of the box: their smallest time bin (a lower bound of every
// target's min_neighbour_bin) and the largest c_j + 3 |v_j - v_ref| (so that a target's
// signal velocity with any neighbour is at most c_i + 3 |v_i - v_ref| + that). Sound speeds
// and velocities are read only when with_signal.
struct ChunkBounds {
  std::int64_t lowest_bin;  // kNoNeighbourBin-like maximum if no candidate is in reach
  double max_signal_part;   // 0 if none, or without with_signal
};
ChunkBounds chunk_neighbour_bounds(const LimiterParticles& particles,
                                   const CandidateList& candidates,
                                   const std::array<double, 3>& centre,
                                   const std::array<double, 3>& half_width, double h_max,
                                   const std::array<double, 3>& v_ref, bool with_signal,
                                   const std::array<double, 3>& box);

// Both, building the list (for tests and occasional callers).
int min_neighbour_bin(const LimiterParticles& particles, std::size_t i,
                      std::span<const CandidateCell> candidates, const std::array<double, 3>& box);
NeighbourSignal neighbour_signal(const LimiterParticles& particles, std::size_t i,
                                 std::span<const CandidateCell> candidates,
                                 const std::array<double, 3>& box);

}  // namespace stardag::physics::hydro
