#include "stardag/simulation.hpp"

#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "stardag/error.hpp"
#include "stardag/physics/gravity/timestep.hpp"
#include "stardag/physics/hydro/eos.hpp"
#include "stardag/physics/kinematics.hpp"
#include "stardag/tasks/step_graph.hpp"

namespace stardag {
namespace {

Tick step_length(std::int64_t bin) {
  return bin < 0 ? 0 : Timeline::step_ticks(static_cast<int>(bin));
}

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

// What SPH cannot start from: the contract's error, naming the first offending particle.
void check_gas(const ParticleStore& gas) {
  const auto mass = gas.real(Field::masses);
  const auto u = gas.real(Field::internal_energy);
  const auto rho = gas.real(Field::density);
  const auto ids = gas.ids();
  for (std::size_t i = 0; i < gas.size(); ++i) {
    if (!(mass[i] > 0.0))
      fail("initial conditions: gas particle {} has mass {}; SPH needs positive masses", ids[i],
           mass[i]);
    if (u[i] < 0.0)
      fail("initial conditions: gas particle {} has negative InternalEnergy {}", ids[i], u[i]);
    if (rho[i] < 0.0)
      fail("initial conditions: gas particle {} has negative Density {}", ids[i], rho[i]);
  }
}

template <typename Fn>
void for_each_in_cell(const Cell& cell, Particles& particles, Fn&& fn) {
  for (Species s : kAllSpecies) {
    const int k = static_cast<int>(s);
    for (std::size_t i = cell.begin[k]; i < cell.end[k]; ++i) fn(particles[s], i);
  }
}

}  // namespace

Simulation::Simulation(const Config& config, Snapshot initial, int threads)
    : state_(std::move(initial)),
      timeline_(config.real("time.begin"), config.real("time.end")),
      max_step_(config.real("time.max_step")),
      cell_max_particles_(static_cast<std::size_t>(config.integer("tasks.cell_max_particles"))),
      rebuild_interval_(config.integer("tasks.rebuild_interval")),
      threads_(threads) {
  if (config.boolean("ics.periodic")) periodic_box_ = state_.header.box_size;
  if (config.boolean("gravity.enabled")) gravity_.emplace(config, periodic_box_);
  if (config.boolean("hydro.enabled") && state_.particles[Species::gas].size() > 0) {
    check_gas(state_.particles[Species::gas]);
    hydro_.emplace(config, periodic_box_);
  }
  if (timeline_.bin_for(max_step_) < 0)
    config.fail_value("time.max_step", "is shorter than one tick of the timeline");
  for (ParticleStore& store : state_.particles.stores) {
    // No step yet: every particle is active at the start, with a step of length zero.
    std::fill(store.integer(Field::time_bin).begin(), store.integer(Field::time_bin).end(), -1);
    std::fill(store.integer(Field::step_begin).begin(), store.integer(Field::step_begin).end(), 0);
  }
  rebuild();
}

Simulation::~Simulation() = default;

void Simulation::rebuild() {
  frame_ = make_frame(state_.particles, periodic_box_);
  const auto keys = sort_by_key(state_.particles, frame_);
  cells_ = build_cell_tree(state_.particles, keys, frame_, cell_max_particles_);
  const int n = state_.particles.total() == 0 ? 0 : static_cast<int>(cells_.top_level.size());
  for (auto& seconds : cell_sph_seconds_) seconds.assign(n, 0.0);
  cell_totals_.assign(n, Totals{});
  cell_moved_.assign(n, 0.0);
  cell_active_.assign(n, 0);
  cell_next_tick_.assign(n, kTimelineTicks);
  for (int c = 0; c < n; ++c) {
    Tick next = kTimelineTicks;
    for_each_in_cell(cells_.cells[cells_.top_level[c]], state_.particles,
                     [&](ParticleStore& store, std::size_t i) {
                       next = std::min(next, store.integer(Field::step_begin)[i] +
                                                 step_length(store.integer(Field::time_bin)[i]));
                     });
    cell_next_tick_[c] = next;
  }
  if (gravity_) gravity_->reset(cells_, frame_);
  if (hydro_) hydro_->reset(cells_, state_.particles[Species::gas].size());
  graph_ = std::make_unique<tasks::TaskGraph>(profiler_);
  tasks::StepGraphOptions options;
  options.gravity = gravity_.has_value();
  options.hydro = hydro_.has_value();
  tasks::build_step_graph(*graph_, n, options,
                          [this](tasks::TaskKind kind, int cell) { return make_body(kind, cell); });
  steps_since_rebuild_ = 0;
}

bool Simulation::rebuild_due() const {
  int due = steps_since_rebuild_ >= rebuild_interval_;
  for (std::size_t c = 0; c < cell_moved_.size() && !due; ++c)
    due = cell_moved_[c] > 0.5 * cells_.cells[cells_.top_level[c]].side;
  int any = 0;
  MPI_Allreduce(&due, &any, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  return any != 0;
}

// The SPH tasks keep their core time per cell (written by the cell's own task), for the
// benchmark figures of the run summary; a clock read costs ~25 ns against microseconds of work.
template <typename Fn>
tasks::TaskGraph::Body Simulation::timed_sph(int slot, int cell, Fn&& body) {
  return [this, slot, cell, body = std::forward<Fn>(body)] {
    const auto start = std::chrono::steady_clock::now();
    const std::uint64_t n = body();
    cell_sph_seconds_[slot][cell] +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return n;
  };
}

tasks::TaskGraph::Body Simulation::make_body(tasks::TaskKind kind, int cell) {
  using tasks::TaskKind;
  switch (kind) {
    case TaskKind::drift:
      return [this, cell] { return drift_cell(cell); };
    case TaskKind::gravity_tree:
      return [this, cell] { return gravity_->build_cell(cell, state_.particles); };
    case TaskKind::gravity_top:
      return [this] {
        gravity_->build_top(state_.particles);
        return std::uint64_t{1};
      };
    case TaskKind::gravity:
      return [this, cell] { return gravity_cell(cell); };
    case TaskKind::density:
      return timed_sph(0, cell, [this, cell] { return density_cell(cell); });
    case TaskKind::ghost:
      return timed_sph(1, cell, [this, cell] { return ghost_cell(cell); });
    case TaskKind::force:
      return timed_sph(2, cell, [this, cell] { return force_cell(cell); });
    case TaskKind::limiter:
      return timed_sph(3, cell, [this, cell] { return limiter_cell(cell); });
    case TaskKind::kick2:
      return [this, cell] { return kick2_cell(cell); };
    case TaskKind::statistics:
      return [this, cell] { return statistics_cell(cell); };
    case TaskKind::time_step:
      return [this, cell] { return time_step_cell(cell); };
    case TaskKind::kick1:
      return [this, cell] { return kick1_cell(cell); };
    default:
      return nullptr;
  }
}

bool Simulation::active(const ParticleStore& store, std::size_t i) const {
  return store.integer(Field::step_begin)[i] + step_length(store.integer(Field::time_bin)[i]) ==
         now_;
}

double Simulation::step_middle_time(const ParticleStore& store, std::size_t i) const {
  const Tick begin = store.integer(Field::step_begin)[i];
  const double t0 = timeline_.time(begin);
  return t0 + 0.5 * (timeline_.time(begin + step_length(store.integer(Field::time_bin)[i])) - t0);
}

double Simulation::max_step_of(const ParticleStore& store, std::size_t i) const {
  double dt = max_step_;
  if (gravity_) {
    const std::array<double, 3> a = total_acceleration(store, i);
    dt = std::min(dt, physics::gravity::gravity_timestep(
                          gravity_->timestep_eta(), gravity_->softening(store.species()),
                          std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])));
  }
  if (hydro_ && store.species() == Species::gas) dt = std::min(dt, hydro_->courant_step(store, i));
  return dt;
}

