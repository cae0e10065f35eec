#pragma once
// The kinds of task a step's graph is made of, defined once: the graph builder, the profiler,
// the log and the docs all read this table. Each kind declares the data it reads and writes
// and over which cells, so a test can prove that the graph orders every producer before its
// consumers (and every reader before a later writer).
#include <cstdint>
#include <span>
#include <string_view>

namespace stardag::tasks {

enum class TaskKind : int {
  sort,               // rebuild: Peano-Hilbert keys and sort (a graph of its own, run at rebuilds)
  drift,              // positions of a cell to the current time, gas predictions
  send_positions,     // message to a rank: drifted positions and gas predictions of its halo
  receive_positions,  // message from a rank: the same for the copies of its cells held here
  import_positions,   // the received positions into the copies; their gas boxes
  drifted,            // hub: every cell has drifted
  density,            // SPH density loop of the cell's active gas at the predicted h
  ghost,              // smoothing-length iteration of what density left unconverged
  send_densities,     // message to a rank: final densities of its halo
  receive_densities,  // message from a rank: densities of the copies held here
  import_densities,   // the received densities into the copies; their reach
  ghosted,            // hub: every cell's densities are final
  force,              // SPH accelerations and entropy rates of the cell's active gas
  gravity_tree,       // the gravity trees of a cell's particles, with multipoles
  gravity_top,        // the top tree above the cells' trees (joins them: a hub with work)
  gravity,            // tree walk (or direct sum) for the cell's active particles
  kick2,              // closing half kick of the cell's active particles
  statistics,         // the cell's energies, momentum and mass at the synchronised time
  time_step,          // new individual time steps of the cell's active particles
  send_bins,          // message to a rank: new time bins of its halo
  receive_bins,       // message from a rank: time bins of the copies held here
  import_bins,        // the received bins into the copies, for the limiter
  time_stepped,       // hub: every cell has its new time steps
  limiter,            // time-bin limiter: which gas must take shorter steps than its neighbours'
  limited,            // hub: every limiter has read the bins
  kick1,              // opening half kick of the cell's active particles; limiter wake-ups
  count_
};
inline constexpr int kNumTaskKinds = static_cast<int>(TaskKind::count_);

// Data a task touches, as bits.
enum DataItem : std::uint32_t {
  kPositions = 1u << 0,
  kVelocities = 1u << 1,
  kAccelerations = 1u << 2,
  kTimeBins = 1u << 3,
  kCellSums = 1u << 4,   // per-cell statistics sums
  kCellTrees = 1u << 5,  // a cell's gravity trees
  kTopTree = 1u << 6,    // the gravity top tree
  kPotentials = 1u << 7,
  kPredictedVelocities = 1u << 8,  // gas velocities predicted to the current time
  kDensities = 1u << 9,            // rho, h, grad-h factor, div v, curl v (predicted when inactive)
  kCellBoxes = 1u << 10,           // the box around a cell's gas at its drifted positions
  kCellReach = 1u << 11,           // the largest smoothing length of a cell's gas
  kStartBins = 1u << 12,           // the gas's time bins as at the start of the step
  kHydroForces = 1u << 13,         // SPH accelerations, dA/dt, signal velocities
  kEntropies = 1u << 14,           // entropies A
  kWakeUps = 1u << 15,             // the bins the limiter imposes on a cell's gas
  kInternalEnergy = 1u << 16,
  kPredictedEntropies = 1u << 17,  // gas entropies predicted to the current time
};

struct TaskKindInfo {
  TaskKind kind;
  std::string_view name;
  std::string_view description;
  int phase;                // order within a step: producers come in earlier phases
  bool implicit;            // a hub with no work of its own
  std::uint32_t reads;      // DataItem bits read from the task's own cell
  std::uint32_t reads_all;  // DataItem bits read from every cell
  std::uint32_t writes;     // DataItem bits, always of the task's own cell
};

std::span<const TaskKindInfo> task_kinds();
// Sends and receives: their events span a message's flight, not work of a thread.
constexpr bool is_message(TaskKind kind) {
  return kind == TaskKind::send_positions || kind == TaskKind::receive_positions ||
         kind == TaskKind::send_densities || kind == TaskKind::receive_densities ||
         kind == TaskKind::send_bins || kind == TaskKind::receive_bins;
}
const TaskKindInfo& task_kind_info(TaskKind kind);

}  // namespace stardag::tasks
