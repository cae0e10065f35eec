#pragma once
// The smoothing-length equation (4 pi / 3) h_i^3 rho_i(h_i) = m_i N_sph (Springel &
// Hernquist 2002, with Gadget-2's mass weighting), solved per particle by Newton-Raphson
// safeguarded by a bracket and bisection. The kernel mass grows monotonically with h (w(r/h)
// rises as h grows), so a bracket always closes around the root once one is found.
//
// Engine use (the ghost task of a cell): for each target particle start from the predicted
// h, evaluate density_sums over candidates within h, feed them to update_smoothing_length
// until it says converged, asking for new candidates whenever the search radius grows;
// solve_density does all of this for a range of targets.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <type_traits>

#include "stardag/error.hpp"
#include "stardag/physics/hydro/density.hpp"
#include "stardag/physics/hydro/neighbours.hpp"

namespace stardag::physics::hydro {

struct SmoothingLengthParams {
  double neighbours = 48.0;  // N_sph (hydro.neighbours): kernel mass = m_i N_sph
  double tolerance = 1e-4;   // relative tolerance on the kernel mass (hydro.neighbour_deviation)
  int max_iterations = 100;  // density evaluations per particle before giving up
};

// The iteration of one particle: the trial h and what is known about the root.
struct SmoothingLengthState {
  explicit SmoothingLengthState(double h0) : h(h0) {}
  double h;                                                    // current trial
  double lower = 0.0;                                          // kernel mass too small here
  double upper = std::numeric_limits<double>::infinity();      // kernel mass too large here
  double last_step = std::numeric_limits<double>::infinity();  // |change| of the last update
  int iterations = 0;  // updates made (density evaluations consumed)
  int bisections = 0;  // updates where Newton was rejected (bisection, doubling or halving)
};

struct SmoothingLengthStep {
  bool converged;        // the sums at state.h satisfy the equation: keep them
  double search_radius;  // otherwise: the new trial state.h, within which neighbours are needed
};

// Consumes the sums evaluated at state.h for a particle whose kernel mass should be
// target_mass (m_i N_sph). Converged when |kernel mass - target| <= tolerance * target, or
// when the bracket has shrunk to rounding. Otherwise the next trial is the Newton step on
// ln M(ln h), M = (4 pi/3) h^3 rho the kernel mass, whose slope is 3/f (f the grad-h factor):
// h (target/M)^(f/3), exact for a uniform medium. Newton is rejected, and the bracket
// bisected (or h doubled while no upper bound is known), when it is undefined (1/f <= 0, as
// when only the particle itself is inside h), would change h by more than a factor 3,
// leaves the bracket, or does not shrink its step (an oscillation).
SmoothingLengthStep update_smoothing_length(SmoothingLengthState& state, const DensitySums& sums,
                                            double target_mass, double tolerance);

// Where solve_density writes, indexed like the particle arrays; only targets are written.
struct DensityResults {
  std::span<double> smoothing_lengths;     // in: the first trial (predicted h); out: converged h
  std::span<double> densities;             // rho_i
  std::span<double> grad_h_factors;        // f_i of Springel & Hernquist (2002)
  std::span<double> velocity_divergences;  // div v_i
  std::span<double> velocity_curls;        // |curl v_i|
  std::span<double> neighbour_counts;      // particles within h_i, self included; may be empty
};

struct DensityStats {
  std::size_t evaluations = 0;  // density_sums calls
  std::size_t bisections = 0;
  std::size_t queries = 0;  // candidate callback calls
  int max_iterations = 0;   // the most any one particle needed
};

namespace detail {

// The iteration of one target particle i for solve_density.
template <typename Candidates>
void solve_one(const DensityParticles& particles, std::span<const std::uint64_t> ids, std::size_t i,
               const std::array<double, 3>& box, const SmoothingLengthParams& params,
               Candidates& candidates, const DensityResults& out, DensityStats& stats) {
  const double target_mass = particles.masses[i] * params.neighbours;
  SmoothingLengthState state(out.smoothing_lengths[i]);
  if (!(state.h > 0.0) || !std::isfinite(state.h))
    fail("gas particle {}: smoothing length guess {} is not a positive number", ids[i], state.h);
  double covered = -1.0;
  std::invoke_result_t<Candidates&, std::size_t, double> ranges{};
  DensitySums sums;
  bool converged = false;
  while (state.iterations < params.max_iterations) {
    if (state.h > covered) {
      ranges = candidates(i, state.h);
      covered = state.h;
      ++stats.queries;
    }
    sums = density_sums(particles, i, state.h, ranges, box);
    ++stats.evaluations;
    if (update_smoothing_length(state, sums, target_mass, params.tolerance).converged) {
      converged = true;
      break;
    }
  }
  stats.bisections += static_cast<std::size_t>(state.bisections);
  if (state.iterations > stats.max_iterations) stats.max_iterations = state.iterations;
  if (!converged)
    fail(
        "gas particle {}: smoothing length did not converge in {} iterations (h = {}, "
        "{} neighbours, kernel mass {} for a wanted {}); check the initial conditions",
        ids[i], params.max_iterations, state.h, sums.neighbours, sums.kernel_mass(state.h),
        target_mass);
  out.smoothing_lengths[i] = state.h;
  out.densities[i] = sums.rho;
  out.grad_h_factors[i] = sums.grad_h_factor(state.h);
  out.velocity_divergences[i] = sums.divergence();
  out.velocity_curls[i] = sums.curl();
  if (!out.neighbour_counts.empty()) out.neighbour_counts[i] = sums.neighbours;
}

}  // namespace detail

// Runs the smoothing-length iteration for particles [targets) and writes their density-loop
// results. `candidates(i, radius)` must return a std::span of IndexRanges or CandidateCells
// holding every particle within `radius` of particle i (i included), valid until the next
// call; it is called again only when a particle's trial h exceeds the radius asked before.
// A particle that has not converged after params.max_iterations evaluations stops the run
// with a stardag::Error naming its ID. Each target depends only on the read-only arrays, so
// results do not depend on how targets are split among tasks.
template <typename Candidates>
DensityStats solve_density(const DensityParticles& particles, std::span<const std::uint64_t> ids,
                           IndexRange targets, const std::array<double, 3>& box,
                           const SmoothingLengthParams& params, Candidates&& candidates,
                           const DensityResults& out) {
  DensityStats stats;
  for (std::size_t i = targets.begin; i < targets.end; ++i)
    detail::solve_one(particles, ids, i, box, params, candidates, out, stats);
  return stats;
}

// The same for a list of target indices (e.g. the active particles of a cell).
template <typename Candidates>
DensityStats solve_density(const DensityParticles& particles, std::span<const std::uint64_t> ids,
                           std::span<const std::size_t> targets, const std::array<double, 3>& box,
                           const SmoothingLengthParams& params, Candidates&& candidates,
                           const DensityResults& out) {
  DensityStats stats;
  for (const std::size_t i : targets)
    detail::solve_one(particles, ids, i, box, params, candidates, out, stats);
  return stats;
}

// Drift of the density-loop quantities of a particle that is not active (Gadget-2's
// prediction): rho_pred = rho exp(-div v dt), h_pred = h exp(div v dt / 3), which keeps
// (4 pi/3) h^3 rho constant to first order.
inline double predict_density(double rho, double div_v, double dt) {
  return rho * std::exp(-div_v * dt);
}
inline double predict_smoothing_length(double h, double div_v, double dt) {
  return h * std::exp(div_v * dt / 3.0);
}

}  // namespace stardag::physics::hydro
