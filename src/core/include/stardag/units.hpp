#pragma once
// Physical constants (Gadget-2 allvars.h values, PHYSICS.md section 0) and the internal unit
// system. Everything that converts between cgs and internal units goes through here.

namespace stardag {

namespace cgs {
inline constexpr double gravitational_constant = 6.672e-8;
inline constexpr double boltzmann = 1.38066e-16;
inline constexpr double proton_mass = 1.6726e-24;
inline constexpr double electron_mass = 9.10953e-28;
inline constexpr double thomson_cross_section = 6.65245e-25;
inline constexpr double radiation_constant = 7.565e-15;
inline constexpr double speed_of_light = 2.9979e10;
inline constexpr double solar_mass = 1.989e33;
inline constexpr double hubble_100 = 3.2407789e-18;  // H0 for h = 1, in s^-1
inline constexpr double year = 3.155e7;
inline constexpr double kiloparsec = 3.085678e21;
}  // namespace cgs

struct Units {
  double length_cm = cgs::kiloparsec;
  double mass_g = 1.0e10 * cgs::solar_mass;
  double velocity_cm_s = 1.0e5;
  // G in internal units; derived from the cgs value unless the config overrides it.
  double gravitational_constant = 0.0;

  double time_s() const { return length_cm / velocity_cm_s; }
  double density_g_cm3() const { return mass_g / (length_cm * length_cm * length_cm); }
  double energy_erg() const { return mass_g * velocity_cm_s * velocity_cm_s; }
  double specific_energy_erg_g() const { return velocity_cm_s * velocity_cm_s; }
  double gravitational_constant_from_cgs() const {
    return cgs::gravitational_constant * mass_g * time_s() * time_s() /
           (length_cm * length_cm * length_cm);
  }
};

}  // namespace stardag
