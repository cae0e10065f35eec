// The density loop and the smoothing-length iteration (hydro/density.hpp,
// hydro/smoothing_length.hpp): exact densities on lattices, the kernel mass, convergence from
// bad guesses, the bisection fallback, the error for a particle that cannot converge, the
// grad-h factor and the velocity divergence and curl.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "stardag/error.hpp"
#include "test_hydro_common.hpp"

namespace stardag::physics::hydro {
namespace {

using testing::Gas;
constexpr double kPi = std::numbers::pi;

double kernel_mass(double h, double rho) { return 4.0 * kPi / 3.0 * h * h * h * rho; }

// rho_i by a different route: W summed over the 27 periodic images of every particle.
double direct_density(const Gas& gas, std::size_t i) {
  double rho = 0.0;
  for (std::size_t j = 0; j < gas.size(); ++j)
    for (int a = -1; a <= 1; ++a)
      for (int b = -1; b <= 1; ++b)
        for (int c = -1; c <= 1; ++c) {
          const double dx = gas.pos[3 * i] - gas.pos[3 * j] + a * gas.box[0];
          const double dy = gas.pos[3 * i + 1] - gas.pos[3 * j + 1] + b * gas.box[1];
          const double dz = gas.pos[3 * i + 2] - gas.pos[3 * j + 2] + c * gas.box[2];
          rho += gas.mass[j] * kernel(std::sqrt(dx * dx + dy * dy + dz * dz), gas.h[i]);
        }
  return rho;
}

// On a cubic lattice the SPH estimate differs from the true density by a lattice-sum error
// that oscillates with h / spacing: +4.0e-3 at 48 neighbours, below 1e-3 at 32 and 58-61
// (an independent numpy lattice sum gives -8.9e-4, +4.02e-3 and +1.3e-4 at 32, 48 and 60).
TEST(HydroDensity, PeriodicLatticeIsExact) {
  const struct {
    double neighbours, error;
  } cases[] = {{32.0, -8.94e-4}, {48.0, 4.021e-3}, {60.0, 1.33e-4}};
  for (const auto& c : cases) {
    Gas gas = testing::uniform_gas(12, 0.0, c.neighbours);
    const double tolerance = 1e-6;
    const DensityStats stats = gas.solve(c.neighbours, tolerance);
    double worst = 0.0;
    for (std::size_t i = 0; i < gas.size(); ++i) {
      worst = std::max(worst, std::abs(gas.rho[i] - 1.0));
      ASSERT_NEAR(kernel_mass(gas.h[i], gas.rho[i]), c.neighbours * gas.mass[i],
                  tolerance * c.neighbours * gas.mass[i]);
      ASSERT_NEAR(gas.rho[i] - 1.0, c.error, 2e-6) << c.neighbours;
      ASSERT_NEAR(gas.div[i], 0.0, 1e-12);
    }
    EXPECT_NEAR(direct_density(gas, 0), gas.rho[0], 1e-13);
    if (c.neighbours != 48.0) {
      EXPECT_LT(worst, 1e-3);
    }
    std::printf("lattice 12^3, %g neighbours: max |rho - 1| = %.3e, %d iterations\n", c.neighbours,
                worst, stats.max_iterations);
  }
}

// A jittered lattice: every particle holds the wanted kernel mass, and rho is the SPH sum
// (checked against the image sum). The estimate itself is biased high by noise (the self
// term m W(0) is 22% of the kernel mass at 48 neighbours and a lattice compensates it
// exactly, a random set does not), so its deviation from 1 is reported, not bounded at 1e-3.
TEST(HydroDensity, JitteredBoxHoldsTheKernelMass) {
  for (double jitter : {0.1, 0.3, 0.5}) {
    Gas gas = testing::uniform_gas(12, jitter);
    const double tolerance = 1e-3;
    const DensityStats stats = gas.solve(48.0, tolerance);
    double worst = 0.0, mean = 0.0;
    for (std::size_t i = 0; i < gas.size(); ++i) {
      worst = std::max(worst, std::abs(gas.rho[i] - 1.0));
      mean += gas.rho[i] / static_cast<double>(gas.size());
      ASSERT_NEAR(kernel_mass(gas.h[i], gas.rho[i]), 48.0 * gas.mass[i],
                  tolerance * 48.0 * gas.mass[i]);
    }
    for (std::size_t i = 0; i < gas.size(); i += 101)
      EXPECT_NEAR(direct_density(gas, i), gas.rho[i], 1e-12 * gas.rho[i]);
    std::printf("jitter %.1f: mean rho - 1 = %.2e, max |rho - 1| = %.2e, max %d iterations\n",
                jitter, mean - 1.0, worst, stats.max_iterations);
  }
}

TEST(HydroDensity, ConvergesFromAFactorTwoOff) {
  Gas gas = testing::uniform_gas(10, 0.5);
  Gas reference = gas;
  reference.solve(48.0, 1e-6);
  for (double factor : {2.0, 0.5}) {
    Gas trial = gas;
    for (double& h : trial.h) h *= factor;
    const DensityStats stats = trial.solve(48.0, 1e-6);
    EXPECT_LE(stats.max_iterations, 5) << "factor " << factor;
    for (std::size_t i = 0; i < gas.size(); ++i)
      ASSERT_NEAR(trial.h[i], reference.h[i], 1e-6 * reference.h[i]);
    std::printf("guess x%.1f: at most %d iterations, %.2f on average, %zu bisections\n", factor,
                stats.max_iterations,
                static_cast<double>(stats.evaluations) / static_cast<double>(gas.size()),
                stats.bisections);
  }
}

// A particle with its neighbours on a thin shell: its kernel mass is flat (only itself)
// until h reaches the shell and then rises steeply, where Newton steps are useless. The
// bracket and bisection must still find h.
TEST(HydroDensity, BisectionFallbackConverges) {
  Gas gas;
  const std::size_t shell = 200;
  gas.resize(shell + 1);
  std::mt19937_64 engine(3);
  std::normal_distribution<double> normal;
  for (std::size_t j = 1; j <= shell; ++j) {
    double d[3] = {normal(engine), normal(engine), normal(engine)};
    const double norm = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    const double radius = 1.0 + 1e-3 * static_cast<double>(j % 7);
    for (int k = 0; k < 3; ++k) gas.pos[3 * j + k] = radius * d[k] / norm;
  }
  for (double& m : gas.mass) m = 1.0;
  const IndexRange everything = gas.all();
  const std::span<const IndexRange> candidates(&everything, 1);
  for (double h0 : {0.3, 0.999, 1.1, 3.0, 30.0}) {
    SmoothingLengthState state(h0);
    const double target = 40.0;
    bool converged = false;
    while (!converged && state.iterations < 100) {
      const DensitySums sums = density_sums(gas.density_view(), 0, state.h, candidates, gas.box);
      converged = update_smoothing_length(state, sums, target, 1e-8).converged;
      if (converged) {
        EXPECT_NEAR(sums.kernel_mass(state.h), target, 1e-8 * target);
      }
    }
    EXPECT_TRUE(converged) << "h0 = " << h0;
    // Newton is useless from inside the shell (only self: dF/dh = 0) and from far outside.
    if (h0 < 1.0 || h0 > 10.0) {
      EXPECT_GT(state.bisections, 0) << "h0 = " << h0;
    }
    EXPECT_GT(state.h, 1.0);
    std::printf("shell, h0 = %.3f: h = %.6f after %d iterations (%d bisections)\n", h0, state.h,
                state.iterations, state.bisections);
  }
}

TEST(HydroDensity, UnconvergedParticleStopsWithItsId) {
  // An open set of 4 particles holds at most 4 * 32/3 < 48 particle masses inside any h.
  Gas gas;
  gas.resize(4);
  for (std::size_t i = 0; i < 4; ++i) {
    gas.pos[3 * i] = 0.1 * static_cast<double>(i);
    gas.mass[i] = 1.0;
    gas.h[i] = 0.2;
    gas.ids[i] = 1000 + i;
  }
  try {
    gas.solve(48.0, 0.01);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("gas particle 1000"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("did not converge"), std::string::npos) << e.what();
  }
  gas.h[0] = 0.0;
  EXPECT_THROW(gas.solve(48.0, 0.01), Error);
}

TEST(HydroDensity, GradHFactorMatchesFiniteDifference) {
  Gas gas = testing::random_cloud(400, 11);
  gas.solve(40.0, 1e-8);
  const IndexRange everything = gas.all();
  const std::span<const IndexRange> candidates(&everything, 1);
  for (std::size_t i = 0; i < gas.size(); i += 37) {
    const double h = gas.h[i], e = 1e-5 * h;
    const DensitySums s = density_sums(gas.density_view(), i, h, candidates, gas.box);
    const double up = density_sums(gas.density_view(), i, h + e, candidates, gas.box).rho;
    const double down = density_sums(gas.density_view(), i, h - e, candidates, gas.box).rho;
    const double drho_dh = (up - down) / (2.0 * e);
    EXPECT_NEAR(s.drho_dh, drho_dh, 1e-6 * std::abs(s.rho / h)) << i;
    const double f = 1.0 / (1.0 + h * drho_dh / (3.0 * s.rho));
    EXPECT_NEAR(gas.f[i], f, 1e-6) << i;
    EXPECT_EQ(gas.rho[i], s.rho);
  }
}

// div v_i = -(1/rho_i) sum_j m_j v_ij . grad_i W_ij, summed directly with kernel_dr.
double direct_divergence(const Gas& gas, std::size_t i) {
  return -compression_sum(gas, i) / gas.rho[i];
}

// Linear velocity fields on an open lattice, away from its edges: div(a x) = 3a and the
// solid rotation Omega z x r has curl 2 Omega and no divergence. The SPH estimates carry the
// lattice-sum error of sum_j m_j r_ij W'(r_ij) / (3 rho), which is -0.99% at 48 neighbours
// (independent numpy lattice sum: ratio 0.990084), so they are held to 1.2% of the exact
// field and to 1e-12 of the direct sum.
TEST(HydroDensity, VelocityDivergenceAndCurl) {
  Gas gas = testing::uniform_gas(14, 0.0);
  gas.box = {0.0, 0.0, 0.0};
  const double a = -0.7, omega = 1.3;
  Gas rotating = gas;
  for (std::size_t i = 0; i < gas.size(); ++i) {
    const double x = gas.pos[3 * i] - 0.5, y = gas.pos[3 * i + 1] - 0.5;
    const double z = gas.pos[3 * i + 2] - 0.5;
    gas.vel[3 * i] = a * x;
    gas.vel[3 * i + 1] = a * y;
    gas.vel[3 * i + 2] = a * z;
    rotating.vel[3 * i] = -omega * y;
    rotating.vel[3 * i + 1] = omega * x;
  }
  gas.solve(48.0, 1e-8);
  rotating.solve(48.0, 1e-8);
  int inner = 0;
  for (std::size_t i = 0; i < gas.size(); ++i) {
    bool interior = true;
    for (int k = 0; k < 3; ++k)
      interior = interior && std::abs(gas.pos[3 * i + k] - 0.5) + gas.h[i] < 0.5;
    if (!interior) continue;
    ++inner;
    EXPECT_NEAR(gas.div[i], 3.0 * a * 0.990084, 1e-5) << i;
    EXPECT_NEAR(gas.div[i], direct_divergence(gas, i), 1e-12) << i;
    EXPECT_NEAR(gas.div[i], 3.0 * a, 0.012 * 3.0 * std::abs(a)) << i;
    EXPECT_NEAR(gas.curl[i], 0.0, 1e-12) << i;
    EXPECT_NEAR(rotating.div[i], 0.0, 1e-12) << i;
    EXPECT_NEAR(rotating.curl[i], 2.0 * omega * 0.990084, 1e-5) << i;
  }
  EXPECT_GT(inner, 8);
}

// Cells with boxes give the very sums of plain ranges (the skipped cells hold no neighbour),
// and a cell whose box is out of reach is indeed skipped.
TEST(HydroDensity, CandidateCellsPruneWithoutChangingTheSums) {
  Gas gas = testing::uniform_gas(12, 0.7);
  std::vector<CandidateCell> cells = testing::sort_into_cells(gas, 6);
  gas.solve(48.0, 1e-6);
  std::vector<IndexRange> ranges;
  for (const CandidateCell& cell : cells) ranges.push_back(cell.range);
  for (std::size_t i = 0; i < gas.size(); i += 7) {
    const DensitySums a = density_sums(gas.density_view(), i, gas.h[i], ranges, gas.box);
    const DensitySums b = density_sums(gas.density_view(), i, gas.h[i], cells, gas.box);
    ASSERT_EQ(a.rho, b.rho) << i;
    ASSERT_EQ(a.drho_dh, b.drho_dh) << i;
    ASSERT_EQ(a.div_v, b.div_v) << i;
    ASSERT_EQ(a.neighbours, b.neighbours) << i;
  }
  // Claim that particle 0's own cell lies on the far side of the box: it is skipped.
  ASSERT_EQ(cells[0].range.begin, 0u);
  std::vector<CandidateCell> lying = cells;
  for (int d = 0; d < 3; ++d) lying[0].centre[d] = gas.pos[d] + 0.5 * gas.box[d];
  lying[0].half_width = {0.01, 0.01, 0.01};
  const DensitySums honest = density_sums(gas.density_view(), 0, gas.h[0], cells, gas.box);
  const DensitySums fooled = density_sums(gas.density_view(), 0, gas.h[0], lying, gas.box);
  EXPECT_LT(fooled.neighbours, honest.neighbours);
}

// A packed list (each candidate particle tested once against a group's box) gives each
// target of the group the very sums of its candidate cells, in a periodic and an open box;
// in the periodic box, groups away from the faces need no minimum image, those at a face do.
TEST(HydroDensity, PackedCandidatesGiveTheSameSums) {
  for (const bool periodic : {true, false}) {
    Gas gas = testing::uniform_gas(12, 0.7);
    std::vector<CandidateCell> cells = testing::sort_into_cells(gas, 6);
    gas.solve(48.0, 1e-6);
    if (!periodic) gas.box = {0.0, 0.0, 0.0};  // the same particles, now with open faces
    const MinimumImage image(gas.box);
    std::size_t interior = 0, wrapping = 0, fewer = 0;
    for (std::size_t first = 0; first < gas.size(); first += 8) {
      const std::size_t last = std::min(first + 8, gas.size());
      const testing::GroupBox box = testing::group_box(gas, first, last);
      const double radius = box.h_max;
      PackedCandidates packed;
      packed.pack(CandidateList(cells), box.centre, box.half_width, radius, false, gas.pos, {},
                  image);
      if (packed.size() < gas.size()) ++fewer;
      for (std::size_t i = first; i < last; ++i) {
        const DensitySums a = density_sums(gas.density_view(), i, gas.h[i], cells, gas.box);
        const DensitySums b = density_sums(gas.density_view(), i, gas.h[i], packed, gas.box);
        ASSERT_EQ(a.rho, b.rho) << i;
        ASSERT_EQ(a.drho_dh, b.drho_dh) << i;
        ASSERT_EQ(a.div_v, b.div_v) << i;
        ASSERT_EQ(a.neighbours, b.neighbours) << i;
      }
      if (!periodic) {
        ASSERT_FALSE(packed.wraps());
        continue;
      }
      bool at_face = false;
      for (int k = 0; k < 3; ++k)
        at_face = at_face || box.centre[k] - box.half_width[k] < radius ||
                  box.centre[k] + box.half_width[k] > gas.box[k] - radius;
      if (at_face) wrapping += packed.wraps() ? 1 : 0;
      const bool deep = [&] {
        for (int k = 0; k < 3; ++k)
          if (box.centre[k] - box.half_width[k] < 0.1 * gas.box[k] + radius ||
              box.centre[k] + box.half_width[k] > 0.9 * gas.box[k] - radius)
            return false;
        return true;
      }();
      if (deep) {
        EXPECT_FALSE(packed.wraps()) << first;
        ++interior;
      }
    }
    EXPECT_GT(fewer, gas.size() / 16);  // the packing does prune
    if (periodic) {
      EXPECT_GT(interior, 0u);
      EXPECT_GT(wrapping, 0u);
    }
  }
}

// Sums at another h from the neighbours one loop cached (within kNeighbourCacheReach h) are bit
// for bit a fresh loop's, so Newton steps that shrink h, or grow it a little, need no search;
// the cached ones beyond h change nothing at h; an h beyond the cache's reach is refused.
TEST(HydroDensity, CachedNeighboursGiveTheSumsOfAFreshLoop) {
  Gas gas = testing::uniform_gas(12, 0.7);
  std::vector<CandidateCell> cells = testing::sort_into_cells(gas, 6);
  gas.solve(48.0, 1e-6);
  const CandidateList list(cells);
  const MinimumImage image(gas.box);
  std::size_t compared = 0, beyond = 0;
  for (std::size_t first = 0; first < gas.size(); first += 8) {
    const std::size_t last = std::min(first + 8, gas.size());
    const testing::GroupBox box = testing::group_box(gas, first, last);
    PackedCandidates packed;
    packed.pack(list, box.centre, box.half_width, kNeighbourCacheReach * box.h_max, false, gas.pos,
                {}, image);
    for (std::size_t i = first; i < last; ++i) {
      NeighbourCache cache;
      const DensitySums at_h =
          density_sums(gas.density_view(), i, gas.h[i], packed, gas.box, &cache);
      const DensitySums plain = density_sums(gas.density_view(), i, gas.h[i], packed, gas.box);
      ASSERT_EQ(plain.rho, at_h.rho) << i;
      ASSERT_EQ(plain.drho_dh, at_h.drho_dh) << i;
      ASSERT_EQ(plain.div_v, at_h.div_v) << i;
      ASSERT_EQ(plain.neighbours, at_h.neighbours) << i;
      ASSERT_GE(static_cast<double>(cache.size()), at_h.neighbours);
      beyond += cache.size() - static_cast<std::size_t>(at_h.neighbours);
      for (const double scale : {1.005, 1.0, 0.97, 0.9, 0.6}) {
        const double h = scale * gas.h[i];
        const DensitySums fresh = density_sums(gas.density_view(), i, h, packed, gas.box);
        const DensitySums cached = density_sums(gas.density_view(), i, h, cache, gas.box);
        ASSERT_EQ(fresh.rho, cached.rho) << i;
        ASSERT_EQ(fresh.drho_dh, cached.drho_dh) << i;
        ASSERT_EQ(fresh.div_v, cached.div_v) << i;
        ASSERT_EQ(fresh.curl_v[2], cached.curl_v[2]) << i;
        ASSERT_EQ(fresh.neighbours, cached.neighbours) << i;
        ++compared;
      }
      EXPECT_THROW(density_sums(gas.density_view(), i, 1.02 * gas.h[i], cache, gas.box),
                   std::exception);
    }
  }
  EXPECT_EQ(compared, 5 * gas.size());
  EXPECT_GT(beyond, 0u);  // some cached neighbours lie beyond h
}

TEST(HydroDensity, PredictionKeepsKernelMass) {
  const double rho = 2.0, h = 0.3, div = -1.7, dt = 0.01;
  const double before = kernel_mass(h, rho);
  const double after =
      kernel_mass(predict_smoothing_length(h, div, dt), predict_density(rho, div, dt));
  EXPECT_NEAR(after, before, 1e-14 * before);
}

}  // namespace
}  // namespace stardag::physics::hydro
