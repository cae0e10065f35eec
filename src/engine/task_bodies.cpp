// The bodies of the step's tasks: the work of one cell per kind, timed for the domain costs.
#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "simulation_detail.hpp"
#include "stardag/error.hpp"
#include "stardag/halo.hpp"
#include "stardag/physics/gravity/timestep.hpp"
#include "stardag/physics/hydro/eos.hpp"
#include "stardag/physics/kinematics.hpp"
#include "stardag/simulation.hpp"
#include "stardag/tasks/step_graph.hpp"

namespace stardag {

// Tasks keep their core time per kind and cell (each slot written by its one task): the cost
// the domain decomposition balances, and the benchmark figures of the run summary; a clock
// read costs ~25 ns against microseconds of work.
template <typename Fn>
tasks::TaskGraph::Body Simulation::timed(tasks::TaskKind kind, int cell, Fn&& body) {
  return [this, kind, cell, body = std::forward<Fn>(body)] {
    const auto start = std::chrono::steady_clock::now();
    const std::uint64_t n = body();
    cell_seconds_[static_cast<int>(kind)][cell] +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    cell_counts_[static_cast<int>(kind)][cell] += static_cast<double>(n);
    return n;
  };
}

tasks::TaskGraph::Body Simulation::make_body(tasks::TaskKind kind, int cell) {
  using tasks::TaskKind;
  switch (kind) {
    case TaskKind::drift:
      return timed(kind, cell, [this, cell] { return drift_cell(cell); });
    case TaskKind::gravity_tree:
      return timed(kind, cell,
                   [this, cell] { return gravity_->build_cell(cell, state_.particles); });
    case TaskKind::gravity_top:
      return [this] {
        gravity_->build_top(state_.particles);
        return std::uint64_t{1};
      };
    case TaskKind::gravity:
      return timed(kind, cell, [this, cell] { return gravity_cell(cell); });
    case TaskKind::density:
      return timed(kind, cell, [this, cell] { return density_cell(cell); });
    case TaskKind::ghost:
      return timed(kind, cell, [this, cell] { return ghost_cell(cell); });
    case TaskKind::force:
      return timed(kind, cell, [this, cell] { return force_cell(cell); });
    case TaskKind::limiter:
      return timed(kind, cell, [this, cell] { return limiter_cell(cell); });
    case TaskKind::kick2:
      return timed(kind, cell, [this, cell] { return kick2_cell(cell); });
    case TaskKind::statistics:
      return timed(kind, cell, [this, cell] { return statistics_cell(cell); });
    case TaskKind::time_step:
      return timed(kind, cell, [this, cell] { return time_step_cell(cell); });
    case TaskKind::kick1:
      return timed(kind, cell, [this, cell] { return kick1_cell(cell); });
    case TaskKind::import_positions:
      return [this, cell] { return unpack(peer_of(cell), 0); };
    case TaskKind::import_densities:
      return [this, cell] { return unpack(peer_of(cell), 1); };
    case TaskKind::import_bins:
      return [this, cell] { return unpack(peer_of(cell), 2); };
    default:
      return nullptr;
  }
}

std::uint64_t Simulation::density_cell(int c) {
  ParticleStore& gas = state_.particles[Species::gas];
  return hydro_->density_cell(c, gas, [&](std::size_t i) { return active(gas, i); });
}

std::uint64_t Simulation::ghost_cell(int c) {
  return hydro_->ghost_cell(c, state_.particles[Species::gas], steps_ == 0);
}

std::uint64_t Simulation::force_cell(int c) {
  ParticleStore& gas = state_.particles[Species::gas];
  return hydro_->force_cell(c, gas, [&](std::size_t i) { return active(gas, i); });
}

std::uint64_t Simulation::limiter_cell(int c) {
  return hydro_->limiter_cell(c, state_.particles[Species::gas], timeline_);
}

std::uint64_t Simulation::gravity_cell(int c) {
  if (cell_next_tick_[c] != now_) return 0;
  return gravity_->walk_cell(
      c, state_.particles, steps_ == 0,
      [this](const ParticleStore& store, std::size_t i) { return active(store, i); });
}

std::uint64_t Simulation::drift_cell(int c) {
  const Cell& cell = cells_.cells[cells_.top_level[c]];
  const double dt = timeline_.time(now_) - timeline_.time(drifted_to_);
  if (dt != 0.0) {
    double fastest = 0.0;
    for (Species s : kAllSpecies) {
      const int k = static_cast<int>(s);
      ParticleStore& store = state_.particles[s];
      const std::size_t b = cell.begin[k], e = cell.end[k];
      if (b == e) continue;
      const auto pos = store.real(Field::coordinates).subspan(3 * b, 3 * (e - b));
      const auto vel = store.real(Field::velocities).subspan(3 * b, 3 * (e - b));
      physics::drift(pos, vel, dt, periodic_box_);
      fastest = std::max(fastest, physics::max_speed(vel));
    }
    cell_moved_[c] += fastest * dt;
  }
  if (hydro_) {
    // Predictions and the gas boxes (of the drifted positions) are needed every step, the
    // first (dt = 0) included.
    const double t = timeline_.time(now_);
    ParticleStore& gas = state_.particles[Species::gas];
    hydro_->predict_cell(
        c, gas, dt, [&](std::size_t i) { return t - step_middle_time(gas, i); },
        [&](std::size_t i) { return active(gas, i); });
  }
  return dt != 0.0 ? cell.count() : (hydro_ ? cell.count(Species::gas) : 0);
}

std::uint64_t Simulation::kick2_cell(int c) {
  cell_active_[c] = 0;
  if (cell_next_tick_[c] != now_) return 0;
  const double t = timeline_.time(now_);
  std::uint64_t n = 0;
  for_each_in_cell(cells_.cells[cells_.top_level[c]], state_.particles,
                   [&](ParticleStore& store, std::size_t i) {
                     if (!active(store, i)) return;
                     kick_particle(store, i, t - step_middle_time(store, i));
                     ++n;
                   });
  cell_active_[c] = n;
  return n;
}

std::uint64_t Simulation::statistics_cell(int c) {
  // Velocities of particles between kicks are predicted to now; those just kicked are there.
  const double t = timeline_.time(now_);
  Totals totals;
  for_each_in_cell(cells_.cells[cells_.top_level[c]], state_.particles,
                   [&](ParticleStore& store, std::size_t i) {
                     const double m = store.real(Field::masses)[i];
                     const double* v = &store.real(Field::velocities)[3 * i];
                     const std::array<double, 3> a = total_acceleration(store, i);
                     const double lag = active(store, i) ? 0.0 : t - step_middle_time(store, i);
                     double v2 = 0.0;
                     for (int k = 0; k < 3; ++k) {
                       const double vk = v[k] + a[k] * lag;
                       v2 += vk * vk;
                       totals.momentum[k] += m * vk;
                     }
                     totals.e_kin += 0.5 * m * v2;
                     totals.mass += m;
                     totals.particles += 1.0;
                     if (gravity_) {
                       // Exact on the rows where every particle is active, the only rows
                       // that use it (potential_energy_row).
                       totals.e_pot += 0.5 * m * store.real(Field::potential)[i];
                       const double* g = &store.real(Field::acceleration)[3 * i];
                       double power = 0.0;
                       for (int k = 0; k < 3; ++k) power += g[k] * (v[k] + a[k] * lag);
                       totals.gravity_power += m * power;
                     }
                     if (hydro_ && store.species() == Species::gas) {
                       // u of the entropy predicted to now (Gadget-2 writes the same).
                       const double entropy =
                           store.real(Field::entropy)[i] + store.real(Field::entropy_rate)[i] * lag;
                       store.real(Field::internal_energy)[i] =
                           hydro_->internal_energy(i, entropy, store.real(Field::density)[i]);
                     }
                     if (store.has(Field::internal_energy))
                       totals.e_therm += m * store.real(Field::internal_energy)[i];
                   });
  cell_totals_[c] = totals;
  return cells_.cells[cells_.top_level[c]].count();
}

std::uint64_t Simulation::time_step_cell(int c) {
  // Bins of the gas, changed or not, are what the limiters nearby compare with.
  const auto note_bins = [&] {
    if (hydro_) hydro_->note_bins(c, state_.particles[Species::gas]);
  };
  if (cell_active_[c] == 0) {
    note_bins();
    return 0;
  }
  const int largest = Timeline::largest_bin_at(now_);
  Tick next = kTimelineTicks;
  for_each_in_cell(
      cells_.cells[cells_.top_level[c]], state_.particles,
      [&](ParticleStore& store, std::size_t i) {
        auto bins = store.integer(Field::time_bin);
        auto begins = store.integer(Field::step_begin);
        if (active(store, i)) {
          const double dt = max_step_of(store, i);
          const int bin = timeline_.bin_for(dt);
          if (bin < 0)
            fail("particle {} ({}): its time step {:g} is shorter than one tick of the timeline",
                 store.ids()[i], species_name(store.species()), dt);
          bins[i] = std::min(bin, largest);
          begins[i] = now_;
        }
        next = std::min(next, begins[i] + step_length(bins[i]));
      });
  cell_next_tick_[c] = next;
  note_bins();
  return cell_active_[c];
}

std::uint64_t Simulation::kick1_cell(int c) {
  const Cell& cell = cells_.cells[cells_.top_level[c]];
  // A sleeper woken onto a step that starts now needs its opening kick even in a cell where
  // no step ended now.
  const bool woken_now = hydro_ && apply_wake_ups(c);
  if (cell_active_[c] == 0 && !woken_now) return 0;
  const double t = timeline_.time(now_);
  std::uint64_t n = 0;
  for_each_in_cell(cell, state_.particles, [&](ParticleStore& store, std::size_t i) {
    if (store.integer(Field::step_begin)[i] != now_) return;
    kick_particle(store, i, step_middle_time(store, i) - t);
    ++n;
  });
  return n;
}

bool Simulation::apply_wake_ups(int c) {
  const Cell& cell = cells_.cells[cells_.top_level[c]];
  const int g = static_cast<int>(Species::gas);
  ParticleStore& gas = state_.particles[Species::gas];
  auto bins = gas.integer(Field::time_bin);
  auto begins = gas.integer(Field::step_begin);
  auto woken_at = gas.integer(Field::woken_at);
  bool changed = false, starts_now = false;
  for (std::size_t i = cell.begin[g]; i < cell.end[g]; ++i) {
    const int bin = hydro_->wake_bin(i);
    if (bin < 0) continue;
    changed = true;
    woken_at[i] = now_;       // the limiters of the next step check their gas against it
    if (begins[i] == now_) {  // active: its new step just becomes shorter
      bins[i] = bin;
      continue;
    }
    // A sleeping particle: its step is cut to end at the next tick of the shorter bin, and its
    // opening kick corrected to the middle of that step (as SWIFT's limiter does), with the
    // acceleration and entropy rate of its last force computation. When the new step starts
    // now, the opening kick below gives its first half: the correction then stops at now.
    const double old_middle = step_middle_time(gas, i);
    const Tick length = Timeline::step_ticks(bin);
    const Tick end = (now_ / length + 1) * length;
    bins[i] = bin;
    begins[i] = end - length;
    starts_now = starts_now || begins[i] == now_;
    const double opened_to = begins[i] == now_ ? timeline_.time(now_) : step_middle_time(gas, i);
    kick_particle(gas, i, opened_to - old_middle);
  }
  if (!changed) return false;
  Tick next = kTimelineTicks;
  for_each_in_cell(cell, state_.particles, [&](ParticleStore& store, std::size_t i) {
    next = std::min(
        next, store.integer(Field::step_begin)[i] + step_length(store.integer(Field::time_bin)[i]));
  });
  cell_next_tick_[c] = next;
  return starts_now;
}

}  // namespace stardag
