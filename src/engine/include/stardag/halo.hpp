#pragma once
// The halo of a distributed run: at each rebuild every rank works out which of its top-level
// cells each other rank needs (SPH: cells within kernel reach of the other's gas, with room for
// the motion and growth of h allowed until the next rebuild; gravity: cells near enough that
// the walk may open them) and sends copies of their particles. With gravity, every other cell
// goes as pseudo-particles: one per non-empty octant, at its centre of mass with its mass
// (dark-matter copies), so the walk sees all mass and, through the eight, its quadrupole. The
// copies ("foreign" particles) sit in the same stores as the rank's own, sorted by key with them;
// messages of the step's graph refresh them every step (see Simulation). The plan holds until the
// next rebuild.
#include <mpi.h>

#include <array>
#include <cstdint>
#include <functional>
#include <vector>

#include "stardag/particles.hpp"
#include "stardag/peano_hilbert.hpp"

namespace stardag {

struct KeyRange {
  std::uint64_t begin = 0, end = 0;  // keys [begin, end)
};

// What the plan knows of one top-level cell of a rank.
struct CellBounds {
  std::uint64_t key_begin = 0, key_end = 0;
  std::array<double, 3> lo{}, hi{};          // box around the cell's gas, if it has any
  std::array<double, 3> all_lo{}, all_hi{};  // box around all its particles
  double h_max = 0.0;                        // largest smoothing length of its gas
  double side = 0.0;                         // side of the cell's cube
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
  // Gravity: a cell is sent whole when its box comes within gravity_reach * (sum of the
  // sides) of a cell of the other rank (seen from there it spans more than ~1/(2 reach)
  // radians), as pseudo-particles otherwise.
  double gravity_reach = 0.5;
  std::array<double, 3> periodic_box{};  // zero: open boundaries
};

// Per rank r: the key ranges (key order) of this rank's cells r needs whole, and of those it
// gets as pseudo-particles.
struct HaloPlan {
  std::vector<std::vector<KeyRange>> whole, summarised;
};

// One pseudo-particle: the particles of all species with keys in [begin, end) (an octant of
// a summarised cell), at their centre of mass.
struct PseudoParticle {
  KeyRange keys;
  std::array<double, 3> position{};
  double mass = 0.0;
  std::uint64_t id = 0;
};
// The pseudo-particles of `summarised` (per rank, as HaloPlan has them) from sorted stores
// and their keys; ids are unique on this rank and the same for the same input.
// Each pseudo-particle lies within one ownership cube (keys [k, k + cube_width)) that
// `owned` says is this rank's, so its key is this rank's whatever the cell's cube spans.
std::vector<std::vector<PseudoParticle>> pseudo_particles(
    const Particles& particles, const std::array<std::vector<std::uint64_t>, kNumSpecies>& keys,
    const std::vector<std::vector<KeyRange>>& summarised, const std::array<double, 3>& box,
    int rank, std::uint64_t cube_width, const std::function<bool(std::uint64_t)>& owned);
// Centre of mass of the particles with keys in `range` (minimum image about the first one if
// periodic); `mass` 0 if none.
void centre_of_mass(const Particles& particles,
                    const std::array<std::vector<std::uint64_t>, kNumSpecies>& keys, KeyRange range,
                    const std::array<double, 3>& box, std::array<double, 3>& position,
                    double& mass);

// The plan (collective).
HaloPlan plan_halo(const std::vector<CellBounds>& mine, const HaloOptions& options, MPI_Comm comm);

// Sends copies of this rank's particles with keys in plan.whole[r] to rank r (every field;
// only the species in `species`) and the pseudo-particles of plan.summarised[r] (as dark
// matter, with the order key of their position in `frame`), and appends the copies it
// receives to its stores, by source rank. `keys` are the stores' order keys (sorted).
// Collective; returns the number of copies received.
std::size_t import_halo(Particles& particles,
                        const std::array<std::vector<std::uint64_t>, kNumSpecies>& keys,
                        const HaloPlan& plan, const std::array<bool, kNumSpecies>& species,
                        const std::array<double, 3>& box, std::uint64_t cube_width,
                        const std::function<bool(std::uint64_t)>& owned, const IntegerFrame& frame,
                        MPI_Comm comm);

}  // namespace stardag
