#include "stardag/hydro_solver.hpp"

#include <algorithm>
#include <thread>

#include "stardag/physics/hydro/eos.hpp"
#include "stardag/physics/hydro/kernel.hpp"
#include "stardag/physics/hydro/limiter.hpp"
#include "stardag/physics/hydro/timestep.hpp"

namespace stardag {
namespace hydro = physics::hydro;

HydroSolver::HydroSolver(const Config& config, const std::array<double, 3>& periodic_box)
    : gamma_(config.real("hydro.gamma")),
      courant_(config.real("hydro.courant")),
      balsara_switch_(config.boolean("hydro.balsara")),
      max_bin_difference_(static_cast<int>(config.integer("hydro.max_bin_difference"))),
      signal_wake_ups_(config.boolean("hydro.signal_wake_up")),
      box_(periodic_box) {
  smoothing_.neighbours = config.real("hydro.neighbours");
  smoothing_.tolerance = config.real("hydro.neighbour_deviation");
  force_params_.alpha = config.real("hydro.viscosity_alpha");
  force_params_.gamma = gamma_;
  max_h_ = periodic_box[0] > 0.0
               ? 0.5 * std::min({periodic_box[0], periodic_box[1], periodic_box[2]})
               : std::numeric_limits<double>::infinity();
}

double HydroSolver::courant_step(const ParticleStore& gas, std::size_t i) const {
  const double v_sig = gas.real(Field::max_signal_velocity)[i];
  if (!(v_sig > 0.0)) return std::numeric_limits<double>::infinity();  // cold gas at rest
  return hydro::courant_time_step(gas.real(Field::smoothing_length)[i], v_sig, courant_);
}

void HydroSolver::reset(const CellTree& cells, std::size_t gas_count, double tick_length,
                        const std::vector<char>& local) {
  cells_ = &cells;
  tick_length_ = tick_length;
  cell_state_.assign(cells.top_level.size(), CellState{});
  work_.assign(cells.top_level.size(), HydroCellWork{});
  predicted_velocities_.assign(3 * gas_count, 0.0);
  predicted_entropies_.assign(gas_count, 0.0);
  pressure_terms_.assign(gas_count, 0.0);
  sound_speeds_.assign(gas_count, 0.0);
  balsara_.assign(gas_count, 0.0);
  start_bins_.assign(gas_count, hydro::kNoNeighbourBin);
  force_min_bins_.assign(gas_count, hydro::kNoNeighbourBin);
  wake_bins_.assign(gas_count, -1);
  changed_bins_.assign(gas_count, hydro::kNoNeighbourBin);
  sleeper_thresholds_.assign(gas_count, std::numeric_limits<double>::infinity());
  sleeper_signals_.assign(gas_count, 0.0);
  energy_memo_.assign(gas_count, Memo{});
  leaf_of_node_.assign(cells.cells.size(), -1);
  for (std::size_t c = 0; c < cells.top_level.size(); ++c)
    leaf_of_node_[cells.top_level[c]] = static_cast<int>(c);
  nodes_.assign(cells.cells.size(), NodeBox{});
  first_chunk_.assign(cells.top_level.size(), 0);
  chunk_ranges_.clear();
  for (std::size_t c = 0; c < cells.top_level.size(); ++c) {
    first_chunk_[c] = static_cast<int>(chunk_ranges_.size());
    const hydro::IndexRange range = gas_range(static_cast<int>(c));
    for (std::size_t first = range.begin; first < range.end; first += kChunk)
      chunk_ranges_.push_back({first, std::min(first + kChunk, range.end)});
  }
  foreign_chunk_.assign(chunk_ranges_.size(), 0);
  for (std::size_t c = 0; c < local.size(); ++c)
    if (!local[c])
      std::fill_n(foreign_chunk_.begin() + first_chunk_[c], chunk_count(static_cast<int>(c)), 1);
  chunk_changed_.assign(chunk_ranges_.size(), 1);
  chunk_min_bin_.assign(chunk_ranges_.size(), 0);
  chunk_claimed_ = std::make_unique<std::atomic<std::uint64_t>[]>(chunk_ranges_.size());
  chunk_ready_ = std::make_unique<std::atomic<std::uint64_t>[]>(chunk_ranges_.size());
  for (std::size_t k = 0; k < chunk_ranges_.size(); ++k) {
    chunk_claimed_[k].store(0);
    chunk_ready_[k].store(0);
  }
  begin_step(now_);
}

void HydroSolver::ensure_force_inputs(int chunk, const ParticleStore& gas) {
  std::atomic<std::uint64_t>& ready = chunk_ready_[chunk];
  if (ready.load(std::memory_order_acquire) == epoch_) return;
  std::uint64_t claimed = chunk_claimed_[chunk].load(std::memory_order_relaxed);
  if (claimed != epoch_ &&
      chunk_claimed_[chunk].compare_exchange_strong(claimed, epoch_, std::memory_order_acq_rel)) {
    const hydro::IndexRange range = chunk_ranges_[chunk];
    hydro::prepare_force_inputs(
        range, predicted_entropies_, gas.real(Field::density), gas.real(Field::smoothing_length),
        gas.real(Field::grad_h_factor), gas.real(Field::velocity_divergence),
        gas.real(Field::velocity_curl), gamma_, {{}, pressure_terms_, sound_speeds_, balsara_});
    if (!balsara_switch_)
      std::fill(balsara_.begin() + static_cast<std::ptrdiff_t>(range.begin),
                balsara_.begin() + static_cast<std::ptrdiff_t>(range.end), 1.0);
    ready.store(epoch_, std::memory_order_release);
    return;
  }
  // Another task is making them (a chunk of 16 particles: under a microsecond).
  while (ready.load(std::memory_order_acquire) != epoch_) std::this_thread::yield();
}

void HydroSolver::begin_step(Tick now) {
  if (epoch_ > 0) previous_now_ = now_;
  now_ = now;
  ++epoch_;
  boxes_ready_.store(false, std::memory_order_relaxed);
  reach_ready_.store(false, std::memory_order_relaxed);
  changed_ready_.store(false, std::memory_order_relaxed);
}

void HydroSolver::ensure_changed() {
  ensure_reach();
  if (changed_ready_.load(std::memory_order_acquire)) return;
  std::lock_guard<std::mutex> lock(nodes_mutex_);
  if (changed_ready_.load(std::memory_order_relaxed)) return;
  for (NodeBox& node : nodes_) node.changed = false;
  for (std::size_t n = nodes_.size(); n-- > 0;) {
    NodeBox& node = nodes_[n];
    if (const int leaf = leaf_of_node_[n]; leaf >= 0) {
      const int first = first_chunk_[leaf];
      for (std::size_t k = 0; k < cell_state_[leaf].chunks.size(); ++k)
        node.changed = node.changed || chunk_changed_[first + static_cast<int>(k)];
    }
    if (const int parent = cells_->cells[n].parent; parent >= 0 && node.changed)
      nodes_[parent].changed = true;
  }
  changed_ready_.store(true, std::memory_order_release);
}

void HydroSolver::ensure_boxes() {
  if (boxes_ready_.load(std::memory_order_acquire)) return;
  std::lock_guard<std::mutex> lock(nodes_mutex_);
  if (boxes_ready_.load(std::memory_order_relaxed)) return;
  constexpr double kHuge = std::numeric_limits<double>::max();
  for (NodeBox& node : nodes_) {
    node.lo.fill(kHuge);
    node.hi.fill(-kHuge);
    node.has_gas = false;
  }
  // Children come after their parents in the node array: a reverse sweep is bottom-up.
  for (std::size_t n = nodes_.size(); n-- > 0;) {
    NodeBox& node = nodes_[n];
    if (const int leaf = leaf_of_node_[n]; leaf >= 0 && cell_state_[leaf].has_gas) {
      const CellState& state = cell_state_[leaf];
      node.has_gas = true;
      for (int k = 0; k < 3; ++k) {
        node.lo[k] = state.centre[k] - state.half_width[k];
        node.hi[k] = state.centre[k] + state.half_width[k];
      }
    }
    if (node.has_gas) {
      for (int k = 0; k < 3; ++k) {
        node.centre[k] = 0.5 * (node.lo[k] + node.hi[k]);
        node.half_width[k] = 0.5 * (node.hi[k] - node.lo[k]);
      }
      if (const int parent = cells_->cells[n].parent; parent >= 0) {
        NodeBox& up = nodes_[parent];
        up.has_gas = true;
        for (int k = 0; k < 3; ++k) {
          up.lo[k] = std::min(up.lo[k], node.lo[k]);
          up.hi[k] = std::max(up.hi[k], node.hi[k]);
        }
      }
    }
  }
  boxes_ready_.store(true, std::memory_order_release);
}

void HydroSolver::ensure_reach() {
  ensure_boxes();
  if (reach_ready_.load(std::memory_order_acquire)) return;
  std::lock_guard<std::mutex> lock(nodes_mutex_);
  if (reach_ready_.load(std::memory_order_relaxed)) return;
  for (NodeBox& node : nodes_) node.h_max = 0.0;
  for (std::size_t n = nodes_.size(); n-- > 0;) {
    NodeBox& node = nodes_[n];
    if (const int leaf = leaf_of_node_[n]; leaf >= 0) node.h_max = cell_state_[leaf].h_max;
    if (const int parent = cells_->cells[n].parent; parent >= 0)
      nodes_[parent].h_max = std::max(nodes_[parent].h_max, node.h_max);
  }
  reach_ready_.store(true, std::memory_order_release);
}

hydro::IndexRange HydroSolver::gas_range(int cell) const {
  const Cell& c = cells_->cells[cells_->top_level[cell]];
  const int g = static_cast<int>(Species::gas);
  return {c.begin[g], c.end[g]};
}

namespace {

// Squared gap between two boxes (zero if they overlap), with the minimum image if periodic:
// the smallest distance between any point of one and any point of the other.
double box_gap2(const hydro::CandidateCell& a, const std::array<double, 3>& centre,
                const std::array<double, 3>& half_width, const hydro::MinimumImage& image) {
  double gap2 = 0.0;
  for (int k = 0; k < 3; ++k) {
    double delta = a.centre[k] - centre[k];
    if (image.periodic) delta = image.wrap(delta, k);
    const double gap = std::max(std::abs(delta) - a.half_width[k] - half_width[k], 0.0);
    gap2 += gap * gap;
  }
  return gap2;
}

// With a relative margin far above rounding: the boxes' centres and half widths are rounded,
// and a candidate too many costs only a box test in the loops.
double reach2(double radius, double h_max, bool with_reach) {
  const double reach = with_reach ? std::max(radius, h_max) : radius;
  return reach * reach * (1.0 + 1e-9);
}

}  // namespace

void HydroSolver::gather(int cell, double radius, bool with_reach, hydro::CandidateList& out,
                         std::vector<int>* chunk_ids, bool only_changed) const {
  const CellState& self = cell_state_[cell];
  gather_around(self.centre, self.half_width, radius, with_reach, out, chunk_ids, only_changed);
}

void HydroSolver::gather_around(const std::array<double, 3>& centre,
                                const std::array<double, 3>& half_width, double radius,
                                bool with_reach, hydro::CandidateList& out,
                                std::vector<int>* chunk_ids, bool only_changed) const {
  out.clear();
  if (chunk_ids) chunk_ids->clear();
  const hydro::MinimumImage image(box_);
  // Depth first through the cell tree, children in key order: the leaves come out in
  // Peano-Hilbert order, the same for every thread count.
  int stack[64 * 8];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const int n = stack[--top];
    const NodeBox& node = nodes_[n];
    if (!node.has_gas || (only_changed && !node.changed)) continue;
    hydro::CandidateCell bounds;
    bounds.centre = node.centre;
    bounds.half_width = node.half_width;
    if (box_gap2(bounds, centre, half_width, image) >= reach2(radius, node.h_max, with_reach))
      continue;
    if (const int leaf = leaf_of_node_[n]; leaf >= 0) {
      const auto& chunks = cell_state_[leaf].chunks;
      for (std::size_t k = 0; k < chunks.size(); ++k)
        if ((!only_changed || chunk_changed_[first_chunk_[leaf] + static_cast<int>(k)]) &&
            box_gap2(chunks[k], centre, half_width, image) <
                reach2(radius, chunks[k].h_max, with_reach)) {
          out.push_back(chunks[k]);
          if (chunk_ids) chunk_ids->push_back(first_chunk_[leaf] + static_cast<int>(k));
        }
      continue;
    }
    const Cell& c = cells_->cells[n];
    for (int child = c.first_child + c.children; child-- > c.first_child;) stack[top++] = child;
  }
}

