// The SPH module's task kinds: where they sit in the step, what they read and write.
#include "stardag/modules/kinds.hpp"

namespace stardag::modules {

using namespace stardag::tasks;

ModuleKinds hydro_kinds() {
  // Data the SPH loops read from every cell within reach (declared as every cell).
  constexpr std::uint64_t kNeighbourGas = kPositions | kPredictedVelocities | kCellBoxes;
  const auto message = [](std::string name, std::string description, std::uint64_t reads_all,
                          std::vector<std::string> after) {
    return KindSpec{.name = std::move(name),
                    .description = std::move(description),
                    .point = "",
                    .per = Per::peer,
                    .message = true,
                    .reads_all = reads_all,
                    .after = std::move(after)};
  };
  ModuleKinds m{.module = "hydro", .kinds = {}};
  auto& k = m.kinds;
  // Density reads the drifted neighbours: all drifts and position imports first.
  k.push_back({.name = "drifted",
               .description = "hub: all cells have drifted",
               .per = Per::hub,
               .after = {"drift", "import_positions"}});
  k.push_back({.name = "density",
               .description =
                   "SPH density loop of the cell's active gas at the predicted smoothing lengths",
               .reads = kTimeBins | kDensities,
               .reads_all = kNeighbourGas,
               .writes = kDensities,
               .after = {"drifted"},
               .costs_particles = true});
  k.push_back({.name = "ghost",
               .description = "smoothing-length iteration of the particles density left "
                              "unconverged; the cell's largest smoothing length",
               .reads = kTimeBins | kDensities | kEntropies | kPredictedEntropies | kInternalEnergy,
               .reads_all = kNeighbourGas,
               .writes = kDensities | kCellReach | kEntropies | kPredictedEntropies,
               .after = {"density"},
               .costs_particles = true});
  k.push_back(message("send_densities",
                      "message to a rank: the final densities, smoothing lengths, grad-h factors, "
                      "velocity divergences and curls of the cells it holds copies of",
                      kDensities | kPredictedEntropies, {"ghost"}));
  k.push_back(message("receive_densities",
                      "message from a rank: densities of the copies of its cells", 0, {}));
  // After the positions import, which remakes the copies' chunks whose reach this one sets.
  k.push_back(
      {.name = "import_densities",
       .description = "the received densities into the copies; their largest smoothing lengths",
       .per = Per::peer,
       .writes = kDensities | kPredictedEntropies | kCellReach,
       .after = {"receive_densities", "import_positions"}});
  // Force reads every neighbour's final density; the positions sends pack before the ghosts
  // change what they carry.
  k.push_back({.name = "ghosted",
               .description = "hub: all cells' densities and force inputs are final",
               .per = Per::hub,
               .after = {"ghost", "import_densities", "send_positions"}});
  k.push_back(
      {.name = "force",
       .description =
           "SPH accelerations, entropy rates and signal velocities of the cell's active "
           "gas (the pressures and sound speeds of the neighbour chunks are made once per "
           "step by the first force task that needs them)",
       .reads = kTimeBins,
       .reads_all = kNeighbourGas | kDensities | kPredictedEntropies | kCellReach | kStartBins,
       .writes = kHydroForces,
       .max_writes_all = kSleeperSignals,  // signal wake-ups of sleeping neighbours
       .after = {"ghosted"},
       .before = {"kick2"},  // kick2 uses the SPH accelerations and entropy rates
       .costs_particles = true});
  for (KindSpec& spec : k) spec.point = "after_drifts";

  std::vector<KindSpec> late;
  late.push_back(message("send_bins",
                         "message to a rank: the new time bins of the cells it holds copies of",
                         kTimeBins, {"time_step"}));
  late.push_back(
      message("receive_bins", "message from a rank: time bins of the copies of its cells", 0, {}));
  late.push_back({.name = "import_bins",
                  .description = "the received time bins into the copies",
                  .per = Per::peer,
                  .reads = kCellBoxes,
                  .writes = kTimeBins,
                  .after = {"receive_bins", "import_densities"}});
  // The limiter reads the neighbours' new bins; the density sends pack before they change.
  late.push_back({.name = "time_stepped",
                  .description = "hub: all cells have their new time steps",
                  .per = Per::hub,
                  .after = {"time_step", "import_bins", "send_densities"}});
  late.push_back({.name = "limiter",
                  .description = "time-bin limiter: gas whose bin exceeds its neighbours' smallest "
                                 "by more than hydro.max_bin_difference gets a shorter step "
                                 "(sleeping particles are woken)",
                  .reads = kTimeBins | kHydroForces | kSleeperSignals,
                  .reads_all = kPositions | kDensities | kTimeBins | kCellBoxes | kCellReach,
                  .writes = kWakeUps | kSleeperSignals,
                  .after = {"time_stepped"},
                  .costs_particles = true});
  // kick1 changes bins other limiters read; the bins sends pack before.
  late.push_back({.name = "limited",
                  .description = "hub: all limiters have read the time bins",
                  .per = Per::hub,
                  .after = {"limiter", "send_bins"},
                  .before = {"kick1"}});
  for (KindSpec& spec : late) {
    spec.point = "after_time_steps";
    k.push_back(std::move(spec));
  }
  return m;
}

}  // namespace stardag::modules
