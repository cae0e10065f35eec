// Glass relaxation. Each particle feels the repulsion -grad_i sum_j W(r_ij, h) of its
// neighbours at a fixed support h: the SPH pressure force of a gas with P / rho^2 constant,
// so particles leave over-dense spots until every kernel sum is nearly the same. The motion is
// damped (velocity times kDamping each iteration) and no particle moves more than kMaxStep
// spacings per iteration, so the pattern freezes as a glass, not a crystal. Iterations are
// Jacobi sweeps (all forces from the previous positions), so the result does not depend on
// the thread count. 200 iterations from a stratified start leave the 48-neighbour SPH
// density uniform to about 0.4% rms (1.4% at the extremes); a lattice at 48 neighbours is off
// by 0.4% everywhere and anisotropic.
#include "glass.hpp"

#include <fmt/format.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "lattice.hpp"
#include "stardag/error.hpp"
#include "stardag/physics/hydro/kernel.hpp"
#include "stardag/physics/hydro/neighbours.hpp"

namespace stardag::ics::detail {
namespace {

// Found by relaxing 16^3 glasses: larger gains oscillate, smaller ones converge slower.
constexpr double kGain = 0.05 / 48.0;  // step per unit force, in kernel supports
constexpr double kDamping = 0.8;
constexpr double kMaxStep = 0.1;  // spacings per iteration
constexpr double kSkin = 0.5;     // of the neighbour lists, in spacings

// Particles binned into cells at least h wide, so neighbours lie in the 27 around a cell (or
// in all cells along an axis that has fewer than 3).
class CellGrid {
 public:
  CellGrid(std::array<double, 3> side, double h) {
    for (int d = 0; d < 3; ++d) {
      cells_[d] = std::max<std::size_t>(1, static_cast<std::size_t>(side[d] / h));
      inverse_width_[d] = static_cast<double>(cells_[d]) / side[d];
    }
    start_.resize(cells_[0] * cells_[1] * cells_[2] + 1);
  }

  // Counting sort by cell: particles of a cell in index order, so sums run in a fixed order.
  void bin(const std::vector<std::array<double, 3>>& x) {
    cell_of_.resize(x.size());
    order_.resize(x.size());
    std::fill(start_.begin(), start_.end(), 0);
    for (std::size_t p = 0; p < x.size(); ++p) {
      cell_of_[p] = index(cell_coordinates(x[p]));
      ++start_[cell_of_[p] + 1];
    }
    for (std::size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
    std::vector<std::size_t> next(start_.begin(), start_.end() - 1);
    for (std::size_t p = 0; p < x.size(); ++p) order_[next[cell_of_[p]]++] = p;
  }

  // Calls visit(q) for every particle q of the cells around position x's cell.
  template <class Visit>
  void for_each_candidate(const std::array<double, 3>& x, Visit&& visit) const {
    const std::array<std::size_t, 3> c = cell_coordinates(x);
    std::array<std::array<std::size_t, 3>, 3> around{};
    std::array<std::size_t, 3> count{};
    for (int d = 0; d < 3; ++d) {
      const std::size_t n = cells_[d];
      if (n < 3) {
        count[d] = n;
        for (std::size_t k = 0; k < n; ++k) around[d][k] = k;
      } else {
        count[d] = 3;
        around[d] = {(c[d] + n - 1) % n, c[d], (c[d] + 1) % n};
      }
    }
    for (std::size_t i = 0; i < count[0]; ++i)
      for (std::size_t j = 0; j < count[1]; ++j)
        for (std::size_t k = 0; k < count[2]; ++k) {
          const std::size_t cell = index({around[0][i], around[1][j], around[2][k]});
          for (std::size_t s = start_[cell]; s < start_[cell + 1]; ++s) visit(order_[s]);
        }
  }

 private:
  std::array<std::size_t, 3> cell_coordinates(const std::array<double, 3>& x) const {
    std::array<std::size_t, 3> c{};
    for (int d = 0; d < 3; ++d)
      c[d] = std::min(cells_[d] - 1, static_cast<std::size_t>(x[d] * inverse_width_[d]));
    return c;
  }
  std::size_t index(const std::array<std::size_t, 3>& c) const {
    return (c[0] * cells_[1] + c[1]) * cells_[2] + c[2];
  }

  std::array<std::size_t, 3> cells_{};
  std::array<double, 3> inverse_width_{};
  std::vector<std::size_t> start_, cell_of_, order_;
};

// Verlet list: for each particle, the others within h + skin when it was built, in the grid's
// fixed order. It stays complete while no two particles have closed in by more than the skin,
// i.e. while each has moved less than half of it.
struct NeighbourList {
  std::vector<std::size_t> start;
  std::vector<std::uint32_t> index;