void HydroSolver::filter(const hydro::CandidateCell& target, double radius, bool with_reach,
                         const hydro::CandidateList& from, hydro::CandidateList& out) const {
  out.clear();
  const hydro::MinimumImage image(box_);
  for (const hydro::CandidateCell& chunk : from.cells())
    if (box_gap2(chunk, target.centre, target.half_width, image) <
        reach2(radius, chunk.h_max, with_reach))
      out.push_back(chunk);
}

void HydroSolver::note_bins(int cell, const ParticleStore& gas) {
  const auto bins = gas.integer(Field::time_bin);
  const auto begins = gas.integer(Field::step_begin);
  const auto woken_at = gas.integer(Field::woken_at);
  const CellState& state = cell_state_[cell];
  for (std::size_t k = 0; k < state.chunks.size(); ++k) {
    const hydro::IndexRange chunk = state.chunks[k].range;
    std::int64_t chunk_lowest = std::numeric_limits<std::int64_t>::max();
    bool changed = false;
    for (std::size_t i = chunk.begin; i < chunk.end; ++i) {
      // A particle by particle record, so that what a limiter compares with does not depend
      // on how the gas is cut into cells and chunks (nor on when the cells were rebuilt).
      const bool renewed = begins[i] == now_ || woken_at[i] == previous_now_;
      changed_bins_[i] = renewed ? bins[i] : hydro::kNoNeighbourBin;
      if (renewed) chunk_lowest = std::min(chunk_lowest, bins[i]);
      changed = changed || renewed;
    }
    chunk_changed_[first_chunk_[cell] + static_cast<int>(k)] = changed;
    chunk_min_bin_[first_chunk_[cell] + static_cast<int>(k)] = chunk_lowest;
  }
}

