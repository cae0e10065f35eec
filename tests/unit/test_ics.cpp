// The built-in initial conditions: counts, IDs, masses and the physical set-up of each
// problem (lattice spacing, profiles, equilibrium), reproducibility of the random ones, and
// the errors for parameter values that cannot work.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <numeric>
#include <set>
#include <string>
#include <vector>

#include "stardag/config.hpp"
#include "stardag/error.hpp"
#include "stardag/ics.hpp"

namespace stardag {
namespace {

// Generates a problem with parameters given as "name: value" entries of the ics section.
Snapshot make(const std::string& problem, const std::string& params = "",
              const std::string& more_sections = "") {
  const std::string yaml =
      "ics: {generator: " + problem + (params.empty() ? "" : ", " + params) + "}\n" + more_sections;
  return generate_ics(Config::from_yaml(yaml, "test.yaml"));
}

std::string error_of(const std::string& problem, const std::string& params) {
  try {
    make(problem, params);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

const ParticleStore& gas(const Snapshot& s) { return s.particles[Species::gas]; }
const ParticleStore& dm(const Snapshot& s) { return s.particles[Species::dark_matter]; }

double sum(std::span<const double> values) {
  return std::accumulate(values.begin(), values.end(), 0.0);
}

// IDs over all species are exactly 1..N.
void expect_ids_one_to_n(const Snapshot& s) {
  std::vector<std::uint64_t> ids;
  for (const ParticleStore& store : s.particles.stores)
    ids.insert(ids.end(), store.ids().begin(), store.ids().end());
  std::sort(ids.begin(), ids.end());
  ASSERT_EQ(ids.size(), s.particles.total());
  for (std::size_t i = 0; i < ids.size(); ++i) ASSERT_EQ(ids[i], i + 1);
}

void expect_equal_masses(const ParticleStore& store) {
  const auto m = store.real(Field::masses);
  ASSERT_FALSE(m.empty());
  for (double mi : m) ASSERT_EQ(mi, m[0]);
}

void expect_inside_box(const Snapshot& s, const ParticleStore& store) {
  for (std::size_t i = 0; i < store.size(); ++i)
    for (int k = 0; k < 3; ++k) {
      ASSERT_GE(store.vec(Field::coordinates, i, k), 0.0);
      ASSERT_LT(store.vec(Field::coordinates, i, k), s.header.box_size[k]);
    }
}

// Byte-wise equality of every column, so that -0.0 vs 0.0 or NaN payloads count too.
bool bitwise_equal(const ParticleStore& a, const ParticleStore& b) {
  if (a.size() != b.size()) return false;
  for (Field f : {Field::coordinates, Field::velocities, Field::masses}) {
    const auto x = a.real(f);
    const auto y = b.real(f);
    if (std::memcmp(x.data(), y.data(), x.size_bytes()) != 0) return false;
  }
  return true;
}

TEST(IcSchema, EveryGeneratorChoiceHasASpecAndValidDefaults) {
  const KeySpec* choice = nullptr;
  for (const KeySpec& k : config_schema())
    if (k.path == "ics.generator") choice = &k;
  ASSERT_NE(choice, nullptr);
  ASSERT_EQ(choice->choices.size(), generator_schema().size());
  for (std::string_view name : choice->choices) {
    const GeneratorSpec* g = find_generator(name);
    ASSERT_NE(g, nullptr) << name;
    EXPECT_FALSE(g->doc.empty());
    for (const KeySpec& k : g->parameters) {
      EXPECT_FALSE(k.doc.empty()) << name << "." << k.path;
      EXPECT_TRUE(!k.default_value.empty() || !k.derived.empty()) << name << "." << k.path;
      // Giving the default explicitly must pass the key's own type and range checks.
      if (!k.default_value.empty()) {
        EXPECT_NO_THROW(Config::from_yaml("ics: {generator: " + std::string(name) + ", " +
                                              std::string(k.path) + ": " +
                                              std::string(k.default_value) + "}",
                                          "test.yaml"))
            << name << "." << k.path;
      }
    }
  }
}

TEST(IcSchema, DefaultsOfEveryProblemGenerate) {
  for (const GeneratorSpec& g : generator_schema()) {
    const Snapshot s = make(std::string(g.name));
    EXPECT_GT(s.particles.total(), 0u) << g.name;
    EXPECT_TRUE(s.header.has_box()) << g.name;
    expect_ids_one_to_n(s);
  }
}

TEST(IcSchema, MissingOrUnknownParameters) {
  EXPECT_THROW(generate_ics(Config::from_yaml("time: {end: 1}", "test.yaml")), Error);
  EXPECT_NE(error_of("sod", "nn: 8").find("ics.nn"), std::string::npos);
  EXPECT_NE(error_of("sod", "n: 1").find("ics.n"), std::string::npos);  // below its minimum
}

TEST(IcSchema, DerivedDefaultsAreResolved) {
  Config sod = Config::from_yaml("ics: {generator: sod}\nhydro: {gamma: 1.4}", "test.yaml");
  EXPECT_FALSE(sod.has("ics.gamma"));
  resolve_generator_defaults(sod);
  EXPECT_DOUBLE_EQ(sod.real("ics.gamma"), 1.4);
  Config plummer = Config::from_yaml(
      "ics: {generator: plummer}\nunits: {gravitational_constant: 4}", "test.yaml");
  resolve_generator_defaults(plummer);
  EXPECT_DOUBLE_EQ(plummer.real("ics.gravitational_constant"), 4.0);
  Config given = Config::from_yaml(
      "ics: {generator: plummer, gravitational_constant: 2}\n"
      "units: {gravitational_constant: 4}",
      "test.yaml");
  resolve_generator_defaults(given);
  EXPECT_DOUBLE_EQ(given.real("ics.gravitational_constant"), 2.0);
}

TEST(IcUniform, PerfectLatticeWithoutJitter) {
  const Snapshot s = make("uniform", "n: 4, density: 2.5, internal_energy: 3");
  const ParticleStore& g = gas(s);
  ASSERT_EQ(g.size(), 64u);
  expect_ids_one_to_n(s);
  expect_equal_masses(g);
  EXPECT_NEAR(sum(g.real(Field::masses)), 2.5, 1e-14);
  EXPECT_EQ(s.header.box_size, (std::array<double, 3>{1.0, 1.0, 1.0}));
  std::set<std::array<long, 3>> cells;
  for (std::size_t i = 0; i < g.size(); ++i) {
    std::array<long, 3> cell;
    for (int k = 0; k < 3; ++k) {
      const double x = g.vec(Field::coordinates, i, k) * 4.0 - 0.5;  // lattice index
      cell[k] = std::lround(x);
      EXPECT_EQ(x, static_cast<double>(cell[k]));  // exactly on the lattice
      EXPECT_EQ(g.vec(Field::velocities, i, k), 0.0);
    }
    cells.insert(cell);
    EXPECT_EQ(g.real(Field::internal_energy)[i], 3.0);
    EXPECT_EQ(g.real(Field::density)[i], 2.5);
  }
  EXPECT_EQ(cells.size(), 64u);  // every lattice point once
  // The smoothing-length guess holds 48 neighbours' mass at the density.
  const double h = g.real(Field::smoothing_length)[0];
  EXPECT_NEAR(4.0 / 3.0 * std::numbers::pi * h * h * h * 2.5, 48 * g.real(Field::masses)[0], 1e-12);
}

TEST(IcUniform, RectangularBoxAndDarkMatter) {
  const Snapshot s =
      make("uniform", "n: 8, box_size: [2, 1, 0.5], species: dark_matter, density: 3");
  EXPECT_EQ(gas(s).size(), 0u);
  const ParticleStore& d = dm(s);
  ASSERT_EQ(d.size(), 8u * 4u * 2u);
  EXPECT_NEAR(sum(d.real(Field::masses)), 3.0 * 2.0 * 1.0 * 0.5, 1e-13);
  EXPECT_EQ(s.header.box_size, (std::array<double, 3>{2.0, 1.0, 0.5}));
  expect_inside_box(s, d);
  EXPECT_NE(error_of("uniform", "n: 8, box_size: [1, 0.3, 1]").find("ics.box_size"),
            std::string::npos);
}

TEST(IcUniform, JitterStaysInItsCellAndIsReproducible) {
  const Snapshot a = make("uniform", "n: 8, jitter: 1, seed: 7");
  const Snapshot b = make("uniform", "n: 8, jitter: 1, seed: 7");
  const Snapshot c = make("uniform", "n: 8, jitter: 1, seed: 8");
  const Snapshot lattice = make("uniform", "n: 8");
  EXPECT_TRUE(bitwise_equal(gas(a), gas(b)));
  EXPECT_FALSE(bitwise_equal(gas(a), gas(c)));
  expect_inside_box(a, gas(a));
  for (std::size_t i = 0; i < gas(a).size(); ++i)
    for (int k = 0; k < 3; ++k) {
      const double shift =
          gas(a).vec(Field::coordinates, i, k) - gas(lattice).vec(Field::coordinates, i, k);
      EXPECT_LE(std::abs(shift), 0.5 / 8.0);
    }
  EXPECT_NEAR(sum(gas(a).real(Field::masses)), 1.0, 1e-14);
}

// Kernel sums rho_i = sum_j m W(r_ij, h) at the fixed h that holds 48 neighbours at the mean
// density, by direct summation over minimum images of the periodic unit box.
std::vector<double> kernel_sums_48(const ParticleStore& g, double spacing) {
  const double h = std::cbrt(3.0 * 48.0 / (4.0 * std::numbers::pi)) * spacing;
  const double norm = 8.0 / (std::numbers::pi * h * h * h);
  const double m = g.real(Field::masses)[0];
  std::vector<double> rho(g.size(), 0.0);
  for (std::size_t i = 0; i < g.size(); ++i)
    for (std::size_t j = 0; j < g.size(); ++j) {
      double r2 = 0.0;
      for (int k = 0; k < 3; ++k) {
        double dx = g.vec(Field::coordinates, i, k) - g.vec(Field::coordinates, j, k);
        dx -= std::round(dx);
        r2 += dx * dx;
      }
      const double q = std::sqrt(r2) / h;
      const double w = q < 0.5 ? 1 - 6 * q * q + 6 * q * q * q : q < 1 ? 2 * std::pow(1 - q, 3) : 0;
      rho[i] += m * norm * w;
    }
  return rho;
}

double nearest_separation(const ParticleStore& g) {
  double nearest2 = 1e300;
  for (std::size_t i = 0; i < g.size(); ++i)
    for (std::size_t j = i + 1; j < g.size(); ++j) {
      double r2 = 0.0;
      for (int k = 0; k < 3; ++k) {
        double dx = g.vec(Field::coordinates, i, k) - g.vec(Field::coordinates, j, k);
        dx -= std::round(dx);
        r2 += dx * dx;
      }
      nearest2 = std::min(nearest2, r2);
    }
  return std::sqrt(nearest2);
}

// A glass is uniform where it counts for SPH: the 48-neighbour kernel sums of a 16^3 glass
// scatter by 0.46% rms (1.9% at the extremes), against 13% (and -29% / +63%) for the
// stratified random start it relaxes from; and no two particles come close (0.46 spacings,
// against 0.11 for the start). A lattice's sums are all equal but 0.4% high (docs/hydro.md).
TEST(IcGlass, KernelSumsAreUniformAndNoParticlesCrowd) {
  const double d = 1.0 / 16.0;
  for (const std::string arrangement : {"arrangement: glass", "jitter: 1"}) {
    SCOPED_TRACE(arrangement);
    const Snapshot s = make("uniform", "n: 16, " + arrangement);
    const ParticleStore& g = gas(s);
    ASSERT_EQ(g.size(), 4096u);
    expect_inside_box(s, g);
    const std::vector<double> rho = kernel_sums_48(g, d);
    const double mean = sum(rho) / static_cast<double>(rho.size());
    double var = 0.0;
    for (double r : rho) var += (r - mean) * (r - mean);
    const double rms = std::sqrt(var / static_cast<double>(rho.size())) / mean;
    const auto [lo, hi] = std::minmax_element(rho.begin(), rho.end());
    const double nearest = nearest_separation(g) / d;
    if (arrangement == "jitter: 1") {  // the start: shows what the tests below would catch
      EXPECT_GT(rms, 0.05);
      EXPECT_LT(nearest, 0.3);
      continue;
    }
    EXPECT_LT(rms, 0.01);
    EXPECT_GT(*lo, 0.97);
    EXPECT_LT(*hi, 1.03);
    EXPECT_GT(nearest, 0.3);
  }
}

TEST(IcGlass, SameForAnyThreadCountAndSeedChangesIt) {
  const auto with_threads = [](int threads, const std::string& seed) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    return make("uniform", "n: 12, box_size: [1, 0.5, 1], arrangement: glass, seed: " + seed);
  };
  const Snapshot one = with_threads(1, "3");
  const Snapshot two = with_threads(2, "3");
  const Snapshot other = with_threads(2, "4");
  ASSERT_EQ(gas(one).size(), 12u * 6u * 12u);
  expect_inside_box(one, gas(one));
  EXPECT_TRUE(bitwise_equal(gas(one), gas(two)));
  EXPECT_FALSE(bitwise_equal(gas(one), gas(other)));
}

TEST(IcGlass, BadArrangements) {
  EXPECT_NE(error_of("uniform", "n: 8, arrangement: glass, jitter: 0.5").find("ics.jitter"),
            std::string::npos);
  // A side of 4 spacings is narrower than two kernel supports (4.5 spacings at 48 neighbours).
  const std::string thin = error_of("uniform", "n: 8, box_size: [1, 0.5, 1], arrangement: glass");
  EXPECT_NE(thin.find("ics.box_size"), std::string::npos) << thin;
  EXPECT_NE(thin.find("two kernel supports"), std::string::npos) << thin;
  EXPECT_NE(error_of("sod", "n: 16, transverse_layers: 4, arrangement: glass")
                .find("ics.transverse_layers"),
            std::string::npos);
  EXPECT_NE(error_of("sedov", "n: 4, arrangement: glass").find("ics.n"), std::string::npos);
}

TEST(IcSod, TwoLatticesWithDensityRatioEight) {
  for (const double length : {2.0, 1.0}) {
    SCOPED_TRACE(length);
    const Snapshot s =
        make("sod", "n: 16, transverse_layers: 2, length: " + std::to_string(length));
    const ParticleStore& g = gas(s);
    const double x0 = 0.5 * length;
    // Dense half: 8 L x 4 x 4 particles; sparse half: 4 L x 2 x 2.
    ASSERT_EQ(g.size(), static_cast<std::size_t>(length * (128 + 16)));
    expect_ids_one_to_n(s);
    expect_equal_masses(g);
    expect_inside_box(s, g);
    const double width = 2.0 * 2.0 / 16.0;
    EXPECT_EQ(s.header.box_size, (std::array<double, 3>{length, width, width}));
    double mass_left = 0.0, mass_right = 0.0;
    double last_left = 0.0, first_right = length, first_left = length, last_right = 0.0;
    for (std::size_t i = 0; i < g.size(); ++i) {
      const double x = g.vec(Field::coordinates, i, 0);
      const double u = g.real(Field::internal_energy)[i];
      const double m = g.real(Field::masses)[i];
      if (x < x0) {
        mass_left += m;
        last_left = std::max(last_left, x);
        first_left = std::min(first_left, x);
        EXPECT_DOUBLE_EQ(u, 1.0 / (2.0 / 3.0 * 1.0));  // P = 1, rho = 1, gamma = 5/3
        EXPECT_EQ(g.real(Field::density)[i], 1.0);
      } else {
        mass_right += m;
        first_right = std::min(first_right, x);
        last_right = std::max(last_right, x);
        EXPECT_DOUBLE_EQ(u, 0.1 / (2.0 / 3.0 * 0.125));
        EXPECT_EQ(g.real(Field::density)[i], 0.125);
      }
    }
    // Mass per unit length is density x cross-section: the ratio is 8 and the total right.
    EXPECT_DOUBLE_EQ(mass_left / mass_right, 8.0);
    EXPECT_NEAR(mass_left / x0, width * width, 1e-15);
    // The gaps across both interfaces are 1.5 dense spacings.
    EXPECT_NEAR(first_right - last_left, 1.5 / 16, 1e-15);
    EXPECT_NEAR(first_left + length - last_right, 1.5 / 16, 1e-15);
  }
}

TEST(IcSod, GammaFollowsHydroAndBadValues) {
  const Snapshot s = make("sod", "n: 8, transverse_layers: 1", "hydro: {gamma: 1.4}");
  EXPECT_DOUBLE_EQ(gas(s).real(Field::internal_energy)[0], 1.0 / 0.4);
  const Snapshot t = make("sod", "n: 8, transverse_layers: 1, gamma: 2", "hydro: {gamma: 1.4}");
  EXPECT_DOUBLE_EQ(gas(t).real(Field::internal_energy)[0], 1.0);
  EXPECT_NE(error_of("sod", "n: 10, length: 1").find("ics.n"), std::string::npos);
  EXPECT_NE(error_of("sod", "gamma: 1").find("ics.gamma"), std::string::npos);
  EXPECT_NE(error_of("sod", "box_size: 1").find("ics.box_size"), std::string::npos);
  EXPECT_EQ(error_of("sod", "box_size: [2, 0.25, 0.25]"), "");  // the tube's own box
}

TEST(IcSedov, EnergyInTheCentralShells) {
  const Snapshot s = make("sedov", "n: 8, pressure: 1e-6");
  const ParticleStore& g = gas(s);
  ASSERT_EQ(g.size(), 512u);
  expect_ids_one_to_n(s);
  expect_equal_masses(g);
  expect_inside_box(s, g);
  // The lattice spacing implied by the density is 1/n.
  EXPECT_NEAR(std::cbrt(g.real(Field::masses)[0] / 1.0), 1.0 / 8.0, 1e-15);
  const double u_background = 1e-6 / (5.0 / 3.0 - 1.0);
  double injected = 0.0;
  std::size_t hot = 0;
  bool centre = false;
  for (std::size_t i = 0; i < g.size(); ++i) {
    double r2 = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double x = g.vec(Field::coordinates, i, k);
      EXPECT_EQ(x * 8.0, std::round(x * 8.0));  // at i/n exactly
      r2 += (x - 0.5) * (x - 0.5);
    }
    if (r2 == 0.0) centre = true;
    const double u = g.real(Field::internal_energy)[i];
    EXPECT_TRUE(u == u_background || u > 1.0);
    if (u > 1.0) {
      ++hot;
      injected += g.real(Field::masses)[i] * u;
      EXPECT_LE(r2, 4.0 / 64.0 * (1 + 1e-12));  // within two spacings
    }
  }
  EXPECT_TRUE(centre);
  EXPECT_EQ(hot, 33u);
  EXPECT_NEAR(injected, 1.0, 1e-14);
}

TEST(IcSedov, InjectionMustFillWholeShells) {
  const Snapshot s = make("sedov", "n: 8, injection_particles: 7, energy: 2");
  std::size_t hot = 0;
  double injected = 0.0;
  for (std::size_t i = 0; i < gas(s).size(); ++i)
    if (gas(s).real(Field::internal_energy)[i] > 1.0) {
      ++hot;
      injected += gas(s).real(Field::masses)[i] * gas(s).real(Field::internal_energy)[i];
    }
  EXPECT_EQ(hot, 7u);
  EXPECT_NEAR(injected, 2.0, 1e-14);
  const std::string e = error_of("sedov", "n: 8, injection_particles: 30");
  EXPECT_NE(e.find("ics.injection_particles"), std::string::npos) << e;
  EXPECT_NE(e.find("27 or 33"), std::string::npos) << e;
  EXPECT_NE(error_of("sedov", "n: 9").find("ics.n"), std::string::npos);
}

TEST(IcSod, GlassHalvesKeepTheDensityRatio) {
  const Snapshot s = make("sod", "n: 32, transverse_layers: 5, arrangement: glass");
  const ParticleStore& g = gas(s);
  // Dense half: 32 x 10 x 10 per unit length over 1; sparse half: 16 x 5 x 5.
  ASSERT_EQ(g.size(), 32u * 10u * 10u + 16u * 5u * 5u);
  expect_ids_one_to_n(s);
  expect_equal_masses(g);
  expect_inside_box(s, g);
  std::size_t left = 0;
  for (std::size_t i = 0; i < g.size(); ++i) {
    const bool dense = g.real(Field::density)[i] == 1.0;
    const double x = g.vec(Field::coordinates, i, 0);
    EXPECT_EQ(x < 1.0, dense) << "particle " << i << " at x = " << x;
    left += dense;
  }
  EXPECT_EQ(left, 3200u);
  EXPECT_FALSE(bitwise_equal(g, gas(make("sod", "n: 32, transverse_layers: 5"))));
}

TEST(IcSedov, GlassInjectsIntoTheNearestParticles) {
  const Snapshot s = make("sedov", "n: 9, arrangement: glass, injection_particles: 20");
  const ParticleStore& g = gas(s);
  ASSERT_EQ(g.size(), 729u);  // odd n is fine without a lattice point to centre on
  double injected = 0.0, hot_r2 = 0.0, cold_r2 = 1e300;
  std::size_t hot = 0;
  for (std::size_t i = 0; i < g.size(); ++i) {
    double r2 = 0.0;
    for (int k = 0; k < 3; ++k) r2 += std::pow(g.vec(Field::coordinates, i, k) - 0.5, 2);
    if (g.real(Field::internal_energy)[i] > 1.0) {
      ++hot;
      injected += g.real(Field::masses)[i] * g.real(Field::internal_energy)[i];
      hot_r2 = std::max(hot_r2, r2);
    } else {
      cold_r2 = std::min(cold_r2, r2);
    }
  }
  EXPECT_EQ(hot, 20u);
  EXPECT_NEAR(injected, 1.0, 1e-14);
  EXPECT_LT(hot_r2, cold_r2);  // every hot particle nearer the centre than every cold one
  EXPECT_NE(error_of("sedov", "n: 8, arrangement: glass, injection_particles: 513")
                .find("ics.injection_particles"),
            std::string::npos);
}

TEST(IcEvrard, DensityFallsAsOneOverR) {
  const Snapshot s = make("evrard", "n: 24");
  const ParticleStore& g = gas(s);
  expect_ids_one_to_n(s);
  expect_equal_masses(g);
  // About n^3 pi / 6 particles (the lattice inside the sphere).
  EXPECT_NEAR(static_cast<double>(g.size()), 24.0 * 24 * 24 * std::numbers::pi / 6,
              0.01 * g.size());
  EXPECT_NEAR(sum(g.real(Field::masses)), 1.0, 1e-12);
  double thermal = 0.0;
  for (std::size_t i = 0; i < g.size(); ++i)
    thermal += g.real(Field::masses)[i] * g.real(Field::internal_energy)[i];
  EXPECT_NEAR(thermal, 0.05, 1e-12);
  EXPECT_EQ(s.header.box_size, (std::array<double, 3>{4.0, 4.0, 4.0}));

  std::vector<double> radii;
  for (std::size_t i = 0; i < g.size(); ++i) {
    double r2 = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double x = g.vec(Field::coordinates, i, k) - 2.0;
      r2 += x * x;
      EXPECT_EQ(g.vec(Field::velocities, i, k), 0.0);
    }
    radii.push_back(std::sqrt(r2));
    EXPECT_LT(radii.back(), 1.0);
    // The stored density is the profile's.
    EXPECT_NEAR(g.real(Field::density)[i], 1.0 / (2.0 * std::numbers::pi * radii.back()),
                1e-12 / radii.back());
  }
  // M(<r) = r^2 for M = R = 1: within the lattice's shell noise at each radius, and the
  // log-log slope fitted over the sphere is 2.
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int points = 0;
  for (double r = 0.2; r < 0.96; r += 0.05, ++points) {
    const double inside = static_cast<double>(
        std::count_if(radii.begin(), radii.end(), [r](double ri) { return ri < r; }));
    const double fraction = inside / static_cast<double>(g.size());
    EXPECT_NEAR(fraction, r * r, 0.06 * r * r) << "r = " << r;
    sx += std::log(r), sy += std::log(fraction);
    sxx += std::log(r) * std::log(r), sxy += std::log(r) * std::log(fraction);
  }
  const double slope = (points * sxy - sx * sy) / (points * sxx - sx * sx);
  EXPECT_NEAR(slope, 2.0, 0.03);
  EXPECT_NE(error_of("evrard", "n: 7").find("ics.n"), std::string::npos);
  EXPECT_NE(error_of("evrard", "box_size: 1.5").find("ics.box_size"), std::string::npos);
}

TEST(IcGresho, ProfileIsContinuousAndInBalance) {
  for (double p0 : {5.0, 1.0}) {
    for (double edge : {0.2, 0.4}) {
      EXPECT_NEAR(ics::gresho_pressure(edge - 1e-12, p0), ics::gresho_pressure(edge, p0), 1e-10);
      EXPECT_NEAR(ics::gresho_velocity(edge - 1e-12), ics::gresho_velocity(edge), 1e-10);
    }
    EXPECT_DOUBLE_EQ(ics::gresho_pressure(0.5, p0), p0 - 2.0 + 4.0 * std::log(2.0));
  }
  EXPECT_DOUBLE_EQ(ics::gresho_pressure(0.3), 9.0 + 12.5 * 0.09 - 6.0 + 4.0 * std::log(1.5));
  EXPECT_DOUBLE_EQ(ics::gresho_velocity(0.2), 1.0);
  // Centrifugal balance dP/dr = rho v^2 / r, by central differences away from the kinks.
  const double h = 1e-5;
  for (double r = 0.01; r < 0.6; r += 0.0123) {
    const double dpdr = (ics::gresho_pressure(r + h) - ics::gresho_pressure(r - h)) / (2 * h);
    const double v = ics::gresho_velocity(r);
    EXPECT_NEAR(dpdr, v * v / r, 1e-6) << "r = " << r;
  }
}

TEST(IcGresho, ParticlesFollowTheProfile) {
  const Snapshot s = make("gresho", "n: 20, layers: 5");
  const ParticleStore& g = gas(s);
  ASSERT_EQ(g.size(), 20u * 20u * 5u);
  expect_ids_one_to_n(s);
  expect_equal_masses(g);
  expect_inside_box(s, g);
  EXPECT_EQ(s.header.box_size, (std::array<double, 3>{1.0, 1.0, 0.25}));
  EXPECT_NEAR(sum(g.real(Field::masses)), 0.25, 1e-12);
  for (std::size_t i = 0; i < g.size(); ++i) {
    const double dx = g.vec(Field::coordinates, i, 0) - 0.5;
    const double dy = g.vec(Field::coordinates, i, 1) - 0.5;
    const double r = std::hypot(dx, dy);
    const double vx = g.vec(Field::velocities, i, 0);
    const double vy = g.vec(Field::velocities, i, 1);
    EXPECT_EQ(g.vec(Field::velocities, i, 2), 0.0);
    EXPECT_NEAR(std::hypot(vx, vy), ics::gresho_velocity(r), 1e-14);
    EXPECT_NEAR(vx * dx + vy * dy, 0.0, 1e-14);  // purely azimuthal
    EXPECT_GE(dx * vy - dy * vx, 0.0);           // counter-clockwise
    EXPECT_NEAR(2.0 / 3.0 * g.real(Field::internal_energy)[i], ics::gresho_pressure(r), 1e-13);
  }
}

// Kinetic and potential energy by direct summation, G = 1.
void energies(const ParticleStore& p, double& kinetic, double& potential) {
  kinetic = potential = 0.0;
  const auto x = p.real(Field::coordinates);
  const auto v = p.real(Field::velocities);
  const auto m = p.real(Field::masses);
  for (std::size_t i = 0; i < p.size(); ++i) {
    kinetic += 0.5 * m[i] *
               (v[3 * i] * v[3 * i] + v[3 * i + 1] * v[3 * i + 1] + v[3 * i + 2] * v[3 * i + 2]);
    double phi = 0.0;
    for (std::size_t j = i + 1; j < p.size(); ++j) {
      const double dx = x[3 * i] - x[3 * j], dy = x[3 * i + 1] - x[3 * j + 1],
                   dz = x[3 * i + 2] - x[3 * j + 2];
      phi += m[j] / std::sqrt(dx * dx + dy * dy + dz * dz);
    }
    potential -= m[i] * phi;
  }
}

TEST(IcPlummer, EquilibriumSphere) {
  const Snapshot s = make("plummer", "particles: 10000");
  const ParticleStore& p = dm(s);
  EXPECT_EQ(gas(s).size(), 0u);
  ASSERT_EQ(p.size(), 10000u);
  expect_ids_one_to_n(s);
  expect_equal_masses(p);
  expect_inside_box(s, p);
  EXPECT_NEAR(sum(p.real(Field::masses)), 1.0, 1e-12);

  // Centre of mass at the box centre, at rest.
  for (int k = 0; k < 3; ++k) {
    double com = 0.0, momentum = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      com += p.real(Field::masses)[i] * p.vec(Field::coordinates, i, k);
      momentum += p.real(Field::masses)[i] * p.vec(Field::velocities, i, k);
    }
    EXPECT_NEAR(com, 0.5 * s.header.box_size[k], 1e-12 * s.header.box_size[k]);
    EXPECT_NEAR(momentum, 0.0, 1e-14);
  }

