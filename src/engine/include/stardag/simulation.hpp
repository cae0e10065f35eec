#pragma once
// The state of a run and its step: particles sorted into cells, the integer timeline, and the
// task graph that advances them. One step = one run of the graph at the next tick where some
// particle's step ends (or an output time falls).
#include <array>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "stardag/cells.hpp"
#include "stardag/config.hpp"
#include "stardag/diagnostics.hpp"
#include "stardag/domain.hpp"
#include "stardag/gravity_solver.hpp"
#include "stardag/halo.hpp"
#include "stardag/hydro_solver.hpp"
#include "stardag/integrator.hpp"
#include "stardag/module.hpp"
#include "stardag/snapshot.hpp"
#include "stardag/tasks/messages.hpp"
#include "stardag/tasks/task_graph.hpp"
#include "stardag/timeline.hpp"

namespace stardag {

struct StepReport {
  long long step = 0;
  double time = 0.0;
  double dt = 0.0;       // time since the previous step
  long long active = 0;  // particles whose step ended here (all ranks)
  Totals totals;         // all ranks
  double wall_seconds = 0.0;
};

class Simulation;

// This rank's particles as a snapshot at the run's current time, read from the run a column
// at a time (see SnapshotColumns): positions drifted, velocities of particles between kicks
// predicted to now (as Gadget-2 writes them), acceleration the total of gravity and SPH.
// Valid until the run steps on. With `kept`, the columns it holds replace the run's own.
class LiveSnapshot final : public SnapshotColumns {
 public:
  LiveSnapshot(const Simulation& simulation, const Snapshot* kept);
  void set_time(double t) { header_.time = t; }
  const Header& header() const override { return header_; }
  std::size_t count(Species s) const override { return own_[static_cast<int>(s)].size(); }
  bool has(Species s, Field f) const override;
  std::span<const double> real(Species s, Field f, std::vector<double>& scratch) const override;
  std::span<const std::uint64_t> ids(Species s, std::vector<std::uint64_t>& scratch) const override;

 private:
  const Simulation& simulation_;
  const Snapshot* kept_;
  Header header_;
  std::array<std::vector<std::size_t>, kNumSpecies> own_;
};

class Simulation {
  friend class LiveSnapshot;

 public:
  // `threads`: the worker threads the graph may use (recorded in task traces).
  Simulation(const Config& config, Snapshot initial, int threads);
  ~Simulation();

  // Takes the step to `tick` (at most the next tick where a step ends); see next_tick().
  // With `trace`, the step's tasks are recorded: see last_trace().
  StepReport step_to(Tick tick, bool trace = false);
  // The task events of the last traced step, and the graph they ran in.
  const tasks::StepTrace& last_trace() const { return last_trace_; }
  // The next tick at which some particle's step ends, over all ranks (collective).
  Tick next_tick() const;
  Tick now() const { return now_; }
  bool finished() const { return now_ >= kTimelineTicks; }
  const Timeline& timeline() const { return timeline_; }

  // The particles as at the current time (see LiveSnapshot).
  LiveSnapshot snapshot_now() const { return LiveSnapshot(*this, nullptr); }
  // The start snapshot shows the initial conditions as given, with what the first step's force
  // computation finds (densities, smoothing lengths, accelerations, potentials, steps). Before
  // that step, start_columns() copies the columns the step may change (velocities, energies...:
  // all but those and the positions and IDs; the cooling and star-formation ones only
  // `with_physics_fields`, as the snapshots hold them); after it, first_snapshot(kept) is the
  // snapshot.
  Snapshot start_columns(bool with_physics_fields) const;
  LiveSnapshot first_snapshot(const Snapshot& kept) const { return LiveSnapshot(*this, &kept); }
  const Snapshot& state() const { return state_; }
  const tasks::TaskGraph& graph() const { return *graph_; }
  const CellTree& cells() const { return cells_; }
  const HydroSolver* hydro() const { return hydro_; }
  // SPH neighbour work summed over all steps so far (this rank).
  const HydroCellWork& hydro_work() const { return hydro_work_; }
  // Core seconds spent in the SPH tasks, by kind (density, ghost, force, limiter; this rank).
  // Core seconds spent in each kind's tasks of cells, so far (this rank; by kind).
  const std::vector<double>& kind_seconds() const { return kind_seconds_; }
  const tasks::KindTable& kinds() const { return kinds_; }
  // Whether the kinds table's module m (KindTable::modules()) is on in this run.
  bool module_on(std::size_t m) const { return module_of_table_[m] != nullptr; }
  // Particle updates (active particles summed over steps, all ranks).
  long long updates() const { return updates_; }
  long long steps() const { return steps_; }
  // The modules' statistics.csv columns, in order (StepReport::totals.module holds them).
  const std::vector<std::string>& statistics_columns() const { return statistics_columns_; }
  // Distributed runs: the largest rank's measured cost over the mean at the last rebuild (1 on
  // one rank), how many rebuilds chose new domains, and the copies of other ranks' particles
  // held here.
  double imbalance() const { return imbalance_; }
  int rebalances() const { return rebalances_; }
  std::size_t copies() const { return copies_; }
  long long rebuilds() const { return rebuilds_; }
  double rebuild_seconds() const { return rebuild_seconds_; }  // this rank's