void HydroSolver::import_cell(int cell, const ParticleStore& gas) {
  const auto bins = gas.integer(Field::time_bin);
  box_chunks(cell, gas, [&](std::size_t i) {
    start_bins_[i] = bins[i] < 0 ? hydro::kNoNeighbourBin : static_cast<hydro::TimeBin>(bins[i]);
  });
}

void HydroSolver::import_densities(int cell, const ParticleStore& gas) {
  set_reach(cell_state_[cell], gas.real(Field::smoothing_length));
}

void HydroSolver::set_reach(CellState& state, std::span<const double> h) {
  double h_max = 0.0;
  for (hydro::CandidateCell& chunk : state.chunks) {
    chunk.h_max = 0.0;
    for (std::size_t i = chunk.range.begin; i < chunk.range.end; ++i)
      chunk.h_max = std::max(chunk.h_max, h[i]);
    h_max = std::max(h_max, chunk.h_max);
  }
  state.h_max = h_max;
}

hydro::DensityParticles HydroSolver::density_particles(const ParticleStore& gas) const {
  return {gas.real(Field::coordinates), predicted_velocities_, gas.real(Field::masses)};
}

void HydroSolver::store_density(ParticleStore& gas, std::size_t i, double h,
                                const hydro::DensitySums& sums) const {
  if (!(h < max_h_))
    fail(
        "gas particle {}: smoothing length {} reaches half the periodic box; too few gas "
        "particles for hydro.neighbours = {}",
        gas.ids()[i], h, smoothing_.neighbours);
  gas.real(Field::smoothing_length)[i] = h;
  gas.real(Field::density)[i] = sums.rho;
  gas.real(Field::grad_h_factor)[i] = sums.grad_h_factor(h);
  gas.real(Field::velocity_divergence)[i] = sums.divergence();
  gas.real(Field::velocity_curl)[i] = sums.curl();
}

