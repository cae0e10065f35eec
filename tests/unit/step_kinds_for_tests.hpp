#pragma once
// The step's kinds table (the engine's and every module's kinds) for tests of the task layer,
// which name kinds as the table does.
#include <string_view>

#include "stardag/modules/kinds.hpp"

namespace stardag::test_kinds {

// Installed before main: graphs name their nodes after the installed table.
inline const tasks::KindTable& installed_step_kinds = step_kinds();

inline tasks::TaskKind kind(std::string_view name) { return step_kinds().find(name); }

}  // namespace stardag::test_kinds