 private:
  // This rank's particles of a species (not the copies of others'), in store order.
  std::vector<std::size_t> own_particles(Species s) const;
  // The halo exchange with one other rank (see halo.hpp): the cells whose data go there and
  // the cells here that copy its cells, with a message buffer per phase (positions,
  // densities, bins).
  struct Peer {
    int rank = 0;
    std::vector<int> send_cells, receive_cells;
    std::array<std::vector<std::size_t>, kNumSpecies> send_particles;  // per species, in order
    // Gravity: the pseudo-particles of the cells it gets summarised, made afresh each step,
    // and the order of its dark-matter copies (index >= 0 or pseudo-particle -1 - p).
    std::vector<PseudoParticle> pseudo;
    std::vector<std::int64_t> dark_matter_order;
    std::vector<std::vector<double>> outbox, inbox;  // per exchange (halo_phases_)
  };

  // `rekey`: the particles' order keys are made afresh from their positions (see
  // stable_keys_); otherwise the rebuild sorts them by the keys they have.
  void rebuild(bool rekey);
  // 0: no rebuild is due; 1: one that keeps the order keys; 2: one that makes them afresh
  // (the same on every rank).
  int rebuild_due() const;
  // The step's birth records, in cell order then record order (births.cpp); returns how many.
  std::size_t apply_births();
  // Hydro-only runs on several ranks (see stable_keys_): the cells a one-rank run would have
  // (made at each re-keying), which rank owns which particles of them, and how far each
  // cell's particles may have moved since, as the one-rank run bounds its own cells' motion.
  void make_order_leaves(const std::array<std::vector<std::uint64_t>, kNumSpecies>& keys);
  void assign_order_leaves();
  void note_order_leaf_motion();
  // Gives the gas particles without a smoothing length (none in the IC file, or not positive)
  // a first guess from their cell's mean density; true on every rank if any rank had such
  // particles (the halo must then be planned again with the guesses).
  bool guess_missing_smoothing_lengths(double neighbours);
  // The same from the cells one rank would have (see stable_keys_), whatever the domains.
  bool guess_in_order_leaves(const std::function<double(double mass, double rho)>& guess);
  // Rebuild steps of a distributed run: drop the copies, choose the domains (anew when the
  // measured imbalance demands it) and move particles to their owners; import the halo.
  void keep_own_particles(std::array<std::vector<double>, kNumSpecies>& costs);
  void decompose(const std::array<std::vector<double>, kNumSpecies>& costs);
  HaloPlan import_copies(std::array<std::vector<std::uint64_t>, kNumSpecies>& keys);
  void make_peers(const HaloPlan& plan);
  std::uint64_t cube_width() const {  // keys per ownership cube
    return std::uint64_t{1} << (3 * (kKeyBitsPerDimension - domains_.level));
  }
  tasks::TaskGraph::Body make_body(tasks::TaskKind kind, int cell);
  tasks::TaskGraph::Start make_message(tasks::TaskKind kind, int peer);
  template <typename Fn>
  tasks::TaskGraph::Body timed(tasks::TaskKind kind, int cell, Fn&& body);
  // Message payloads: what exchange `phase` carries of one particle, packed or unpacked.
  std::vector<HaloColumn> halo_columns(int phase, Species s);
  std::size_t payload_size(int phase, const std::array<std::size_t, kNumSpecies>& counts);
  int halo_phase(std::string_view name) const;
  static constexpr std::size_t kPlanCell = 128;  // particles per cell of the halo plan
  void pack(Peer& peer, int phase);
  std::uint64_t unpack(Peer& peer, int phase);
  Peer& peer_of(int rank);

  // Work of one cell, run by its tasks.
  std::uint64_t drift_cell(int cell);
  std::uint64_t kick2_cell(int cell);
  std::uint64_t statistics_cell(int cell);
  std::uint64_t time_step_cell(int cell);
  std::uint64_t kick1_cell(int cell);

  double max_step_of(const ParticleStore& store, std::size_t i) const;
  // The potential energy a statistics row reports (exact sum or its continuation).
  double potential_energy_row(const StepReport& report);
  // The cell's work this step at nominal unit costs (domain.balance: work).
  double nominal_work(std::size_t cell);

