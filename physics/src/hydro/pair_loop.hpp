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
    return from(x[3 * j + k], k);
  }

  // The separation from a candidate at coordinate xj along axis k.
  STARDAG_HYDRO_INLINE double from(double xj, int k) const {
    const double d = xi[k] - xj;
    if constexpr (kPeriodic) {
      constexpr double kRound = 0x1.8p52;
      return d - ((d * inverse[k] + kRound) - kRound) * side[k];
    }
    return d;
  }

  const double* x;
  double xi[3], side[3], inverse[3];
};

// Whether a candidate at squared distance r2 with smoothing length h_j is a force-loop
// neighbour of a target with h_i^2 = hi2: gather and scatter, r < max(h_i, h_j); the target
// itself (and any particle at the very same place, whose gradient vanishes) is left out. The
// force loop and the limiter share it, so both see the same neighbours.
STARDAG_HYDRO_INLINE bool is_force_neighbour(double r2, double hi2, double hj) {
  return (r2 < std::max(hi2, hj * hj)) & (r2 > 0.0);
}

// Collects the candidates j that pass keep(j, r2) and calls batch(js, r2s, n) with them, in
// candidate order, n <= kPairBatch at a time, js their indices and r2s their squared
// distances. Candidates of consecutive ranges share one buffer, so small cells cost little
// more than large ones; the distance loop over a range vectorises, and the hits are then
// compacted without branches (a store per candidate, the count advanced by the cut's 0 or 1).
template <bool kPeriodic, typename Keep, typename Batch>
class Batcher {
 public:
  STARDAG_HYDRO_INLINE Batcher(const Separation<kPeriodic>& sep, Keep& keep, Batch& batch)
      : sep_(sep), keep_(keep), batch_(batch) {}

  STARDAG_HYDRO_INLINE void scan(const IndexRange& range) {
    for (std::size_t first = range.begin; first < range.end;) {
      const std::size_t count = std::min(kScan - fill_, range.end - first);
      for (std::size_t c = 0; c < count; ++c) {
        const std::size_t j = first + c;
        const double dx = sep_(j, 0), dy = sep_(j, 1), dz = sep_(j, 2);
        const double r2 = dx * dx + dy * dy + dz * dz;
        r2s_[fill_ + c] = r2;
        index_[fill_ + c] = j;
        flags_[fill_ + c] = keep_(j, r2) ? 1 : 0;
      }
      fill_ += count;
      first += count;
      if (fill_ == kScan) compact();
    }
  }

  // The same over a packed list, keep_ called with the list's slot instead of the index.
  STARDAG_HYDRO_INLINE void scan(const PackedCandidates& list) {
    const double *px = list.position(0), *py = list.position(1), *pz = list.position(2);
    const std::size_t* index = list.index();
    for (std::size_t first = 0; first < list.size();) {
      const std::size_t count = std::min(kScan - fill_, list.size() - first);
      for (std::size_t c = 0; c < count; ++c) {
        const std::size_t s = first + c;
        const double dx = sep_.from(px[s], 0), dy = sep_.from(py[s], 1), dz = sep_.from(pz[s], 2);
        const double r2 = dx * dx + dy * dy + dz * dz;
        r2s_[fill_ + c] = r2;
        index_[fill_ + c] = index[s];
        flags_[fill_ + c] = keep_(s, r2) ? 1 : 0;
      }
      fill_ += count;
      first += count;
      if (fill_ == kScan) compact();
    }
  }

  STARDAG_HYDRO_INLINE void finish() {
    compact();
    if (n_ > 0) batch_(hit_j_, hit_r2_, n_);
  }

 private:
  // Candidates are buffered kScan at a time; hits collect until the next scan could overflow
  // them, so a target with ~50 neighbours usually makes one batch call.
  static constexpr std::size_t kScan = kPairBatch / 2;

  STARDAG_HYDRO_INLINE void compact() {
    for (std::size_t c = 0; c < fill_; ++c) {
      hit_j_[n_] = index_[c];
      hit_r2_[n_] = r2s_[c];
      n_ += flags_[c];
    }
    fill_ = 0;
    if (n_ > kPairBatch - kScan) {
      batch_(hit_j_, hit_r2_, n_);
      n_ = 0;
    }
  }

