#pragma once
// Global sums a user checks conservation with: energies, momentum, mass.
#include <array>

namespace stardag {

struct Totals {
  double e_kin = 0.0;
  double e_therm = 0.0;
  double e_pot = 0.0;
  std::array<double, 3> momentum{0.0, 0.0, 0.0};
  double mass = 0.0;
  double gravity_power = 0.0;  // sum of m a_grav . v: the potential energy falls at this rate
  double particles = 0.0;
  // The modules' statistics columns (Module::statistics_columns), summed like the others.
  static constexpr int kMaxModuleColumns = 8;
  std::array<double, kMaxModuleColumns> module{};
};

}  // namespace stardag
