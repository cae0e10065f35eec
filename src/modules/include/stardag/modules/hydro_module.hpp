#pragma once
// SPH as a module of the step: the gas predictions of the drift, the density, ghost, force and
// limiter tasks with their hubs and halo phases (hydro_kinds.cpp), the gas's internal energies
// in the statistics, the Courant criterion, the bins the limiters compare and the wake-ups
// before the opening kicks. SPH's acceleration and entropy are integrated by the engine's
// integrator, as this module declares.
#include "stardag/config.hpp"
#include "stardag/hydro_solver.hpp"
#include "stardag/module.hpp"
#include "stardag/modules/registry.hpp"

namespace stardag {

class HydroModule final : public Module {
 public:
  // What SPH cannot start from (masses not positive, negative energies or densities): the
  // contract's error, naming the first offending particle. Called before construction.
  static void check_initial_gas(const ParticleStore& gas);
  HydroModule(const Config& config, const ModuleContext& context, Integrator& integrator);
  std::string_view name() const override { return "hydro"; }
  HydroSolver& solver() { return solver_; }

  void on_rebuild(const RebuildInfo& rebuild) override;
  void begin_step(Tick now) override { solver_.begin_step(now); }
  tasks::TaskGraph::Body make_body(tasks::TaskKind kind, std::string_view kind_name,
                                   int cell) override;
  std::uint64_t after_drift(int cell, double dt) override;
  void add_statistics(int cell, Totals& totals) override;
  double max_step(const ParticleStore& store, std::size_t i) const override;
  void after_time_steps(int cell) override;
  bool before_opening_kicks(int cell, bool& changed) override;
  void halo_columns(std::string_view phase, Species s, std::vector<HaloColumn>& columns) override;
  void after_import(std::string_view phase, Species s, int cell) override;

 private:
  ParticleStore& gas() { return context_.particles[Species::gas]; }
  ModuleContext context_;
  HydroSolver solver_;
};

// Its entry in the registry (src/modules/registry.cpp).
ModuleEntry hydro_module();

}  // namespace stardag
