#pragma once
// IDs of particles born during a run (a star spawned by a gas particle): a function of the
// parent's ID and of how many particles the parent has spawned, so that every thread and rank
// names a newborn alike, without a collective and without a counter shared between cells.
//
// The 64-bit ID space is split in three (docs/engine.md, "Particles born during a run"):
//   [0, 2^40)          IDs from the initial conditions (0 included);
//   parent + n 2^40    the n-th particle (n = 1, 2, ..., 2^23 - 1) spawned by `parent`,
//                      all in [2^40, 2^63);
//   [2^63, 2^64)       the engine's own IDs (the halo's pseudo-particles, src/engine/halo.cpp).
// A child's ID keeps its parent's in its low 40 bits and the spawn count above them, so
// (parent, n) is unique because parents are unique and each parent counts its own spawns,
// and no child ID is an IC ID. Only particles from the ICs spawn: a child's child would have
// the ID parent + (n + m) 2^40 of one of the parent's own children. A gas particle turned
// wholly into a star is not a birth: it keeps its ID.
#include <cstdint>
#include <string>

#include "stardag/particles.hpp"

namespace stardag {

inline constexpr int kInitialIdBits = 40;
// IDs of the initial conditions are below this (2^40, about 1.1e12) when particles can be
// born during the run.
inline constexpr std::uint64_t kInitialIdLimit = std::uint64_t{1} << kInitialIdBits;
// The engine's own IDs start here; children stay below.
inline constexpr std::uint64_t kEngineIdBegin = std::uint64_t{1} << 63;
// The most particles one particle may spawn: 2^23 - 1 (8,388,607).
inline constexpr std::uint64_t kMaxSpawnCount = kEngineIdBegin / kInitialIdLimit - 1;
static_assert((kInitialIdLimit - 1) + kMaxSpawnCount * kInitialIdLimit < kEngineIdBegin);

constexpr bool is_initial_id(std::uint64_t id) { return id < kInitialIdLimit; }

// The ID of the `spawn_count`-th particle (1, 2, ...) spawned by the particle `parent_id`.
// A parent that was itself born during the run, or a spawn count of 0, is an internal error
// (naming the particle); a spawn count above kMaxSpawnCount is an error naming the particle
// and the limit.
std::uint64_t child_id(std::uint64_t parent_id, std::uint64_t spawn_count);

// Where an ID comes from: the ID of the IC particle it is or was spawned by, and the spawn
// count (0 for the IC particle itself).
struct IdLineage {
  std::uint64_t initial_id;
  std::uint64_t spawn_count;
  bool operator==(const IdLineage&) const = default;
};

// The inverse of child_id, for the IDs of a run whose ICs passed
// check_ids_leave_room_for_births.
constexpr IdLineage lineage_of(std::uint64_t id) {
  return {id & (kInitialIdLimit - 1), id >> kInitialIdBits};
}

// The largest ID of the particles (0 when there are none).
std::uint64_t largest_id(const Particles& particles);

// Refuses initial conditions that leave no room for births: `largest_ic_id`, the largest ID
// over every rank's share, must be below kInitialIdLimit. `source` names the ICs ("file
// ics.hdf5", "generator sedov"). Called at IC load when a module that spawns is on: without
// births, any 64-bit IDs are fine (Gadget ICs may hold hashed ones).
void check_ids_leave_room_for_births(std::uint64_t largest_ic_id, const std::string& source);

}  // namespace stardag
