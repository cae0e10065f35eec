// The physics modules compiled into stardag. Adding one is one line here (see docs/modules.md).
#include "stardag/modules/registry.hpp"

#include <map>
#include <mutex>

#include "stardag/modules/example_spawning_module.hpp"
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
  static const ModuleEntry modules[] = {kHydro, kGravity, example_spawning_entry()};
  return modules;
}

std::vector<bool> listed_modules(const Config& config) {
  std::vector<bool> listed;
  for (const ModuleEntry& m : registered_modules()) listed.push_back(!m.listed || m.listed(config));
  return listed;
}

const tasks::KindTable& run_kinds(const std::vector<bool>& listed) {
  static std::mutex mutex;
  static std::map<std::vector<bool>, std::unique_ptr<tasks::KindTable>> tables;
  const std::lock_guard lock(mutex);
  std::unique_ptr<tasks::KindTable>& table = tables[listed];
  if (!table) {
    std::vector<tasks::ModuleKinds> kinds;
    const auto modules = registered_modules();
    for (std::size_t m = 0; m < modules.size(); ++m)
      if (m < listed.size() && listed[m]) kinds.push_back(modules[m].kinds());
    table = std::make_unique<tasks::KindTable>(kinds);
  }
  tasks::install_kind_table(*table);
  return *table;
}

const tasks::KindTable& step_kinds() {
  static const tasks::KindTable& table = [] {
    std::vector<bool> listed;
    for (const ModuleEntry& m : registered_modules()) listed.push_back(!m.listed);
    return std::cref(run_kinds(listed));
  }();
  tasks::install_kind_table(table);
  return table;
}

bool births_possible(const Config& config) {
  for (const ModuleEntry& m : registered_modules())
    if (m.spawns && m.spawns(config)) return true;
  return false;
}

}  // namespace stardag
