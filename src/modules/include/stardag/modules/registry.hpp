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
  // Null: the module's kinds are in every run's kinds table (gravity and SPH: their columns
  // of the trace files are the same in every run). A module added since answers whether a
  // run lists them (say, when its `enabled` key is true; `wanted` must imply it), so runs
  // without it write the same trace files as before it existed.
  bool (*listed)(const Config& config) = nullptr;
  // Null: no particle fields of its own. Else its fields (FieldInfo without `field`, which
  // registration assigns): registered by install_modules, allocated in the runs that turn the
  // module on, written to snapshots by their output rule.
  std::span<const FieldInfo> (*fields)() = nullptr;
  // Null: the module never spawns particles. Else whether, with this config, it may (then
  // the ICs' IDs must leave room for the children's: stardag/birth_ids.hpp, and the gas gets
  // its initial masses and spawn counts, Field::initial_mass and Field::spawn_count).
  bool (*spawns)(const Config& config) = nullptr;
};

// In registration order: the order of their kinds at a shared point of the step, of their
// hooks within one task, and of their statistics.
std::span<const ModuleEntry> registered_modules();

// Installs the modules' configuration keys and the step's kinds table (idempotent): main()
// calls it before anything reads a config; tests get it through tests/unit/modules_for_tests.hpp.
void install_modules();

// Per registered module: whether this run lists its kinds (ModuleEntry::listed).
std::vector<bool> listed_modules(const Config& config);

// The kinds table of a run with these modules listed (one table per distinct list, made once),
// installed as the process-wide table (tasks::install_kind_table).
const tasks::KindTable& run_kinds(const std::vector<bool>& listed);

// Whether a module the config turns on may spawn particles during the run.
bool births_possible(const Config& config);

}  // namespace stardag
