#include "stardag/physics/hydro/limiter.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "pair_loop.hpp"
#include "stardag/physics/hydro/kernel.hpp"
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
          STARDAG_HYDRO_LAMBDA { return detail::is_force_neighbour(r2, hi2, h[j]); },
      [&](const std::size_t* js, const double* r2, std::size_t n)
          STARDAG_HYDRO_LAMBDA { batch(sep, js, r2, n); });
}

template <bool kPeriodic>
STARDAG_HYDRO_INLINE int packed_min_bin_impl(const LimiterParticles& p, std::size_t i,
                                             const PackedCandidates& candidates,
                                             const MinimumImage& image) {
  const double* x = p.positions.data();
  const double* packed_h = candidates.smoothing_length();
  const std::int64_t* bins = p.time_bins.data();
  const double target[3] = {x[3 * i], x[3 * i + 1], x[3 * i + 2]};
  const double hi = p.smoothing_lengths[i], hi2 = hi * hi;
  const detail::Separation<kPeriodic> sep(x, target, image);
  std::int64_t lowest = kNoNeighbourBin;
  detail::for_each_packed(
      sep, candidates,
      [packed_h, hi2](std::size_t s, double r2)
          STARDAG_HYDRO_LAMBDA { return detail::is_force_neighbour(r2, hi2, packed_h[s]); },
      [&](const std::size_t* js, const double*, std::size_t n) STARDAG_HYDRO_LAMBDA {
        for (std::size_t t = 0; t < n; ++t) lowest = std::min(lowest, bins[js[t]]);
      });
  return static_cast<int>(lowest);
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
  const std::int64_t* begins = p.step_begins.empty() ? nullptr : p.step_begins.data();
  const std::int64_t source_tick = p.source_tick;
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
              // A neighbour that gives no signal counts as c_j = 0 at rest: c_i < 2 c_i.
              if (begins && begins[j] != source_tick) approach[t] = cj[t] = 0.0;
            }
            for (std::size_t t = 0; t < n; ++t)
              v_sig_max = std::max(
                  v_sig_max, signal_velocity(c_i, cj[t], approach[t] * (1.0 / std::sqrt(r2[t]))));
          });
  return {static_cast<int>(lowest), v_sig_max};
}

// Branch-free, so that the irregular in/out pattern of a chunk's surroundings costs no
// mispredictions; bins are compared as doubles (exact below 2^53) to keep one data type.
template <bool kPeriodic, bool kSignal>
STARDAG_HYDRO_INLINE ChunkBounds bounds_impl(const LimiterParticles& p,
                                             const CandidateList& candidates,
                                             const std::array<double, 3>& centre,
                                             const std::array<double, 3>& half_width, double h_max,
                                             const std::array<double, 3>& v_ref,
                                             const MinimumImage& image) {
  const double* x = p.positions.data();
  const double* h = p.smoothing_lengths.data();
  const std::int64_t* bins = p.time_bins.data();
  const double* v = p.velocities.data();
  const double* c = p.sound_speeds.data();
  constexpr double kNone = 0x1p62;
  double lowest = kNone, largest = 0.0;
  for (const CandidateCell& near : candidates) {
    for (std::size_t j = near.range.begin; j < near.range.end; ++j) {
      double gap2 = 0.0;
      for (int k = 0; k < 3; ++k) {
        double delta = x[3 * j + k] - centre[k];
        if constexpr (kPeriodic) delta = image.wrap(delta, k);
        const double gap = positive_part(std::abs(delta) - half_width[k]);
        gap2 += gap * gap;
      }
      const double reach = std::max(h[j], h_max);
      const bool in = gap2 < reach * reach;
      const double bin = static_cast<double>(bins[j]);
      lowest = std::min(lowest, in ? bin : kNone);
      if constexpr (kSignal) {
        // |dv| <= |dv_x| + |dv_y| + |dv_z|: a looser bound without a square root.
        const double dv = std::abs(v[3 * j] - v_ref[0]) + std::abs(v[3 * j + 1] - v_ref[1]) +
                          std::abs(v[3 * j + 2] - v_ref[2]);
        largest = std::max(largest, in ? c[j] + 3.0 * dv : 0.0);
      }
    }
  }
  const std::int64_t lowest_bin = lowest == kNone ? std::numeric_limits<std::int64_t>::max()
                                                  : static_cast<std::int64_t>(lowest);
  return {lowest_bin, largest};
}

}  // namespace

STARDAG_HYDRO_CLONES
ChunkBounds chunk_neighbour_bounds(const LimiterParticles& particles,
                                   const CandidateList& candidates,
                                   const std::array<double, 3>& centre,
                                   const std::array<double, 3>& half_width, double h_max,
                                   const std::array<double, 3>& v_ref, bool with_signal,
                                   const std::array<double, 3>& box) {
  const MinimumImage image(box);
  if (image.periodic)
    return with_signal ? bounds_impl<true, true>(particles, candidates, centre, half_width, h_max,
                                                 v_ref, image)
                       : bounds_impl<true, false>(particles, candidates, centre, half_width, h_max,
                                                  v_ref, image);
  return with_signal ? bounds_impl<false, true>(particles, candidates, centre, half_width, h_max,
                                                v_ref, image)
                     : bounds_impl<false, false>(particles, candidates, centre, half_width, h_max,
                                                 v_ref, image);
}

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

STARDAG_HYDRO_CLONES
int min_neighbour_bin(const LimiterParticles& particles, std::size_t i,
                      const PackedCandidates& candidates, const std::array<double, 3>& box) {
  const MinimumImage image(box);
  return image.periodic && candidates.wraps()
             ? packed_min_bin_impl<true>(particles, i, candidates, image)
             : packed_min_bin_impl<false>(particles, i, candidates, image);
}

std::int64_t lowest_packed_bin(const LimiterParticles& particles,
                               const PackedCandidates& candidates) {
  std::int64_t lowest = std::numeric_limits<std::int64_t>::max();
  const std::size_t* index = candidates.index();
  for (std::size_t s = 0; s < candidates.size(); ++s)
    lowest = std::min(lowest, particles.time_bins[index[s]]);
  return lowest;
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