  const Separation<kPeriodic>& sep_;
  Keep& keep_;
  Batch& batch_;
  std::size_t fill_ = 0, n_ = 0;
  alignas(64) double r2s_[kScan];
  alignas(64) std::size_t index_[kScan];
  alignas(64) std::size_t flags_[kScan];  // as wide as the doubles: one vector holds 4 of each
  alignas(64) double hit_r2_[kPairBatch];
  alignas(64) std::size_t hit_j_[kPairBatch];
};

// The neighbours of the target of `sep` among plain candidate ranges; see Batcher. Plain
// ranges have no box to test, so reach2 goes unused (the loops are written once for both
// kinds of candidates).
template <bool kPeriodic, typename Reach, typename Keep, typename Batch>
STARDAG_HYDRO_INLINE void for_each_batch(const Separation<kPeriodic>& sep,
                                         std::span<const IndexRange> candidates, Reach&&,
                                         Keep&& keep, Batch&& batch) {
  Batcher<kPeriodic, Keep, Batch> batcher(sep, keep, batch);
  for (const IndexRange& range : candidates) batcher.scan(range);
  batcher.finish();
}

// The same among candidate cells, skipping those whose box lies farther from the target
// than sqrt(reach2(h_max)), h_max the cell's largest smoothing length. The box tests of a
// block of cells run first, in a loop of their own over the list's arrays: branch-free (a
// positive part, no compare, so irregular boxes such as a glass's mispredict nothing) and
// vectorised; then the particles of the boxes in reach.
template <bool kPeriodic, typename Reach, typename Keep, typename Batch>
STARDAG_HYDRO_INLINE void for_each_batch(const Separation<kPeriodic>& sep,
                                         const CandidateList& candidates, Reach&& reach2,
                                         Keep&& keep, Batch&& batch) {
  Batcher<kPeriodic, Keep, Batch> batcher(sep, keep, batch);
  constexpr std::size_t kBoxes = 64;
  alignas(64) std::uint64_t in_reach[kBoxes];
  const double *cx = candidates.centre(0), *cy = candidates.centre(1), *cz = candidates.centre(2);
  const double *wx = candidates.half_width(0), *wy = candidates.half_width(1),
               *wz = candidates.half_width(2), *h_max = candidates.h_max();
  const auto gap = [&sep](double d, double w, int k) STARDAG_HYDRO_LAMBDA {
    if constexpr (kPeriodic) {
      constexpr double kRound = 0x1.8p52;
      d -= ((d * sep.inverse[k] + kRound) - kRound) * sep.side[k];
    }
    return positive_part(std::abs(d) - w);
  };
  for (std::size_t block = 0; block < candidates.size(); block += kBoxes) {
    const std::size_t boxes = std::min(kBoxes, candidates.size() - block);
    for (std::size_t b = 0; b < boxes; ++b) {
      const std::size_t c = block + b;
      const double gx = gap(sep.xi[0] - cx[c], wx[c], 0);
      const double gy = gap(sep.xi[1] - cy[c], wy[c], 1);
      const double gz = gap(sep.xi[2] - cz[c], wz[c], 2);
      in_reach[b] = gx * gx + gy * gy + gz * gz < reach2(h_max[c]) ? 1 : 0;
    }
    for (std::size_t b = 0; b < boxes; ++b)
      if (in_reach[b]) batcher.scan(candidates[block + b].range);
  }
  batcher.finish();
}

// The neighbours of the target of `sep` in a packed list (see PackedCandidates); keep(s, r2)
// gets the list's slot s, so a loop can read the candidate's packed smoothing length.
template <bool kPeriodic, typename Keep, typename Batch>
STARDAG_HYDRO_INLINE void for_each_packed(const Separation<kPeriodic>& sep,
                                          const PackedCandidates& candidates, Keep&& keep,
                                          Batch&& batch) {
  Batcher<kPeriodic, Keep, Batch> batcher(sep, keep, batch);
  batcher.scan(candidates);
  batcher.finish();
}

}  // namespace stardag::physics::hydro::detail
