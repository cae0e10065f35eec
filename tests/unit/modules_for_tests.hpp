#pragma once
// Every unit test and benchmark gets this header first (tests/CMakeLists.txt: -include): the
// modules' configuration keys and the step's kinds table are installed before main, as the
// stardag executable installs them first thing, and tests of the task layer name kinds as the
// table does.
#include <string_view>

#include "stardag/modules/registry.hpp"

namespace stardag::test_kinds {

inline const bool modules_installed = (install_modules(), true);

inline tasks::TaskKind kind(std::string_view name) { return step_kinds().find(name); }

}  // namespace stardag::test_kinds
