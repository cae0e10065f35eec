#pragma once
// The task kinds of the physics modules, and the step's kinds table they make with the
// engine's own (tasks/task_kinds.hpp).
#include "stardag/tasks/task_kinds.hpp"

namespace stardag::modules {

tasks::ModuleKinds hydro_kinds();
tasks::ModuleKinds gravity_kinds();
tasks::ModuleKinds example_spawning_kinds();

}  // namespace stardag::modules

namespace stardag {

// The kinds table of the step with the modules every run lists (gravity and SPH; see
// ModuleEntry::listed), installed for the profiler and the trace writers on first use.
const tasks::KindTable& step_kinds();

}  // namespace stardag
