#pragma once
// Self-gravity of the step's graph: per top-level cell and species, a tree built as a task
// (gravity_tree); the top tree above them (gravity_top, one task); per cell, the walk of its
// active particles (gravity). gravity.solver: direct replaces the trees by exact summation
// over a packed copy of all particles (for tests and small problems).
#include <tbb/enumerable_thread_specific.h>

#include <memory>
#include <optional>
#include <vector>

#include "stardag/cells.hpp"
#include "stardag/config.hpp"
#include "stardag/physics/gravity/direct.hpp"
#include "stardag/physics/gravity/ewald.hpp"
#include "stardag/physics/gravity/tree.hpp"
#include "stardag/physics/gravity/walk.hpp"

namespace stardag {

class GravitySolver {
 public:
  // Reads gravity.*; `periodic_box` is zero for open boundaries.
  GravitySolver(const Config& config, const std::array<double, 3>& periodic_box);

  bool direct() const { return direct_; }
  double softening(Species s) const { return softening_[static_cast<int>(s)]; }
  double timestep_eta() const { return eta_; }

  // After a rebuild: storage for the new cells.
  void reset(const CellTree& cells, const IntegerFrame& frame);
  // Task bodies. Each writes only its own cell's storage (or, for top(), the top tree).
  std::uint64_t build_cell(int cell, const Particles& particles);
  void build_top(const Particles& particles);
  // Accelerations and potentials of the active particles of a cell; `first_step`: no
  // previous accelerations for the relative criterion yet.
  template <typename IsActive>
  std::uint64_t walk_cell(int cell, Particles& particles, bool first_step, IsActive&& is_active);

  std::uint64_t interactions() const;  // since the last reset_counters()
  // The interactions of the cell's walks since the last take (a deterministic cost).
  std::uint64_t take_interactions(int cell);
  void reset_counters();

 private:
  struct Scratch {
    physics::gravity::WalkScratch walk;
    std::vector<double> positions, old_acceleration, acceleration, potential;
    std::vector<std::size_t> index;
    physics::gravity::WalkStats stats;
  };
  int slot(int cell, Species s) const { return cell * kNumSpecies + static_cast<int>(s); }
  std::uint64_t walk_species(int cell, Species s, ParticleStore& store, bool first_step,
                             const std::vector<std::size_t>& active, Scratch& scratch);

  bool direct_;
  std::array<double, kNumSpecies> softening_{};
  double eta_;
  std::array<double, 3> box_;
  physics::gravity::WalkOptions walk_options_;
  physics::gravity::TreeParams tree_params_;
  int group_size_ = 64;  // targets per interaction list
  std::optional<physics::gravity::EwaldTable> ewald_;

  const CellTree* cells_ = nullptr;
  std::vector<std::uint64_t> cell_interactions_;  // per top-level cell, written by its walk
  IntegerFrame frame_;
  // One tree per (cell, species), at slot(cell, species); empty trees have no particles.
  std::vector<physics::gravity::CellTree> trees_;
  std::vector<physics::gravity::CellSummary> summaries_;
  std::vector<const physics::gravity::CellTree*> leaf_trees_;  // per top-tree leaf
  std::vector<int> leaf_of_slot_;
  physics::gravity::TopTree top_;
  // gravity.solver: direct: every particle packed species after species.
  std::vector<double> packed_positions_, packed_masses_, packed_softening_;
  std::array<std::size_t, kNumSpecies> packed_offset_{};
  tbb::enumerable_thread_specific<Scratch> scratch_;
};

template <typename IsActive>
std::uint64_t GravitySolver::walk_cell(int cell, Particles& particles, bool first_step,
                                       IsActive&& is_active) {
  Scratch& scratch = scratch_.local();
  const Cell& c = cells_->cells[cells_->top_level[cell]];
  const std::uint64_t before = scratch.stats.interactions();  // this thread's, so this cell's
  std::uint64_t n = 0;
  for (Species s : kAllSpecies) {
    const int k = static_cast<int>(s);
    ParticleStore& store = particles[s];
    scratch.index.clear();
    for (std::size_t i = c.begin[k]; i < c.end[k]; ++i)
      if (is_active(store, i)) scratch.index.push_back(i);
    if (!scratch.index.empty())
      n += walk_species(cell, s, store, first_step, scratch.index, scratch);
  }
  cell_interactions_[cell] += scratch.stats.interactions() - before;
  return n;
}

}  // namespace stardag
