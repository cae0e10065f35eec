#include "stardag/birth_ids.hpp"

#include <algorithm>

#include "stardag/error.hpp"

namespace stardag {

std::uint64_t child_id(std::uint64_t parent_id, std::uint64_t spawn_count) {
  if (!is_initial_id(parent_id)) {
    const IdLineage lineage = lineage_of(parent_id);
    fail(
        "internal: particle {} spawns, but it was born during the run (spawn {} of particle "
        "{}): only particles of the initial conditions may spawn",
        parent_id, lineage.spawn_count, lineage.initial_id);
  }
  if (spawn_count == 0)
    fail("internal: particle {} spawns with spawn count 0: its first child is spawn 1", parent_id);
  if (spawn_count > kMaxSpawnCount)
    fail(
        "particle {} cannot spawn again: it has spawned {} particles, the most its ID leaves "
        "room for (2^{} - 1)",
        parent_id, spawn_count - 1, 63 - kInitialIdBits);
  return parent_id + spawn_count * kInitialIdLimit;
}

std::uint64_t largest_id(const Particles& particles) {
  std::uint64_t largest = 0;
  for (const ParticleStore& store : particles.stores)
    for (std::uint64_t id : store.ids()) largest = std::max(largest, id);
  return largest;
}

void check_ids_leave_room_for_births(std::uint64_t largest_ic_id, const std::string& source) {
  if (is_initial_id(largest_ic_id)) return;
  fail(
      "{}: ParticleIDs must be below 2^{} = {} when particles can be born during the run (a "
      "child's ID is its parent's + n * 2^{}), but ID {} is not",
      source, kInitialIdBits, kInitialIdLimit, kInitialIdBits, largest_ic_id);
}

}  // namespace stardag
