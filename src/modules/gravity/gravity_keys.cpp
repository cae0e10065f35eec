// The gravity module's configuration keys (gravity.*).
#include "stardag/modules/keys.hpp"

namespace stardag::modules {

std::span<const KeySpec> gravity_keys() {
  static const std::vector<KeySpec> keys = {
      {.path = "gravity.enabled",
       .type = KeyType::boolean,
       .default_value = "true",
       .doc = "self-gravity"},
      {.path = "gravity.opening",
       .type = KeyType::choice,
       .default_value = "relative",
       .doc = "tree opening criterion: relative (Gadget-2) or geometric (Barnes-Hut)",
       .choices = {"relative", "geometric"}},
      {.path = "gravity.tolerance",
       .type = KeyType::real,
       .doc = "relative: force accuracy parameter; geometric: opening angle",
       .min = 0.0,
       .max = 2.0,
       .min_exclusive = true,
       .derived = "0.005 (relative) or 0.7 (geometric)"},
      {.path = "gravity.softening",
       .type = KeyType::real,
       .doc = "Plummer-equivalent softening length of every type",
       .min = 0.0,
       .min_exclusive = true,
       .derived = "required when gravity is on"},
      {.path = "gravity.softening_gas",
       .type = KeyType::real,
       .doc = "softening of gas",
       .min = 0.0,
       .min_exclusive = true,
       .derived = "gravity.softening"},
      {.path = "gravity.softening_dm",
       .type = KeyType::real,
       .doc = "softening of dark matter",
       .min = 0.0,
       .min_exclusive = true,
       .derived = "gravity.softening"},
      {.path = "gravity.softening_stars",
       .type = KeyType::real,
       .doc = "softening of stars",
       .min = 0.0,
       .min_exclusive = true,
       .derived = "gravity.softening"},
      {.path = "gravity.solver",
       .type = KeyType::choice,
       .default_value = "tree",
       .doc = "tree, or direct (exact summation)",
       .choices = {"tree", "direct"}},
      // Half Gadget-2's usual ErrTolIntAccuracy of 0.025 (issue 25): with 0.025 a Plummer
      // sphere of 20000 particles (softening 0.01, to t = 20) drifts by |dE/E| 0.8-1.7e-3 here
      // and, measured from its snapshots on the same files, 0.8-1.8e-3 in Gadget-2 itself (the
      // same bins and force updates: the drift is that integrator's); 0.0125 gives 1.5-3.5e-4
      // on the same three samplings for 34% more force updates. See docs/gravity.md.
      {.path = "gravity.timestep_eta",
       .type = KeyType::real,
       .default_value = "0.0125",
       .doc = "gravitational time-step accuracy eta of dt = sqrt(2 eta epsilon / |a|) (Gadget-2 "
              "ErrTolIntAccuracy; 0.025 gives Gadget-2's usual steps)",
       .min = 0.0,
       .max = 1.0,
       .min_exclusive = true},
  };
  return keys;
}

}  // namespace stardag::modules
