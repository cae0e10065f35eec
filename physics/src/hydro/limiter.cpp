#include "stardag/physics/hydro/limiter.hpp"

#include <algorithm>
#include <cmath>

#include "pair_loop.hpp"
#include "stardag/physics/hydro/timestep.hpp"
#include "stardag/physics/hydro/viscosity.hpp"

namespace stardag::physics::hydro {
namespace {

// Calls batch(sep, js, r2s, n) with the gather-and-scatter neighbours of i, 0 < r_ij <
// max(h_i, h_j), as the force loop has them.
template <bool kPeriodic, typename Batch>
STARDAG_HYDRO_INLINE void for_each_neighbour_batch(const LimiterParticles& p, std::size_t i,
                                                   const CandidateList& candidates,
                                                   const MinimumImage& image, Batch&& batch) {
  const double* x = p.positions.data();
  const double* h = p.smoothing_lengths.data();
  const double target[3] = {x[3 * i], x[3 * i + 1], x[3 * i + 2]};
  const double hi = h[i], hi2 = hi * hi;
  const detail::Separation<kPeriodic> sep(x, target, image);
  detail::for_each_batch(
      sep, candidates,
      [hi](double h_max) STARDAG_HYDRO_LAMBDA {
        const double reach = std::max(hi, h_max);
        return reach * reach;
      },
      [h, hi2](std::size_t j, double r2)
          STARDAG_HYDRO_LAMBDA { return (r2 < std::max(hi2, h[j] * h[j])) & (r2 > 0.0); },
      [&](const std::size_t* js, const double* r2, std::size_t n)
          STARDAG_HYDRO_LAMBDA { batch(sep, js, r2, n); });
}

template <bool kPeriodic>
STARDAG_HYDRO_INLINE int min_bin_impl(const LimiterParticles& p, std::size_t i,
                                      const CandidateList& candidates, const MinimumImage& image) {
  const std::int64_t* bins = p.time_bins.data();
  std::int64_t lowest = kNoNeighbourBin;
  for_each_neighbour_batch<kPeriodic>(
      p, i, candidates, image,
      [&](const auto&, const std::size_t* js, const double*, std::size_t n) STARDAG_HYDRO_LAMBDA {
        for (std::size_t t = 0; t < n; ++t) lowest = std::min(lowest, bins[js[t]]);
      });
  return static_cast<int>(lowest);
}

template <bool kPeriodic>
STARDAG_HYDRO_INLINE NeighbourSignal signal_impl(const LimiterParticles& p, std::size_t i,
                                                 const CandidateList& candidates,
                                                 const MinimumImage& image) {
  const double* v = p.velocities.data();
  const double* c = p.sound_speeds.data();
  const std::int64_t* bins = p.time_bins.data();
  const double vxi = v[3 * i], vyi = v[3 * i + 1], vzi = v[3 * i + 2];
  const double c_i = c[i];
  std::int64_t lowest = kNoNeighbourBin;
  double v_sig_max = 2.0 * c_i;
  for_each_neighbour_batch<kPeriodic>(
      p, i, candidates, image,
      [&](const auto& sep, const std::size_t* js, const double* r2, std::size_t n)
          STARDAG_HYDRO_LAMBDA {
            // Gathered first, then branch-free, as in the force loop, so that it vectorises; w_ij
            // is rounded as there, so both see the same signal velocity.
            constexpr std::size_t kN = detail::kPairBatch;
            double approach[kN], cj[kN];
            for (std::size_t t = 0; t < n; ++t) {
              const std::size_t j = js[t];
              lowest = std::min(lowest, bins[j]);
              approach[t] = (vxi - v[3 * j]) * sep(j, 0) + (vyi - v[3 * j + 1]) * sep(j, 1) +
                            (vzi - v[3 * j + 2]) * sep(j, 2);
              cj[t] = c[j];
            }
            for (std::size_t t = 0; t < n; ++t)
              v_sig_max = std::max(
                  v_sig_max, signal_velocity(c_i, cj[t], approach[t] * (1.0 / std::sqrt(r2[t]))));
          });
  return {static_cast<int>(lowest), v_sig_max};
}

}  // namespace

STARDAG_HYDRO_CLONES
NeighbourSignal neighbour_signal(const LimiterParticles& particles, std::size_t i,
                                 const CandidateList& candidates,
                                 const std::array<double, 3>& box) {
  const MinimumImage image(box);
  return image.periodic ? signal_impl<true>(particles, i, candidates, image)
                        : signal_impl<false>(particles, i, candidates, image);
}

STARDAG_HYDRO_CLONES
int min_neighbour_bin(const LimiterParticles& particles, std::size_t i,
                      const CandidateList& candidates, const std::array<double, 3>& box) {
  const MinimumImage image(box);
  return image.periodic ? min_bin_impl<true>(particles, i, candidates, image)
                        : min_bin_impl<false>(particles, i, candidates, image);
}

NeighbourSignal neighbour_signal(const LimiterParticles& particles, std::size_t i,
                                 std::span<const CandidateCell> candidates,
                                 const std::array<double, 3>& box) {
  return neighbour_signal(particles, i, CandidateList(candidates), box);
}

int min_neighbour_bin(const LimiterParticles& particles, std::size_t i,
                      std::span<const CandidateCell> candidates, const std::array<double, 3>& box) {
  return min_neighbour_bin(particles, i, CandidateList(candidates), box);
}

}  // namespace stardag::physics::hydro
