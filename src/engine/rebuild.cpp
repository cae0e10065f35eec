// Rebuilds: when one is due, and the re-keying, sort, cell tree and step graph it makes.
#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <limits>

#include "simulation_detail.hpp"
#include "stardag/halo.hpp"
#include "stardag/simulation.hpp"
#include "stardag/tasks/step_graph.hpp"

namespace stardag {

namespace {

// The cube every rank maps onto the integer grid: the periodic box, or the bounding cube of
// all particles with a small margin so that none sits on its upper faces.
IntegerFrame make_frame(const Particles& particles, const std::array<double, 3>& box) {
  IntegerFrame frame;
  if (box[0] > 0.0) {
    frame.side = std::max({box[0], box[1], box[2]});
    return frame;
  }
  double lo[3], hi[3];
  for (int k = 0; k < 3; ++k) {
    lo[k] = std::numeric_limits<double>::max();
    hi[k] = -std::numeric_limits<double>::max();
  }
  for (const ParticleStore& store : particles.stores) {
    const auto pos = store.real(Field::coordinates);
    for (std::size_t i = 0; i < store.size(); ++i)
      for (int k = 0; k < 3; ++k) {
        lo[k] = std::min(lo[k], pos[3 * i + k]);
        hi[k] = std::max(hi[k], pos[3 * i + k]);
      }
  }
  double global_lo[3], global_hi[3];
  MPI_Allreduce(lo, global_lo, 3, MPI_DOUBLE, MPI_MIN, MPI_COMM_WORLD);
  MPI_Allreduce(hi, global_hi, 3, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  double extent = 0.0;
  for (int k = 0; k < 3; ++k) extent = std::max(extent, global_hi[k] - global_lo[k]);
  if (!(extent > 0.0)) extent = 1.0;  // a single particle, or all at one point
  frame.side = extent * 1.001;
  for (int k = 0; k < 3; ++k)
    frame.origin[k] = 0.5 * (global_lo[k] + global_hi[k]) - 0.5 * frame.side;
  return frame;
}

}  // namespace

void Simulation::rebuild(bool rekey) {
  const auto start = std::chrono::steady_clock::now();
  ++rebuilds_;
  std::array<std::vector<double>, kNumSpecies> costs;
  keep_own_particles(costs);
  // Kept keys keep their frame: the particles may have left it since (open boundaries).
  const bool fresh = rekey || !stable_keys_;
  if (fresh) {
    frame_ = make_frame(state_.particles, periodic_box_);
    assign_order_keys(state_.particles, frame_);
  }
  decompose(costs);
  auto keys = sort_by_order_key(state_.particles);
  if (stable_keys_ && fresh) make_order_leaves(keys);
  const HaloPlan plan = import_copies(keys);
  // No top-level cell may hold particles of two ranks: each is this rank's or a copy.
  const MustSplit mixed = [this](std::uint64_t first, std::uint64_t last) {
    return domains_.single_owner(first, last + 1) < 0;
  };
  cells_ = build_cell_tree(state_.particles, keys, frame_, cell_max_particles_, mixed);
  const int n = state_.particles.total() == 0 ? 0 : static_cast<int>(cells_.top_level.size());
  for (auto& seconds : cell_seconds_) seconds.assign(n, 0.0);
  for (auto& counts : cell_counts_) counts.assign(n, 0.0);
  cell_totals_.assign(n, Totals{});
  births_.per_cell().assign(static_cast<std::size_t>(n), {});
  cell_moved_.assign(n, 0.0);
  cell_active_.assign(n, 0);
  cell_cost_.assign(n, 0.0);
  cell_next_tick_.assign(n, kTimelineTicks);
  local_cell_.assign(n, 1);
  cell_of_gas_.assign(state_.particles[Species::gas].size(), -1);
  planned_h_max_.assign(n, 0.0);
  for (int c = 0; c < n; ++c) {
    const Cell& cell = cells_.cells[cells_.top_level[c]];
    for (int s = 0; s < kNumSpecies; ++s)
      if (cell.end[s] > cell.begin[s]) {
        local_cell_[c] = domains_.owner(keys[s][cell.begin[s]]) == rank_;
        break;
      }
    for (std::size_t i = cell.begin[0]; i < cell.end[0]; ++i) cell_of_gas_[i] = c;
    if (!local_cell_[c]) continue;
    cell_next_tick_[c] = next_step_end(cell, state_.particles);
    if (hydro_) {
      const auto h = state_.particles[Species::gas].real(Field::smoothing_length);
      const int g = static_cast<int>(Species::gas);
      for (std::size_t i = cell.begin[g]; i < cell.end[g]; ++i)
        planned_h_max_[c] = std::max(planned_h_max_[c], h[i]);
    }
  }
  keys_ = keys;
  if (stable_keys_) assign_order_leaves();
  make_peers(plan);
  const RebuildInfo made{.cells = cells_, .frame = frame_, .local = local_cell_, .ranks = ranks_};
  for (const auto& module : modules_) module->on_rebuild(made);
  graph_ = std::make_unique<tasks::TaskGraph>(profiler_);
  tasks::StepGraphOptions options;
  for (const Module* module : module_of_table_) options.modules_on.push_back(module != nullptr);
  if (ranks_ > 1) {
    options.local = local_cell_;
    for (const Peer& peer : peers_)
      options.peers.push_back({peer.rank, peer.send_cells, peer.receive_cells});
  }
  tasks::build_step_graph(
      *graph_, n, kinds_, options,
      [this](tasks::TaskKind kind, int cell) { return make_body(kind, cell); },
      [this](tasks::TaskKind kind, int peer) { return make_message(kind, peer); });
  steps_since_rebuild_ = 0;
  rebuild_seconds_ +=
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

int Simulation::rebuild_due() const {
  int due = 0;
  if (stable_keys_) {
    // Re-keyed where one rank would rebuild (its cells are order_leaves_, bounded as below);
    // the cells here are only re-cut when the halo needs it (a rebuild that keeps the keys
    // changes no order, so it would not make them more compact).
    bool rekey = steps_since_rekey_ >= rebuild_interval_;
    for (std::size_t l = 0; l < order_leaves_.size() && !rekey; ++l)
      rekey = order_leaf_moved_[l] > 0.5 * order_leaves_[l].side;
    due = rekey ? 2 : 0;
  } else {
    due = steps_since_rebuild_ >= rebuild_interval_ ? 2 : 0;
    for (std::size_t c = 0; c < cell_moved_.size() && !due; ++c)
      due = cell_moved_[c] > 0.5 * cells_.cells[cells_.top_level[c]].side ? 2 : 0;
  }
  if (ranks_ > 1 && !due) {
    // The halo plan allowed for this much motion and growth of h (see halo.hpp).
    const HaloOptions allowed;
    for (std::size_t c = 0; c < cell_moved_.size() && !due; ++c) {
      if (!local_cell_[c]) continue;
      const bool halo =
          cell_moved_[c] > allowed.motion_fraction * cells_.cells[cells_.top_level[c]].side ||
          (hydro_ && hydro_->h_max(static_cast<int>(c)) > allowed.reach_factor * planned_h_max_[c]);
      due = halo ? (stable_keys_ ? 1 : 2) : 0;
    }
  }
  int any = 0;
  MPI_Allreduce(&due, &any, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  return any;
}

}  // namespace stardag
