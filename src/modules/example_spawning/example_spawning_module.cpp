// The example spawning module (see example_spawning_module.hpp): the body of its one task kind,
// and its entry in the registry.
#include "stardag/modules/example_spawning_module.hpp"

#include "stardag/birth_ids.hpp"
#include "stardag/counter_random.hpp"
#include "stardag/modules/keys.hpp"
#include "stardag/modules/kinds.hpp"

namespace stardag {

ExampleSpawningModule::ExampleSpawningModule(const Config& config, const ModuleContext& context)
    : context_(context),
      probability_(config.real("example_spawning.probability")),
      mass_fraction_(config.real("example_spawning.mass_fraction")),
      spawned_mass_(field_named("ExampleSpawnedMass")) {}

// Its one field: a module's own column, allocated and written only when the module is on.
std::span<const FieldInfo> example_spawning_fields() {
  static const FieldInfo fields[] = {
      {.field = Field{},
       .name = "ExampleSpawnedMass",
       .type = ValueType::real,
       .components = 1,
       .species = kGas,
       .output = OutputRule::always,
       .required_in_ics = false,
       .dims = {.length = 0, .mass = 1, .velocity = 0},
       .description = "mass the gas particle gave to its children (the example module)"}};
  return fields;
}

tasks::TaskGraph::Body ExampleSpawningModule::make_body(tasks::TaskKind, std::string_view,
                                                        int cell) {
  return [this, cell] { return spawn_in_cell(cell); };
}

void ExampleSpawningModule::on_rebuild(const RebuildInfo& rebuild) {
  recorded_.assign(rebuild.cells.top_level.size(), 0.0);
}

void ExampleSpawningModule::add_statistics(int cell, Totals& totals) {
  totals.module[static_cast<std::size_t>(statistics_offset)] +=
      recorded_[static_cast<std::size_t>(cell)];
}

std::uint64_t ExampleSpawningModule::spawn_in_cell(int cell) {
  recorded_[static_cast<std::size_t>(cell)] = 0.0;
  const Integrator& integrator = context_.integrator;
  // Not at the first step, of length zero (no time passed; the start snapshot, written after
  // it, shows the initial conditions).
  if (context_.steps == 0) return 0;
  if (context_.cell_next_tick[static_cast<std::size_t>(cell)] != integrator.now()) return 0;
  const Cell& c = context_.cells.cells[context_.cells.top_level[static_cast<std::size_t>(cell)]];
  ParticleStore& gas = context_.particles[Species::gas];
  const int g = static_cast<int>(Species::gas);
  const auto ids = gas.ids();
  const auto mass = gas.real(Field::masses);
  const auto initial = gas.real(Field::initial_mass);
  auto spawned = gas.integer(Field::spawn_count);
  auto given = gas.real(spawned_mass_);
  const auto tick = static_cast<std::uint64_t>(integrator.now());
  std::uint64_t drawn = 0;
  for (std::size_t i = c.begin[g]; i < c.end[g]; ++i) {
    if (!integrator.active(gas, i)) continue;
    ++drawn;
    // Keyed by the particle's ID and the tick its step ends at: the same draw on any number
    // of threads and ranks.
    if (counter_uniform(ids[i], tick, RandomStream::example_spawning) >= probability_) continue;
    const double child = mass_fraction_ * initial[i];
    BirthRecord birth{.parent_species = Species::gas,
                      .parent = i,
                      .child_species = Species::stars,
                      .mass = child,
                      .spawn = 0};
    // What the parent would keep; below one child's mass (with a margin for the rounding of
    // the earlier subtractions) it becomes a star whole instead.
    if (mass[i] - child >= (1.0 - 1e-9) * child) {
      birth.spawn = ++spawned[i];
      given[i] += child;  // what the parent keeps then adds up to its initial mass
    }
    context_.births.record(cell, birth);
    recorded_[static_cast<std::size_t>(cell)] += 1.0;
  }
  return drawn;
}

ModuleEntry example_spawning_module() {
  return {
      .keys = modules::example_spawning_keys,
      .kinds = modules::example_spawning_kinds,
      .wanted =
          [](const Config& config, const RunFacts& facts) {
            return config.boolean("example_spawning.enabled") && facts.gas_particles > 0;
          },
      .make = [](const Config& config, const ModuleContext& context,
                 Integrator&) -> std::unique_ptr<Module> {
        return std::make_unique<ExampleSpawningModule>(config, context);
      },
      .listed = [](const Config& config) { return config.boolean("example_spawning.enabled"); },
      .fields = example_spawning_fields,
      .spawns = [](const Config& config) { return config.boolean("example_spawning.enabled"); }};
}

}  // namespace stardag
