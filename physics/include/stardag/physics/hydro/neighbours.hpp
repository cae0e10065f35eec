#pragma once
// What every SPH loop needs to find its neighbours: candidate particle index ranges (the
// engine's cells, which are contiguous ranges of the Peano-Hilbert-sorted arrays), optionally
// with their bounds, and the minimum-image convention of a periodic, possibly rectangular,
// box.
#include <algorithm>
#include <array>
#include <cstddef>
#include <memory>
#include <span>
#include <vector>

namespace stardag::physics::hydro {

// Particles [begin, end) of the arrays a loop reads.
struct IndexRange {
  std::size_t begin = 0;
  std::size_t end = 0;
  std::size_t size() const { return end - begin; }
};

// A candidate range with what lets a loop skip it for a target out of reach: a box holding
// its particles at their current (drifted) positions, as centre and half widths, and the
// largest smoothing length among them (for the scatter half of the force loop). Every loop
// accepts these (as a CandidateList) in place of plain ranges; the cost is one box test per
// cell and target, against a distance test per particle saved.
struct CandidateCell {
  IndexRange range;
  std::array<double, 3> centre{};
  std::array<double, 3> half_width{};
  double h_max = 0.0;
};

// Candidate cells with their boxes and largest h also as separate arrays, so that a loop
// tests one target against many boxes in vector instructions (the cells themselves are 72
// bytes apart). Built once per chunk of targets, read by each of them.
class CandidateList {
 public:
  CandidateList() = default;
  explicit CandidateList(std::span<const CandidateCell> cells) {
    for (const CandidateCell& c : cells) push_back(c);
  }
  void clear() {
    cells_.clear();
    for (int k = 0; k < 3; ++k) {
      centre_[k].clear();
      half_width_[k].clear();
    }
    h_max_.clear();
  }
  void reserve(std::size_t cells) {
    cells_.reserve(cells);
    for (int k = 0; k < 3; ++k) {
      centre_[k].reserve(cells);
      half_width_[k].reserve(cells);
    }
    h_max_.reserve(cells);
  }
  void push_back(const CandidateCell& cell) {
    // A task's list starts empty: room for a typical reach at once instead of eight arrays
    // regrown from one element (3.6% of a glass run's instructions went to the regrowth).
    if (cells_.size() == cells_.capacity()) reserve(std::max<std::size_t>(128, 2 * cells_.size()));
    cells_.push_back(cell);
    for (int k = 0; k < 3; ++k) {
      centre_[k].push_back(cell.centre[k]);
      half_width_[k].push_back(cell.half_width[k]);
    }
    h_max_.push_back(cell.h_max);
  }
  std::size_t size() const { return cells_.size(); }
  bool empty() const { return cells_.empty(); }
  const CandidateCell& operator[](std::size_t b) const { return cells_[b]; }
  std::span<const CandidateCell> cells() const { return cells_; }
  auto begin() const { return cells_.begin(); }
  auto end() const { return cells_.end(); }
  const double* centre(int k) const { return centre_[k].data(); }
  const double* half_width(int k) const { return half_width_[k].data(); }
  const double* h_max() const { return h_max_.data(); }

 private:
  std::vector<CandidateCell> cells_;
  std::array<std::vector<double>, 3> centre_, half_width_;
  std::vector<double> h_max_;
};

struct MinimumImage;

// The particles of candidate cells that can reach some target of one group (a chunk of
// targets) by position, each particle tested once against the group's box instead of once per
// target: in a lattice or a glass a target's candidate cells hold about nine particles per
// neighbour, the packed list about three. Kept in candidate order as separate arrays (raw
// positions, smoothing lengths and particle indices) that a target's distance loop reads
// contiguously. `wraps` is false when no target of the box needs the periodic minimum image
// with any of them: loops then skip it (the image of a separation under half the box is the
// separation itself, bit for bit).
class PackedCandidates {
 public:
  // Keeps the particles j of the cells `from` whose gap to the box (centre, half_width) is
  // under max(radius, h_j) (with_reach: the force loop's gather-and-scatter reach) or radius,
  // with a margin far above rounding so that no neighbour of a target in the box is lost.
  // Cells out of reach by their boxes are skipped whole, those wholly within it kept whole.
  void pack(const CandidateList& from, const std::array<double, 3>& centre,
            const std::array<double, 3>& half_width, double radius, bool with_reach,
            std::span<const double> positions, std::span<const double> smoothing_lengths,
            const MinimumImage& image);
  std::size_t size() const { return size_; }
  bool wraps() const { return wraps_; }
  const double* position(int k) const { return position_[k].get(); }
  const double* smoothing_length() const { return h_.get(); }
  const std::size_t* index() const { return index_.get(); }

 private:
  template <bool kPeriodic, bool kWithReach>
  void pack_impl(const CandidateList& from, const std::array<double, 3>& centre,
                 const std::array<double, 3>& half_width, double radius, const double* x,
                 const double* h, const MinimumImage& image);

  // Storage only grows (a list is reused for every chunk of a task); size_ is what is used.
  // It is left uninitialised: pack writes every element it keeps before anything reads it,
  // and zero-filling (std::vector::resize) cost a memset of the whole reach per task.
  std::array<std::unique_ptr<double[]>, 3> position_;
  std::unique_ptr<double[]> h_;
  std::unique_ptr<std::size_t[]> index_;
  std::size_t capacity_ = 0;
  std::size_t size_ = 0;
  bool wraps_ = false;
};

// Minimum image in a box with sides `box` (all positive: periodic; all zero: open, as in
// physics::drift). Positions must lie in [0, box) on each axis, and smoothing lengths must
// stay below half the shortest side, so that a neighbour has one image.
struct MinimumImage {
  explicit MinimumImage(const std::array<double, 3>& box)
      : side(box),
        inverse{box[0] > 0.0 ? 1.0 / box[0] : 0.0, box[1] > 0.0 ? 1.0 / box[1] : 0.0,
                box[2] > 0.0 ? 1.0 / box[2] : 0.0},
        periodic(box[0] > 0.0 && box[1] > 0.0 && box[2] > 0.0) {}

  // Nearest image of the separation dx along axis k: dx - side * round(dx / side). Rounding by
  // adding and removing 1.5 * 2^52 (round half to even, exact for |dx / side| < 2^51) needs
  // no compare or branch, so the distance loops vectorise, and it is odd-symmetric: -dx maps
  // to the exact negative of dx's image, which keeps pair forces antisymmetric to the last
  // bit. (It relies on IEEE arithmetic as written: no -ffast-math.)
  double wrap(double dx, int k) const {
    constexpr double kRound = 0x1.8p52;
    const double n = (dx * inverse[k] + kRound) - kRound;
    return dx - n * side[k];
  }

  std::array<double, 3> side;
  std::array<double, 3> inverse;
  bool periodic;
};

}  // namespace stardag::physics::hydro
