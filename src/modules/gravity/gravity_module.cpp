#include "stardag/modules/gravity_module.hpp"

#include <algorithm>
#include <cmath>

#include "stardag/modules/keys.hpp"
#include "stardag/modules/kinds.hpp"
#include "stardag/physics/gravity/timestep.hpp"

namespace stardag {

ModuleEntry gravity_module() {
  return {.keys = modules::gravity_keys,
          .kinds = modules::gravity_kinds,
          .wanted = [](const Config& config,
                       const RunFacts&) { return config.boolean("gravity.enabled"); },
          .make = [](const Config& config, const ModuleContext& context,
                     Integrator&) -> std::unique_ptr<Module> {
            return std::make_unique<GravityModule>(config, context);
          }};
}

GravityModule::GravityModule(const Config& config, const ModuleContext& context)
    : context_(context), solver_(config, context.periodic_box) {}

void GravityModule::on_rebuild(const RebuildInfo& rebuild) {
  solver_.reset(rebuild.cells, rebuild.frame);
}

tasks::TaskGraph::Body GravityModule::make_body(tasks::TaskKind, std::string_view kind_name,
                                                int cell) {
  if (kind_name == "gravity_tree")
    return [this, cell] { return solver_.build_cell(cell, context_.particles); };
  if (kind_name == "gravity_top")
    return [this] {
      solver_.build_top(context_.particles);
      return std::uint64_t{1};
    };
  // The walk of the cell's active particles.
  return [this, cell] {
    const Integrator& integrator = context_.integrator;
    if (context_.cell_next_tick[static_cast<std::size_t>(cell)] != integrator.now())
      return std::uint64_t{0};
    return solver_.walk_cell(cell, context_.particles, context_.steps == 0,
                             [&integrator](const ParticleStore& store, std::size_t i) {
                               return integrator.active(store, i);
                             });
  };
}

void GravityModule::add_statistics(int cell, Totals& totals) {
  const Cell& c = context_.cells.cells[context_.cells.top_level[static_cast<std::size_t>(cell)]];
  const Integrator& integrator = context_.integrator;
  for (Species s : kAllSpecies) {
    const ParticleStore& store = context_.particles[s];
    const auto k = static_cast<std::size_t>(s);
    for (std::size_t i = c.begin[k]; i < c.end[k]; ++i) {
      const double m = store.real(Field::masses)[i];
      const double* v = &store.real(Field::velocities)[3 * i];
      const std::array<double, 3> a = integrator.acceleration(store, i);
      const double lag = integrator.lag(store, i);
      // Exact on the rows where every particle is active, the only rows that use it
      // (Simulation::potential_energy_row).
      totals.e_pot += 0.5 * m * store.real(Field::potential)[i];
      const double* g = &store.real(Field::acceleration)[3 * i];
      double power = 0.0;
      for (int d = 0; d < 3; ++d) power += g[d] * (v[d] + a[d] * lag);
      totals.gravity_power += m * power;
    }
  }
}

double GravityModule::max_step(const ParticleStore& store, std::size_t i) const {
  const std::array<double, 3> a = context_.integrator.acceleration(store, i);
  return physics::gravity::gravity_timestep(solver_.timestep_eta(),
                                            solver_.softening(store.species()),
                                            std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]));
}

}  // namespace stardag
