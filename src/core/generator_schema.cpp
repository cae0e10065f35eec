// The parameters of every built-in initial-condition problem, as KeySpecs. Config validates
// ics.<name> against the chosen generator's list, `stardag ic --help` prints it, and the
// generators (generators.cpp and one file per problem) read the values by these names.
#include "stardag/config.hpp"

namespace stardag {
namespace {

// Shared parameter shapes. Values are YAML text; 5/3 is written with 17 digits so that it
// parses back to the double nearest 5/3.
KeySpec gamma_key() {
  return {.path = "gamma",
          .type = KeyType::real,
          .doc = "adiabatic index used to turn pressure into internal energy",
          .min = 1.0,
          .min_exclusive = true,
          .derived = "hydro.gamma (5/3 by default)"};
}
KeySpec seed_key() {
  return {.path = "seed",
          .type = KeyType::integer,
          .default_value = "1",
          .doc = "seed of the random stream (mt19937_64); equal seeds give bitwise equal ICs",
          .min = 0.0};
}
KeySpec arrangement_key() {
  return {.path = "arrangement",
          .type = KeyType::choice,
          .default_value = "lattice",
          .doc =
              "particle arrangement: a cubic lattice, or a glass relaxed at hydro.neighbours "
              "(random start from ics.seed; uniform without the lattice's planes and axes)",
          .choices = {"lattice", "glass"}};
}
KeySpec positive(std::string_view path, std::string_view default_value, std::string_view doc) {
  return {.path = path,
          .type = KeyType::real,
          .default_value = default_value,
          .doc = doc,
          .min = 0.0,
          .min_exclusive = true};
}

const std::vector<GeneratorSpec>& schema() {
  static const std::vector<GeneratorSpec> generators = {
      {.name = "uniform",
       .doc = "uniform box on a cubic lattice, optionally jittered; the box is ics.box_size "
              "(default 1; three values for a rectangular box that the lattice tiles)",
       .parameters =
           {
               {.path = "n",
                .type = KeyType::integer,
                .default_value = "16",
                .doc = "lattice points along x; y and z get as many as the box holds at the "
                       "same spacing",
                .min = 1.0,
                .max = 4096.0},
               positive("density", "1", "mass density"),
               {.path = "internal_energy",
                .type = KeyType::real,
                .default_value = "1",
                .doc = "specific internal energy of gas particles",
                .min = 0.0},
               {.path = "jitter",
                .type = KeyType::real,
                .default_value = "0",
                .doc = "random displacement within each lattice cell, as a fraction of the "
                       "spacing: 0 = perfect lattice, 1 = anywhere in its cell",
                .min = 0.0,
                .max = 1.0},
               seed_key(),
               arrangement_key(),
               {.path = "species",
                .type = KeyType::choice,
                .default_value = "gas",
                .doc = "particle species",
                .choices = {"gas", "dark_matter"}},
           }},
      {.name = "sod",
       .doc = "Sod (1978) shock tube in 3D: periodic box [0, length) x width x width, a dense "
              "lattice or glass for x < length / 2 and one of twice the spacing (density / 8, "
              "equal masses) beyond, so there are interfaces at x = length / 2 and at the periodic "
              "boundary x = 0 = length",
       .parameters =
           {
               {.path = "n",
                .type = KeyType::integer,
                .default_value = "64",
                .doc = "particles per unit length in the dense half (n * length / 4 must be "
                       "whole)",
                .min = 2.0,
                .max = 4096.0},
               {.path = "length",
                .type = KeyType::real,
                .default_value = "2",
                .doc = "tube length; 2 keeps the waves of the two interfaces apart until "
                       "t = 0.2 within 0.5 of the central one (the SWIFT set-up)",
                .min = 0.0,
                .min_exclusive = true},
               {.path = "transverse_layers",
                .type = KeyType::integer,
                .default_value = "8",
                .doc = "lattice layers of the sparse half across y and z (the dense half has "
                       "twice as many); width = 2 * transverse_layers / n. Keep the width "
                       "above two kernel radii of the sparse side (about 10 / n)",
                .min = 1.0,
                .max = 4096.0},
               positive("density_left", "1", "density of the dense half (the other is 1/8 of it)"),
               positive("pressure_left", "1", "pressure of the dense half"),
               positive("pressure_right", "0.1", "pressure of the sparse half"),
               gamma_key(),
               arrangement_key(),
               seed_key(),
           }},
      {.name = "sedov",
       .doc = "Sedov-Taylor blast: lattice at positions i/n of the periodic unit box, the "
              "energy given to the particles of the central lattice point and its nearest "
              "shells (Sedov 1959)",
       .parameters =
           {
               {.path = "n",
                .type = KeyType::integer,
                .default_value = "32",
                .doc = "particles per side (on the lattice even, so that the centre 0.5 is a "
                       "lattice point)",
                .min = 4.0,
                .max = 4096.0},
               positive("density", "1", "background density"),
               positive("energy", "1", "blast energy E, shared equally by the injection particles"),
               {.path = "injection_particles",
                .type = KeyType::integer,
                .default_value = "33",
                .doc = "particles that receive E: on the lattice whole shells around the centre "
                       "(1, 7, 19, 27, 33 = distances 0, 1, sqrt 2, sqrt 3, 2 spacings; 57, 81, "
                       "...), on a glass the particles nearest the centre",
                .min = 1.0},
               {.path = "pressure",
                .type = KeyType::real,
                .default_value = "1e-6",
                .doc = "background pressure (cold but not zero)",
                .min = 0.0},
               gamma_key(),
               arrangement_key(),
               seed_key(),
           }},
      {.name = "evrard",
       .doc = "Evrard (1988) collapse of a cold gas sphere, rho = M / (2 pi R^2 r), from a "
              "lattice of n per side inside the sphere stretched radially (r -> r^(3/2)); "
              "open boundaries, centred in a box of ics.box_size (default 4)",
       .parameters =
           {
               {.path = "n",
                .type = KeyType::integer,
                .default_value = "24",
                .doc = "lattice points across the diameter (even); about n^3 pi / 6 particles",
                .min = 2.0,
                .max = 4096.0},
               positive("mass", "1", "total mass M"),
               positive("radius", "1", "radius R"),
               {.path = "internal_energy",
                .type = KeyType::real,
                .default_value = "0.05",
                .doc = "specific internal energy; 0.05 G M / R in Evrard's set-up",
                .min = 0.0},
           }},
      {.name = "gresho",
       .doc = "Gresho & Chan (1990) vortex: a triangular v_phi(r) in pressure balance, rho = 1, "
              "in the thin periodic slab [0,1) x [0,1) x [0, layers / n), centred on x = y = 0.5",
       .parameters =
           {
               {.path = "n",
                .type = KeyType::integer,
                .default_value = "32",
                .doc = "lattice points per side in x and y",
                .min = 2.0,
                .max = 4096.0},
               {.path = "layers",
                .type = KeyType::integer,
                .default_value = "8",
                .doc = "lattice layers in z; keep the thickness above two kernel radii "
                       "(5 layers for 48 neighbours)",
                .min = 1.0,
                .max = 4096.0},
               positive("central_pressure", "5", "pressure on the axis (5 in the classic set-up)"),
               gamma_key(),
           }},
      {.name = "plummer",
       .doc = "Plummer (1911) sphere of collisionless particles in equilibrium, sampled as in "
              "Aarseth, Henon & Wielen (1974), centred on its centre of mass at rest in an "
              "open box that encloses it",
       .parameters =
           {
               {.path = "particles",
                .type = KeyType::integer,
                .default_value = "10000",
                .doc = "number of particles",
                .min = 2.0,
                .max = 1e9},
               positive("mass", "1", "total mass M"),
               positive("scale_radius", "1", "Plummer radius a"),
               {.path = "cutoff",
                .type = KeyType::real,
                .default_value = "20",
                .doc = "outer radius of the sampled sphere, in units of a (99.6% of the mass "
                       "lies within 20 a)",
                .min = 0.0,
                .min_exclusive = true},
               {.path = "gravitational_constant",
                .type = KeyType::real,
                .doc = "G that the velocities are in equilibrium with",
                .min = 0.0,
                .min_exclusive = true,
                .derived = "units.gravitational_constant when set, else 1"},
               seed_key(),
           }},
  };
  return generators;
}

}  // namespace

std::span<const GeneratorSpec> generator_schema() { return schema(); }

}  // namespace stardag
