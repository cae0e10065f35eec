// The SPH module's configuration keys (hydro.*).
#include "stardag/modules/keys.hpp"

namespace stardag::modules {

std::span<const KeySpec> hydro_keys() {
  static const std::vector<KeySpec> keys = {
      {.path = "hydro.enabled",
       .type = KeyType::boolean,
       .doc = "SPH for the gas",
       .derived = "true when the ICs have gas"},
      {.path = "hydro.gamma",
       .type = KeyType::real,
       .default_value = "1.6666666666666667",
       .doc = "adiabatic index",
       .min = 1.0,
       .min_exclusive = true},
      {.path = "hydro.neighbours",
       .type = KeyType::real,
       .default_value = "48",
       .doc = "desired neighbour number (mass in the kernel = m * neighbours)",
       .min = 0.0,
       .min_exclusive = true},
      {.path = "hydro.neighbour_deviation",
       .type = KeyType::real,
       .default_value = "1e-4",
       .doc = "tolerance on the kernel mass, relative to hydro.neighbours",
       .min = 0.0,
       .max = 0.5,
       .min_exclusive = true},
      {.path = "hydro.viscosity_alpha",
       .type = KeyType::real,
       .default_value = "0.8",
       .doc = "artificial viscosity strength",
       .min = 0.0,
       .max = 10.0},
      {.path = "hydro.balsara",
       .type = KeyType::boolean,
       .default_value = "true",
       .doc = "Balsara (1995) switch on the viscosity (Gadget-2); false: full viscosity in "
              "shear flows too"},
      {.path = "hydro.max_bin_difference",
       .type = KeyType::integer,
       .default_value = "1",
       .doc = "time-step limiter: most time bins a gas particle may lie above any neighbour "
              "(1: steps at most twice as long; SWIFT's 2 lets blasts gain more energy; "
              "sleeping neighbours are woken)",
       .min = 0.0,
       .max = 8.0},
      {.path = "hydro.signal_wake_up",
       .type = KeyType::boolean,
       .default_value = "true",
       .doc = "also wake sleeping gas when the signal velocity with its neighbours, as they are "
              "now, asks for a shorter step than its bin (false: bins alone, as SWIFT)"},
      {.path = "hydro.courant",
       .type = KeyType::real,
       .default_value = "0.15",
       .doc = "Courant factor",
       .min = 0.0,
       .max = 1.0,
       .min_exclusive = true},
  };
  return keys;
}

}  // namespace stardag::modules