std::array<double, 3> Simulation::total_acceleration(const ParticleStore& store,
                                                     std::size_t i) const {
  const double* g = &store.real(Field::acceleration)[3 * i];
  if (!hydro_ || store.species() != Species::gas) return {g[0], g[1], g[2]};
  const double* h = &store.real(Field::hydro_acceleration)[3 * i];
  return {g[0] + h[0], g[1] + h[1], g[2] + h[2]};
}

void Simulation::kick_particle(ParticleStore& store, std::size_t i, double dt) const {
  const std::array<double, 3> a = total_acceleration(store, i);
  physics::kick(&store.real(Field::velocities)[3 * i], a.data(), dt);
  if (!hydro_ || store.species() != Species::gas) return;
  // Entropy is kicked like the velocity (Gadget-2), but never by more than halving it in one
  // half step: a large viscous cooling rate from a noisy force must not make it negative.
  double& entropy = store.real(Field::entropy)[i];
  const double change = store.real(Field::entropy_rate)[i] * dt;
  entropy = change > -0.5 * entropy ? entropy + change : 0.5 * entropy;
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
  return hydro_->limiter_cell(c, state_.particles[Species::gas]);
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
  std::uint64_t work = 0;
  if (hydro_) {
    // Predictions and the gas box are needed every step, the first (dt = 0) included.
    const double t = timeline_.time(now_);
    ParticleStore& gas = state_.particles[Species::gas];
    hydro_->predict_cell(c, gas, dt, [&](std::size_t i) { return t - step_middle_time(gas, i); });
    work = cell.count(Species::gas);
  }
  if (dt == 0.0) return work;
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
  return cell.count();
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
                     if (gravity_) totals.e_pot += 0.5 * m * potential_now(store, i);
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

double Simulation::potential_now(const ParticleStore& store, std::size_t i) const {
  const double phi = store.real(Field::potential)[i];
  if (active(store, i)) return phi;
  // Computed at the start of the particle's step. The total potential energy W changes at
  // dW/dt = -sum_j m_j a_j . v_j, twice what the particle's own motion through the field
  // contributes to its potential (the rest comes from the others' motion); predicting each
  // potential with twice its own term makes the sum first-order exact when most of the
  // particles sleep, as they do on the rows where this matters.
  const double begin = timeline_.time(store.integer(Field::step_begin)[i]);
  const double elapsed = timeline_.time(now_) - begin;
  const double at = begin + 0.5 * elapsed;  // the velocity over [begin, now]
  const double lag = at - step_middle_time(store, i);
  const double* v = &store.real(Field::velocities)[3 * i];
  const double* g = &store.real(Field::acceleration)[3 * i];
  const std::array<double, 3> a = total_acceleration(store, i);
  double g_dot_v = 0.0;
  for (int k = 0; k < 3; ++k) g_dot_v += g[k] * (v[k] + a[k] * lag);
  return phi - 2.0 * g_dot_v * elapsed;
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
  if (hydro_) apply_wake_ups(c);
  if (cell_active_[c] == 0) return 0;
  const double t = timeline_.time(now_);
  std::uint64_t n = 0;
  for_each_in_cell(cell, state_.particles, [&](ParticleStore& store, std::size_t i) {
    if (store.integer(Field::step_begin)[i] != now_) return;
    kick_particle(store, i, step_middle_time(store, i) - t);
    ++n;
  });
  return n;
}

void Simulation::apply_wake_ups(int c) {
  const Cell& cell = cells_.cells[cells_.top_level[c]];
  const int g = static_cast<int>(Species::gas);
  ParticleStore& gas = state_.particles[Species::gas];
  auto bins = gas.integer(Field::time_bin);
  auto begins = gas.integer(Field::step_begin);
  bool changed = false;
  for (std::size_t i = cell.begin[g]; i < cell.end[g]; ++i) {
    const int bin = hydro_->wake_bin(i);
    if (bin < 0) continue;
    changed = true;
    if (begins[i] == now_) {  // active: its new step just becomes shorter
      bins[i] = bin;
      continue;
    }
    // A sleeping particle: its step is cut to end at the next tick of the shorter bin, and its
    // opening kick corrected to the middle of that step (as SWIFT's limiter does), with the
    // acceleration and entropy rate of its last force computation.
    const double old_middle = step_middle_time(gas, i);
    const Tick length = Timeline::step_ticks(bin);
    const Tick end = (now_ / length + 1) * length;
    bins[i] = bin;
    begins[i] = end - length;
    kick_particle(gas, i, step_middle_time(gas, i) - old_middle);
  }
  hydro_->note_wake_ups(c, changed);
  if (!changed) return;
  Tick next = kTimelineTicks;
  for_each_in_cell(cell, state_.particles, [&](ParticleStore& store, std::size_t i) {
    next = std::min(
        next, store.integer(Field::step_begin)[i] + step_length(store.integer(Field::time_bin)[i]));
  });
  cell_next_tick_[c] = next;
}

Tick Simulation::next_tick() const {
  Tick local = kTimelineTicks;
  for (Tick t : cell_next_tick_) local = std::min(local, t);
  Tick global = local;
  MPI_Allreduce(&local, &global, 1, MPI_INT64_T, MPI_MIN, MPI_COMM_WORLD);
  return global;
}

StepReport Simulation::step_to(Tick tick, bool trace) {
  const auto start = std::chrono::steady_clock::now();
  if (steps_ > 0 && rebuild_due()) rebuild();
  const double previous = timeline_.time(now_);
  now_ = tick;
  if (trace) {
    int rank = 0;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    profiler_.begin_step(steps_, threads_, rank);
  }
  if (hydro_) hydro_->begin_step(now_);
  graph_->run();
  if (trace) last_trace_ = profiler_.end_step();
  drifted_to_ = now_;
  ++steps_;
  ++steps_since_rebuild_;

  StepReport report;
  report.step = steps_ - 1;
  report.time = timeline_.time(now_);
  report.dt = report.time - previous;
  // Cell sums in cell order, then over ranks: the same figures for any number of threads.
  Totals local;
  long long active = 0;
  for (std::size_t c = 0; c < cell_totals_.size(); ++c) {
    const Totals& t = cell_totals_[c];
    local.e_kin += t.e_kin;
    local.e_therm += t.e_therm;
    local.e_pot += t.e_pot;
    for (int k = 0; k < 3; ++k) local.momentum[k] += t.momentum[k];
    local.mass += t.mass;
    active += static_cast<long long>(cell_active_[c]);
    if (hydro_) {
      for (int k = 0; k < 4; ++k) {
        sph_task_seconds_[k] += cell_sph_seconds_[k][c];
        cell_sph_seconds_[k][c] = 0.0;
      }
      const HydroCellWork& w = hydro_->work(static_cast<int>(c));
      hydro_work_.density_evaluations += w.density_evaluations;
      hydro_work_.density_pairs += w.density_pairs;
      hydro_work_.force_pairs += w.force_pairs;
      hydro_work_.iterations_in_ghost += w.iterations_in_ghost;
    }
  }
  double send[8] = {local.e_kin,       local.e_therm,     local.e_pot, local.momentum[0],
                    local.momentum[1], local.momentum[2], local.mass,  static_cast<double>(active)};
  double sum[8];
  MPI_Allreduce(send, sum, 8, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
  report.totals = {sum[0], sum[1], sum[2], {sum[3], sum[4], sum[5]}, sum[6]};
  report.active = static_cast<long long>(sum[7]);
  updates_ += report.active;
  report.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

Snapshot Simulation::snapshot_now() const {
  Snapshot out = state_;
  out.header.time = timeline_.time(now_);
  const double t = timeline_.time(now_);
  if (hydro_) {  // Acceleration is the total: gravity plus SPH
    ParticleStore& gas = out.particles[Species::gas];
    auto acc = gas.real(Field::acceleration);
    const auto sph = gas.real(Field::hydro_acceleration);
    for (std::size_t k = 0; k < acc.size(); ++k) acc[k] += sph[k];
  }
  for (ParticleStore& store : out.particles.stores) {
    auto vel = store.real(Field::velocities);
    const auto acc = store.real(Field::acceleration);
    auto step = store.real(Field::time_step);
    for (std::size_t i = 0; i < store.size(); ++i) {
      if (!active(store, i)) {
        const double lag = t - step_middle_time(store, i);
        for (int k = 0; k < 3; ++k) vel[3 * i + k] += acc[3 * i + k] * lag;
      }
      step[i] = static_cast<double>(step_length(store.integer(Field::time_bin)[i])) *
                timeline_.tick_length();
    }
  }
  return out;
}

}  // namespace stardag
