#pragma once
// Domain decomposition. Ownership is decided per cube of one octree level (8^level cubes, in
// Peano-Hilbert key order), which both ways of decomposing express:
// - Peano-Hilbert segments (Springel 2005, sect. 5): the cubes, in key order, are cut into one
//   contiguous segment per rank, of near-equal cost;
// - a METIS partition of the graph of the non-empty cubes (SWIFT's way), weighted by cost,
//   whose edges are the faces the ranks would exchange boundary data across.
// Costs and particle counts are summed over the cubes on all ranks, so every rank computes the
// same decomposition; particles of every species then move to the rank that owns their key.
#include <mpi.h>

#include <array>
#include <cstdint>
#include <functional>
#include <limits>
#include <span>
#include <string_view>
#include <vector>

#include "stardag/particles.hpp"
#include "stardag/peano_hilbert.hpp"

namespace stardag {

inline constexpr std::uint64_t kKeyEnd = std::uint64_t{1} << (3 * kKeyBitsPerDimension);

// The finest level a decomposition may use: the per-cube tables cost 8^level entries.
inline constexpr int kMaxDomainLevel = 8;

// Number of cubes of an octree level (8^level).
inline std::size_t cubes_of(int level) { return std::size_t{1} << (3 * level); }

// The integer coordinates (each in [0, 2^level)) of the level cube with index `cube` (the
// leading 3 level bits of its keys), and back: cube_index(cube_coordinates(c, L), L) == c.
std::array<std::uint32_t, 3> cube_coordinates(std::uint64_t cube, int level);
std::uint64_t cube_index(const std::array<std::uint32_t, 3>& coordinates, int level);

// Who owns which part of the key space. Build it with the constructor (or a function below),
// which checks the owners and precomputes the runs of equal owner that single_owner uses; the
// public fields are for reading.
struct Domains {
  Domains() = default;  // one rank owning everything
  Domains(int cube_level, std::vector<int> owners, int ranks);

  int level = 0;                   // ownership is per cube of this level, 8^level cubes
  std::vector<int> cube_owner{0};  // rank of each cube, in key order

  int ranks() const { return ranks_; }  // the number of ranks the decomposition is for
  int owner(std::uint64_t key) const { return cube_owner[key >> shift()]; }
  // The one rank owning every key in [begin, end), or -1 if several do or the range is empty.
  // O(1) whatever the number of cubes the range spans.
  int single_owner(std::uint64_t begin, std::uint64_t end) const;
  // The first key of the level cube `cube`.
  std::uint64_t cube_begin(std::size_t cube) const {
    return static_cast<std::uint64_t>(cube) << shift();
  }

 private:
  int shift() const { return 3 * (kKeyBitsPerDimension - level); }
  int ranks_ = 1;
  std::vector<std::uint32_t> run_end_{1};  // one past the last cube of each cube's run
};

// Per-particle cost (e.g. its share of the measured task time); unit costs if empty.
using ParticleCost = std::function<double(Species, std::size_t)>;

// The costs of the level cubes, summed over the particles of all ranks (collective). With an
// empty `cost` these are the particle counts per cube.
std::vector<double> cube_costs(const std::array<std::vector<std::uint64_t>, kNumSpecies>& keys,
                               const ParticleCost& cost, int level, MPI_Comm comm);

// Costs and counts below are per cube of the level (8^level values in key order), finite and
// >= 0, or the functions fail.

// Cuts the cubes, in key order, into `ranks` contiguous segments: segment r ends at the cube
// boundary where the running cost comes nearest to (r + 1) / ranks of the total, as far as
// that keeps every segment within the least largest segment cost that contiguous segments
// allow (found to 0.1% of the mean cost by bisection; greedy packing decides feasibility). A
// segment may be empty when one cube outweighs a rank's share.
Domains cut_domains(std::span<const double> costs, int level, int ranks);

// The same with a memory cap: `counts` are the particles per cube (cube_costs without a cost
// function), and no segment holds more than `max_count` of them; the least largest cost is
// then that of segments meeting the cap. Where the cap cannot be met (a single cube holding
// more than max_count, or cubes that do not pack into `ranks` contiguous segments of
// max_count), it is raised to the smallest whole number of particles that can be met: the
// decomposition never fails for want of memory, and largest_count() tells what a rank holds.
Domains cut_domains(std::span<const double> costs, std::span<const double> counts, int level,
                    int ranks, double max_count);

// A METIS (Karypis & Kumar 1998) k-way partition of the graph of the non-empty cubes (counts
// > 0): vertices weighted by cost, edges between face neighbours (6 per cube; wrapping
// round the box when `periodic`) weighted by the smaller particle count of the two (the
// boundary traffic the edge stands for). Empty cubes go to the owner of the nearest preceding
// non-empty cube in key order (the first ones to that of the first), so runs stay long. With
// a finite `max_count`, the particle count is a second balance constraint, and cubes then
// move off any rank still above max_count to a neighbouring rank with room (a single cube
// above it stays where it is). The seed is fixed; every rank of `comm` must call this with the
// same input (a different number of non-empty cubes is an error on all ranks), and rank 0
// partitions and broadcasts, so all ranks hold the same result (MPI_COMM_SELF: partition
// locally). One rank: everything to rank 0, without METIS.
Domains partition_metis(std::span<const double> costs, std::span<const double> counts, int level,
                        int ranks, bool periodic, MPI_Comm comm,
                        double max_count = std::numeric_limits<double>::infinity());

// The largest rank cost over the mean (1 = perfect balance); costs per cube of domains.level.
double imbalance(std::span<const double> costs, const Domains& domains);

// The sum of `counts` (per cube of domains.level) on the rank that has the most.
double largest_count(std::span<const double> counts, const Domains& domains);

// The octree level of the ownership cubes: `configured` when it is positive (domain.level),
// otherwise the smallest level with at least 64 cubes per rank, at most 7.
int domain_level(int configured, int ranks);

// The decomposition methods of domain.method.
enum class DomainMethod { peano_hilbert, metis };
DomainMethod domain_method(std::string_view name);  // "peano_hilbert" or "metis"

// Decomposes by `method`: cut_domains with the cap, or partition_metis. Collective over comm
// either way: rank 0's Peano-Hilbert cuts are broadcast too, so that all ranks agree even if
// their summed costs were to differ in the last bit.
Domains decompose(DomainMethod method, std::span<const double> costs,
                  std::span<const double> counts, int level, int ranks, bool periodic,
                  double max_count, MPI_Comm comm);

// Sends every particle to the rank that owns its key (keys[s][i] of particle i of species s,
// as particle_keys gives them). Collective; returns how many particles this rank sent away.
// Received particles are ordered by source rank, each source's in their old order.
std::size_t migrate(Particles& particles,
                    const std::array<std::vector<std::uint64_t>, kNumSpecies>& keys,
                    const Domains& domains, MPI_Comm comm);

}  // namespace stardag
