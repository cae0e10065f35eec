// The schema of the engine's configuration keys: type, default, range and documentation; each
// physics module declares its own section (src/modules/*/*_keys.cpp), installed between the
// physical set-up and the engine's own keys. These tables are the single source for
// validation, for the resolved config written with the outputs, and for
// docs/configuration.md (a test checks that every key is documented there).
#include <array>
#include <atomic>
#include <stdexcept>

#include "stardag/config.hpp"

namespace stardag {
namespace {

// The engine's keys before the modules' sections (the physical set-up)...
const std::vector<KeySpec>& keys_before_modules() {
  static const std::vector<KeySpec> keys = {
      // units
      {.path = "units.length_cm",
       .type = KeyType::real,
       .default_value = "3.085678e21",
       .doc = "internal length unit in cm (default 1 kpc/h)",
       .min = 0.0,
       .min_exclusive = true},
      {.path = "units.mass_g",
       .type = KeyType::real,
       .default_value = "1.989e43",
       .doc = "internal mass unit in g (default 1e10 Msun/h)",
       .min = 0.0,
       .min_exclusive = true},
      {.path = "units.velocity_cm_s",
       .type = KeyType::real,
       .default_value = "1e5",
       .doc = "internal velocity unit in cm/s (default 1 km/s)",
       .min = 0.0,
       .min_exclusive = true},
      {.path = "units.gravitational_constant",
       .type = KeyType::real,
       .doc = "G in internal units; dimensionless test problems set 1",
       .min = 0.0,
       .min_exclusive = true,
       .derived = "G = 6.672e-8 cgs converted to the units above"},
      // initial conditions
      {.path = "ics.file",
       .type = KeyType::string,
       .doc = "initial conditions file (HDF5 or Gadget binary); name.0.hdf5 for split files",
       .derived = "required unless ics.generator is given"},
      {.path = "ics.format",
       .type = KeyType::choice,
       .default_value = "auto",
       .doc = "format of ics.file; auto detects it from the file's first bytes",
       .choices = {"auto", "hdf5", "gadget1", "gadget2"}},
      {.path = "ics.periodic",
       .type = KeyType::boolean,
       .default_value = "true",
       .doc = "periodic box"},
      {.path = "ics.symmetry_breaking",
       .type = KeyType::real,
       .default_value = "2e-3",
       .doc = "with SPH: each gas particle is displaced at load by up to this fraction of the "
              "mean gas spacing along each axis, drawn from its ID (an exact lattice is an "
              "unstable equilibrium of SPH that exact arithmetic never leaves); 0 = off",
       .min = 0.0,
       .max = 0.1},
      {.path = "ics.box_size",
       .type = KeyType::real_list,
       .doc = "box side (one value for a cube, three for a rectangular box)",
       .derived = "from the IC header"},
      {.path = "ics.generator",
       .type = KeyType::choice,
       .doc = "built-in problem to set up instead of reading ics.file; its parameters are "
              "further ics.* keys (see `stardag ic --help`)",
       .choices = {"uniform", "sod", "sedov", "evrard", "gresho", "plummer"}},
      // time
      {.path = "time.begin",
       .type = KeyType::real,
       .doc = "start time",
       .min = 0.0,
       .derived = "Time from the IC header"},
      {.path = "time.end",
       .type = KeyType::real,
       .doc = "end time (after time.begin)",
       .min = 0.0,
       .required = true},
      {.path = "time.max_step",
       .type = KeyType::real,
       .doc = "largest allowed time step",
       .min = 0.0,
       .min_exclusive = true,
       .derived = "(end - begin) / 100"},
  };
  return keys;
}

// ... and after them (the engine's own: task graph, domains, output).
const std::vector<KeySpec>& keys_after_modules() {
  static const std::vector<KeySpec> keys = {
      // task graph
      {.path = "tasks.cell_max_particles",
       .type = KeyType::integer,
       .default_value = "400",
       .doc = "largest number of particles in a top-level cell (the unit of work of a task)",
       .min = 1.0,
       .max = 1.0e8},
      {.path = "tasks.rebuild_interval",
       .type = KeyType::integer,
       .default_value = "100",
       .doc = "most steps between rebuilds of keys, cells and graph (also rebuilt when "
              "particles have moved half a cell)",
       .min = 1.0,
       .max = 1.0e9},
      // domain decomposition
      {.path = "domain.method",
       .type = KeyType::choice,
       .default_value = "peano_hilbert",
       .doc = "how the work is shared between ranks: peano_hilbert (contiguous key segments, "
              "Gadget-2) or metis (a METIS partition of the graph of the level cubes, SWIFT)",
       .choices = {"peano_hilbert", "metis"}},
      {.path = "domain.balance",
       .type = KeyType::choice,
       .default_value = "seconds",
       .doc = "what the domains balance: seconds (each cell's measured task time, as SWIFT) or "
              "work (its neighbour pairs, gravity interactions and particle updates at fixed "
              "nominal costs, as Gadget-2 counts work: a repeated run on the same ranks then "
              "gives bitwise the same snapshots)",
       .choices = {"seconds", "work"}},
      {.path = "domain.imbalance_threshold",
       .type = KeyType::real,
       .default_value = "1.1",
       .doc = "rebalance at a rebuild when the measured largest rank cost over the mean "
              "exceeds this",
       .min = 1.0,
       .min_exclusive = true},
      {.path = "domain.level",
       .type = KeyType::integer,
       .default_value = "0",
       .doc = "octree level of the cubes that ownership is decided by (8^level of them); 0: "
              "the smallest level with at least 64 cubes per rank, at most 7",
       .min = 0.0,
       .max = 8.0},
      {.path = "domain.memory_cap",
       .type = KeyType::real,
       .default_value = "3.0",
       .doc = "no rank holds more than this times the mean particle count per rank (Gadget-2 "
              "PartAllocFactor), where the cubes allow it",
       .min = 1.0},
      // output
      {.path = "output.directory",
       .type = KeyType::string,
       .default_value = "output",
       .doc = "where all output goes"},
      {.path = "output.times",
       .type = KeyType::real_list,
       .doc = "snapshot times (a snapshot is also written at the start)",
       .derived = "none, or from output.first and output.interval"},
      {.path = "output.first",
       .type = KeyType::real,
       .doc = "time of the first snapshot",
       .derived = "time.begin when output.interval is given"},
      {.path = "output.interval",
       .type = KeyType::real,
       .doc = "time between snapshots from output.first",
       .min = 0.0,
       .min_exclusive = true,
       .derived = "none"},
      {.path = "output.accelerations",
       .type = KeyType::boolean,
       .default_value = "false",
       .doc = "also write Acceleration, Potential and TimeStep"},
      {.path = "output.task_trace",
       .type = KeyType::bool_or_integer,
       .default_value = "false",
       .doc = "task traces: false, true (every step) or N (every N-th step)"},
      {.path = "output.statistics",
       .type = KeyType::boolean,
       .default_value = "true",
       .doc = "write statistics.csv, one row per step"},
      {.path = "output.overwrite",
       .type = KeyType::boolean,
       .default_value = "false",
       .doc = "replace the files of an earlier run in output.directory (else they are an "
              "error); --overwrite sets it"},
  };
  return keys;
}

std::atomic<const std::vector<KeySpec>*> installed{nullptr};

}  // namespace

void install_module_keys(std::span<const std::span<const KeySpec>> sections) {
  static const std::vector<KeySpec> all = [&] {
    std::vector<KeySpec> keys = keys_before_modules();
    for (const auto& section : sections) keys.insert(keys.end(), section.begin(), section.end());
    const auto& after = keys_after_modules();
    keys.insert(keys.end(), after.begin(), after.end());
    return keys;
  }();
  installed.store(&all);
}

std::span<const KeySpec> config_schema() {
  const std::vector<KeySpec>* keys = installed.load();
  if (!keys)
    throw std::logic_error(
        "internal: the modules' configuration keys are not installed (stardag::install_modules)");
  return *keys;
}

}  // namespace stardag