void HydroSolver::fail_unconverged(const ParticleStore& gas, std::size_t i,
                                   const hydro::SmoothingLengthState& state,
                                   const hydro::DensitySums& sums) const {
  fail(
      "gas particle {}: smoothing length did not converge in {} iterations (h = {:g}, {:g} "
      "neighbours, kernel mass {:g} for a wanted {:g}); check the initial conditions and "
      "hydro.neighbours",
      gas.ids()[i], smoothing_.max_iterations, state.h, sums.neighbours, sums.kernel_mass(state.h),
      gas.real(Field::masses)[i] * smoothing_.neighbours);
}

std::uint64_t HydroSolver::ghost_cell(int cell, ParticleStore& gas, bool initial) {
  CellState& state = cell_state_[cell];
  const hydro::IndexRange range = gas_range(cell);
  if (range.size() == 0) return 0;
  const auto mass = gas.real(Field::masses);
  if (!state.pending.empty()) {
    ensure_boxes();
    // Candidates in two stages, as in density: the cell's (`near`, within `gathered`), then
    // those packed for the pending particles of a chunk (within `covered`); the pending come
    // in chunk order, so a chunk's list serves all of its particles.
    hydro::CandidateList near;
    hydro::PackedCandidates candidates;
    hydro::NeighbourCache cache;
    std::size_t cached_for = range.end;  // the particle `cache` holds the neighbours of
    double gathered = 0.0, covered = 0.0;
    std::size_t chunk = state.chunks.size();  // the chunk `candidates` was made for
    std::size_t chunk_end = 0;                // the end of its run in `pending`
    const hydro::DensityParticles particles = density_particles(gas);
    // The lists reach the widest pending h (of the cell, of the chunk) with a small margin:
    // a Newton step moves h by ~1e-3, and every candidate beyond h costs a distance test.
    // A particle that outgrows them widens them by more.
    constexpr double kMargin = 1.02;
    double widest_in_cell = 0.0, widest_in_chunk = 0.0;
    for (const Pending& p : state.pending) widest_in_cell = std::max(widest_in_cell, p.state.h);
    for (std::size_t n = 0; n < state.pending.size(); ++n) {
      Pending& p = state.pending[n];
      hydro::DensitySums sums;
      bool converged = false;
      const std::size_t own = (p.index - range.begin) / kChunk;
      if (own != chunk) {
        chunk = own;
        covered = 0.0;
        widest_in_chunk = 0.0;
        for (chunk_end = n; chunk_end < state.pending.size() &&
                            (state.pending[chunk_end].index - range.begin) / kChunk == own;
             ++chunk_end)
          widest_in_chunk = std::max(widest_in_chunk, state.pending[chunk_end].state.h);
      }
      while (p.state.iterations < smoothing_.max_iterations) {
        if (!(p.state.h < max_h_)) break;
        if (hydro::kNeighbourCacheReach * p.state.h > covered) {
          const bool outgrown = covered > 0.0;
          covered = (outgrown ? 1.25 : kMargin) * hydro::kNeighbourCacheReach *
                    std::max(p.state.h, widest_in_chunk);
          if (covered > gathered) {
            gathered = std::max(covered, kMargin * widest_in_cell);
            gather(cell, gathered, false, near);
          }
          const auto pending_in_chunk =
              [&, first = state.pending.begin() + static_cast<std::ptrdiff_t>(n),
               last =
                   state.pending.begin() + static_cast<std::ptrdiff_t>(chunk_end)](std::size_t i) {
                return std::any_of(first, last, [i](const Pending& q) { return q.index == i; });
              };
          pack(state.chunks[chunk], pending_in_chunk, covered, false, near, gas, candidates);
        }
        // As in density: a trial within the last fresh loop's reach is summed from its
        // neighbours.
        const double h = p.state.h;
        if (cached_for == p.index && h <= cache.radius()) {
          sums = hydro::density_sums(particles, p.index, h, cache, box_);
        } else {
          sums = hydro::density_sums(particles, p.index, h, candidates, box_, &cache);
          cached_for = p.index;
        }
        ++work_[cell].density_evaluations;
        ++work_[cell].iterations_in_ghost;
        if (hydro::update_smoothing_length(p.state, sums, mass[p.index] * smoothing_.neighbours,
                                           smoothing_.tolerance)
                .converged) {
          converged = true;
          break;
        }
      }
      if (!converged) {
        if (!(p.state.h < max_h_)) store_density(gas, p.index, p.state.h, sums);  // fails
        fail_unconverged(gas, p.index, p.state, sums);
      }
      store_density(gas, p.index, p.state.h, sums);
      work_[cell].density_pairs += static_cast<std::uint64_t>(sums.neighbours);
    }
  }
  const auto rho = gas.real(Field::density);
  if (initial) {
    const auto u = gas.real(Field::internal_energy);
    auto entropy = gas.real(Field::entropy);
    for (std::size_t i = range.begin; i < range.end; ++i) {
      entropy[i] = hydro::entropy_from_internal_energy(u[i], rho[i], gamma_);
      predicted_entropies_[i] = entropy[i];
    }
  }
  set_reach(state, gas.real(Field::smoothing_length));
  return range.size();
}

