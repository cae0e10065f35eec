#pragma once
// The physics modules compiled into stardag (registry.cpp): for each, its task kinds, whether
// a run turns it on, and how it is made.
#include <memory>
#include <span>

#include "stardag/config.hpp"
#include "stardag/module.hpp"
#include "stardag/modules/keys.hpp"
#include "stardag/modules/kinds.hpp"

namespace stardag {

// Figures of the whole run (all ranks) a module's choice to be on may depend on.
struct RunFacts {
  unsigned long long gas_particles = 0;
};

struct ModuleEntry {
  std::span<const KeySpec> (*keys)();  // its section of the configuration schema
  tasks::ModuleKinds (*kinds)();
  bool (*wanted)(const Config& config, const RunFacts& facts);
  // Makes the module (once its `wanted` said yes); it may declare what the integrator
  // integrates for it.
  std::unique_ptr<Module> (*make)(const Config& config, const ModuleContext& context,
                                  Integrator& integrator);
};

// In registration order: the order of their kinds at a shared point of the step, of their
// hooks within one task, and of their statistics.
std::span<const ModuleEntry> registered_modules();

// Installs the modules' configuration keys and the step's kinds table (idempotent): main()
// calls it before anything reads a config; tests get it through tests/unit/modules_for_tests.hpp.
void install_modules();

}  // namespace stardag