  void build(const std::vector<std::array<double, 3>>& x, const CellGrid& grid,
             const physics::hydro::MinimumImage& image, double radius) {
    const std::size_t n = x.size();
    const double r2_max = radius * radius;
    const auto within = [&](std::size_t p, std::size_t q) {
      double r2 = 0.0;
      for (int d = 0; d < 3; ++d) {
        const double dx = image.wrap(x[p][d] - x[q][d], d);
        r2 += dx * dx;
      }
      return q != p && r2 < r2_max;
    };
    start.assign(n + 1, 0);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const auto& range) {
      for (std::size_t p = range.begin(); p < range.end(); ++p)
        grid.for_each_candidate(x[p], [&](std::size_t q) { start[p + 1] += within(p, q); });
    });
    for (std::size_t p = 0; p < n; ++p) start[p + 1] += start[p];
    index.resize(start[n]);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const auto& range) {
      for (std::size_t p = range.begin(); p < range.end(); ++p) {
        std::size_t s = start[p];
        grid.for_each_candidate(x[p], [&](std::size_t q) {
          if (within(p, q)) index[s++] = static_cast<std::uint32_t>(q);
        });
      }
    });
  }
};

double wrap_into(double x, double side) {
  if (x < 0.0) x += side;
  if (x >= side) x -= side;
  return x < side ? x : 0.0;  // x + side can round up to side itself
}

std::vector<std::array<double, 3>> relaxed(std::array<std::size_t, 3> counts, double spacing,
                                           const GlassSettings& settings) {
  const double h = settings.support * spacing;
  std::array<double, 3> side{};
  for (int d = 0; d < 3; ++d) {
    side[d] = static_cast<double>(counts[d]) * spacing;
    if (!(side[d] >= 2.0 * h))
      fail(
          "glass: the box side {} holds {} particles, fewer than two kernel supports ({:.3g} "
          "spacings): a periodic glass needs a wider box",
          "xyz"[d], counts[d], 2.0 * settings.support);
  }
  if (counts[0] * counts[1] * counts[2] > std::numeric_limits<std::uint32_t>::max())
    fail("glass: {} x {} x {} particles is more than one glass holds (2^32)", counts[0], counts[1],
         counts[2]);
  const physics::hydro::MinimumImage image(side);

  std::vector<std::array<double, 3>> x;
  x.reserve(counts[0] * counts[1] * counts[2]);
  Random random(settings.seed);
  for (std::size_t i = 0; i < counts[0]; ++i)
    for (std::size_t j = 0; j < counts[1]; ++j)
      for (std::size_t k = 0; k < counts[2]; ++k) {
        const std::size_t cell[3] = {i, j, k};
        std::array<double, 3> p{};
        for (int d = 0; d < 3; ++d)
          p[d] = wrap_into((static_cast<double>(cell[d]) + random.uniform()) * spacing, side[d]);
        x.push_back(p);
      }

  const std::size_t n = x.size();
  std::vector<std::array<double, 3>> velocity(n, {0.0, 0.0, 0.0});
  std::vector<double> speed(n);
  CellGrid grid(side, h + kSkin * spacing);
  NeighbourList list;
  double moved = 0.0;  // largest step summed since the list was built, an upper bound
  const double inverse_h = 1.0 / h;
  for (std::size_t iteration = 0; iteration < settings.iterations; ++iteration) {
    if (iteration == 0 || 2.0 * moved > kSkin * spacing) {
      grid.bin(x);
      list.build(x, grid, image, h + kSkin * spacing);
      moved = 0.0;
    }
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const auto& range) {
      for (std::size_t p = range.begin(); p < range.end(); ++p) {
        std::array<double, 3> force{};
        for (std::size_t s = list.start[p]; s < list.start[p + 1]; ++s) {
          const std::size_t q = list.index[s];
          std::array<double, 3> dx{};
          double r2 = 0.0;
          for (int d = 0; d < 3; ++d) {
            dx[d] = image.wrap(x[p][d] - x[q][d], d);
            r2 += dx[d] * dx[d];
          }
          // -dW/dr pushes p away from q; the factor 2 is (P/rho^2)_p + (P/rho^2)_q. No
          // branch: dw/dq is zero from q = 1 on, and the floor on r only guards r = 0,
          // where dx = 0 too.
          const double r = std::max(std::sqrt(r2), 1e-300);
          const double push = -2.0 * physics::hydro::kernel_dw(r * inverse_h) / r;
          for (int d = 0; d < 3; ++d) force[d] += push * dx[d];
        }
        double s2 = 0.0;
        for (int d = 0; d < 3; ++d) {
          velocity[p][d] = kDamping * velocity[p][d] + kGain * h * force[d];
          s2 += velocity[p][d] * velocity[p][d];
        }
        speed[p] = std::sqrt(s2);
      }
    });
    const double fastest = *std::max_element(speed.begin(), speed.end());
    const double scale = fastest > kMaxStep * spacing ? kMaxStep * spacing / fastest : 1.0;
    moved += scale * fastest;
    for (std::size_t p = 0; p < n; ++p)
      for (int d = 0; d < 3; ++d) x[p][d] = wrap_into(x[p][d] + scale * velocity[p][d], side[d]);
  }
  return x;
}

