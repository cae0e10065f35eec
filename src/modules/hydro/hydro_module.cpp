#include "stardag/modules/hydro_module.hpp"

#include "stardag/error.hpp"
#include "stardag/modules/keys.hpp"
#include "stardag/modules/kinds.hpp"

namespace stardag {

ModuleEntry hydro_module() {
  return {.keys = modules::hydro_keys,
          .kinds = modules::hydro_kinds,
          // SPH needs gas somewhere (all ranks: RunFacts).
          .wanted =
              [](const Config& config, const RunFacts& facts) {
                return config.boolean("hydro.enabled") && facts.gas_particles > 0;
              },
          .make = [](const Config& config, const ModuleContext& context,
                     Integrator& integrator) -> std::unique_ptr<Module> {
            HydroModule::check_initial_gas(context.particles[Species::gas]);
            return std::make_unique<HydroModule>(config, context, integrator);
          }};
}

void HydroModule::check_initial_gas(const ParticleStore& gas) {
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

HydroModule::HydroModule(const Config& config, const ModuleContext& context, Integrator& integrator)
    : context_(context), solver_(config, context.periodic_box) {
  // The gas's SPH acceleration adds to gravity's; its entropy is kicked like the velocity
  // (Gadget-2), never by more than halving it in one half step.
  integrator.add_acceleration(Species::gas, Field::hydro_acceleration);
  integrator.add_kicked_scalar(
      Species::gas, {.value = Field::entropy, .rate = Field::entropy_rate, .at_most_halved = true});
}

void HydroModule::on_rebuild(const RebuildInfo& rebuild) {
  solver_.reset(rebuild.cells, gas().size(), context_.timeline.tick_length(),
                rebuild.ranks > 1 ? rebuild.local : std::vector<char>{});
}

tasks::TaskGraph::Body HydroModule::make_body(tasks::TaskKind, std::string_view kind_name,
                                              int cell) {
  const Integrator& integrator = context_.integrator;
  if (kind_name == "density")
    return [this, cell, &integrator] {
      ParticleStore& g = gas();
      return solver_.density_cell(cell, g, [&](std::size_t i) { return integrator.active(g, i); });
    };
  if (kind_name == "ghost")
    return [this, cell] { return solver_.ghost_cell(cell, gas(), context_.steps == 0); };
  if (kind_name == "force")
    return [this, cell, &integrator] {
      ParticleStore& g = gas();
      return solver_.force_cell(cell, g, [&](std::size_t i) { return integrator.active(g, i); });
    };
  if (kind_name == "limiter")
    return [this, cell] { return solver_.limiter_cell(cell, gas(), context_.timeline); };
  return nullptr;  // the imports: the engine's halo exchange
}

std::uint64_t HydroModule::after_drift(int cell, double dt) {
  // Predictions and the gas boxes (of the drifted positions) are needed every step, the
  // first (dt = 0) included.
  const Integrator& integrator = context_.integrator;
  ParticleStore& g = gas();
  solver_.predict_cell(
      cell, g, dt, [&](std::size_t i) { return integrator.prediction_interval(g, i); },
      [&](std::size_t i) { return integrator.active(g, i); });
  return context_.cells.cells[context_.cells.top_level[static_cast<std::size_t>(cell)]].count(
      Species::gas);
}

void HydroModule::add_statistics(int cell, Totals&) {
  // u of the entropy predicted to now (Gadget-2 writes the same); the engine sums e_therm.
  const Cell& c = context_.cells.cells[context_.cells.top_level[static_cast<std::size_t>(cell)]];
  const Integrator& integrator = context_.integrator;
  ParticleStore& g = gas();
  const auto k = static_cast<std::size_t>(Species::gas);
  for (std::size_t i = c.begin[k]; i < c.end[k]; ++i) {
    const double lag = integrator.lag(g, i);
    const double entropy = g.real(Field::entropy)[i] + g.real(Field::entropy_rate)[i] * lag;
    g.real(Field::internal_energy)[i] =
        solver_.internal_energy(i, entropy, g.real(Field::density)[i]);
  }
}

double HydroModule::max_step(const ParticleStore& store, std::size_t i) const {
  if (store.species() != Species::gas) return Module::max_step(store, i);
  return solver_.courant_step(store, i);
}

void HydroModule::after_time_steps(int cell) {
  // Bins of the gas, changed or not, are what the limiters nearby compare with.
  solver_.note_bins(cell, gas());
}

bool HydroModule::before_opening_kicks(int cell, bool& changed) {
  const Cell& c = context_.cells.cells[context_.cells.top_level[static_cast<std::size_t>(cell)]];
  const Integrator& integrator = context_.integrator;
  const Tick now = integrator.now();
  const auto k = static_cast<std::size_t>(Species::gas);
  ParticleStore& g = gas();
  auto bins = g.integer(Field::time_bin);
  auto begins = g.integer(Field::step_begin);
  auto woken_at = g.integer(Field::woken_at);
  changed = false;
  bool starts_now = false;
  for (std::size_t i = c.begin[k]; i < c.end[k]; ++i) {
    const int bin = solver_.wake_bin(i);
    if (bin < 0) continue;
    changed = true;
    woken_at[i] = now;       // the limiters of the next step check their gas against it
    if (begins[i] == now) {  // active: its new step just becomes shorter
      bins[i] = bin;
      continue;
    }
    // A sleeping particle: its step is cut to end at the next tick of the shorter bin, and its
    // opening kick corrected to the middle of that step (as SWIFT's limiter does), with the
    // acceleration and entropy rate of its last force computation. When the new step starts
    // now, the opening kick gives its first half: the correction then stops at now.
    const double old_middle = integrator.step_middle_time(g, i);
    const Tick length = Timeline::step_ticks(bin);
    const Tick end = (now / length + 1) * length;
    bins[i] = bin;
    begins[i] = end - length;
    starts_now = starts_now || begins[i] == now;
    const double opened_to =
        begins[i] == now ? integrator.time() : integrator.step_middle_time(g, i);
    integrator.kick(g, i, opened_to - old_middle);
  }
  return starts_now;
}

// The copies' SPH data, phase by phase: what the neighbour loops of this rank read of them.
void HydroModule::halo_columns(std::string_view phase, Species s,
                               std::vector<HaloColumn>& columns) {
  if (s != Species::gas) return;
  ParticleStore& g = gas();
  if (phase == "positions") {
    columns.push_back({.reals = solver_.predicted_velocities(), .components = 3});
    columns.push_back({.integers = g.integer(Field::time_bin)});
    columns.push_back({.integers = g.integer(Field::step_begin)});
  } else if (phase == "densities") {
    for (const Field f : {Field::density, Field::smoothing_length, Field::grad_h_factor,
                          Field::velocity_divergence, Field::velocity_curl})
      columns.push_back({.reals = g.real(f)});
    columns.push_back({.reals = solver_.predicted_entropies()});
  } else if (phase == "bins") {
    for (const Field f : {Field::time_bin, Field::step_begin, Field::woken_at})
      columns.push_back({.integers = g.integer(f)});
  }
}

void HydroModule::after_import(std::string_view phase, Species s, int cell) {
  if (s != Species::gas) return;
  if (phase == "positions")
    solver_.import_cell(cell, gas());  // the copies' chunks, boxes and start bins
  else if (phase == "densities")
    solver_.import_densities(cell, gas());  // their reach
  else if (phase == "bins")
    solver_.note_bins(cell, gas());  // for the limiters here
}

}  // namespace stardag
