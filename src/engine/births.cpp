// Births (docs/engine.md, "Births"): the records the tasks made during the step's graph, applied
// after it in cell order, then record order, so the stores come out the same for any number of
// threads. The rebuild that follows (Simulation::step_to) sorts the children into cells and
// removes the converted parents (keep_own_particles).
#include <algorithm>
#include <limits>

#include "stardag/birth_ids.hpp"
#include "stardag/error.hpp"
#include "stardag/simulation.hpp"

namespace stardag {

std::size_t Simulation::apply_births() {
  std::size_t applied = 0;
  const double now = timeline_.time(now_);
  for (std::vector<BirthRecord>& list : births_.per_cell()) {
    for (const BirthRecord& birth : list) {
      ParticleStore& from = state_.particles[birth.parent_species];
      ParticleStore& to = state_.particles[birth.child_species];
      const auto p = static_cast<int>(birth.parent_species);
      const auto k = static_cast<int>(birth.child_species);
      if (birth.parent >= from.size())
        fail("internal: a birth record names {} particle {} of {}",
             species_name(birth.parent_species), birth.parent, from.size());
      born_from_[k] = std::min(born_from_[k], to.size());
      // A copy of the parent: position, velocity, time bin and step start, so the child is
      // synchronised with it; the fields only the child's species carries start at zero.
      const std::size_t j = to.append_copy(from, birth.parent);
      const std::uint64_t parent_id = from.ids()[birth.parent];
      if (birth.spawn == 0) {
        // Converted whole: its ID and mass; it leaves its store at the rebuild.
        gone_[p].push_back(birth.parent);
      } else {
        to.ids()[j] = child_id(parent_id, static_cast<std::uint64_t>(birth.spawn));
        to.real(Field::masses)[j] = birth.mass;
        from.real(Field::masses)[birth.parent] -= birth.mass;
      }
      if (to.has(Field::initial_mass)) to.real(Field::initial_mass)[j] = to.real(Field::masses)[j];
      if (to.has(Field::stellar_formation_time)) to.real(Field::stellar_formation_time)[j] = now;
      if (to.has(Field::spawn_count)) to.integer(Field::spawn_count)[j] = 0;
      ++applied;
    }
    list.clear();
  }
  return applied;
}

}  // namespace stardag
