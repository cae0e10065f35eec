// The gravity module's task kinds: where they sit in the step, what they read and write.
#include "stardag/modules/kinds.hpp"

namespace stardag::modules {

using namespace stardag::tasks;

ModuleKinds gravity_kinds() {
  ModuleKinds m{.module = "gravity", .kinds = {}};
  // Trees of the drifted positions, the copies' too (after their import).
  m.kinds.push_back({.name = "gravity_tree",
                     .description = "gravity trees of the cell's particles (one per species) with "
                                    "their multipoles",
                     .on_copies = true,
                     .reads = kPositions,
                     .writes = kCellTrees,
                     .after = {"drift", "import_positions"}});
  // Every walk may read every cell: the top tree joins them.
  m.kinds.push_back({.name = "gravity_top",
                     .description = "the top tree above all cells' gravity trees",
                     .per = Per::step,
                     .reads_all = kCellTrees,
                     .writes = kTopTree,
                     .after = {"gravity_tree"}});
  m.kinds.push_back({.name = "gravity",
                     .description = "accelerations and potentials of the cell's active particles: "
                                    "tree walk or direct sum",
                     .reads = kAccelerations | kTimeBins,
                     .reads_all = kPositions | kCellTrees | kTopTree,
                     .writes = kAccelerations | kPotentials,
                     .after = {"gravity_top"},
                     .before = {"kick2"},  // kick2 uses the new accelerations
                     .costs_particles = true});
  for (KindSpec& spec : m.kinds) spec.point = "after_drifts";
  return m;
}

}  // namespace stardag::modules
