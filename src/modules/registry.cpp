// The physics modules compiled into stardag, in registration order. Adding one is one entry
// in registered_modules() (see docs/modules.md).
#include "stardag/modules/registry.hpp"

#include <map>
#include <mutex>

#include "stardag/modules/example_spawning_module.hpp"
#include "stardag/modules/gravity_module.hpp"
#include "stardag/modules/hydro_module.hpp"

namespace stardag {

std::span<const ModuleEntry> registered_modules() {
  static const ModuleEntry modules[] = {hydro_module(), gravity_module(),
                                        example_spawning_module()};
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

void install_modules() {
  static const bool installed = [] {
    std::vector<std::span<const KeySpec>> sections;
    for (const ModuleEntry& m : registered_modules()) {
      sections.push_back(m.keys());
      if (m.fields)
        for (const FieldInfo& f : m.fields()) register_field(f);
    }
    install_module_keys(sections);
    step_kinds();
    return true;
  }();
  (void)installed;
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
