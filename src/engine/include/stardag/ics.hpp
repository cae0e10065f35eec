#pragma once
// Built-in initial conditions: `stardag ic PROBLEM` and `ics: {generator: PROBLEM, ...}`.
// Each problem's parameters are the ics.<name> keys of its GeneratorSpec
// (src/core/generator_schema.cpp). Results depend only on the parameters: random numbers come
// from a seeded mt19937_64 with an explicit conversion to double, never from the clock.
#include "stardag/config.hpp"
#include "stardag/snapshot.hpp"

namespace stardag {

// Builds the problem named by ics.generator. Particle IDs run 1..N; all particles of a
// species have equal masses; the header gives the box (the problem's own box for the open
// problems too, which the engine drops when ics.periodic is false) and time 0. Gas carries
// its intended Density and a SmoothingLength guess for hydro.neighbours.
Snapshot generate_ics(const Config& config);

// Fills in the generator parameters whose defaults come from other keys (ics.gamma from
// hydro.gamma, the Plummer ics.gravitational_constant from units.gravitational_constant or
// 1), so that the resolved config shows the values used. Call before generate_ics; without
// it generate_ics uses the same values.
void resolve_generator_defaults(Config& config);

namespace ics {

// The problems one by one (what generate_ics dispatches to), without the IDs.
Snapshot uniform(const Config& config);
Snapshot sod(const Config& config);
Snapshot sedov(const Config& config);
Snapshot evrard(const Config& config);
Snapshot gresho(const Config& config);
Snapshot plummer(const Config& config);

// The Gresho-Chan vortex (Gresho & Chan 1990; Liska & Wendroff 2003): azimuthal velocity
// and pressure at distance r from the axis, for rho = 1. With the classic central pressure 5
// the pressure is 5 + 12.5 r^2, 9 + 12.5 r^2 - 20 r + 4 ln(5 r), 3 + 4 ln 2 in the three
// zones; in general the central pressure replaces 5 (the profile only shifts).
double gresho_velocity(double r);
double gresho_pressure(double r, double central_pressure = 5.0);

// Half-mass radius of an untruncated Plummer sphere, in units of a: 1 / sqrt(2^(2/3) - 1).
inline constexpr double kPlummerHalfMassRadius = 1.3047660265041068;

}  // namespace ics
}  // namespace stardag
