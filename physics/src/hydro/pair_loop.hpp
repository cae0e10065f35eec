#pragma once
// The neighbour search shared by the density and force kernels (internal to
// physics/src/hydro). Candidates outnumber neighbours about ten to one, so candidates are
// taken in batches: a branch-free pass computes every squared distance (the compiler
// vectorises it), the indices that pass the cut are compacted, and the kernel then works on
// the compacted neighbours only, again in branch-free loops over local arrays.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <type_traits>

#include "stardag/physics/hydro/kernel.hpp"
#include "stardag/physics/hydro/neighbours.hpp"

// The public kernels get an AVX2 clone, chosen at load time where the CPU has it (GCC and
// Clang on x86-64 Linux; elsewhere, or when the whole build already targets AVX2, one plain
// version). AVX2 without FMA: a fused multiply-add would round the two halves of a pair term
// differently from the two sides and break the bitwise antisymmetry of pair forces.
#if defined(__x86_64__) && defined(__linux__) && defined(__GNUC__) && !defined(__AVX2__)
#define STARDAG_HYDRO_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define STARDAG_HYDRO_CLONES
#endif
// The loop templates are forced inline so that each clone compiles them for its own target.
#define STARDAG_HYDRO_INLINE [[gnu::always_inline]] inline
#define STARDAG_HYDRO_LAMBDA __attribute__((always_inline))

namespace stardag::physics::hydro::detail {

inline constexpr std::size_t kPairBatch = 128;

// Minimum-image separation x_i - x_j of the candidates of one target; see MinimumImage::wrap
// for the rounding trick, spelled out here on locals.
template <bool kPeriodic>
struct Separation {
  Separation(const double* positions, const double (&target)[3], const MinimumImage& image)
      : x(positions),
        xi{target[0], target[1], target[2]},
        side{image.side[0], image.side[1], image.side[2]},
        inverse{image.inverse[0], image.inverse[1], image.inverse[2]} {}

  STARDAG_HYDRO_INLINE double operator()(std::size_t j, int k) const {
    const double d = xi[k] - x[3 * j + k];
    if constexpr (kPeriodic) {
      constexpr double kRound = 0x1.8p52;
      return d - ((d * inverse[k] + kRound) - kRound) * side[k];
    }
    return d;
  }

  // Whether the box of `cell` comes closer to the target than sqrt(reach2).
  STARDAG_HYDRO_INLINE bool reaches(const CandidateCell& cell, double reach2) const {
    double d2 = 0.0;
    for (int k = 0; k < 3; ++k) {
      double d = xi[k] - cell.centre[k];
      if constexpr (kPeriodic) {
        constexpr double kRound = 0x1.8p52;
        d -= ((d * inverse[k] + kRound) - kRound) * side[k];
      }
      // max(|d| - w, 0) as a positive part: no compare, so no branch to mispredict when
      // the boxes around a target are irregular (a glass), and the loop vectorises.
      d = positive_part(std::abs(d) - cell.half_width[k]);
      d2 += d * d;
    }
    return d2 < reach2;
  }

  const double* x;
  double xi[3], side[3], inverse[3];
};

inline const IndexRange& range_of(const IndexRange& range) { return range; }
inline const IndexRange& range_of(const CandidateCell& cell) { return cell.range; }

// Calls batch(js, r2s, n) with the candidates j that pass keep(j, r2), in candidate order,
// n <= kPairBatch at a time, js their indices and r2s their squared distances. Candidates
// of consecutive ranges share one buffer, so small cells cost little more than large ones;
// the distance loop over a range vectorises, and the hits are then compacted without
// branches (a store per candidate, the count advanced by the cut's 0 or 1). CandidateCells
// farther from the target than sqrt(reach2(cell)) are skipped whole.
template <bool kPeriodic, typename Range, typename Reach, typename Keep, typename Batch>
STARDAG_HYDRO_INLINE void for_each_batch(const Separation<kPeriodic>& sep,
                                         std::span<const Range> candidates, Reach&& reach2,
                                         Keep&& keep, Batch&& batch) {
  // Candidates are buffered kScan at a time; hits collect until the next scan could overflow
  // them, so a target with ~50 neighbours usually makes one batch call.
  constexpr std::size_t kScan = kPairBatch / 2;
  alignas(64) double r2s[kScan];
  alignas(64) std::size_t index[kScan];
  alignas(64) std::size_t flags[kScan];  // as wide as the doubles, so one vector holds 4 of each
  alignas(64) double hit_r2[kPairBatch];
  alignas(64) std::size_t hit_j[kPairBatch];
  std::size_t fill = 0, n = 0;
  auto compact = [&]() STARDAG_HYDRO_LAMBDA {
    for (std::size_t c = 0; c < fill; ++c) {
      hit_j[n] = index[c];
      hit_r2[n] = r2s[c];
      n += flags[c];
    }
    fill = 0;
    if (n > kPairBatch - kScan) {
      batch(hit_j, hit_r2, n);
      n = 0;
    }
  };
  const auto scan = [&](const IndexRange& range) STARDAG_HYDRO_LAMBDA {
    for (std::size_t first = range.begin; first < range.end;) {
      const std::size_t count = std::min(kScan - fill, range.end - first);
      for (std::size_t c = 0; c < count; ++c) {
        const std::size_t j = first + c;
        const double dx = sep(j, 0), dy = sep(j, 1), dz = sep(j, 2);
        const double r2 = dx * dx + dy * dy + dz * dz;
        r2s[fill + c] = r2;
        index[fill + c] = j;
        flags[fill + c] = keep(j, r2) ? 1 : 0;
      }
      fill += count;
      first += count;
      if (fill == kScan) compact();
    }
  };
  if constexpr (std::is_same_v<Range, CandidateCell>) {
    // The box tests of a block of candidates first, in a loop of their own without
    // branches (it pipelines, where a test between particle scans stalls on its branch);
    // then the particles of the boxes in reach.
    constexpr std::size_t kBoxes = 64;
    alignas(64) std::uint8_t in_reach[kBoxes];
    for (std::size_t block = 0; block < candidates.size(); block += kBoxes) {
      const std::size_t boxes = std::min(kBoxes, candidates.size() - block);
      for (std::size_t b = 0; b < boxes; ++b) {
        const CandidateCell& cell = candidates[block + b];
        in_reach[b] = sep.reaches(cell, reach2(cell)) ? 1 : 0;
      }
      for (std::size_t b = 0; b < boxes; ++b)
        if (in_reach[b]) scan(candidates[block + b].range);
    }
  } else {
    for (const Range& candidate : candidates) scan(range_of(candidate));
  }
  compact();
  if (n > 0) batch(hit_j, hit_r2, n);
}

}  // namespace stardag::physics::hydro::detail
