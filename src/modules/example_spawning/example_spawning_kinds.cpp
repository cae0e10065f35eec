// The example spawning module's task kind (a worked example of docs/modules.md): where it sits
// in the step and what it reads and writes.
#include "stardag/modules/kinds.hpp"

namespace stardag::modules {

using namespace stardag::tasks;

ModuleKinds example_spawning_kinds() {
  ModuleKinds m{.module = "example_spawning", .kinds = {}};
  // After the closing kicks, when the particles whose step ends are synchronised; before the
  // new time steps, which change which particles are active (the task reads their bins). It
  // writes only its cell's birth records and its gas's spawn counts (kBirths): the engine
  // applies the records after the graph, so no other task sees them. Its hook in the
  // statistics task reads the count of the cell's records: it comes before that task.
  m.kinds.push_back({.name = "example_spawn",
                     .description = "example module: each active gas particle of the cell spawns "
                                    "a star with example_spawning.probability (recorded; the "
                                    "engine adds them after the step)",
                     .point = "after_kick2",
                     .reads = kTimeBins | kPositions,
                     .writes = kBirths,
                     .after = {"kick2"},
                     .before = {"statistics", "time_step"},
                     .costs_particles = true});
  return m;
}

}  // namespace stardag::modules