  std::vector<double> radii;
  for (std::size_t i = 0; i < p.size(); ++i) {
    double r2 = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double x = p.vec(Field::coordinates, i, k) - 0.5 * s.header.box_size[k];
      r2 += x * x;
    }
    radii.push_back(std::sqrt(r2));
  }
  std::nth_element(radii.begin(), radii.begin() + radii.size() / 2, radii.end());
  EXPECT_NEAR(radii[radii.size() / 2], ics::kPlummerHalfMassRadius,
              0.03 * ics::kPlummerHalfMassRadius);

  double kinetic, potential;
  energies(p, kinetic, potential);
  EXPECT_NEAR(2.0 * kinetic / std::abs(potential), 1.0, 0.05);
  // The untruncated model has W = -3 pi / 32 G M^2 / a.
  EXPECT_NEAR(potential, -3.0 * std::numbers::pi / 32.0, 0.05 * 3.0 * std::numbers::pi / 32.0);
}

TEST(IcPlummer, SeedsAndUnits) {
  const Snapshot a = make("plummer", "particles: 500, seed: 3");
  const Snapshot b = make("plummer", "particles: 500, seed: 3");
  const Snapshot c = make("plummer", "particles: 500, seed: 4");
  EXPECT_TRUE(bitwise_equal(dm(a), dm(b)));
  EXPECT_FALSE(bitwise_equal(dm(a), dm(c)));
  // Velocities scale as sqrt(G M / a), positions as a; same random stream.
  const Snapshot d = make("plummer", "particles: 500, seed: 3, scale_radius: 2",
                          "units: {gravitational_constant: 4}");
  const double ca = 0.5 * a.header.box_size[0], cd = 0.5 * d.header.box_size[0];
  for (std::size_t i = 0; i < 500; ++i) {
    EXPECT_NEAR(dm(d).vec(Field::coordinates, i, 0) - cd,
                2.0 * (dm(a).vec(Field::coordinates, i, 0) - ca), 1e-11);
    EXPECT_NEAR(dm(d).vec(Field::velocities, i, 1),
                std::sqrt(2.0) * dm(a).vec(Field::velocities, i, 1), 1e-12);
  }
  EXPECT_NE(error_of("plummer", "particles: 100, box_size: 2").find("ics.box_size"),
            std::string::npos);
}

}  // namespace
}  // namespace stardag
