#pragma once
// The run: initial conditions in, the step loop, outputs out.
#include <string>
#include <vector>

#include "stardag/config.hpp"
#include "stardag/io/ic_reader.hpp"
#include "stardag/snapshot.hpp"

namespace stardag {

struct RunOptions {
  std::string config_path;
  std::vector<std::string> overrides;  // --set SECTION.KEY=VALUE
  int threads = 0;                     // 0: every core available to the process
  bool restart = false;
  bool overwrite = false;  // --overwrite: output.overwrite = true
};

// Runs a simulation; throws stardag::Error for any bad input.
void run(const RunOptions& options);

// Loads (ics.file) or generates (ics.generator) the initial conditions of a config, checks
// them, and resolves the keys whose defaults come from them (box size, begin time, ...).
// Collective: each rank gets its `share` of the particles.
Snapshot load_initial_conditions(Config& config, io::Share share = {});

}  // namespace stardag