std::uint64_t HydroSolver::limiter_cell(int cell, const ParticleStore& gas,
                                        const Timeline& timeline) {
  const CellState& state = cell_state_[cell];
  const hydro::IndexRange range = gas_range(cell);
  if (range.size() == 0) return 0;
  const auto bins = gas.integer(Field::time_bin);
  const auto begins = gas.integer(Field::step_begin);
  const auto h = gas.real(Field::smoothing_length);
  const auto wake_to = [&](std::size_t i, int bin) {
    if (bin < bins[i] && (wake_bins_[i] < 0 || bin < wake_bins_[i])) wake_bins_[i] = bin;
  };
  const auto courant_bin = [&](std::size_t i, double signal) {
    return std::max(timeline.bin_for(hydro::courant_time_step(h[i], signal, courant_)), 0);
  };
  // Signal wake-ups: a sleeping particle takes the Courant step that the largest signal
  // velocity with its neighbours as they are now asks for (what a force loop now would give
  // it), so that a shock never runs into sleeping gas. The force loops of this rank's active
  // gas measured it for their pairs; pairs of two sleepers keep the velocities their last
  // check saw, so need none.
  std::uint64_t checked = 0;
  for (std::size_t i = range.begin; i < range.end; ++i) {
    wake_bins_[i] = -1;
    const double signal = sleeper_signals_[i];
    if (signal == 0.0) continue;  // only sleepers are raised, and only with signal wake-ups
    sleeper_signals_[i] = 0.0;
    wake_to(i, courant_bin(i, signal));
    ++checked;
  }
  ensure_changed();
  hydro::CandidateList changed;
  hydro::PackedCandidates packed;
  std::vector<int> ids;
  gather(cell, state.h_max, true, changed, &ids, true);
  if (changed.empty()) return checked;
  // Active copies of another rank's gas had their force loops there: their signals to this
  // rank's sleepers are measured here, against those chunks only.
  hydro::CandidateList foreign;
  if (signal_wake_ups_)
    for (std::size_t k = 0; k < ids.size(); ++k)
      if (foreign_chunk_[ids[k]]) foreign.push_back(changed[k]);
  const bool by_signal = !foreign.empty();
  if (by_signal) {
    for (const int id : ids)
      if (foreign_chunk_[id]) ensure_force_inputs(id, gas);
    for (std::size_t k = 0; k < state.chunks.size(); ++k)
      ensure_force_inputs(first_chunk_[cell] + static_cast<int>(k), gas);
  }
  // The limit was met against every neighbour when its bin last changed; so a particle needs
  // checking only against the neighbours whose bins changed since (found in the chunks that
  // hold any), and nothing at all if none of those runs more than the margin faster.
  std::int64_t lowest_changed = std::numeric_limits<std::int64_t>::max();
  for (const int id : ids) lowest_changed = std::min(lowest_changed, chunk_min_bin_[id]);
  const int margin = max_bin_difference_;
  const auto limited = [margin](std::int64_t bin, std::int64_t lowest) {
    return lowest != std::numeric_limits<std::int64_t>::max() &&
           hydro::limit_time_bin(static_cast<int>(bin), static_cast<int>(lowest), margin) < bin;
  };
  // The limit compares with the changed bins only; signals come from the gas whose force loop
  // ran now (a new step began).
  const hydro::LimiterParticles particles{.positions = gas.real(Field::coordinates),
                                          .smoothing_lengths = h,
                                          .time_bins = changed_bins_,
                                          .velocities = predicted_velocities_,
                                          .sound_speeds = sound_speeds_,
                                          .step_begins = begins,
                                          .source_tick = now_};
  // A particle that renewed its step got, from its force loop, the smallest bin among its
  // neighbours as they stood at the start of the step (right for all that did not change
  // since); against the chunks that changed it is checked here, like everyone else.
  const auto lowest_for = [&](std::size_t i, std::int64_t lowest_changed_near) {
    return begins[i] == now_ && force_min_bins_[i] != hydro::kNoNeighbourBin
               ? std::min<std::int64_t>(lowest_changed_near, force_min_bins_[i])
               : lowest_changed_near;
  };
  const auto lowest_source_bin = [&](const hydro::CandidateList& list) {
    std::int64_t lowest = std::numeric_limits<std::int64_t>::max();
    for (const hydro::CandidateCell& near : list)
      for (std::size_t j = near.range.begin; j < near.range.end; ++j)
        if (begins[j] == now_) lowest = std::min(lowest, bins[j]);
    return lowest;
  };
  hydro::CandidateList foreign_candidates;
  hydro::CandidateList limiting;  // the changed chunks that can limit a bin of limiting_for
  std::int64_t limiting_for = -1;
  const auto positions = gas.real(Field::coordinates);
  const hydro::MinimumImage image(box_);
  for (std::size_t k = 0; k < state.chunks.size(); ++k) {
    const hydro::CandidateCell& chunk = state.chunks[k];
    bool any = false;
    for (std::size_t i = chunk.range.begin; i < chunk.range.end && !any; ++i)
      any = limited(bins[i], lowest_for(i, lowest_changed)) ||
            (by_signal && begins[i] != now_ && bins[i] > lowest_changed);
    if (!any) continue;
    // Only changed chunks running more than the margin faster than this chunk's slowest
    // particle can limit one here (limit_time_bin is monotone in the neighbour bin, so the
    // others change no result); the list depends on that slowest bin alone, so consecutive
    // chunks that share it share the list.
    std::int64_t slowest = 0;
    for (std::size_t i = chunk.range.begin; i < chunk.range.end; ++i)
      slowest = std::max<std::int64_t>(slowest, bins[i]);
    if (slowest != limiting_for) {
      limiting_for = slowest;
      limiting.clear();
      for (std::size_t q = 0; q < ids.size(); ++q)
        if (chunk_min_bin_[ids[q]] < slowest - margin) limiting.push_back(changed[q]);
    }
    // The particles of those chunks that can be a neighbour of any particle here (within
    // max(h_j, the chunk's h_max) of its box), and their lowest bin, which bounds each
    // particle's smallest neighbour bin from below: most sleeping chunks near fast gas are in
    // reach of none of its faster particles, and need no particle loop. Without any, only
    // the force loop's bins and foreign signals could still wake a particle here; when they
    // might, the chunk is packed against all changed chunks as before.
    packed.pack(limiting, chunk.centre, chunk.half_width, chunk.h_max, true, positions, h, image);
    if (packed.size() == 0) {
      bool force_bins_limit = false;
      for (std::size_t i = chunk.range.begin; i < chunk.range.end && !force_bins_limit; ++i)
        force_bins_limit =
            limited(bins[i], lowest_for(i, std::numeric_limits<std::int64_t>::max()));
      if (!by_signal && !force_bins_limit) continue;
      packed.pack(changed, chunk.centre, chunk.half_width, chunk.h_max, true, positions, h, image);
      if (packed.size() == 0) continue;
    }
    const std::int64_t lowest_near = hydro::lowest_packed_bin(particles, packed);
    std::int64_t lowest_foreign = std::numeric_limits<std::int64_t>::max();
    if (by_signal) {
      filter(chunk, chunk.h_max, true, foreign, foreign_candidates);
      lowest_foreign = lowest_source_bin(foreign_candidates);
    }
    bool needed = false;
    for (std::size_t i = chunk.range.begin; i < chunk.range.end && !needed; ++i)
      needed = (begins[i] != now_ && bins[i] > lowest_foreign) ||
               limited(bins[i], lowest_for(i, lowest_near));
    if (!needed) continue;
    // Over the foreign candidates, the largest c_j + 3 |v_j - v_ref| (v_ref the chunk's mean
    // velocity). A pair's signal velocity is at most c_i + c_j + 3 |v_i - v_j| <= c_i + 3 |v_i -
    // v_ref| + c_j + 3 |v_j - v_ref|, so a particle whose Courant bin at that bound is no
    // shorter than its own cannot be woken by the signal. Like the lowest bin, it prunes
    // without changing a result.
    std::array<double, 3> v_ref{};
    double far_signal = 0.0;
    if (lowest_foreign != std::numeric_limits<std::int64_t>::max()) {
      for (std::size_t i = chunk.range.begin; i < chunk.range.end; ++i)
        for (int d = 0; d < 3; ++d) v_ref[d] += predicted_velocities_[3 * i + d];
      for (int d = 0; d < 3; ++d) v_ref[d] /= static_cast<double>(chunk.range.size());
      far_signal = hydro::chunk_neighbour_bounds(particles, foreign_candidates, chunk.centre,
                                                 chunk.half_width, chunk.h_max, v_ref, true, box_)
                       .max_signal_part;
    }
    const auto signal_can_wake = [&](std::size_t i) {
      double dv2 = 0.0;
      for (int d = 0; d < 3; ++d) {
        const double dv = predicted_velocities_[3 * i + d] - v_ref[d];
        dv2 += dv * dv;
      }
      const double c_i = sound_speeds_[i];
      // A relative margin far above rounding keeps the bound above the loop's own sums.
      const double bound =
          (1.0 + 1e-9) * std::max(2.0 * c_i, c_i + far_signal + 3.0 * std::sqrt(dv2));
      return courant_bin(i, bound) < bins[i];
    };
    for (std::size_t i = chunk.range.begin; i < chunk.range.end; ++i) {
      if (begins[i] != now_ && bins[i] > lowest_foreign && signal_can_wake(i)) {
        const hydro::NeighbourSignal signal =
            hydro::neighbour_signal(particles, i, foreign_candidates, box_);
        if (signal.max_signal_velocity > 0.0)
          wake_to(i, courant_bin(i, signal.max_signal_velocity));
        ++checked;
      }
      if (!limited(bins[i], lowest_for(i, lowest_near))) continue;
      int lowest = hydro::min_neighbour_bin(particles, i, packed, box_);
      if (begins[i] == now_) lowest = std::min<int>(lowest, force_min_bins_[i]);
      wake_to(i, hydro::limit_time_bin(static_cast<int>(bins[i]), lowest, margin));
      ++checked;
    }
  }
  return checked;
}

}  // namespace stardag
