// The physics modules compiled into stardag, in registration order. Adding one is one entry
// here (see docs/modules.md).
#include "stardag/modules/registry.hpp"

#include "stardag/modules/gravity_module.hpp"
#include "stardag/modules/hydro_module.hpp"

namespace stardag {

std::span<const ModuleEntry> registered_modules() {
  static const ModuleEntry modules[] = {hydro_module(), gravity_module()};
  return modules;
}

void install_modules() {
  static const bool installed = [] {
    std::vector<std::span<const KeySpec>> sections;
    for (const ModuleEntry& m : registered_modules()) sections.push_back(m.keys());
    install_module_keys(sections);
    step_kinds();
    return true;
  }();
  (void)installed;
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
