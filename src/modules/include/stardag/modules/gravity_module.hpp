#pragma once
// Self-gravity as a module of the step: the trees of each cell (gravity_tree), the top tree
// above them (gravity_top), the walks (gravity), the potential energy and its rate in the
// statistics, and the gravitational time-step criterion.
#include "stardag/config.hpp"
#include "stardag/gravity_solver.hpp"
#include "stardag/module.hpp"
#include "stardag/modules/registry.hpp"

namespace stardag {

class GravityModule final : public Module {
 public:
  GravityModule(const Config& config, const ModuleContext& context);
  std::string_view name() const override { return "gravity"; }
  GravitySolver& solver() { return solver_; }

  void on_rebuild(const RebuildInfo& rebuild) override;
  tasks::TaskGraph::Body make_body(tasks::TaskKind kind, std::string_view kind_name,
                                   int cell) override;
  void add_statistics(int cell, Totals& totals) override;
  double max_step(const ParticleStore& store, std::size_t i) const override;

 private:
  ModuleContext context_;
  GravitySolver solver_;
};

// Its entry in the registry (src/modules/registry.cpp).
ModuleEntry gravity_module();

}  // namespace stardag
