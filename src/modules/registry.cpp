// The physics modules compiled into stardag. Adding one is one line here (see docs/modules.md).
#include "stardag/modules/registry.hpp"

#include "stardag/modules/gravity_module.hpp"
#include "stardag/modules/hydro_module.hpp"

namespace stardag {
namespace {

const ModuleEntry kHydro = {.kinds = modules::hydro_kinds,
                            .wanted =
                                [](const Config& config, const RunFacts& facts) {
                                  return config.boolean("hydro.enabled") && facts.gas_particles > 0;
                                },
                            .make = [](const Config& config, const ModuleContext& context,
                                       Integrator& integrator) -> std::unique_ptr<Module> {
                              HydroModule::check_initial_gas(context.particles[Species::gas]);
                              return std::make_unique<HydroModule>(config, context, integrator);
                            }};

const ModuleEntry kGravity = {
    .kinds = modules::gravity_kinds,
    .wanted = [](const Config& config,
                 const RunFacts&) { return config.boolean("gravity.enabled"); },
    .make = [](const Config& config, const ModuleContext& context, Integrator&)
        -> std::unique_ptr<Module> { return std::make_unique<GravityModule>(config, context); }};

}  // namespace

std::span<const ModuleEntry> registered_modules() {
  static const ModuleEntry modules[] = {kHydro, kGravity};
  return modules;
}

const tasks::KindTable& step_kinds() {
  static const tasks::KindTable table = [] {
    std::vector<tasks::ModuleKinds> kinds;
    for (const ModuleEntry& m : registered_modules()) kinds.push_back(m.kinds());
    return tasks::KindTable(kinds);
  }();
  static const bool installed = (tasks::install_kind_table(table), true);
  (void)installed;
  return table;
}

}  // namespace stardag