// The tile along an axis of `count` particles: its largest divisor up to `largest`, unless
// that is too thin for a periodic glass, then the whole axis.
std::size_t tile_count(std::size_t count, std::size_t largest, std::size_t thinnest) {
  for (std::size_t t = std::min(count, largest); t >= thinnest && t > 0; --t)
    if (count % t == 0) return t;
  return count;
}

// The fewest particles along an axis of a periodic glass: two kernel supports, so that a
// neighbour has one image.
std::size_t thinnest_axis(const GlassSettings& settings) {
  return static_cast<std::size_t>(std::ceil(2.0 * settings.support));
}

}  // namespace

GlassSettings glass_settings(const Config& config) {
  GlassSettings settings;
  settings.support = std::cbrt(3.0 * config.real("hydro.neighbours") / (4.0 * std::numbers::pi));
  settings.seed = static_cast<std::uint64_t>(config.integer("ics.seed"));
  return settings;
}

void check_glass_axis(const Config& config, const GlassSettings& settings, std::size_t count,
                      const std::string& key) {
  if (count < thinnest_axis(settings))
    config.fail_value(key,
                      fmt::format("gives {} particles along an axis; a periodic glass needs "
                                  "at least {} (two kernel supports at hydro.neighbours = "
                                  "{:g})",
                                  count, thinnest_axis(settings), config.real("hydro.neighbours")));
}

std::vector<std::array<double, 3>> glass(std::array<std::size_t, 3> counts, double spacing,
                                         const GlassSettings& settings) {
  std::array<std::size_t, 3> tile{}, repeats{};
  for (int d = 0; d < 3; ++d) {
    tile[d] = tile_count(counts[d], settings.largest_tile, thinnest_axis(settings));
    repeats[d] = counts[d] / tile[d];
  }
  const std::vector<std::array<double, 3>> one = relaxed(tile, spacing, settings);
  std::vector<std::array<double, 3>> x;
  x.reserve(one.size() * repeats[0] * repeats[1] * repeats[2]);
  for (std::size_t a = 0; a < repeats[0]; ++a)
    for (std::size_t b = 0; b < repeats[1]; ++b)
      for (std::size_t c = 0; c < repeats[2]; ++c) {
        const std::size_t copy[3] = {a, b, c};
        for (const auto& p : one) {
          std::array<double, 3> q{};
          for (int d = 0; d < 3; ++d) {
            const double side = static_cast<double>(counts[d]) * spacing;
            q[d] = wrap_into(p[d] + static_cast<double>(copy[d] * tile[d]) * spacing, side);
          }
          x.push_back(q);
        }
      }
  return x;
}

void fill_glass(ParticleStore& store, std::size_t first, std::array<std::size_t, 3> counts,
                double spacing, std::array<double, 3> origin, std::array<double, 3> box,
                const GlassSettings& settings) {
  const auto x = glass(counts, spacing, settings);
  for (std::size_t p = 0; p < x.size(); ++p)
    for (int k = 0; k < 3; ++k)
      store.vec(Field::coordinates, first + p, k) =
          std::min(origin[k] + x[p][k], std::nextafter(box[k], 0.0));
}

}  // namespace stardag::ics::detail
