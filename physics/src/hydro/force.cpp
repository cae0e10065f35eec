#include "stardag/physics/hydro/force.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <type_traits>

#include "pair_loop.hpp"
#include "stardag/physics/hydro/eos.hpp"
#include "stardag/physics/hydro/kernel.hpp"
#include "stardag/physics/hydro/viscosity.hpp"

namespace stardag::physics::hydro {
namespace {

// dW/dr(r, h) given 1/h, zero from r = h on. The same function serves h_i and h_j, so the
// pair term is computed with identical arithmetic from both sides.
STARDAG_HYDRO_INLINE double dw_dr(double r, double hinv) {
  const double scale = kKernelNorm * hinv * hinv * hinv * hinv;
  return kernel_shape_dw(r * hinv) * scale;
}

// slot = max(slot, value), atomically: several force tasks may raise one sleeper's slot.
inline void raise_to(double& slot, double value) {
  std::atomic_ref<double> shared(slot);
  double seen = shared.load(std::memory_order_relaxed);
  while (value > seen && !shared.compare_exchange_weak(seen, value, std::memory_order_relaxed)) {
  }
}

template <bool kPeriodic, bool kBins, bool kRecord, typename Candidates>
STARDAG_HYDRO_INLINE HydroForce force_impl(const ForceParticles& p, std::size_t i,
                                           const Candidates& candidates, const MinimumImage& image,
                                           const ForceParams& params,
                                           const SleeperSignals* sleepers) {
  const double* x = p.positions.data();
  const double* v = p.velocities.data();
  const double* m = p.masses.data();
  const double* h = p.smoothing_lengths.data();
  const double* rho = p.densities.data();
  const double* pt = p.pressure_terms.data();
  const double* c = p.sound_speeds.data();
  const double* bal = p.balsara.data();
  const TimeBin* bins = p.time_bins.data();

  const double target[3] = {x[3 * i], x[3 * i + 1], x[3 * i + 2]};
  const double vxi = v[3 * i], vyi = v[3 * i + 1], vzi = v[3 * i + 2];
  const double hi = h[i], hinv_i = 1.0 / hi, hi2 = hi * hi;
  const double rho_i = rho[i], pt_i = pt[i], c_i = c[i], bal_i = bal[i];
  const double alpha = params.alpha;
  const detail::Separation<kPeriodic> sep(x, target, image);

  double ax = 0.0, ay = 0.0, az = 0.0, entropy_sum = 0.0, count = 0.0, div_sum = 0.0;
  double v_sig_max = 2.0 * c_i;
  int min_bin = kNoNeighbourBin;
  const auto batch = [&](const std::size_t* js, const double* r2,
                         std::size_t n) STARDAG_HYDRO_LAMBDA {
    constexpr std::size_t kN = detail::kPairBatch;
    double dx[kN], dy[kN], dz[kN], dvx[kN], dvy[kN], dvz[kN];
    double mj[kN], hj[kN], rhoj[kN], ptj[kN], cj[kN], balj[kN];
    for (std::size_t t = 0; t < n; ++t) {
      const std::size_t j = js[t];
      dx[t] = sep(j, 0);
      dy[t] = sep(j, 1);
      dz[t] = sep(j, 2);
      dvx[t] = vxi - v[3 * j];
      dvy[t] = vyi - v[3 * j + 1];
      dvz[t] = vzi - v[3 * j + 2];
      mj[t] = m[j];
      hj[t] = h[j];
      rhoj[t] = rho[j];
      ptj[t] = pt[j];
      cj[t] = c[j];
      balj[t] = bal[j];
      if constexpr (kBins) min_bin = std::min(min_bin, static_cast<int>(bins[j]));
    }
    // The pair terms, branch-free so that the loop vectorises.
    double fx[kN], fy[kN], fz[kN], heat[kN], vsig[kN], div[kN];
    for (std::size_t t = 0; t < n; ++t) {
      const double r = std::sqrt(r2[t]);
      const double rinv = 1.0 / r;
      const double dwi = dw_dr(r, hinv_i);
      const double dwj = dw_dr(r, 1.0 / hj[t]);
      const double w = (dvx[t] * dx[t] + dvy[t] * dy[t] + dvz[t] * dz[t]) * rinv;
      vsig[t] = signal_velocity(c_i, cj[t], w);
      const double visc = viscosity_pi(alpha, c_i, cj[t], w, rho_i, rhoj[t], bal_i, balj[t]);
      const double dw_mean = 0.5 * (dwi + dwj);
      // Symmetric in (i, j): a sum of commutative terms, times the antisymmetric
      // r_ij / r.
      const double s = mj[t] * ((pt_i * dwi + ptj[t] * dwj + visc * dw_mean) * rinv);
      fx[t] = s * dx[t];
      fy[t] = s * dy[t];
      fz[t] = s * dz[t];
      // v_ij . grad_i Wbar_ij = dWbar/dr * w_ij.
      heat[t] = mj[t] * visc * dw_mean * w;
      div[t] = mj[t] / rhoj[t] * w * dwi;
    }
    for (std::size_t t = 0; t < n; ++t) {
      ax -= fx[t];
      ay -= fy[t];
      az -= fz[t];
      entropy_sum += heat[t];
      div_sum += div[t];
      v_sig_max = std::max(v_sig_max, vsig[t]);
    }
    if constexpr (kRecord)
      for (std::size_t t = 0; t < n; ++t)
        if (vsig[t] > sleepers->threshold[js[t]]) raise_to(sleepers->largest[js[t]], vsig[t]);
    count += static_cast<double>(n);
  };
  if constexpr (std::is_same_v<Candidates, PackedCandidates>) {
    const double* packed_h = candidates.smoothing_length();
    detail::for_each_packed(
        sep, candidates,
        [packed_h, hi2](std::size_t s, double r2)
            STARDAG_HYDRO_LAMBDA { return detail::is_force_neighbour(r2, hi2, packed_h[s]); },
        batch);
  } else {
    detail::for_each_batch(
        sep, candidates,
        [hi](double h_max) STARDAG_HYDRO_LAMBDA {
          const double reach = std::max(hi, h_max);
          return reach * reach;
        },
        [h, hi2](std::size_t j, double r2)
            STARDAG_HYDRO_LAMBDA { return detail::is_force_neighbour(r2, hi2, h[j]); },
        batch);
  }
  HydroForce f;
  f.acceleration = {ax, ay, az};
  f.entropy_rate = 0.5 * (params.gamma - 1.0) * entropy_sum / std::pow(rho_i, params.gamma - 1.0);
  f.max_signal_velocity = v_sig_max;
  f.min_neighbour_bin = min_bin;
  f.neighbours = count;
  f.divergence = -div_sum;
  return f;
}

template <typename Candidates>
STARDAG_HYDRO_INLINE HydroForce dispatch(const ForceParticles& particles, std::size_t i,
                                         const Candidates& candidates,
                                         const std::array<double, 3>& box,
                                         const ForceParams& params,
                                         const SleeperSignals* sleepers = nullptr) {
  const MinimumImage image(box);
  const bool bins = !particles.time_bins.empty();
  bool periodic = image.periodic;
  if constexpr (std::is_same_v<Candidates, PackedCandidates>)
    periodic = periodic && candidates.wraps();
  if (sleepers) {  // the simulation's loop: always with bins
    return periodic
               ? force_impl<true, true, true>(particles, i, candidates, image, params, sleepers)
               : force_impl<false, true, true>(particles, i, candidates, image, params, sleepers);
  }
  if (periodic)
    return bins ? force_impl<true, true, false>(particles, i, candidates, image, params, nullptr)
                : force_impl<true, false, false>(particles, i, candidates, image, params, nullptr);
  return bins ? force_impl<false, true, false>(particles, i, candidates, image, params, nullptr)
              : force_impl<false, false, false>(particles, i, candidates, image, params, nullptr);
}

void store(const HydroForce& f, std::size_t i, const ForceResults& out) {
  for (int k = 0; k < 3; ++k) out.accelerations[3 * i + k] = f.acceleration[k];
  out.entropy_rates[i] = f.entropy_rate;
  out.max_signal_velocities[i] = f.max_signal_velocity;
  if (!out.min_neighbour_bins.empty())
    out.min_neighbour_bins[i] = static_cast<TimeBin>(f.min_neighbour_bin);
}

}  // namespace

STARDAG_HYDRO_CLONES
HydroForce hydro_force(const ForceParticles& particles, std::size_t i,
                       std::span<const IndexRange> candidates, const std::array<double, 3>& box,
                       const ForceParams& params) {
  return dispatch(particles, i, candidates, box, params);
}

STARDAG_HYDRO_CLONES
HydroForce hydro_force(const ForceParticles& particles, std::size_t i,
                       const CandidateList& candidates, const std::array<double, 3>& box,
                       const ForceParams& params, const SleeperSignals* sleepers) {
  return dispatch(particles, i, candidates, box, params, sleepers);
}

STARDAG_HYDRO_CLONES
HydroForce hydro_force(const ForceParticles& particles, std::size_t i,
                       const PackedCandidates& candidates, const std::array<double, 3>& box,
                       const ForceParams& params, const SleeperSignals* sleepers) {
  return dispatch(particles, i, candidates, box, params, sleepers);
}

HydroForce hydro_force(const ForceParticles& particles, std::size_t i,
                       std::span<const CandidateCell> candidates, const std::array<double, 3>& box,
                       const ForceParams& params) {
  return hydro_force(particles, i, CandidateList(candidates), box, params);
}

void hydro_forces(const ForceParticles& particles, IndexRange targets,
                  std::span<const IndexRange> candidates, const std::array<double, 3>& box,
                  const ForceParams& params, const ForceResults& out) {
  for (std::size_t i = targets.begin; i < targets.end; ++i)
    store(hydro_force(particles, i, candidates, box, params), i, out);
}

void hydro_forces(const ForceParticles& particles, IndexRange targets,
                  std::span<const CandidateCell> candidates, const std::array<double, 3>& box,
                  const ForceParams& params, const ForceResults& out) {
  const CandidateList list(candidates);
  for (std::size_t i = targets.begin; i < targets.end; ++i)
    store(hydro_force(particles, i, list, box, params), i, out);
}

void hydro_forces(const ForceParticles& particles, std::span<const std::size_t> targets,
                  std::span<const IndexRange> candidates, const std::array<double, 3>& box,
                  const ForceParams& params, const ForceResults& out) {
  for (const std::size_t i : targets)
    store(hydro_force(particles, i, candidates, box, params), i, out);
}

void hydro_forces(const ForceParticles& particles, std::span<const std::size_t> targets,
                  std::span<const CandidateCell> candidates, const std::array<double, 3>& box,
                  const ForceParams& params, const ForceResults& out) {
  const CandidateList list(candidates);
  for (const std::size_t i : targets) store(hydro_force(particles, i, list, box, params), i, out);
}

void prepare_force_inputs(IndexRange range, std::span<const double> entropies,
                          std::span<const double> densities,
                          std::span<const double> smoothing_lengths,
                          std::span<const double> grad_h_factors,
                          std::span<const double> velocity_divergences,
                          std::span<const double> velocity_curls, double gamma,
                          const ForceInputs& out) {
  for (std::size_t i = range.begin; i < range.end; ++i) {
    const double rho = densities[i];
    const double pressure = pressure_from_entropy(entropies[i], rho, gamma);
    const double c = sound_speed(pressure, rho, gamma);
    if (!out.pressures.empty()) out.pressures[i] = pressure;
    out.pressure_terms[i] = grad_h_factors[i] * pressure / (rho * rho);
    out.sound_speeds[i] = c;
    out.balsara[i] =
        balsara_switch(velocity_divergences[i], velocity_curls[i], c, smoothing_lengths[i]);
  }
}

}  // namespace stardag::physics::hydro
