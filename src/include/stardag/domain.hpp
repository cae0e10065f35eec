#pragma once
// Peano-Hilbert domain decomposition (Springel 2005, sect. 5): the key space is cut into one
// contiguous segment per rank, of near-equal cost, and particles of every species move to
// the rank whose segment holds their key. Costs are summed over the cubes of one octree
// level (8^level of them) on all ranks, so every rank computes the same cuts.
#include <mpi.h>

#include <array>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "stardag/particles.hpp"
#include "stardag/peano_hilbert.hpp"

namespace stardag {

inline constexpr std::uint64_t kKeyEnd = std::uint64_t{1} << (3 * kKeyBitsPerDimension);

struct Domains {
  std::vector<std::uint64_t> cuts;  // ranks + 1 keys: rank r owns keys [cuts[r], cuts[r + 1])
  int ranks() const { return static_cast<int>(cuts.size()) - 1; }
  int owner(std::uint64_t key) const;
};

// Per-particle cost (e.g. its share of the measured task time); unit costs if empty.
using ParticleCost = std::function<double(Species, std::size_t)>;

// The costs of the level cubes, summed over the particles of all ranks (collective).
std::vector<double> cube_costs(const std::array<std::vector<std::uint64_t>, kNumSpecies>& keys,
                               const ParticleCost& cost, int level, MPI_Comm comm);

// Cuts the cubes, in key order, into `ranks` contiguous segments: segment r ends at the cube
// boundary where the running cost comes nearest to (r + 1) / ranks of the total. A segment
// may be empty when one cube outweighs a rank's share.
Domains cut_domains(std::span<const double> costs, int level, int ranks);

// The largest rank cost over the mean (1 = perfect balance).
double imbalance(std::span<const double> costs, int level, const Domains& domains);

// Sends every particle to the rank that owns its key (keys[s][i] of particle i of species s,
// as particle_keys gives them). Collective; returns how many particles this rank sent away.
// Received particles are ordered by source rank, each source's in their old order.
std::size_t migrate(Particles& particles,
                    const std::array<std::vector<std::uint64_t>, kNumSpecies>& keys,
                    const Domains& domains, MPI_Comm comm);

}  // namespace stardag
