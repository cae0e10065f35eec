// The bodies of the step's tasks: the work of one cell per kind, timed for the domain costs.
#include <algorithm>
#include <chrono>
#include <cmath>

#include "simulation_detail.hpp"
#include "stardag/error.hpp"
#include "stardag/physics/kinematics.hpp"
#include "stardag/simulation.hpp"

namespace stardag {

// Tasks keep their core time per kind and cell (each slot written by its one task): the cost
// the domain decomposition balances, and the benchmark figures of the run summary; a clock
// read costs ~25 ns against microseconds of work.
template <typename Fn>
tasks::TaskGraph::Body Simulation::timed(tasks::TaskKind kind, int cell, Fn&& body) {
  return [this, kind, cell, body = std::forward<Fn>(body)] {
    const auto start = std::chrono::steady_clock::now();
    const std::uint64_t n = body();
    cell_seconds_[static_cast<std::size_t>(kind)][cell] +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    cell_counts_[static_cast<std::size_t>(kind)][cell] += static_cast<double>(n);
    return n;
  };
}

tasks::TaskGraph::Body Simulation::make_body(tasks::TaskKind kind, int cell) {
  const tasks::EngineKinds& engine = kinds_.engine();
  if (kind == engine.drift) return timed(kind, cell, [this, cell] { return drift_cell(cell); });
  if (kind == engine.kick2) return timed(kind, cell, [this, cell] { return kick2_cell(cell); });
  if (kind == engine.statistics)
    return timed(kind, cell, [this, cell] { return statistics_cell(cell); });
  if (kind == engine.time_step)
    return timed(kind, cell, [this, cell] { return time_step_cell(cell); });
  if (kind == engine.kick1) return timed(kind, cell, [this, cell] { return kick1_cell(cell); });
  const tasks::TaskKindInfo& info = kinds_.info(kind);
  // The halo's imports are the engine's, with the columns the modules name (halo_payloads.cpp).
  if (info.per == tasks::Per::peer && info.name.starts_with("import_")) {
    const int phase = halo_phase(std::string_view(info.name).substr(7));
    return [this, cell, phase] { return unpack(peer_of(cell), phase); };
  }
  Module* module =
      info.module >= 0 ? module_of_table_[static_cast<std::size_t>(info.module)] : nullptr;
  if (!module) return nullptr;
  tasks::TaskGraph::Body body = module->make_body(kind, info.name, cell);
  // A cell's tasks keep their seconds and counts for the domain costs.
  if (body && info.per == tasks::Per::cell) return timed(kind, cell, std::move(body));
  return body;
}

double Simulation::max_step_of(const ParticleStore& store, std::size_t i) const {
  double dt = max_step_;
  for (const auto& module : modules_) dt = std::min(dt, module->max_step(store, i));
  return dt;
}

std::uint64_t Simulation::drift_cell(int c) {
  const Cell& cell = cells_.cells[cells_.top_level[c]];
  const double dt = integrator_.drift_interval(drifted_to_);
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
  std::uint64_t n = dt != 0.0 ? cell.count() : 0;
  for (const auto& module : modules_) n = std::max(n, module->after_drift(c, dt));
  return n;
}

std::uint64_t Simulation::kick2_cell(int c) {
  cell_active_[c] = 0;
  if (cell_next_tick_[c] != now_) return 0;
  std::uint64_t n = 0;
  for_each_in_cell(cells_.cells[cells_.top_level[c]], state_.particles,
                   [&](ParticleStore& store, std::size_t i) {
                     if (!integrator_.active(store, i)) return;
                     integrator_.closing_kick(store, i);
                     ++n;
                   });
  cell_active_[c] = n;
  return n;
}

std::uint64_t Simulation::statistics_cell(int c) {
  // Velocities of particles between kicks are predicted to now; those just kicked are there.
  const Cell& cell = cells_.cells[cells_.top_level[c]];
  Totals totals;
  for_each_in_cell(cell, state_.particles, [&](ParticleStore& store, std::size_t i) {
    const double m = store.real(Field::masses)[i];
    const double* v = &store.real(Field::velocities)[3 * i];
    const std::array<double, 3> a = integrator_.acceleration(store, i);
    const double lag = integrator_.lag(store, i);
    double v2 = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double vk = v[k] + a[k] * lag;
      v2 += vk * vk;
      totals.momentum[k] += m * vk;
    }
    totals.e_kin += 0.5 * m * v2;
    totals.mass += m;
    totals.particles += 1.0;
  });
  // The modules' figures (potential energy; the gas's internal energies), then the thermal
  // energy of what they made.
  for (const auto& module : modules_) module->add_statistics(c, totals);
  for_each_in_cell(cell, state_.particles, [&](ParticleStore& store, std::size_t i) {
    if (store.has(Field::internal_energy))
      totals.e_therm += store.real(Field::masses)[i] * store.real(Field::internal_energy)[i];
  });
  cell_totals_[c] = totals;
  return cell.count();
}

std::uint64_t Simulation::time_step_cell(int c) {
  const auto note_bins = [&] {
    for (const auto& module : modules_) module->after_time_steps(c);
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
        if (integrator_.active(store, i)) {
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
  bool woken_now = false;
  for (const auto& module : modules_) {
    bool changed = false;
    woken_now = module->before_opening_kicks(c, changed) || woken_now;
    if (!changed) continue;
    cell_next_tick_[c] = next_step_end(cell, state_.particles);
  }
  if (cell_active_[c] == 0 && !woken_now) return 0;
  std::uint64_t n = 0;
  for_each_in_cell(cell, state_.particles, [&](ParticleStore& store, std::size_t i) {
    if (store.integer(Field::step_begin)[i] != now_) return;
    integrator_.opening_kick(store, i);
    ++n;
  });
  return n;
}

}  // namespace stardag
