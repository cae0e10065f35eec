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
    {TaskKind::drifted, "drifted", "hub: all cells have drifted", 2, true, 0, 0, 0},
    {TaskKind::density, "density",
     "SPH density loop of the cell's active gas at the predicted smoothing lengths", 3, false,
     kTimeBins | kDensities, kNeighbourGas, kDensities},
    {TaskKind::ghost, "ghost",
     "smoothing-length iteration of the particles density left unconverged; the cell's "
     "largest smoothing length",
     4, false, kTimeBins | kDensities | kEntropies | kPredictedEntropies | kInternalEnergy,
     kNeighbourGas, kDensities | kCellReach | kEntropies | kPredictedEntropies},
    {TaskKind::ghosted, "ghosted", "hub: all cells' densities and force inputs are final", 5, true,
     0, 0, 0},
    {TaskKind::force, "force",
     "SPH accelerations, entropy rates and signal velocities of the cell's active gas (the "
     "pressures and sound speeds of the neighbour chunks are made once per step by the first "
     "force task that needs them)",
     6, false, kTimeBins,
     kNeighbourGas | kDensities | kPredictedEntropies | kCellReach | kStartBins, kHydroForces},
    {TaskKind::gravity_tree, "gravity_tree",
     "gravity trees of the cell's particles (one per species) with their multipoles", 7, false,
     kPositions, 0, kCellTrees},
    {TaskKind::gravity_top, "gravity_top", "the top tree above all cells' gravity trees", 8, false,
     0, kCellTrees, kTopTree},
    {TaskKind::gravity, "gravity",
     "accelerations and potentials of the cell's active particles: tree walk or direct sum", 9,
     false, kAccelerations | kTimeBins, kPositions | kCellTrees | kTopTree,
     kAccelerations | kPotentials},
    {TaskKind::kick2, "kick2", "closing half kick of the cell's active particles", 10, false,
     kAccelerations | kHydroForces | kTimeBins, 0, kVelocities | kEntropies},
    {TaskKind::statistics, "statistics",
     "energies, momentum and mass of the cell at the synchronised time; the gas's internal "
     "energies",
     11, false,
     kPositions | kVelocities | kAccelerations | kTimeBins | kPotentials | kHydroForces |
         kEntropies | kDensities,
     0, kCellSums | kInternalEnergy},
    {TaskKind::time_step, "time_step",
     "new time steps of the cell's active particles (gravity, Courant, largest step)", 12, false,
     kAccelerations | kVelocities | kTimeBins | kHydroForces | kDensities, 0, kTimeBins},
    {TaskKind::time_stepped, "time_stepped", "hub: all cells have their new time steps", 13, true,
     0, 0, 0},
    {TaskKind::limiter, "limiter",
     "time-bin limiter: gas whose bin exceeds its neighbours' smallest by more than 2 gets a "
     "shorter step (sleeping particles are woken)",
     14, false, kTimeBins | kHydroForces,
     kPositions | kDensities | kTimeBins | kCellBoxes | kCellReach, kWakeUps},
    {TaskKind::limited, "limited", "hub: all limiters have read the time bins", 15, true, 0, 0, 0},
    {TaskKind::kick1, "kick1",
     "opening half kick of the cell's active particles; the limiter's wake-ups", 16, false,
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
