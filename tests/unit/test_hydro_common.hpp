#pragma once
// Shared by the test_hydro_* files: a gas set held in plain arrays, built from the IC
// generators or by hand, with brute-force neighbour candidates (every particle).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "stardag/config.hpp"
#include "stardag/ics.hpp"
#include "stardag/physics/hydro/density.hpp"
#include "stardag/physics/hydro/force.hpp"
#include "stardag/physics/hydro/kernel.hpp"
#include "stardag/physics/hydro/smoothing_length.hpp"

namespace stardag::physics::hydro::testing {

struct Gas {
  std::array<double, 3> box{0.0, 0.0, 0.0};
  std::vector<double> pos, vel, mass, h, rho, f, div, curl, count;
  std::vector<double> entropy, pressure, pterm, c, balsara;
  std::vector<std::uint64_t> ids;

  std::size_t size() const { return mass.size(); }
  void resize(std::size_t n) {
    pos.assign(3 * n, 0.0);
    vel.assign(3 * n, 0.0);
    for (auto* v :
         {&mass, &h, &rho, &f, &div, &curl, &count, &entropy, &pressure, &pterm, &c, &balsara})
      v->assign(n, 0.0);
    ids.resize(n);
    for (std::size_t i = 0; i < n; ++i) ids[i] = i + 1;
  }
  IndexRange all() const { return {0, size()}; }
  DensityParticles density_view() const { return {pos, vel, mass}; }
  DensityResults density_results() { return {h, rho, f, div, curl, count}; }
  ForceParticles force_view(std::span<const TimeBin> bins = {}) const {
    return {pos, vel, mass, h, rho, pterm, c, balsara, bins};
  }

  // Converges every h against all particles as candidates.
  DensityStats solve(double neighbours, double tolerance) {
    const IndexRange everything = all();
    auto candidates = [everything](std::size_t, double) {
      return std::span<const IndexRange>(&everything, 1);
    };
    return solve_density(density_view(), ids, all(), box, {neighbours, tolerance, 100}, candidates,
                         density_results());
  }

  void prepare(double gamma) {
    prepare_force_inputs(all(), entropy, rho, h, f, div, curl, gamma,
                         {pressure, pterm, c, balsara});
  }
};

// The built-in uniform generator: gas at rho = 1 on a lattice of n points along x, in the
// unit box or in `box` (YAML, e.g. "[2, 1, 1]").
// sum_j m_j v_ij . grad_i W_ij(h_i) by brute force over all particles: the compression the
// density loop's divergence and the energy equation's pdV term are both made of.
inline double compression_sum(const Gas& gas, std::size_t i) {
  double sum = 0.0;
  for (std::size_t j = 0; j < gas.size(); ++j) {
    double d[3], dv[3], r2 = 0.0;
    for (int k = 0; k < 3; ++k) {
      d[k] = gas.pos[3 * i + k] - gas.pos[3 * j + k];
      dv[k] = gas.vel[3 * i + k] - gas.vel[3 * j + k];
      r2 += d[k] * d[k];
    }
    if (r2 == 0.0) continue;
    const double r = std::sqrt(r2);
    sum += gas.mass[j] * kernel_dr(r, gas.h[i]) * (dv[0] * d[0] + dv[1] * d[1] + dv[2] * d[2]) / r;
  }
  return sum;
}

inline Gas uniform_gas(int n, double jitter, double neighbours = 48.0,
                       const std::string& box = "1") {
  const std::string yaml = "ics: {generator: uniform, n: " + std::to_string(n) +
                           ", jitter: " + std::to_string(jitter) + ", seed: 7, box_size: " + box +
                           "}\n" + "hydro: {neighbours: " + std::to_string(neighbours) + "}\n";
  const Snapshot s = generate_ics(Config::from_yaml(yaml, "test.yaml"));
  const ParticleStore& g = s.particles[Species::gas];
  Gas gas;
  gas.resize(g.size());
  gas.box = s.header.box_size;
  auto copy = [](std::span<const double> from, std::vector<double>& to) {
    to.assign(from.begin(), from.end());
  };
  copy(g.real(Field::coordinates), gas.pos);
  copy(g.real(Field::velocities), gas.vel);
  copy(g.real(Field::masses), gas.mass);
  copy(g.real(Field::smoothing_length), gas.h);
  gas.ids.assign(g.ids().begin(), g.ids().end());
  return gas;
}

// A lumpy open cloud: n particles from two overlapping Gaussian blobs of unequal width (so
// smoothing lengths differ by large factors), random masses, velocities and entropies.
inline Gas random_cloud(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 engine(seed);
  auto uniform = [&engine] { return static_cast<double>(engine() >> 11) * 0x1.0p-53; };
  auto normal = [&] {  // Box-Muller, written out so the stream is portable
    const double u1 = 1.0 - uniform(), u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * 3.141592653589793 * u2);
  };
  Gas gas;
  gas.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const bool narrow = i % 3 == 0;
    for (int k = 0; k < 3; ++k) {
      gas.pos[3 * i + k] = (narrow ? 0.15 : 0.5) * normal() + (narrow ? 0.3 : 0.0);
      gas.vel[3 * i + k] = normal();
    }
    gas.mass[i] = 0.5 + uniform();
    gas.entropy[i] = 0.2 + uniform();
    gas.h[i] = 0.3;
  }
  return gas;
}