  const tasks::KindTable& kinds_;  // the step's kinds (every module's)
  Snapshot state_;
  Timeline timeline_;
  Integrator integrator_;  // the leapfrog's clock and arithmetic (at now_)
  double max_step_;
  std::size_t cell_max_particles_;
  long long rebuild_interval_;
  std::array<double, 3> periodic_box_{};  // zero for open boundaries
  int rank_ = 0, ranks_ = 1;
  MPI_Comm comm_ = MPI_COMM_NULL;  // a duplicate of the world's, for the halo messages
  std::string domain_method_;
  bool balance_work_;  // domain.balance: work counts instead of measured seconds
  double imbalance_threshold_;
  int domain_level_;
  double memory_cap_;
  Domains domains_;
  double imbalance_ = 1.0;
  int rebalances_ = 0;
  long long rebuilds_ = 0;
  double rebuild_seconds_ = 0.0;
  std::size_t copies_ = 0;
  std::array<bool, kNumSpecies> exchanged_{};  // species whose copies the halo holds

  // The modules that are on, in registration order, and the module of each of the kinds
  // table's modules (null: off). The engine still reaches two of them directly, through
  // their solvers, for what the seam does not carry yet (docs/modules.md): the halo payloads,
  // the rebuild's allowance for h, first guesses of h, nominal costs and the run summary.
  Births births_;          // per top-level cell, written by its tasks, applied after the graph
  bool spawning_ = false;  // a module that is on records births
  // Since the last rebuild: the stores' sizes before the first child was appended (children
  // sit at the end, outside every cell), and the converted parents the rebuild removes.
  std::array<std::size_t, kNumSpecies> born_from_{};
  std::array<std::vector<std::size_t>, kNumSpecies> gone_;
  std::vector<std::unique_ptr<Module>> modules_;
  std::vector<Module*> module_of_table_;
  std::vector<std::string> statistics_columns_;
  GravitySolver* gravity_ = nullptr;
  HydroSolver* hydro_ = nullptr;
  IntegerFrame frame_;
  CellTree cells_;
  int threads_;
  tasks::Profiler profiler_;
  tasks::StepTrace last_trace_;
  std::unique_ptr<tasks::TaskGraph> graph_;

  // Per top-level cell, each written only by that cell's tasks.
  std::vector<Totals> cell_totals_;
  std::vector<Tick> cell_next_tick_;
  std::vector<double> cell_moved_;  // bound on how far its particles moved since the rebuild
  std::vector<std::uint64_t> cell_active_;
  std::vector<char> local_cell_;  // this rank's cells (the others hold copies)
  std::vector<int> cell_of_gas_;  // the top-level cell of each gas particle
  std::array<std::vector<std::uint64_t>, kNumSpecies> keys_;  // at the last rebuild
  std::vector<double> planned_h_max_;  // the cell's largest h when the halo was planned
  std::vector<double> cell_cost_;      // task seconds (or nominal work) since the rebuild
  std::vector<Peer> peers_;
  // The halo exchanges, by name: "positions", then those of the modules that are on (the X of
  // their import_X kinds, in step order); an exchange's index is its message tag's offset.
  std::vector<std::string> halo_phases_;
  std::unique_ptr<tasks::MessageThread> messages_;

  HydroCellWork hydro_work_;
  double potential_row_ = 0.0;      // the potential energy of the last statistics row
  double gravity_power_row_ = 0.0;  // and sum m a_grav . v there
  std::vector<double> kind_seconds_;
  // Per kind and cell, the task's seconds and the count it returned this step (each slot
  // written by one task).
  std::vector<std::vector<double>> cell_seconds_;
  std::vector<std::vector<double>> cell_counts_;
  long long updates_ = 0;
  Tick now_ = 0;
  Tick drifted_to_ = 0;
  long long steps_ = 0;
  long long steps_since_rebuild_ = 0;

  // Reproducibility across ranks. The SPH sums of a particle visit its neighbours in store
  // order, which is the order of the particles' keys as the last re-keying made them (then
  // IDs); an SPH result is therefore bitwise independent of the decomposition only if the
  // keys are made afresh at the same steps whatever the ranks and cells. One rank re-keys at
  // each of its rebuilds (every rebuild_interval steps, or when one of its cells may have
  // moved half its side). Hydro-only runs on several ranks re-key at exactly those steps, by
  // tracking the cells one rank would have (order_leaves_), and their other rebuilds (the
  // halo's: particles moved or h grew beyond what the plan allowed) keep the keys, so the
  // order, and every sum, stays the one-rank run's. With gravity every rebuild re-keys as
  // before: the trees depend on the decomposition anyway (docs/engine.md).
  bool stable_keys_ = false;
  struct OrderLeaf {
    std::uint64_t key_begin = 0, key_end = 0;
    double side = 0.0;
  };
  std::vector<OrderLeaf> order_leaves_;   // in key order; the same on every rank
  std::vector<double> order_leaf_moved_;  // bound on the motion since the re-keying
  std::array<std::vector<int>, kNumSpecies> order_leaf_of_;  // own particles' leaf; -1 copies
  long long steps_since_rekey_ = 0;
};

}  // namespace stardag
