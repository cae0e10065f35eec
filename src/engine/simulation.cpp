// Step control: the run's set-up, one step (the graph run at the next tick where some
// particle's step ends) and its statistics row.
#include "stardag/simulation.hpp"

#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "stardag/error.hpp"
#include "stardag/modules/gravity_module.hpp"
#include "stardag/modules/hydro_module.hpp"
#include "stardag/modules/registry.hpp"

namespace stardag {

Simulation::Simulation(const Config& config, Snapshot initial, int threads)
    : kinds_(run_kinds(listed_modules(config))),
      state_(std::move(initial)),
      timeline_(config.real("time.begin"), config.real("time.end")),
      integrator_(timeline_),
      max_step_(config.real("time.max_step")),
      cell_max_particles_(static_cast<std::size_t>(config.integer("tasks.cell_max_particles"))),
      rebuild_interval_(config.integer("tasks.rebuild_interval")),
      domain_method_(config.string("domain.method")),
      balance_work_(config.string("domain.balance") == "work"),
      imbalance_threshold_(config.real("domain.imbalance_threshold")),
      domain_level_(static_cast<int>(config.integer("domain.level"))),
      memory_cap_(config.real("domain.memory_cap")),
      threads_(threads) {
  born_from_.fill(std::numeric_limits<std::size_t>::max());
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks_);
  // Not freed: MPI_Comm_free is collective, and a run that fails on one rank must not wait.
  MPI_Comm_dup(MPI_COMM_WORLD, &comm_);
  if (ranks_ > 1) messages_ = std::make_unique<tasks::MessageThread>(comm_);
  if (config.boolean("ics.periodic")) periodic_box_ = state_.header.box_size;
  unsigned long long gas = state_.particles[Species::gas].size();
  RunFacts facts;
  MPI_Allreduce(&gas, &facts.gas_particles, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  const ModuleContext context{.particles = state_.particles,
                              .cells = cells_,
                              .integrator = integrator_,
                              .timeline = timeline_,
                              .cell_next_tick = cell_next_tick_,
                              .steps = steps_,
                              .periodic_box = periodic_box_,
                              .births = births_};
  const std::vector<bool> listed = listed_modules(config);
  for (std::size_t m = 0; m < registered_modules().size(); ++m) {
    const ModuleEntry& entry = registered_modules()[m];
    const bool wanted = entry.wanted(config, facts);
    if (wanted && !listed[m])
      fail("internal: module {} is on but its kinds are not listed", entry.kinds().module);
    if (!listed[m]) continue;  // not in the kinds table
    if (!wanted) {
      module_of_table_.push_back(nullptr);
      continue;
    }
    // The module's own fields exist only in the runs that turn it on.
    if (entry.fields)
      for (const FieldInfo& f : entry.fields())
        for (ParticleStore& store : state_.particles.stores) store.request(field_named(f.name));
    modules_.push_back(entry.make(config, context, integrator_));
    module_of_table_.push_back(modules_.back().get());
    if (auto* g = dynamic_cast<GravityModule*>(modules_.back().get())) gravity_ = &g->solver();
    if (auto* h = dynamic_cast<HydroModule*>(modules_.back().get())) hydro_ = &h->solver();
    spawning_ = spawning_ || (entry.spawns && entry.spawns(config));
  }
  for (const auto& module : modules_) {
    module->statistics_offset = static_cast<int>(statistics_columns_.size());
    for (std::string& column : module->statistics_columns())
      statistics_columns_.push_back(std::move(column));
  }
  if (statistics_columns_.size() > static_cast<std::size_t>(Totals::kMaxModuleColumns))
    fail("internal: the modules declare {} statistics columns, room for {}",
         statistics_columns_.size(), Totals::kMaxModuleColumns);
  for (const tasks::TaskKindInfo& info : kinds_.all()) {
    const bool on = info.module < 0 || module_of_table_[static_cast<std::size_t>(info.module)];
    if (on && info.per == tasks::Per::peer && info.name.starts_with("import_"))
      halo_phases_.push_back(info.name.substr(7));
  }
  if (timeline_.bin_for(max_step_) < 0)
    config.fail_value("time.max_step", "is shorter than one tick of the timeline");
  cell_seconds_.resize(kinds_.size());
  kind_seconds_.assign(kinds_.size(), 0.0);
  cell_counts_.resize(kinds_.size());
  for (ParticleStore& store : state_.particles.stores) {
    // No step yet: every particle is active at the start, with a step of length zero.
    std::fill(store.integer(Field::time_bin).begin(), store.integer(Field::time_bin).end(), -1);
    std::fill(store.integer(Field::step_begin).begin(), store.integer(Field::step_begin).end(), 0);
  }
  auto woken_at = state_.particles[Species::gas].integer(Field::woken_at);
  std::fill(woken_at.begin(), woken_at.end(), -1);
  // The gas's cooling and star-formation columns serve no module yet, and snapshots hold
  // them only with that physics on: freed (32 bytes per particle).
  for (const Field f : {Field::electron_abundance, Field::neutral_hydrogen_abundance,
                        Field::star_formation_rate, Field::metallicity})
    state_.particles[Species::gas].drop(f);
  // The gas's initial masses and spawn counts serve the births (a spawning module): its
  // children's masses and IDs. Columns on request: runs without births never allocate them.
  if (spawning_) {
    ParticleStore& gas_store = state_.particles[Species::gas];
    gas_store.request(Field::initial_mass);
    gas_store.request(Field::spawn_count);
    const auto mass = gas_store.real(Field::masses);
    const auto mass_at_start = gas_store.real(Field::initial_mass);
    for (std::size_t i = 0; i < gas_store.size(); ++i) mass_at_start[i] = mass[i];
  }
  stable_keys_ = ranks_ > 1 && !gravity_;
  rebuild(true);
  if (hydro_ && guess_missing_smoothing_lengths(config.real("hydro.neighbours"))) rebuild(true);
}

Simulation::~Simulation() = default;

// A cell's work this step at nominal unit costs (seconds on this project's test machine), from
// counts that do not depend on timing: the neighbour pairs of its density and force loops,
// its gravity interactions, and the particles its per-particle tasks touched. Balancing on it
// makes the decomposition, and so the run, the same each time on the same ranks.
double Simulation::nominal_work(std::size_t c) {
  constexpr double kPairSeconds = 3e-8, kInteractionSeconds = 1e-8, kParticleSeconds = 2e-8;
  // Counts summed first (exact in a double), then costed: the same whatever the kinds' order.
  double particles = 0.0;
  for (const tasks::TaskKindInfo& info : kinds_.all())
    if (info.costs_particles) particles += cell_counts_[static_cast<std::size_t>(info.kind)][c];
  double work = kParticleSeconds * particles;
  if (gravity_)
    work +=
        kInteractionSeconds * static_cast<double>(gravity_->take_interactions(static_cast<int>(c)));
  if (hydro_) {
    const HydroCellWork& w = hydro_->work(static_cast<int>(c));
    work += kPairSeconds * static_cast<double>(w.density_pairs + w.force_pairs);
  }
  return work;
}

Tick Simulation::next_tick() const {
  Tick local = kTimelineTicks;
  for (Tick t : cell_next_tick_) local = std::min(local, t);
  Tick global = local;
  MPI_Allreduce(&local, &global, 1, MPI_INT64_T, MPI_MIN, MPI_COMM_WORLD);
  return global;
}

// The potential energy of a statistics row. When every particle is active their potentials
// are all of this step and the sum is exact. In between, most potentials are of earlier
// steps, and predicting each from its own motion miscounts the pairs of a sleeping and an
// active particle (Evrard 4224 particles: 0.9% of E during the collapse); instead the row
// continues the last exact sum with dW/dt = -sum m a . v, integrated by the trapezoid rule
// over the steps since (0.17% there; the rows' total energy then stays within 0.59% of the
// start instead of 1.13%).
double Simulation::potential_energy_row(const StepReport& report) {
  const double power = report.totals.gravity_power;
  if (static_cast<double>(report.active) == report.totals.particles) {
    potential_row_ = report.totals.e_pot;
  } else {
    potential_row_ -= 0.5 * (gravity_power_row_ + power) * report.dt;
  }
  gravity_power_row_ = power;
  return potential_row_;
}

StepReport Simulation::step_to(Tick tick, bool trace) {
  const auto start = std::chrono::steady_clock::now();
  if (steps_ > 0)
    if (const int due = rebuild_due()) rebuild(due == 2);
  const double previous = timeline_.time(now_);
  now_ = tick;
  integrator_.set_now(now_);
  if (stable_keys_) note_order_leaf_motion();
  if (trace) {
    int rank = 0;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    profiler_.begin_step(steps_, threads_, rank);
  }
  for (const auto& module : modules_) module->begin_step(now_);
  graph_->run();
  if (messages_ && messages_->failed()) fail("halo exchange: {}", messages_->error());
  if (trace) last_trace_ = profiler_.end_step();
  drifted_to_ = now_;
  ++steps_;
  ++steps_since_rebuild_;
  ++steps_since_rekey_;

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
    local.gravity_power += t.gravity_power;
    local.particles += t.particles;
    for (std::size_t k = 0; k < statistics_columns_.size(); ++k) local.module[k] += t.module[k];
    active += static_cast<long long>(cell_active_[c]);
    for (std::size_t k = 0; k < cell_seconds_.size(); ++k) kind_seconds_[k] += cell_seconds_[k][c];
    if (!balance_work_)
      for (const auto& seconds : cell_seconds_) cell_cost_[c] += seconds[c];
    else
      cell_cost_[c] += nominal_work(c);
    for (auto& seconds : cell_seconds_) seconds[c] = 0.0;
    for (auto& counts : cell_counts_) counts[c] = 0.0;
    if (hydro_) {
      const HydroCellWork& w = hydro_->work(static_cast<int>(c));
      hydro_work_.density_evaluations += w.density_evaluations;
      hydro_work_.density_pairs += w.density_pairs;
      hydro_work_.force_pairs += w.force_pairs;
      hydro_work_.iterations_in_ghost += w.iterations_in_ghost;
    }
  }
  std::vector<double> send = {
      local.e_kin,         local.e_therm,     local.e_pot, local.momentum[0],
      local.momentum[1],   local.momentum[2], local.mass,  static_cast<double>(active),
      local.gravity_power, local.particles};
  const std::size_t engine_sums = send.size();
  for (std::size_t k = 0; k < statistics_columns_.size(); ++k) send.push_back(local.module[k]);
  std::vector<double> sum(send.size());
  MPI_Allreduce(send.data(), sum.data(), static_cast<int>(send.size()), MPI_DOUBLE, MPI_SUM,
                MPI_COMM_WORLD);
  report.totals = {sum[0], sum[1], sum[2], {sum[3], sum[4], sum[5]}, sum[6], sum[8], sum[9]};
  for (std::size_t k = 0; k < statistics_columns_.size(); ++k)
    report.totals.module[k] = sum[engine_sums + k];
  report.active = static_cast<long long>(sum[7]);
  if (gravity_) report.totals.e_pot = potential_energy_row(report);
  if (spawning_) {
    // The births of the step (after the statistics, which were taken before them): then a
    // rebuild before anything uses the cells again (the children sit outside every cell).
    unsigned long long born = static_cast<unsigned long long>(apply_births()), all = 0;
    MPI_Allreduce(&born, &all, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
    if (all > 0) rebuild(true);
  }
  updates_ += report.active;
  report.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

}  // namespace stardag
