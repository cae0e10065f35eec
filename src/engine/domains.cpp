// Rebuild steps of a distributed run: the copies dropped, the domains chosen (anew when the
// measured imbalance demands it), particles moved to their owners and the halo imported.
#include <mpi.h>

#include <algorithm>
#include <limits>
#include <numeric>

#include "stardag/halo.hpp"
#include "stardag/simulation.hpp"

namespace stardag {

void Simulation::keep_own_particles(std::array<std::vector<double>, kNumSpecies>& costs) {
  const bool measured = !local_cell_.empty();
  double total_cost = 0.0, counted = 0.0;
  for (std::size_t c = 0; c < local_cell_.size(); ++c)
    if (local_cell_[c]) {
      total_cost += cell_cost_[c];
      counted += static_cast<double>(cells_.cells[cells_.top_level[c]].count());
    }
  double sums[2] = {total_cost, counted}, global[2] = {0.0, 0.0};
  MPI_Allreduce(sums, global, 2, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
  // Costs per particle: its cell's measured seconds shared out, with a floor so that cells
  // that were idle still weigh a little (their particles need memory and a drift).
  const bool use_measured = measured && global[0] > 0.0 && global[1] > 0.0;
  const double floor = use_measured ? 0.01 * global[0] / global[1] : 1.0;
  for (Species s : kAllSpecies) {
    const int k = static_cast<int>(s);
    ParticleStore& store = state_.particles[s];
    costs[k].clear();
    if (!measured) {
      costs[k].assign(store.size(), 1.0);
      continue;
    }
    std::vector<std::size_t> own;
    // Births since the last rebuild (Simulation::apply_births): converted parents leave, the
    // children (appended after every cell) are this rank's.
    std::vector<char> gone;
    if (!gone_[k].empty()) {
      gone.assign(store.size(), 0);
      for (const std::size_t i : gone_[k]) gone[i] = 1;
    }
    const std::size_t born = std::min(born_from_[k], store.size());
    for (std::size_t c = 0; c < local_cell_.size(); ++c) {
      if (!local_cell_[c]) continue;
      const Cell& cell = cells_.cells[cells_.top_level[c]];
      const double share =
          use_measured ? cell_cost_[c] / static_cast<double>(std::max<std::size_t>(cell.count(), 1))
                       : 0.0;
      for (std::size_t i = cell.begin[k]; i < cell.end[k]; ++i) {
        if (!gone.empty() && gone[i]) continue;
        own.push_back(i);
        costs[k].push_back(share + floor);
      }
    }
    for (std::size_t i = born; i < store.size(); ++i) {
      own.push_back(i);
      costs[k].push_back(floor);
    }
    gone_[k].clear();
    if (own.size() != store.size()) store.select(own);
  }
  born_from_.fill(std::numeric_limits<std::size_t>::max());
}

void Simulation::decompose(const std::array<std::vector<double>, kNumSpecies>& costs) {
  std::array<std::vector<std::uint64_t>, kNumSpecies> keys;
  for (Species s : kAllSpecies) {
    const auto order = state_.particles[s].integer(Field::order_key);
    keys[static_cast<int>(s)].assign(order.begin(), order.end());
  }
  const int level = domain_level(domain_level_, ranks_);
  const ParticleCost cost = [&](Species s, std::size_t i) { return costs[static_cast<int>(s)][i]; };
  const std::vector<double> cube_cost = cube_costs(keys, cost, level, comm_);
  const std::vector<double> cube_count = cube_costs(keys, nullptr, level, comm_);
  const bool fresh = rebalances_ == 0 || domains_.level != level;
  if (!fresh) imbalance_ = stardag::imbalance(cube_cost, domains_);
  if (fresh || imbalance_ > imbalance_threshold_) {
    double total = 0.0;
    for (double n : cube_count) total += n;
    const double cap = memory_cap_ * total / ranks_;
    domains_ = stardag::decompose(domain_method(domain_method_), cube_cost, cube_count, level,
                                  ranks_, periodic_box_[0] > 0.0, cap, comm_);
    if (fresh) imbalance_ = stardag::imbalance(cube_cost, domains_);
    ++rebalances_;
  }
  migrate(state_.particles, keys, domains_, comm_);
}

HaloPlan Simulation::import_copies(std::array<std::vector<std::uint64_t>, kNumSpecies>& keys) {
  copies_ = 0;
  if (ranks_ == 1) return HaloPlan{};
  // The plan's cells are finer than the tasks' (a task cell at a domain boundary is often
  // only partly within reach of the other side): what is sent is chosen particle by particle.
  // They lie within one ownership cube, so a pseudo-particle (inside its cell) keeps a key of
  // this rank's domain.
  const int shift = 3 * (kKeyBitsPerDimension - domains_.level);
  const MustSplit within_cube = [shift](std::uint64_t first, std::uint64_t last) {
    return (first >> shift) != (last >> shift);
  };
  const CellTree own =
      build_cell_tree(state_.particles, keys, frame_,
                      std::min<std::size_t>(cell_max_particles_, kPlanCell), within_cube);
  std::vector<CellBounds> bounds;
  const ParticleStore& gas = state_.particles[Species::gas];
  const auto pos = gas.real(Field::coordinates);
  const auto h = gas.real(Field::smoothing_length);
  const int g = static_cast<int>(Species::gas);
  if (state_.particles.total() > 0)
    for (const int top : own.top_level) {
      const Cell& cell = own.cells[top];
      CellBounds b;
      b.key_begin = cell.key_begin;
      b.key_end = cell.key_end;
      b.side = cell.side;
      b.lo.fill(std::numeric_limits<double>::max());
      b.hi.fill(-std::numeric_limits<double>::max());
      b.all_lo = b.lo;
      b.all_hi = b.hi;
      for (Species sp : kAllSpecies) {
        const int k = static_cast<int>(sp);
        const auto x = state_.particles[sp].real(Field::coordinates);
        for (std::size_t i = cell.begin[k]; i < cell.end[k]; ++i)
          for (int q = 0; q < 3; ++q) {
            b.all_lo[q] = std::min(b.all_lo[q], x[3 * i + q]);
            b.all_hi[q] = std::max(b.all_hi[q], x[3 * i + q]);
          }
      }
      for (std::size_t i = cell.begin[g]; i < cell.end[g]; ++i) {
        b.has_gas = 1;
        b.h_max = std::max(b.h_max, h[i]);
        for (int k = 0; k < 3; ++k) {
          b.lo[k] = std::min(b.lo[k], pos[3 * i + k]);
          b.hi[k] = std::max(b.hi[k], pos[3 * i + k]);
        }
      }
      bounds.push_back(b);
    }
  HaloOptions options;
  options.hydro = hydro_ != nullptr;
  options.gravity = gravity_ != nullptr;
  options.periodic_box = periodic_box_;
  const HaloPlan plan = plan_halo(bounds, options, comm_);
  exchanged_.fill(gravity_ != nullptr);
  exchanged_[g] = gravity_ != nullptr || hydro_ != nullptr;
  copies_ = import_halo(
      state_.particles, keys, plan, exchanged_, periodic_box_, cube_width(),
      [this](std::uint64_t key) { return domains_.owner(key) == rank_; }, frame_, comm_);
  if (copies_ > 0) keys = sort_by_order_key(state_.particles);
  return plan;
}

void Simulation::make_peers(const HaloPlan& plan) {
  peers_.clear();
  if (ranks_ == 1) return;
  const auto& keys = keys_;
  const std::vector<std::vector<PseudoParticle>> pseudo =
      pseudo_particles(state_.particles, keys, plan.summarised, periodic_box_, rank_, cube_width(),
                       [this](std::uint64_t key) { return domains_.owner(key) == rank_; });
  const int n = static_cast<int>(local_cell_.size());
  std::vector<int> owner(static_cast<std::size_t>(n), rank_);
  for (int c = 0; c < n; ++c) {
    const Cell& cell = cells_.cells[cells_.top_level[c]];
    for (int s = 0; s < kNumSpecies; ++s)
      if (cell.end[s] > cell.begin[s]) {
        owner[static_cast<std::size_t>(c)] = domains_.owner(keys[s][cell.begin[s]]);
        break;
      }
  }
  for (int r = 0; r < ranks_; ++r) {
    if (r == rank_) continue;
    Peer peer;
    peer.rank = r;
    const std::vector<KeyRange>& ranges = plan.whole[static_cast<std::size_t>(r)];
    const auto is_sent = [&](std::uint64_t key) {
      const auto it =
          std::upper_bound(ranges.begin(), ranges.end(), key,
                           [](std::uint64_t k, const KeyRange& range) { return k < range.end; });
      return it != ranges.end() && key >= it->begin;
    };
    for (int c = 0; c < n; ++c) {
      const Cell& cell = cells_.cells[cells_.top_level[c]];
      if (local_cell_[c]) {
        bool any = false;
        for (int s = 0; s < kNumSpecies; ++s) {
          if (!exchanged_[s]) continue;
          for (std::size_t i = cell.begin[s]; i < cell.end[s]; ++i)
            if (is_sent(keys[s][i])) {
              peer.send_particles[s].push_back(i);
              any = true;
            }
        }
        if (any || !pseudo[static_cast<std::size_t>(r)].empty()) peer.send_cells.push_back(c);
      } else if (owner[static_cast<std::size_t>(c)] == r) {
        peer.receive_cells.push_back(c);
      }
    }
    // The pseudo-particles go with the dark matter, in the order the receiver sorts its
    // copies: by key, then id (a real particle is entry i, pseudo-particle p is -1 - p).
    const int dm = static_cast<int>(Species::dark_matter);
    peer.pseudo = pseudo[static_cast<std::size_t>(r)];
    if (!peer.pseudo.empty()) {
      struct Entry {
        std::uint64_t key, id;
        std::int64_t what;
      };
      std::vector<Entry> entries;
      const auto ids = state_.particles[Species::dark_matter].ids();
      for (const std::size_t i : peer.send_particles[dm])
        entries.push_back({keys[dm][i], ids[i], static_cast<std::int64_t>(i)});
      for (std::size_t p = 0; p < peer.pseudo.size(); ++p) {
        const auto g = frame_.to_grid(peer.pseudo[p].position.data());
        entries.push_back({peano_hilbert_key(g[0], g[1], g[2]), peer.pseudo[p].id,
                           -1 - static_cast<std::int64_t>(p)});
      }
      std::sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) {
        return a.key != b.key ? a.key < b.key : a.id < b.id;
      });
      peer.dark_matter_order.clear();
      for (const Entry& e : entries) peer.dark_matter_order.push_back(e.what);
    }
    if (peer.send_cells.empty() && peer.receive_cells.empty()) continue;
    std::array<std::size_t, kNumSpecies> sending{}, receiving{};
    for (int s = 0; s < kNumSpecies; ++s) {
      sending[s] = peer.send_particles[s].size() + (s == dm ? peer.pseudo.size() : std::size_t{0});
      for (int c : peer.receive_cells)
        receiving[s] += cells_.cells[cells_.top_level[c]].count(static_cast<Species>(s));
    }
    peer.outbox.resize(halo_phases_.size());
    peer.inbox.resize(halo_phases_.size());
    for (std::size_t phase = 0; phase < halo_phases_.size(); ++phase) {
      peer.outbox[phase].assign(payload_size(static_cast<int>(phase), sending), 0.0);
      peer.inbox[phase].assign(payload_size(static_cast<int>(phase), receiving), 0.0);
    }
    peers_.push_back(std::move(peer));
  }
}

}  // namespace stardag
