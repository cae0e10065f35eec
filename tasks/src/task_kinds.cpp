#include "stardag/tasks/task_kinds.hpp"

namespace stardag::tasks {
namespace {

// Data the SPH loops read from every cell within reach (declared as every cell).
constexpr std::uint32_t kNeighbourGas = kPositions | kPredictedVelocities | kCellBoxes;

constexpr TaskKindInfo kTaskKinds[] = {
    {TaskKind::sort, "sort", "Peano-Hilbert keys, sort of the particles and the cell tree", 0,
     false, 0, kPositions, kPositions | kVelocities},
    {TaskKind::drift, "drift",
     "drift the cell's particles to the current time; predict the gas's velocities, "
     "entropies, densities and smoothing lengths",
     1, false, kVelocities | kAccelerations | kTimeBins | kEntropies | kHydroForces | kDensities, 0,
     kPositions | kPredictedVelocities | kPredictedEntropies | kDensities | kCellBoxes |
         kStartBins},
    {TaskKind::send_positions, "send_positions",
     "message to a rank: the drifted positions, predicted velocities and time bins of the cells "
     "it holds copies of",
     2, false, 0, kPositions | kPredictedVelocities | kTimeBins, 0},
    {TaskKind::receive_positions, "receive_positions",
     "message from a rank: positions and predicted velocities of the copies of its cells", 3, false,
     0, 0, 0},
    {TaskKind::import_positions, "import_positions",
     "the received positions, predicted velocities and bins into the copies; their gas boxes "
     "and start bins (their reach starts anew)",
     4, false, 0, 0,
     kPositions | kPredictedVelocities | kTimeBins | kStartBins | kCellBoxes | kCellReach},
    {TaskKind::drifted, "drifted", "hub: all cells have drifted", 5, true, 0, 0, 0},
    {TaskKind::density, "density",
     "SPH density loop of the cell's active gas at the predicted smoothing lengths", 6, false,
     kTimeBins | kDensities, kNeighbourGas, kDensities},
    {TaskKind::ghost, "ghost",
     "smoothing-length iteration of the particles density left unconverged; the cell's "
     "largest smoothing length",
     7, false, kTimeBins | kDensities | kEntropies | kPredictedEntropies | kInternalEnergy,
     kNeighbourGas, kDensities | kCellReach | kEntropies | kPredictedEntropies},
    {TaskKind::send_densities, "send_densities",
     "message to a rank: the final densities, smoothing lengths, grad-h factors, velocity "
     "divergences and curls of the cells it holds copies of",
     8, false, 0, kDensities | kPredictedEntropies, 0},
    {TaskKind::receive_densities, "receive_densities",
     "message from a rank: densities of the copies of its cells", 9, false, 0, 0, 0},
    {TaskKind::import_densities, "import_densities",
     "the received densities into the copies; their largest smoothing lengths", 10, false, 0, 0,
     kDensities | kPredictedEntropies | kCellReach},
    {TaskKind::ghosted, "ghosted", "hub: all cells' densities and force inputs are final", 11, true,
     0, 0, 0},
    {TaskKind::force, "force",
     "SPH accelerations, entropy rates and signal velocities of the cell's active gas (the "
     "pressures and sound speeds of the neighbour chunks are made once per step by the first "
     "force task that needs them)",
     12, false, kTimeBins,
     kNeighbourGas | kDensities | kPredictedEntropies | kCellReach | kStartBins, kHydroForces},
    {TaskKind::gravity_tree, "gravity_tree",
     "gravity trees of the cell's particles (one per species) with their multipoles", 13, false,
     kPositions, 0, kCellTrees},
    {TaskKind::gravity_top, "gravity_top", "the top tree above all cells' gravity trees", 14, false,
     0, kCellTrees, kTopTree},
    {TaskKind::gravity, "gravity",
     "accelerations and potentials of the cell's active particles: tree walk or direct sum", 15,
     false, kAccelerations | kTimeBins, kPositions | kCellTrees | kTopTree,
     kAccelerations | kPotentials},
    {TaskKind::kick2, "kick2", "closing half kick of the cell's active particles", 16, false,
     kAccelerations | kHydroForces | kTimeBins, 0, kVelocities | kEntropies},
    {TaskKind::statistics, "statistics",
     "energies, momentum and mass of the cell at the synchronised time; the gas's internal "
     "energies",
     17, false,
     kPositions | kVelocities | kAccelerations | kTimeBins | kPotentials | kHydroForces |
         kEntropies | kDensities,
     0, kCellSums | kInternalEnergy},
    {TaskKind::time_step, "time_step",
     "new time steps of the cell's active particles (gravity, Courant, largest step)", 18, false,
     kAccelerations | kVelocities | kTimeBins | kHydroForces | kDensities, 0, kTimeBins},
    {TaskKind::send_bins, "send_bins",
     "message to a rank: the new time bins of the cells it holds copies of", 19, false, 0,
     kTimeBins, 0},
    {TaskKind::receive_bins, "receive_bins",
     "message from a rank: time bins of the copies of its cells", 20, false, 0, 0, 0},
    {TaskKind::import_bins, "import_bins", "the received time bins into the copies", 21, false,
     kCellBoxes, 0, kTimeBins},
    {TaskKind::time_stepped, "time_stepped", "hub: all cells have their new time steps", 22, true,
     0, 0, 0},
    {TaskKind::limiter, "limiter",
     "time-bin limiter: gas whose bin exceeds its neighbours' smallest by more than "
     "hydro.max_bin_difference "
     "gets a shorter step (sleeping particles are woken)",
     23, false, kTimeBins | kHydroForces,
     kPositions | kDensities | kTimeBins | kCellBoxes | kCellReach, kWakeUps},
    {TaskKind::limited, "limited", "hub: all limiters have read the time bins", 24, true, 0, 0, 0},
    {TaskKind::kick1, "kick1",
     "opening half kick of the cell's active particles; the limiter's wake-ups", 25, false,
     kAccelerations | kHydroForces | kTimeBins | kWakeUps, 0, kVelocities | kEntropies | kTimeBins},
};
static_assert(std::size(kTaskKinds) == static_cast<std::size_t>(TaskKind::count_));

constexpr bool in_order() {
  for (int i = 0; i < kNumTaskKinds; ++i)
    if (static_cast<int>(kTaskKinds[i].kind) != i) return false;
  return true;
}
static_assert(in_order(), "kTaskKinds must follow the order of enum TaskKind");

}  // namespace

std::span<const TaskKindInfo> task_kinds() { return kTaskKinds; }
const TaskKindInfo& task_kind_info(TaskKind kind) { return kTaskKinds[static_cast<int>(kind)]; }

}  // namespace stardag::tasks