// Sorts the gas into g^3 grid cells of its periodic box (reordering every array) and returns
// the cells as CandidateCells with tight boxes and their largest h.
inline std::vector<CandidateCell> sort_into_cells(Gas& gas, int g) {
  const std::size_t n = gas.size();
  std::vector<std::size_t> key(n), order(n);
  for (std::size_t i = 0; i < n; ++i) {
    std::size_t k = 0;
    for (int d = 0; d < 3; ++d) {
      const int c = std::min(g - 1, static_cast<int>(gas.pos[3 * i + d] / gas.box[d] * g));
      k = k * static_cast<std::size_t>(g) + static_cast<std::size_t>(c);
    }
    key[i] = k;
    order[i] = i;
  }
  std::stable_sort(order.begin(), order.end(),
                   [&key](std::size_t a, std::size_t b) { return key[a] < key[b]; });
  auto permute = [&order](auto& v, int width) {
    auto old = v;
    for (std::size_t i = 0; i < order.size(); ++i)
      for (int k = 0; k < width; ++k) v[width * i + k] = old[width * order[i] + k];
  };
  permute(gas.pos, 3);
  permute(gas.vel, 3);
  for (auto* v : {&gas.mass, &gas.h, &gas.rho, &gas.f, &gas.div, &gas.curl, &gas.count,
                  &gas.entropy, &gas.pressure, &gas.pterm, &gas.c, &gas.balsara})
    permute(*v, 1);
  permute(gas.ids, 1);
  std::vector<std::size_t> sorted(n);
  for (std::size_t i = 0; i < n; ++i) sorted[i] = key[order[i]];
  std::vector<CandidateCell> cells;
  for (std::size_t i = 0; i < n;) {
    std::size_t j = i;
    while (j < n && sorted[j] == sorted[i]) ++j;
    CandidateCell cell;
    cell.range = {i, j};
    std::array<double, 3> lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
    for (std::size_t p = i; p < j; ++p)
      for (int d = 0; d < 3; ++d) {
        lo[d] = std::min(lo[d], gas.pos[3 * p + d]);
        hi[d] = std::max(hi[d], gas.pos[3 * p + d]);
      }
    for (int d = 0; d < 3; ++d) {
      cell.centre[d] = 0.5 * (lo[d] + hi[d]);
      cell.half_width[d] = 0.5 * (hi[d] - lo[d]);
    }
    cells.push_back(cell);
    i = j;
  }
  return cells;
}

inline void update_h_max(std::vector<CandidateCell>& cells, const Gas& gas) {
  for (CandidateCell& cell : cells) {
    cell.h_max = 0.0;
    for (std::size_t p = cell.range.begin; p < cell.range.end; ++p)
      cell.h_max = std::max(cell.h_max, gas.h[p]);
  }
}

// The bounding box (centre, half widths) and largest h of particles [first, last): a target
// group for PackedCandidates::pack.
struct GroupBox {
  std::array<double, 3> centre{}, half_width{};
  double h_max = 0.0;
};
inline GroupBox group_box(const Gas& gas, std::size_t first, std::size_t last) {
  GroupBox b;
  for (std::size_t i = first; i < last; ++i) b.h_max = std::max(b.h_max, gas.h[i]);
  for (int k = 0; k < 3; ++k) {
    double lo = gas.pos[3 * first + k], hi = lo;
    for (std::size_t i = first; i < last; ++i) {
      lo = std::min(lo, gas.pos[3 * i + k]);
      hi = std::max(hi, gas.pos[3 * i + k]);
    }
    b.centre[k] = 0.5 * (lo + hi);
    b.half_width[k] = 0.5 * (hi - lo);
  }
  return b;
}

}  // namespace stardag::physics::hydro::testing
