#include "stardag/physics/hydro/neighbours.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <type_traits>

#include "pair_loop.hpp"
#include "stardag/physics/hydro/kernel.hpp"

namespace stardag::physics::hydro {

template <bool kPeriodic, bool kWithReach>
STARDAG_HYDRO_INLINE void PackedCandidates::pack_impl(const CandidateList& from,
                                                      const std::array<double, 3>& centre,
                                                      const std::array<double, 3>& half_width,
                                                      double radius, const double* x,
                                                      const double* h, const MinimumImage& image) {
  // The box's centre and half widths are rounded, and so are the gaps: a relative margin
  // of 1e-9 on the squared reach keeps every particle a target of the box could reach.
  // (Keeping too many costs only a distance test in each target's loop.)
  constexpr double kMargin = 1.0 + 1e-9;
  const double radius2 = radius * radius * kMargin;
  // A target in the box is at most half_width farther than the centre: a separation under
  // 0.49 of the side is its own image.
  double unwrapped[3];
  for (int k = 0; k < 3; ++k) unwrapped[k] = 0.49 * image.side[k] - half_width[k];
  const auto separation = [&](double d, int k) STARDAG_HYDRO_LAMBDA {
    if constexpr (kPeriodic) return image.wrap(d, k);
    return d;
  };
  double *px = position_[0].get(), *py = position_[1].get(), *pz = position_[2].get();
  double* ph = h_.get();
  std::size_t* index = index_.get();
  std::size_t n = 0;
  bool wraps = false;
  constexpr std::size_t kMaxRange = 64;
  alignas(64) std::uint64_t keep[kMaxRange];
  // The cells' boxes a block at a time, in a branch-free loop over the list's arrays
  // (vectorised): skipped when the boxes are farther apart than the reach, kept whole when
  // the cell's box lies wholly within `radius` of the target box, and whether a pair might
  // need the periodic image.
  constexpr std::size_t kBlock = 64;
  constexpr std::uint64_t kInReach = 1, kWhole = 2, kFar = 4;
  alignas(64) std::uint64_t verdict[kBlock];
  const double *cx = from.centre(0), *cy = from.centre(1), *cz = from.centre(2);
  const double *wx = from.half_width(0), *wy = from.half_width(1), *wz = from.half_width(2);
  const double* h_max = from.h_max();
  const double whole2 = radius * radius;
  for (std::size_t block = 0; block < from.size(); block += kBlock) {
    const std::size_t cells = std::min(kBlock, from.size() - block);
    for (std::size_t b = 0; b < cells; ++b) {
      const std::size_t c = block + b;
      const double d[3] = {centre[0] - cx[c], centre[1] - cy[c], centre[2] - cz[c]};
      const double w[3] = {wx[c], wy[c], wz[c]};
      double near2 = 0.0, far2 = 0.0;
      bool far = false;
      for (int k = 0; k < 3; ++k) {
        if constexpr (kPeriodic) far = far | (std::abs(d[k]) + w[k] >= unwrapped[k]);
        const double distance = std::abs(separation(d[k], k));
        const double gap = positive_part(distance - w[k] - half_width[k]);
        const double out = positive_part(distance + w[k] - half_width[k]);
        near2 += gap * gap;
        far2 += out * out;
      }
      double reach2 = radius2;
      if constexpr (kWithReach) reach2 = std::max(radius2, h_max[c] * h_max[c] * kMargin);
      verdict[b] =
          (near2 < reach2 ? kInReach : 0) | (far2 < whole2 ? kWhole : 0) | (far ? kFar : 0);
    }
    for (std::size_t b = 0; b < cells; ++b) {
      if (!(verdict[b] & kInReach)) continue;
      const IndexRange range = from[block + b].range;
      const bool whole = (verdict[b] & kWhole) || range.size() > kMaxRange;
      if (!whole) {
        // Branch-free over the cell's particles, an axis at a time (vectorised), then
        // compacted.
        const std::size_t count = range.size();
        const double* xs = x + 3 * range.begin;
        alignas(64) double gap2[kMaxRange];
        // Cells that no pair reaches across a face need no minimum image (it would return
        // the separation itself, bit for bit).
        const bool image_needed = kPeriodic && (verdict[b] & kFar);
        // The first axis sets gap2 (no zeroing pass: a call to memset per cell, 3.6% of a
        // glass run's instructions), the others add to it.
        const auto gaps = [&](auto with_image) STARDAG_HYDRO_LAMBDA {
          const auto gap = [&](std::size_t c, int k) STARDAG_HYDRO_LAMBDA {
            const double d = centre[k] - xs[3 * c + k];
            if constexpr (decltype(with_image)::value)
              return positive_part(std::abs(separation(d, k)) - half_width[k]);
            return positive_part(std::abs(d) - half_width[k]);
          };
          for (std::size_t c = 0; c < count; ++c) {
            const double g = gap(c, 0);
            gap2[c] = g * g;
          }
          for (int k = 1; k < 3; ++k) {
            for (std::size_t c = 0; c < count; ++c) {
              const double g = gap(c, k);
              gap2[c] += g * g;
            }
          }
        };
        if (image_needed)
          gaps(std::true_type{});
        else
          gaps(std::false_type{});
        for (std::size_t c = 0; c < count; ++c) {
          double reach2 = radius2;
          if constexpr (kWithReach) {
            const double hj = h[range.begin + c];
            reach2 = std::max(radius2, hj * hj * kMargin);
          }
          keep[c] = gap2[c] < reach2 ? 1 : 0;
        }
      }
      std::size_t kept = 0;
      for (std::size_t c = 0; c < range.size(); ++c) {
        const std::size_t j = range.begin + c;
        px[n] = x[3 * j];
        py[n] = x[3 * j + 1];
        pz[n] = x[3 * j + 2];
        if constexpr (kWithReach) ph[n] = h[j];
        index[n] = j;
        const std::size_t in = whole ? 1 : keep[c];
        n += in;
        kept += in;
      }
      wraps = wraps || ((verdict[b] & kFar) && kept > 0);
    }
  }
  size_ = n;
  wraps_ = wraps;
}

STARDAG_HYDRO_CLONES
void PackedCandidates::pack(const CandidateList& from, const std::array<double, 3>& centre,
                            const std::array<double, 3>& half_width, double radius, bool with_reach,
                            std::span<const double> positions,
                            std::span<const double> smoothing_lengths, const MinimumImage& image) {
  std::size_t total = 0;
  for (const CandidateCell& cell : from) total += cell.range.size();  // an upper bound
  if (capacity_ < total) {  // the old contents need not survive
    for (auto& p : position_) p = std::make_unique_for_overwrite<double[]>(total);
    h_ = std::make_unique_for_overwrite<double[]>(total);
    index_ = std::make_unique_for_overwrite<std::size_t[]>(total);
    capacity_ = total;
  }
  const double* x = positions.data();
  const double* h = smoothing_lengths.data();
  if (image.periodic) {
    if (with_reach)
      pack_impl<true, true>(from, centre, half_width, radius, x, h, image);
    else
      pack_impl<true, false>(from, centre, half_width, radius, x, h, image);
  } else {
    if (with_reach)
      pack_impl<false, true>(from, centre, half_width, radius, x, h, image);
    else
      pack_impl<false, false>(from, centre, half_width, radius, x, h, image);
  }
}

}  // namespace stardag::physics::hydro
