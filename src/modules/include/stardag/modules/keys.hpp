#pragma once
// The configuration keys each physics module declares: its section of the schema.
#include <span>

#include "stardag/config.hpp"

namespace stardag::modules {

std::span<const KeySpec> hydro_keys();
std::span<const KeySpec> gravity_keys();
std::span<const KeySpec> example_spawning_keys();

}  // namespace stardag::modules
