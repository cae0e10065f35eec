#pragma once
// The kinds of task a step's graph is made of, in one table: the graph builder, the profiler,
// the log and the docs all read it. The engine's own kinds and the named points where the
// physics modules attach theirs are listed once, in step order (step_graph.cpp); each module
// declares its kinds, with the point they attach to, the kinds they follow and precede, and
// the data they read and write over which cells, so a test can prove that the graph orders
// every producer before its consumers (and every reader before a later writer) whatever
// modules are on.
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace stardag::tasks {

// A kind of task: its position in the step's order (the index of its row in the table).
enum class TaskKind : int {};

// Data a task touches, as bits.
enum DataItem : std::uint64_t {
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
  kSleeperSignals = 1u << 18,      // largest signal velocity an active neighbour sent a sleeper
  kBirths = 1u << 19,              // a cell's birth records and its gas's spawn counts
};

// What one task of a kind stands for.
enum class Per {
  cell,  // one task per top-level cell of this rank (and per copy, with on_copies)
  hub,   // one node with no work that joins its predecessors to its successors
  step,  // one task per step with work of its own
  peer,  // one per rank this one exchanges halo data with (messages and their imports)
};

// A kind as its owner declares it. `after` and `before` name kinds (the engine's or any
// module's) that tasks of this kind follow and precede. Between two kinds per cell the edge
// joins the tasks of the same cell; between a kind per cell and one per hub or step it joins
// every cell's task; a send per peer follows the tasks of the cells it carries, and the tasks
// of the copies follow their import.
struct KindSpec {
  std::string name{};
  std::string description{};
  std::string point{};  // where a module's kind attaches (task_kinds.cpp); empty: the engine's
  Per per = Per::cell;
  bool on_copies = false;       // per cell: also for cells that copy other ranks' cells
  bool message = false;         // per peer: an MPI message (a send or a receive)
  std::uint64_t reads = 0;      // DataItem bits read from the task's own cell
  std::uint64_t reads_all = 0;  // DataItem bits read from every cell
  std::uint64_t writes = 0;     // DataItem bits, always of the task's own cell
  // DataItem bits the kind raises in any cell by an atomic maximum: order-independent, so
  // tasks of the kind may run at once, but ordered against every other reader and writer.
  std::uint64_t max_writes_all = 0;
  std::vector<std::string> after{}, before{};
  // domain.balance: work charges the particles the task returns at a nominal cost.
  bool costs_particles = false;
};

// The kinds one module declares (the engine's module seam supplies them).
struct ModuleKinds {
  std::string module{};
  std::vector<KindSpec> kinds{};
};

struct TaskKindInfo {
  TaskKind kind{};
  std::string name;
  std::string description;
  std::string point;  // the named point it attaches to; empty for the engine's own
  int phase = 0;      // order within a step: producers come in earlier phases
  Per per = Per::cell;
  bool implicit = false;  // a hub with no work of its own
  bool message = false;   // sends and receives: their events span a message's flight
  bool on_copies = false;
  bool costs_particles = false;
  int module = -1;  // index of the declaring module in the table's list; -1: the engine
  std::uint64_t reads = 0, reads_all = 0, writes = 0, max_writes_all = 0;
};

// The engine's own kinds, as the table numbers them.
struct EngineKinds {
  TaskKind sort{}, drift{}, send_positions{}, receive_positions{}, import_positions{}, kick2{},
      statistics{}, time_step{}, kick1{};
};

class KindTable {
 public:
  // The engine's step with the modules' kinds placed at their points, in the order given
  // (the registration order of the modules, then each module's order). Throws
  // std::logic_error ("internal: ...") for a kind attached to an unknown point, a name given
  // twice, a module listed twice, an unknown kind in `after` or `before`, or an ordering
  // against the step's order.
  explicit KindTable(std::span<const ModuleKinds> modules);

  std::span<const TaskKindInfo> all() const { return kinds_; }
  std::size_t size() const { return kinds_.size(); }
  const TaskKindInfo& info(TaskKind kind) const { return kinds_[static_cast<std::size_t>(kind)]; }
  // The kind of that name; std::logic_error when there is none.
  TaskKind find(std::string_view name) const;
  bool has(std::string_view name) const;
  const EngineKinds& engine() const { return engine_; }
  std::span<const std::string> modules() const { return modules_; }
  // Pairs (before, after): tasks of `after` follow the tasks of `before` (see KindSpec).
  std::span<const std::pair<TaskKind, TaskKind>> orderings() const { return orderings_; }

 private:
  std::vector<TaskKindInfo> kinds_;
  std::vector<std::string> modules_;
  std::vector<std::pair<TaskKind, TaskKind>> orderings_;
  EngineKinds engine_;
};

// The process-wide table: the engine's kinds and those of the modules a run lists (gravity's
// and SPH's in every run, whether it turns them on or not, so those columns of the trace files
// are the same for every run; a module added since lists its kinds only in runs that turn it
// on, see stardag/modules/registry.hpp). Installed by the engine (install_kind_table) before
// any graph is built; a later run in the same process installs its own in its place.
void install_kind_table(const KindTable& table);
const KindTable& kind_table();
inline std::span<const TaskKindInfo> task_kinds() { return kind_table().all(); }
inline const TaskKindInfo& task_kind_info(TaskKind kind) { return kind_table().info(kind); }
inline bool is_message(TaskKind kind) { return task_kind_info(kind).message; }

}  // namespace stardag::tasks
