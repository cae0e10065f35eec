#include "stardag/gravity_solver.hpp"

#include <cmath>
#include <stdexcept>

#include "stardag/error.hpp"

namespace stardag {
namespace gravity = physics::gravity;

GravitySolver::GravitySolver(const Config& config, const std::array<double, 3>& periodic_box)
    : direct_(config.string("gravity.solver") == "direct"),
      eta_(config.real("gravity.timestep_eta")),
      box_(periodic_box) {
  softening_ = {config.real("gravity.softening_gas"), config.real("gravity.softening_dm"),
                config.real("gravity.softening_stars")};
  walk_options_.opening = config.string("gravity.opening") == "relative"
                              ? gravity::Opening::relative
                              : gravity::Opening::geometric;
  walk_options_.tolerance = config.real("gravity.tolerance");
  walk_options_.gravitational_constant = config.real("units.gravitational_constant");
  walk_options_.quadrupole = true;
  walk_options_.potential = true;
  if (periodic_box[0] > 0.0) {
    if (periodic_box[0] != periodic_box[1] || periodic_box[1] != periodic_box[2])
      config.fail_value("ics.box_size",
                        "gravity in a periodic box needs a cubic box (Ewald summation)");
    ewald_.emplace(periodic_box[0]);
    walk_options_.ewald = &*ewald_;
  }
}

void GravitySolver::reset(const CellTree& cells, const IntegerFrame& frame) {
  cells_ = &cells;
  cell_interactions_.assign(cells.top_level.size(), 0);
  frame_ = frame;
  trees_.resize(cells.top_level.size() * kNumSpecies);
}

std::uint64_t GravitySolver::build_cell(int cell, const Particles& particles) {
  if (direct_) return 0;
  const Cell& c = cells_->cells[cells_->top_level[cell]];
  gravity::Cube cube;
  cube.side = c.side;
  for (int k = 0; k < 3; ++k) cube.centre[k] = c.lower[k] + 0.5 * c.side;
  std::uint64_t n = 0;
  for (Species s : kAllSpecies) {
    const int k = static_cast<int>(s);
    gravity::CellTree& tree = trees_[slot(cell, s)];
    const std::size_t count = c.end[k] - c.begin[k];
    if (count == 0) {
      tree = gravity::CellTree{};
      continue;
    }
    const ParticleStore& store = particles[s];
    gravity::GravitySources sources{
        store.real(Field::coordinates).subspan(3 * c.begin[k], 3 * count),
        store.real(Field::masses).subspan(c.begin[k], count),
        std::span<const double>(&softening_[k], 1)};
    gravity::build_cell_tree(sources, cube, tree_params_, tree);
    n += count;
  }
  return n;
}

void GravitySolver::build_top(const Particles& particles) {
  if (direct_) {
    packed_positions_.clear();
    packed_masses_.clear();
    packed_softening_.clear();
    for (Species s : kAllSpecies) {
      const ParticleStore& store = particles[s];
      packed_offset_[static_cast<int>(s)] = packed_masses_.size();
      const auto pos = store.real(Field::coordinates);
      const auto mass = store.real(Field::masses);
      packed_positions_.insert(packed_positions_.end(), pos.begin(), pos.end());
      packed_masses_.insert(packed_masses_.end(), mass.begin(), mass.end());
      packed_softening_.insert(packed_softening_.end(), store.size(), softening(s));
    }
    return;
  }
  summaries_.clear();
  leaf_trees_.clear();
  for (std::size_t i = 0; i < trees_.size(); ++i) {
    if (trees_[i].size() == 0) continue;
    summaries_.push_back(trees_[i].summary());
    leaf_trees_.push_back(&trees_[i]);
  }
  gravity::Cube root;
  root.side = frame_.side;
  for (int k = 0; k < 3; ++k) root.centre[k] = frame_.origin[k] + 0.5 * frame_.side;
  gravity::build_top_tree(summaries_, root, top_);
}

std::uint64_t GravitySolver::walk_species(int cell, Species s, ParticleStore& store,
                                          bool first_step, const std::vector<std::size_t>& active,
                                          Scratch& scratch) {
  const std::size_t n = active.size();
  const auto pos = store.real(Field::coordinates);
  auto acc = store.real(Field::acceleration);
  auto pot = store.real(Field::potential);
  if (direct_) {
    // Exact sums for the cell's whole range of this species; only the active ones are kept.
    const Cell& c = cells_->cells[cells_->top_level[cell]];
    const int k = static_cast<int>(s);
    const std::size_t begin = packed_offset_[k] + c.begin[k], count = c.end[k] - c.begin[k];
    scratch.acceleration.resize(3 * count);
    scratch.potential.resize(count);
    gravity::GravitySources sources{packed_positions_, packed_masses_, packed_softening_};
    gravity::DirectOptions options{walk_options_.gravitational_constant, walk_options_.ewald};
    gravity::direct_gravity(sources, begin, begin + count, scratch.acceleration, scratch.potential,
                            options);
    for (std::size_t i : active) {
      const std::size_t j = i - c.begin[k];
      for (int d = 0; d < 3; ++d) acc[3 * i + d] = scratch.acceleration[3 * j + d];
      pot[i] = scratch.potential[j];
    }
    scratch.stats.particle_interactions += n * packed_masses_.size();
    return n;
  }
  scratch.positions.resize(3 * n);
  scratch.old_acceleration.resize(3 * n);
  scratch.acceleration.resize(3 * n);
  scratch.potential.resize(n);
  for (std::size_t j = 0; j < n; ++j)
    for (int k = 0; k < 3; ++k) {
      scratch.positions[3 * j + k] = pos[3 * active[j] + k];
      scratch.old_acceleration[3 * j + k] = acc[3 * active[j] + k];
    }
  gravity::WalkTargets targets;
  targets.positions = scratch.positions;
  targets.softening = std::span<const double>(&softening_[static_cast<int>(s)], 1);
  if (!first_step) targets.old_acceleration = scratch.old_acceleration;
  targets.acceleration = scratch.acceleration;
  targets.potential = scratch.potential;
  try {
    gravity::walk_targets(top_, leaf_trees_, targets, group_size_, walk_options_, scratch.walk,
                          scratch.stats);
    if (first_step && walk_options_.opening == gravity::Opening::relative) {
      // As Gadget-2: the first walk (geometric) gives the accelerations the relative
      // criterion needs; the second is the one kept.
      scratch.old_acceleration = scratch.acceleration;
      targets.old_acceleration = scratch.old_acceleration;
      gravity::walk_targets(top_, leaf_trees_, targets, group_size_, walk_options_, scratch.walk,
                            scratch.stats);
    }
  } catch (const std::invalid_argument& e) {
    fail("gravity: {}", e.what());
  }
  for (std::size_t j = 0; j < n; ++j) {
    for (int k = 0; k < 3; ++k) acc[3 * active[j] + k] = scratch.acceleration[3 * j + k];
    pot[active[j]] = scratch.potential[j];
  }
  return n;
}

std::uint64_t GravitySolver::take_interactions(int cell) {
  const std::uint64_t n = cell_interactions_[cell];
  cell_interactions_[cell] = 0;
  return n;
}

std::uint64_t GravitySolver::interactions() const {
  std::uint64_t n = 0;
  for (const Scratch& s : scratch_) n += s.stats.interactions();
  return n;
}

void GravitySolver::reset_counters() {
  for (Scratch& s : scratch_) s.stats = {};
}

}  // namespace stardag
