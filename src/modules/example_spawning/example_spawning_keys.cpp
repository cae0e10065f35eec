// The example spawning module's configuration keys (example_spawning.*): the births tests'
// module (docs/modules.md). Written to used_config.yaml and /Parameters only when it is on.
#include "stardag/modules/keys.hpp"

namespace stardag::modules {

std::span<const KeySpec> example_spawning_keys() {
  static const std::vector<KeySpec> keys = {
      {.path = "example_spawning.enabled",
       .type = KeyType::boolean,
       .default_value = "false",
       .doc = "the example module that spawns stars from gas at random (tests, docs/modules.md)",
       .written_when = "example_spawning.enabled"},
      {.path = "example_spawning.probability",
       .type = KeyType::real,
       .default_value = "0.1",
       .doc = "chance that an active gas particle spawns at the end of its step",
       .min = 0.0,
       .max = 1.0,
       .written_when = "example_spawning.enabled"},
      {.path = "example_spawning.mass_fraction",
       .type = KeyType::real,
       .default_value = "0.25",
       .doc = "each child's mass as a fraction of its parent's initial mass; a parent that "
              "would keep less than that becomes a star whole",
       .min = 0.0,
       .max = 1.0,
       .min_exclusive = true,
       .written_when = "example_spawning.enabled"},
  };
  return keys;
}

}  // namespace stardag::modules
