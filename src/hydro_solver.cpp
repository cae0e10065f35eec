#include "stardag/hydro_solver.hpp"

#include "stardag/physics/hydro/eos.hpp"
#include "stardag/physics/hydro/limiter.hpp"
#include "stardag/physics/hydro/timestep.hpp"

namespace stardag {
namespace hydro = physics::hydro;

HydroSolver::HydroSolver(const Config& config, const std::array<double, 3>& periodic_box)
    : gamma_(config.real("hydro.gamma")),
      courant_(config.real("hydro.courant")),
      box_(periodic_box) {
  smoothing_.neighbours = config.real("hydro.neighbours");
  smoothing_.tolerance = config.real("hydro.neighbour_deviation");
  force_params_.alpha = config.real("hydro.viscosity_alpha");
  force_params_.gamma = gamma_;
  max_h_ = periodic_box[0] > 0.0
               ? 0.5 * std::min({periodic_box[0], periodic_box[1], periodic_box[2]})
               : std::numeric_limits<double>::infinity();
}

double HydroSolver::courant_step(const ParticleStore& gas, std::size_t i) const {
  const double v_sig = gas.real(Field::max_signal_velocity)[i];
  if (!(v_sig > 0.0)) return std::numeric_limits<double>::infinity();  // cold gas at rest
  return hydro::courant_time_step(gas.real(Field::smoothing_length)[i], v_sig, courant_);
}

void HydroSolver::reset(const CellTree& cells, std::size_t gas_count) {
  cells_ = &cells;
  cell_state_.assign(cells.top_level.size(), CellState{});
  work_.assign(cells.top_level.size(), HydroCellWork{});
  predicted_velocities_.assign(3 * gas_count, 0.0);
  predicted_entropies_.assign(gas_count, 0.0);
  pressure_terms_.assign(gas_count, 0.0);
  sound_speeds_.assign(gas_count, 0.0);
  balsara_.assign(gas_count, 0.0);
  wake_bins_.assign(gas_count, -1);
}

hydro::IndexRange HydroSolver::gas_range(int cell) const {
  const Cell& c = cells_->cells[cells_->top_level[cell]];
  const int g = static_cast<int>(Species::gas);
  return {c.begin[g], c.end[g]};
}

void HydroSolver::gather(int cell, double radius, bool with_reach,
                         std::vector<hydro::CandidateCell>& out, std::vector<int>* cells) const {
  out.clear();
  if (cells) cells->clear();
  const CellState& self = cell_state_[cell];
  const hydro::MinimumImage image(box_);
  for (std::size_t d = 0; d < cell_state_.size(); ++d) {
    const CellState& other = cell_state_[d];
    if (!other.has_gas) continue;
    const double reach = with_reach ? std::max(radius, other.h_max) : radius;
    double gap2 = 0.0;
    for (int k = 0; k < 3; ++k) {
      double delta = self.centre[k] - other.centre[k];
      if (image.periodic) delta = image.wrap(delta, k);
      const double gap = std::max(std::abs(delta) - self.half_width[k] - other.half_width[k], 0.0);
      gap2 += gap * gap;
    }
    if (gap2 >= reach * reach) continue;
    out.push_back({gas_range(static_cast<int>(d)), other.centre, other.half_width, other.h_max});
    if (cells) cells->push_back(static_cast<int>(d));
  }
}

hydro::DensityParticles HydroSolver::density_particles(const ParticleStore& gas) const {
  return {gas.real(Field::coordinates), predicted_velocities_, gas.real(Field::masses)};
}

void HydroSolver::store_density(ParticleStore& gas, std::size_t i, double h,
                                const hydro::DensitySums& sums) const {
  if (!(h < max_h_))
    fail(
        "gas particle {}: smoothing length {} reaches half the periodic box; too few gas "
        "particles for hydro.neighbours = {}",
        gas.ids()[i], h, smoothing_.neighbours);
  gas.real(Field::smoothing_length)[i] = h;
  gas.real(Field::density)[i] = sums.rho;
  gas.real(Field::grad_h_factor)[i] = sums.grad_h_factor(h);
  gas.real(Field::velocity_divergence)[i] = sums.divergence();
  gas.real(Field::velocity_curl)[i] = sums.curl();
}

void HydroSolver::fail_unconverged(const ParticleStore& gas, std::size_t i,
                                   const hydro::SmoothingLengthState& state,
                                   const hydro::DensitySums& sums) const {
  fail(
      "gas particle {}: smoothing length did not converge in {} iterations (h = {:g}, {:g} "
      "neighbours, kernel mass {:g} for a wanted {:g}); check the initial conditions and "
      "hydro.neighbours",
      gas.ids()[i], smoothing_.max_iterations, state.h, sums.neighbours, sums.kernel_mass(state.h),
      gas.real(Field::masses)[i] * smoothing_.neighbours);
}

std::uint64_t HydroSolver::ghost_cell(int cell, ParticleStore& gas, bool initial) {
  CellState& state = cell_state_[cell];
  const hydro::IndexRange range = gas_range(cell);
  if (range.size() == 0) return 0;
  const auto mass = gas.real(Field::masses);
  if (!state.pending.empty()) {
    std::vector<hydro::CandidateCell> candidates;
    double covered = 0.0;
    const hydro::DensityParticles particles = density_particles(gas);
    for (Pending& p : state.pending) {
      hydro::DensitySums sums;
      bool converged = false;
      while (p.state.iterations < smoothing_.max_iterations) {
        if (!(p.state.h < max_h_)) break;
        if (p.state.h > covered) {
          // Some margin, so that a particle creeping outwards does not re-gather each time.
          covered = 1.25 * p.state.h;
          gather(cell, covered, false, candidates);
        }
        const double h = p.state.h;
        sums = hydro::density_sums(particles, p.index, h, candidates, box_);
        ++work_[cell].density_evaluations;
        ++work_[cell].iterations_in_ghost;
        if (hydro::update_smoothing_length(p.state, sums, mass[p.index] * smoothing_.neighbours,
                                           smoothing_.tolerance)
                .converged) {
          converged = true;
          break;
        }
      }
      if (!converged) {
        if (!(p.state.h < max_h_)) store_density(gas, p.index, p.state.h, sums);  // fails
        fail_unconverged(gas, p.index, p.state, sums);
      }
      store_density(gas, p.index, p.state.h, sums);
      work_[cell].density_pairs += static_cast<std::uint64_t>(sums.neighbours);
    }
  }
  const auto rho = gas.real(Field::density);
  if (initial) {
    const auto u = gas.real(Field::internal_energy);
    auto entropy = gas.real(Field::entropy);
    for (std::size_t i = range.begin; i < range.end; ++i) {
      entropy[i] = hydro::entropy_from_internal_energy(u[i], rho[i], gamma_);
      predicted_entropies_[i] = entropy[i];
    }
  }
  const auto h = gas.real(Field::smoothing_length);
  hydro::prepare_force_inputs(range, predicted_entropies_, rho, h, gas.real(Field::grad_h_factor),
                              gas.real(Field::velocity_divergence), gas.real(Field::velocity_curl),
                              gamma_, {{}, pressure_terms_, sound_speeds_, balsara_});
  double h_max = 0.0;
  for (std::size_t i = range.begin; i < range.end; ++i) h_max = std::max(h_max, h[i]);
  state.h_max = h_max;
  return range.size();
}

std::uint64_t HydroSolver::limiter_cell(int cell, const ParticleStore& gas) {
  const CellState& state = cell_state_[cell];
  const hydro::IndexRange range = gas_range(cell);
  for (std::size_t i = range.begin; i < range.end; ++i) wake_bins_[i] = -1;
  if (range.size() == 0) return 0;
  std::vector<hydro::CandidateCell> candidates;
  std::vector<int> gathered;
  gather(cell, state.h_max, true, candidates, &gathered);
  // Bins change only where gas was active: without any within reach there is nothing to do.
  bool any_active = false;
  for (const int d : gathered) any_active = any_active || cell_state_[d].active_gas > 0;
  if (!any_active) return 0;
  const hydro::LimiterParticles particles{gas.real(Field::coordinates),
                                          gas.real(Field::smoothing_length),
                                          gas.integer(Field::time_bin)};
  const auto bins = gas.integer(Field::time_bin);
  for (std::size_t i = range.begin; i < range.end; ++i) {
    const int lowest = hydro::min_neighbour_bin(particles, i, candidates, box_);
    const int allowed = hydro::limit_time_bin(static_cast<int>(bins[i]), lowest);
    if (allowed < bins[i]) wake_bins_[i] = allowed;
  }
  return range.size();
}

}  // namespace stardag
