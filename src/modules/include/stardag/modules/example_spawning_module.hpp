#pragma once
// The example spawning module (issue 18): the worked example of docs/modules.md, and the module
// the births tests use. It is not physics. Each step, every active gas particle draws
// counter_uniform(ID, tick, RandomStream::example_spawning) and with probability
// `example_spawning.probability` spawns a star of `example_spawning.mass_fraction` of its
// initial mass (ID child_id(parent, n)); a particle whose remaining mass would fall below that
// becomes a star whole (keeping its ID). Keys: example_spawning.* (docs/configuration.md).
//
// The whole module is three pieces, as any module's:
//   example_spawning_kinds.cpp   its task kind `example_spawn` at the point after_kick2, with
//                                what it reads and writes;
//   example_spawning_module.cpp  the task's body (records births through the engine's Births
//                                service: it writes only its own cell's records and spawn
//                                counts) and its registry entry;
//   one line in src/modules/registry.cpp.
#include "stardag/config.hpp"
#include "stardag/module.hpp"
#include "stardag/modules/registry.hpp"

namespace stardag {

class ExampleSpawningModule final : public Module {
 public:
  ExampleSpawningModule(const Config& config, const ModuleContext& context);
  std::string_view name() const override { return "example_spawning"; }

  void on_rebuild(const RebuildInfo& rebuild) override;
  // Its statistics column: the births recorded this step (one per star that will appear).
  std::vector<std::string> statistics_columns() const override { return {"example_births"}; }
  void add_statistics(int cell, Totals& totals) override;
  tasks::TaskGraph::Body make_body(tasks::TaskKind kind, std::string_view kind_name,
                                   int cell) override;

 private:
  // The births of one cell's active gas at this step; returns the particles drawn for.
  std::uint64_t spawn_in_cell(int cell);

  ModuleContext context_;
  double probability_;
  double mass_fraction_;
  Field spawned_mass_;
  std::vector<double> recorded_;  // per top-level cell: births recorded this step  // its own
                                  // column (ExampleSpawnedMass)
};

// Its entry in the registry (kinds, when on, how it is made; listed only when on).
ModuleEntry example_spawning_module();

}  // namespace stardag
