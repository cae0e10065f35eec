// The live snapshot view: this rank's particles as at the current time, a column at a time.
#include <algorithm>
#include <numeric>

#include "simulation_detail.hpp"
#include "stardag/error.hpp"
#include "stardag/simulation.hpp"

namespace stardag {

std::vector<std::size_t> Simulation::own_particles(Species s) const {
  const int k = static_cast<int>(s);
  std::vector<std::size_t> own;
  if (copies_ == 0) {
    own.resize(state_.particles[s].size());
    std::iota(own.begin(), own.end(), std::size_t{0});
    return own;
  }
  for (std::size_t c = 0; c < local_cell_.size(); ++c) {
    if (!local_cell_[c]) continue;
    const Cell& cell = cells_.cells[cells_.top_level[c]];
    for (std::size_t i = cell.begin[k]; i < cell.end[k]; ++i) own.push_back(i);
  }
  return own;
}

namespace {
// What the first step cannot change in a snapshot column, or sets itself (see start_columns).
bool set_by_first_step(Field f) {
  switch (f) {
    case Field::coordinates:  // the first drift is over dt = 0
    case Field::particle_ids:
    case Field::density:  // what its force computation finds
    case Field::smoothing_length:
    case Field::acceleration:
    case Field::potential:
    case Field::time_step:
      return true;
    default:
      return false;
  }
}
}  // namespace

Snapshot Simulation::start_columns(bool with_physics_fields) const {
  const LiveSnapshot now = snapshot_now();
  Snapshot kept;
  kept.header = now.header();
  std::vector<Field> fields;
  for (const FieldInfo& info : all_fields())
    if (info.output != OutputRule::never && !set_by_first_step(info.field) &&
        (with_physics_fields || info.output != OutputRule::physics))
      fields.push_back(info.field);
  std::vector<double> scratch;
  for (Species s : kAllSpecies) {
    const ParticleStore& store = state_.particles[s];
    ParticleStore& out = kept.particles[s];
    out = store.output_copy(own_particles(s), fields);
    for (const Field f : fields) {
      if (!out.has(f) || !store.has(f)) continue;
      const auto values = now.real(s, f, scratch);
      std::copy(values.begin(), values.end(), out.real(f).begin());
    }
  }
  return kept;
}

LiveSnapshot::LiveSnapshot(const Simulation& simulation, const Snapshot* kept)
    : simulation_(simulation), kept_(kept), header_(simulation.state_.header) {
  header_.time = simulation.timeline_.time(simulation.now_);
  if (kept_) header_ = kept_->header;
  for (Species s : kAllSpecies) {
    own_[static_cast<int>(s)] = simulation.own_particles(s);
    if (kept_ && kept_->particles[s].size() != count(s))
      fail("internal: the start snapshot holds {} particles of a species, the run {}",
           kept_->particles[s].size(), count(s));
  }
}

bool LiveSnapshot::has(Species s, Field f) const { return simulation_.state_.particles[s].has(f); }

std::span<const std::uint64_t> LiveSnapshot::ids(Species s,
                                                 std::vector<std::uint64_t>& scratch) const {
  const auto& own = own_[static_cast<int>(s)];
  const auto from = simulation_.state_.particles[s].ids();
  scratch.resize(own.size());
  for (std::size_t j = 0; j < own.size(); ++j) scratch[j] = from[own[j]];
  return scratch;
}

std::span<const double> LiveSnapshot::real(Species s, Field f, std::vector<double>& scratch) const {
  const ParticleStore& store = simulation_.state_.particles[s];
  const auto& own = own_[static_cast<int>(s)];
  const auto c = static_cast<std::size_t>(field_info(f).components);
  if (kept_ && !set_by_first_step(f) && kept_->particles[s].real(f).size() == c * own.size())
    return kept_->particles[s].real(f);
  scratch.resize(c * own.size());
  const auto from = store.real(f);
  for (std::size_t j = 0; j < own.size(); ++j)
    for (std::size_t k = 0; k < c; ++k) scratch[c * j + k] = from[c * own[j] + k];
  const Integrator& integrator = simulation_.integrator_;
  if (f == Field::acceleration) {  // the total: gravity's plus what the modules add (SPH's)
    for (std::size_t j = 0; j < own.size(); ++j) {
      const std::array<double, 3> a = integrator.acceleration(store, own[j]);
      for (int k = 0; k < 3; ++k) scratch[3 * j + k] = a[k];
    }
  } else if (f == Field::velocities) {
    for (std::size_t j = 0; j < own.size(); ++j) {
      const std::size_t i = own[j];
      if (integrator.active(store, i)) continue;
      const double lag = integrator.prediction_interval(store, i);
      const std::array<double, 3> a = integrator.acceleration(store, i);
      for (int k = 0; k < 3; ++k) scratch[3 * j + k] += a[k] * lag;
    }
  } else if (f == Field::time_step) {
    const auto bins = store.integer(Field::time_bin);
    for (std::size_t j = 0; j < own.size(); ++j)
      scratch[j] =
          static_cast<double>(step_length(bins[own[j]])) * simulation_.timeline_.tick_length();
  }
  return scratch;
}

}  // namespace stardag
