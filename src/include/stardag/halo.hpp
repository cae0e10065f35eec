#pragma once
// The halo of a distributed run: at each rebuild every rank works out which of its top-level
// cells each other rank needs (SPH: cells within kernel reach of the other's gas, with room for
// the motion and growth of h allowed until the next rebuild; gravity: every cell, so that the
// walk sees all mass) and sends copies of their particles. The copies ("foreign" particles)
// sit in the same stores as the rank's own, sorted by key with them; messages of the step's
// graph refresh them every step (see Simulation). The plan holds until the next rebuild.
#include <mpi.h>

#include <array>
#include <cstdint>
#include <vector>

#include "stardag/particles.hpp"

namespace stardag {

struct KeyRange {
  std::uint64_t begin = 0, end = 0;  // keys [begin, end)
};

// What the plan knows of one top-level cell of a rank.
struct CellBounds {
  std::uint64_t key_begin = 0, key_end = 0;
  std::array<double, 3> lo{}, hi{};  // box around the cell's gas, if it has any
  double h_max = 0.0;                // largest smoothing length of its gas
  double side = 0.0;                 // side of the cell's cube
  int has_gas = 0;
};

struct HaloOptions {
  bool hydro = false;
  bool gravity = false;  // every cell goes to every rank
  // A pair of cells is exchanged when their gas boxes come within
  // reach_factor * max(h) + motion_fraction * (sum of the sides): the rebuild comes before h
  // grows by more than reach_factor or a cell's particles move more than motion_fraction of
  // its side.
  double reach_factor = 1.5;
  double motion_fraction = 0.125;
  std::array<double, 3> periodic_box{};  // zero: open boundaries
};

// Per rank r, the key ranges (in key order) of this rank's cells that r needs. Collective.
std::vector<std::vector<KeyRange>> plan_halo(const std::vector<CellBounds>& mine,
                                             const HaloOptions& options, MPI_Comm comm);

// Sends copies of this rank's particles with keys in send[r] to rank r (every field; only the
// species in `species`) and appends the copies it receives to its stores, by source rank.
// `keys` are the stores' keys (sorted). Collective; returns the number of copies received.
std::size_t import_halo(Particles& particles,
                        const std::array<std::vector<std::uint64_t>, kNumSpecies>& keys,
                        const std::vector<std::vector<KeyRange>>& send,
                        const std::array<bool, kNumSpecies>& species, MPI_Comm comm);

}  // namespace stardag
