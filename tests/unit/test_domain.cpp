// Domain decompositions (Peano-Hilbert segments, METIS partitions) and particle migration.
// Run on 1, 2 and 3 ranks (mpi.domain.npN).
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>
#include <random>
#include <span>

#include "stardag/cells.hpp"
#include "stardag/domain.hpp"
#include "stardag/error.hpp"

namespace stardag {
namespace {

int rank_of(MPI_Comm comm) {
  int r = 0;
  MPI_Comm_rank(comm, &r);
  return r;
}
int size_of(MPI_Comm comm) {
  int n = 1;
  MPI_Comm_size(comm, &n);
  return n;
}

// Values every particle carries, as functions of its ID, so that a test can tell whether the
// fields travelled with their particle.
double mass_of(std::uint64_t id) { return 1.0 + static_cast<double>(id % 97) * 1e-3; }
double velocity_of(std::uint64_t id, int k) { return static_cast<double>(id) * 1e-6 + k; }

Particles random_particles(int rank, std::size_t per_species, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Particles p;
  for (Species s : kAllSpecies) {
    ParticleStore& store = p[s];
    // Different counts per rank and species, and clustered positions on some ranks.
    const std::size_t n = per_species + 37 * static_cast<std::size_t>(rank) +
                          13 * static_cast<std::size_t>(static_cast<int>(s));
    store.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint64_t id = (std::uint64_t{1} << 40) + 1000000ull * rank +
                               100000ull * static_cast<std::uint64_t>(static_cast<int>(s)) + i;
      store.ids()[i] = id;
      store.real(Field::masses)[i] = mass_of(id);
      for (int k = 0; k < 3; ++k) {
        const double x = unit(rng);
        store.vec(Field::coordinates, i, k) = rank % 2 == 0 ? x : 0.25 + 0.1 * x;
        store.vec(Field::velocities, i, k) = velocity_of(id, k);
      }
    }
  }
  return p;
}

std::array<std::vector<std::uint64_t>, kNumSpecies> keys_of(const Particles& p) {
  std::array<std::vector<std::uint64_t>, kNumSpecies> keys;
  for (Species s : kAllSpecies) keys[static_cast<int>(s)] = particle_keys(p[s], IntegerFrame{});
  return keys;
}

// All IDs of all ranks, sorted, on every rank.
std::vector<std::uint64_t> all_ids(const Particles& p, MPI_Comm comm) {
  std::vector<std::uint64_t> mine;
  for (const ParticleStore& store : p.stores)
    mine.insert(mine.end(), store.ids().begin(), store.ids().end());
  const int ranks = size_of(comm);
  int count = static_cast<int>(mine.size());
  std::vector<int> counts(static_cast<std::size_t>(ranks)),
      displs(static_cast<std::size_t>(ranks), 0);
  MPI_Allgather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, comm);
  for (int r = 1; r < ranks; ++r) displs[r] = displs[r - 1] + counts[r - 1];
  std::vector<std::uint64_t> all(static_cast<std::size_t>(displs.back() + counts.back()));
  MPI_Allgatherv(mine.data(), count, MPI_UINT64_T, all.data(), counts.data(), displs.data(),
                 MPI_UINT64_T, comm);
  std::sort(all.begin(), all.end());
  return all;
}

double total_mass(const Particles& p, MPI_Comm comm) {
  double local = 0.0;
  for (const ParticleStore& store : p.stores)
    for (double m : store.real(Field::masses)) local += m;
  double global = 0.0;
  MPI_Allreduce(&local, &global, 1, MPI_DOUBLE, MPI_SUM, comm);
  return global;
}

// Every rank's cost or count, summed over its cubes.
std::vector<double> per_rank(std::span<const double> values, const Domains& d) {
  std::vector<double> sums(static_cast<std::size_t>(d.ranks()), 0.0);
  for (std::size_t c = 0; c < values.size(); ++c)
    sums[static_cast<std::size_t>(d.cube_owner[c])] += values[c];
  return sums;
}

// Faces between non-empty cubes of different owners (each face once).
std::size_t cut_faces(const std::vector<int>& owner, std::span<const double> counts, int level,
                      bool periodic) {
  const std::uint32_t side = 1u << level;
  std::size_t cut = 0;
  for (std::size_t c = 0; c < owner.size(); ++c) {
    if (!(counts[c] > 0.0)) continue;
    for (int axis = 0; axis < 3; ++axis) {
      auto x = cube_coordinates(c, level);
      if (x[axis] + 1 == side && !periodic) continue;
      x[axis] = (x[axis] + 1) % side;
      const std::uint64_t n = cube_index(x, level);
      if (n != c && counts[n] > 0.0 && owner[n] != owner[c]) ++cut;
    }
  }
  return cut;
}

// A smooth cost field on the cubes of a level: 1 + 0.8 sin-like variation, with
// particle counts proportional to it.
void smooth_field(int level, std::vector<double>& costs, std::vector<double>& counts) {
  const std::size_t n = cubes_of(level);
  const double side = static_cast<double>(1u << level);
  costs.assign(n, 0.0);
  counts.assign(n, 0.0);
  for (std::size_t c = 0; c < n; ++c) {
    const auto x = cube_coordinates(c, level);
    const double k = 2.0 * std::numbers::pi / side;
    const double u = k * (x[0] + 0.5), v = k * (x[1] + 0.5), w = k * (x[2] + 0.5);
    costs[c] = 1.0 + 0.8 * std::sin(u) * std::cos(v) * std::sin(w + 0.3);
    counts[c] = std::round(50.0 * costs[c]);
  }
}

TEST(Domains, CubeCoordinatesInvertTheKey) {
  for (int level = 0; level <= 5; ++level) {
    const std::uint32_t side = 1u << level;
    std::vector<int> seen(cubes_of(level), 0);
    for (std::size_t c = 0; c < cubes_of(level); ++c) {
      const auto x = cube_coordinates(c, level);
      for (int k = 0; k < 3; ++k) ASSERT_LT(x[k], side);
      ASSERT_EQ(cube_index(x, level), c) << "level " << level;
      ++seen[(static_cast<std::size_t>(x[0]) * side + x[1]) * side + x[2]];
    }
    for (int s : seen) ASSERT_EQ(s, 1);  // a bijection
  }
  // The leading bits of a fine key are the cube of the coarse coordinates.
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<std::uint32_t> grid(0, kIntegerGridSize - 1);
  for (int trial = 0; trial < 2000; ++trial) {
    const std::uint32_t x = grid(rng), y = grid(rng), z = grid(rng);
    const std::uint64_t key = peano_hilbert_key(x, y, z);
    for (int level : {1, 3, 7, 10}) {
      const int s = kKeyBitsPerDimension - level;
      const std::array<std::uint32_t, 3> coarse{x >> s, y >> s, z >> s};
      ASSERT_EQ(cube_coordinates(key >> (3 * s), level), coarse);
    }
  }
}

TEST(Domains, EqualCostsGiveEqualSegments) {
  std::vector<double> costs(64, 1.0);  // level 2
  const Domains d = cut_domains(costs, 2, 4);
  ASSERT_EQ(d.ranks(), 4);
  ASSERT_EQ(d.level, 2);
  ASSERT_EQ(d.cube_owner.size(), 64u);
  EXPECT_DOUBLE_EQ(imbalance(costs, d), 1.0);
  for (std::size_t c = 0; c < 64; ++c) EXPECT_EQ(d.cube_owner[c], static_cast<int>(c / 16));
  for (int r = 0; r < 4; ++r) EXPECT_EQ(d.owner(d.cube_begin(16 * static_cast<std::size_t>(r))), r);
  EXPECT_EQ(d.owner(0), 0);
  EXPECT_EQ(d.owner(kKeyEnd - 1), 3);
}

TEST(Domains, OneHeavyCubeTakesARankOfItsOwn) {
  std::vector<double> costs(64, 1.0);
  costs[10] = 1000.0;
  const Domains d = cut_domains(costs, 2, 3);
  const std::uint64_t width = kKeyEnd / 64;
  const int heavy = d.owner(10 * width);
  // The heavy cube's rank holds nothing else of substance; the others share the rest.
  EXPECT_EQ(d.owner(10 * width + width - 1), heavy);
  EXPECT_GT(imbalance(costs, d), 2.0);  // unavoidable: 1000 of 1063 in one cube
  for (std::size_t c = 1; c < 64; ++c) EXPECT_LE(d.cube_owner[c - 1], d.cube_owner[c]);
}

TEST(Domains, DefaultIsOneRankOwningEverything) {
  const Domains d;
  EXPECT_EQ(d.ranks(), 1);
  EXPECT_EQ(d.owner(0), 0);
  EXPECT_EQ(d.owner(kKeyEnd - 1), 0);
  EXPECT_EQ(d.single_owner(0, kKeyEnd), 0);
}

TEST(Domains, ConstructorChecksTheOwners) {
  EXPECT_THROW(Domains(1, std::vector<int>(7, 0), 2), Error);  // 8 cubes at level 1
  EXPECT_THROW(Domains(1, std::vector<int>(8, 2), 2), Error);  // rank 2 of 2
  EXPECT_THROW(Domains(1, std::vector<int>(8, 0), 0), Error);  // no ranks
  EXPECT_THROW(Domains(kMaxDomainLevel + 1, {}, 1), Error);    // too fine
  EXPECT_NO_THROW(Domains(1, std::vector<int>{0, 1, 1, 0, 2, 2, 2, 1}, 3));
}

TEST(Domains, SingleOwnerOfRanges) {
  // Level 2: cubes 0-9 rank 0, 10-11 rank 2, 12 rank 1, 13-40 rank 0, 41-63 rank 1.
  std::vector<int> owner(64, 0);
  std::fill(owner.begin() + 10, owner.begin() + 12, 2);
  owner[12] = 1;
  std::fill(owner.begin() + 41, owner.end(), 1);
  const Domains d(2, owner, 3);
  const std::uint64_t w = kKeyEnd / 64;
  EXPECT_EQ(d.single_owner(0, 10 * w), 0);
  EXPECT_EQ(d.single_owner(0, 10 * w + 1), -1);  // one key of cube 10
  EXPECT_EQ(d.single_owner(3, 4), 0);            // a single key
  EXPECT_EQ(d.single_owner(10 * w, 12 * w), 2);
  EXPECT_EQ(d.single_owner(12 * w + 5, 13 * w), 1);
  EXPECT_EQ(d.single_owner(13 * w, 41 * w), 0);  // 28 cubes
  EXPECT_EQ(d.single_owner(41 * w, kKeyEnd), 1);
  EXPECT_EQ(d.single_owner(41 * w, ~std::uint64_t{0}), 1);  // clamped to the key space
  EXPECT_EQ(d.single_owner(0, kKeyEnd), -1);
  EXPECT_EQ(d.single_owner(5, 5), -1);  // empty
  EXPECT_EQ(d.single_owner(9, 5), -1);

  // Against a brute-force scan, at level 3 with a random owner pattern of long runs.
  std::mt19937_64 rng(3);
  std::vector<int> random_owner(512);
  int current = 0;
  for (int& o : random_owner) {
    if (rng() % 9 == 0) current = static_cast<int>(rng() % 4);
    o = current;
  }
  const Domains r(3, random_owner, 4);
  const std::uint64_t cw = kKeyEnd / 512;
  for (int trial = 0; trial < 20000; ++trial) {
    std::uint64_t a = rng() % kKeyEnd, b = rng() % kKeyEnd;
    if (trial % 2) b = a + rng() % (40 * cw);  // short ranges, which often have one owner
    b = std::min(b, kKeyEnd);
    int expected = -1;
    if (a < b) {
      expected = random_owner[a / cw];
      for (std::uint64_t c = a / cw; c <= (b - 1) / cw; ++c)
        if (random_owner[c] != expected) expected = -1;
    }
    ASSERT_EQ(r.single_owner(a, b), expected) << a << " " << b;
  }
}

TEST(Domains, MemoryCapSpreadsTheParticles) {
  // Level 3: equal counts, but the cost is concentrated in a few cubes at the start, so that a
  // cost balance alone piles the cheap cubes, and most particles, onto the last rank.
  const int level = 3, ranks = 4;
  std::vector<double> costs(512, 1.0), counts(512, 100.0);
  for (std::size_t c = 0; c < 10; ++c) costs[c] = 1000.0;
  const double mean = 51200.0 / ranks, cap = 1.5 * mean;
  const Domains free = cut_domains(costs, level, ranks);
  EXPECT_GT(largest_count(counts, free), 3.0 * mean);
  const Domains capped = cut_domains(costs, counts, level, ranks, cap);
  EXPECT_LE(largest_count(counts, capped), cap);
  // The best contiguous segments under the cap: 5 heavy cubes and 118 cheap ones on one rank.
  EXPECT_LT(imbalance(costs, capped), 1.95);
  for (std::size_t c = 1; c < 512; ++c) ASSERT_LE(capped.cube_owner[c - 1], capped.cube_owner[c]);
  EXPECT_DOUBLE_EQ(std::accumulate(counts.begin(), counts.end(), 0.0), [&] {
    const auto s = per_rank(counts, capped);
    return std::accumulate(s.begin(), s.end(), 0.0);
  }());
  // An infinite cap is the plain cut.
  EXPECT_EQ(
      cut_domains(costs, counts, level, ranks, std::numeric_limits<double>::infinity()).cube_owner,
      free.cube_owner);
  // A generous cap changes nothing where the plain cut already meets it.
  const std::vector<double> flat(512, 1.0);
  EXPECT_EQ(cut_domains(flat, counts, level, ranks, 3.0 * mean).cube_owner,
            cut_domains(flat, level, ranks).cube_owner);
}

// The least largest segment cost of contiguous segments under a count cap (a cube above the
// cap may be alone), by dynamic programming over the cut positions.
double least_largest_cost(const std::vector<double>& costs, const std::vector<double>& counts,
                          int ranks, double cap) {
  const std::size_t n = costs.size();
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> best(n + 1, inf);  // segments so far, ending at cube i
  best[0] = 0.0;
  for (int r = 0; r < ranks; ++r) {
    std::vector<double> next = best;  // an empty segment
    for (std::size_t end = 1; end <= n; ++end) {
      double cost = 0.0, count = 0.0;
      for (std::size_t begin = end; begin-- > 0;) {
        cost += costs[begin];
        count += counts[begin];
        if (count > cap && end - begin > 1) break;
        next[end] = std::min(next[end], std::max(best[begin], cost));
      }
    }
    best = next;
  }
  return best[n];
}

TEST(Domains, CutsReachTheLeastLargestCost) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int compared = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const int ranks = 2 + trial % 5;
    std::vector<double> costs(64), counts(64);
    for (std::size_t c = 0; c < 64; ++c) {
      // Mostly cheap cubes with a few expensive ones, and counts unrelated to the costs.
      costs[c] = unit(rng) < 0.1 ? 50.0 * unit(rng) : unit(rng);
      counts[c] = std::floor(100.0 * unit(rng));
    }
    const double mean = std::accumulate(counts.begin(), counts.end(), 0.0) / ranks;
    const double cap =
        trial % 3 == 0 ? std::numeric_limits<double>::infinity() : (1.1 + unit(rng)) * mean;
    const double best = least_largest_cost(costs, counts, ranks, cap);
    if (!std::isfinite(best)) continue;  // the cap cannot be met: tested elsewhere
    ++compared;
    const Domains d = cut_domains(costs, counts, 2, ranks, cap);
    const auto loads = per_rank(costs, d);
    const double total = std::accumulate(costs.begin(), costs.end(), 0.0);
    EXPECT_LE(*std::max_element(loads.begin(), loads.end()), best + 1e-3 * total / ranks + 1e-12)
        << "trial " << trial;
    EXPECT_LE(largest_count(counts, d), cap) << "trial " << trial;
    for (std::size_t c = 1; c < 64; ++c) ASSERT_LE(d.cube_owner[c - 1], d.cube_owner[c]);
  }
  EXPECT_GT(compared, 30);
}

TEST(Domains, MemoryCapIsRaisedOnlyWhereItCannotBeMet) {
  // One cube above the cap: that cube's rank holds it alone, the others meet the cap.
  std::vector<double> costs(8, 1.0), counts(8, 10.0);
  counts[3] = 500.0;
  const Domains d = cut_domains(costs, counts, 1, 3, 100.0);
  const auto loads = per_rank(counts, d);
  EXPECT_EQ(largest_count(counts, d), 500.0);
  for (double load : loads) EXPECT_TRUE(load == 500.0 || load <= 100.0) << load;
  // Cubes of 60 into 2 ranks with a cap of 100 do not pack; the least cap that does is 240.
  const std::vector<double> sixty(8, 60.0);
  const Domains packed = cut_domains(costs, sixty, 1, 2, 100.0);
  EXPECT_EQ(largest_count(sixty, packed), 240.0);
  // More ranks than cubes, and no particles at all.
  EXPECT_EQ(cut_domains(std::vector<double>{1.0}, std::vector<double>{5.0}, 0, 3, 1.0).ranks(), 3);
  EXPECT_NO_THROW(cut_domains(costs, std::vector<double>(8, 0.0), 1, 3, 0.0));
}

TEST(Domains, AutomaticLevel) {
  EXPECT_EQ(domain_level(0, 1), 2);  // 64 cubes
  EXPECT_EQ(domain_level(0, 3), 3);  // 512 >= 192
  EXPECT_EQ(domain_level(0, 8), 3);
  EXPECT_EQ(domain_level(0, 9), 4);
  EXPECT_EQ(domain_level(0, 1000000), 7);
  EXPECT_EQ(domain_level(5, 3), 5);
  EXPECT_EQ(domain_method("metis"), DomainMethod::metis);
  EXPECT_EQ(domain_method("peano_hilbert"), DomainMethod::peano_hilbert);
  EXPECT_THROW(domain_method("hilbert"), Error);
}

TEST(Metis, OneRankTakesEverything) {
  std::vector<double> costs, counts;
  smooth_field(2, costs, counts);
  const Domains d = partition_metis(costs, counts, 2, 1, true, MPI_COMM_SELF);
  EXPECT_EQ(d.ranks(), 1);
  EXPECT_EQ(d.cube_owner, std::vector<int>(64, 0));
}

TEST(Metis, BalancesASmoothFieldWithFewerCutsThanRandom) {
  const int level = 4;
  std::vector<double> costs, counts;
  smooth_field(level, costs, counts);
  std::mt19937_64 rng(11);
  for (bool periodic : {true, false})
    for (int ranks : {2, 3, 5, 8}) {
      const Domains d = partition_metis(costs, counts, level, ranks, periodic, MPI_COMM_SELF);
      ASSERT_EQ(d.ranks(), ranks);
      ASSERT_EQ(d.level, level);
      for (int o : d.cube_owner) ASSERT_TRUE(o >= 0 && o < ranks);
      const auto loads = per_rank(costs, d);
      for (double load : loads) EXPECT_GT(load, 0.0);  // nobody idle
      EXPECT_LT(imbalance(costs, d), 1.3) << ranks << " ranks";
      std::vector<int> random(d.cube_owner.size());
      for (int& o : random) o = static_cast<int>(rng() % static_cast<unsigned>(ranks));
      const std::size_t metis_cut = cut_faces(d.cube_owner, counts, level, periodic);
      const std::size_t random_cut = cut_faces(random, counts, level, periodic);
      EXPECT_LT(3 * metis_cut, random_cut) << ranks << " ranks";
      // Peano-Hilbert segments for comparison: METIS should not do much worse.
      const Domains ph = cut_domains(costs, level, ranks);
      EXPECT_LT(metis_cut, 2 * cut_faces(ph.cube_owner, counts, level, periodic) + 1);
    }
}

TEST(Metis, EmptyCubesFollowTheirPredecessor) {
  const int level = 3;
  std::vector<double> costs, counts;
  smooth_field(level, costs, counts);
  // Empty the cubes of one octant and every third cube elsewhere.
  for (std::size_t c = 0; c < costs.size(); ++c) {
    const auto x = cube_coordinates(c, level);
    if ((x[0] < 4 && x[1] < 4 && x[2] < 4) || c % 3 == 0) costs[c] = counts[c] = 0.0;
  }
  const Domains d = partition_metis(costs, counts, level, 3, true, MPI_COMM_SELF);
  std::size_t first = 0;
  while (!(counts[first] > 0.0)) ++first;
  for (std::size_t c = 0; c < costs.size(); ++c) {
    if (counts[c] > 0.0) continue;
    const std::size_t from = c < first ? first : c - 1;
    ASSERT_EQ(d.cube_owner[c], d.cube_owner[from]) << "cube " << c;
  }
  EXPECT_LT(imbalance(costs, d), 1.3);
  // Nothing in the box at all, and fewer non-empty cubes than ranks.
  const std::vector<double> none(512, 0.0);
  EXPECT_EQ(partition_metis(none, none, level, 3, true, MPI_COMM_SELF).cube_owner,
            std::vector<int>(512, 0));
  std::vector<double> two(512, 0.0);
  two[100] = two[300] = 1.0;
  const Domains sparse = partition_metis(two, two, level, 3, false, MPI_COMM_SELF);
  EXPECT_NE(sparse.cube_owner[100], sparse.cube_owner[300]);
  // Levels 0 and 1 in a periodic box: a cube is its own neighbour, or twice another's.
  for (int tiny : {0, 1}) {
    std::vector<double> c0, n0;
    smooth_field(tiny, c0, n0);
    EXPECT_NO_THROW(partition_metis(c0, n0, tiny, 2, true, MPI_COMM_SELF));
  }
}

TEST(Metis, MemoryCapSpreadsTheParticles) {
  // The cost is concentrated in one corner: cost balance alone gives the ranks that share the
  // rest of the box far more than their share of particles.
  const int level = 4, ranks = 4;
  std::vector<double> costs(cubes_of(level), 1.0), counts(cubes_of(level), 100.0);
  for (std::size_t c = 0; c < costs.size(); ++c) {
    const auto x = cube_coordinates(c, level);
    if (x[0] < 4 && x[1] < 4 && x[2] < 4) costs[c] = 200.0;
  }
  const double mean = 100.0 * static_cast<double>(costs.size()) / ranks;
  const Domains free = partition_metis(costs, counts, level, ranks, true, MPI_COMM_SELF);
  EXPECT_GT(largest_count(counts, free), 2.0 * mean);
  const double cap = 1.5 * mean;
  const Domains capped = partition_metis(costs, counts, level, ranks, true, MPI_COMM_SELF, cap);
  EXPECT_LE(largest_count(counts, capped), cap);
  for (int o : capped.cube_owner) ASSERT_TRUE(o >= 0 && o < ranks);
  // Tight caps, which METIS's own balance of the counts does not always meet, and uneven
  // counts: the cubes that METIS leaves above the cap are moved.
  for (std::size_t c = 0; c < counts.size(); ++c) counts[c] += static_cast<double>(c % 7);
  for (int r : {2, 3, 4, 8, 16})
    for (double factor : {1.02, 1.1, 1.3}) {
      const double m = std::accumulate(counts.begin(), counts.end(), 0.0) / r;
      const Domains d = partition_metis(costs, counts, level, r, true, MPI_COMM_SELF, factor * m);
      EXPECT_LE(largest_count(counts, d), factor * m) << r << " ranks, cap " << factor;
      // The cost balance suffers where the cap binds, but stays well below contiguous
      // segments' (3 to 12 here).
      EXPECT_LT(imbalance(costs, d), 2.5) << r << " ranks, cap " << factor;
    }
}

TEST(Metis, EveryRankGetsTheSamePartition) {
  const MPI_Comm comm = MPI_COMM_WORLD;
  const int level = 4;
  std::vector<double> costs, counts;
  smooth_field(level, costs, counts);
  for (int ranks : {3, 7}) {
    // Partitioned on rank 0 and broadcast, and partitioned independently on every rank: the
    // seed is fixed, so all agree.
    const Domains shared = partition_metis(costs, counts, level, ranks, true, comm);
    const Domains own = partition_metis(costs, counts, level, ranks, true, MPI_COMM_SELF);
    std::vector<int> root = own.cube_owner;
    MPI_Bcast(root.data(), static_cast<int>(root.size()), MPI_INT, 0, comm);
    EXPECT_EQ(shared.cube_owner, root);
    EXPECT_EQ(own.cube_owner, root);
  }
  // decompose() agrees on all ranks for both methods.
  for (DomainMethod method : {DomainMethod::peano_hilbert, DomainMethod::metis}) {
    const Domains d = decompose(method, costs, counts, level, 4, true, 1e300, comm);
    std::vector<int> root = d.cube_owner;
    MPI_Bcast(root.data(), static_cast<int>(root.size()), MPI_INT, 0, comm);
    EXPECT_EQ(d.cube_owner, root);
  }
  // Ranks that disagree on the input all fail, rather than wait for each other.
  if (size_of(comm) > 1) {
    std::vector<double> differing = counts;
    if (rank_of(comm) == 1) differing[17] = 0.0;
    EXPECT_THROW(partition_metis(costs, differing, level, 3, true, comm), Error);
  }
}

TEST(Domains, MigrationLosesAndDuplicatesNothingOverManyRebalances) {
  const MPI_Comm comm = MPI_COMM_WORLD;
  const int rank = rank_of(comm), ranks = size_of(comm);
  std::mt19937_64 rng(12345 + static_cast<unsigned>(rank));
  Particles p = random_particles(rank, 2000, rng);
  const std::vector<std::uint64_t> ids0 = all_ids(p, comm);
  const double mass0 = total_mass(p, comm);
  std::uniform_real_distribution<double> step(-0.2, 0.2);
  std::size_t moved_total = 0;
  for (int round = 0; round < 25; ++round) {
    // Particles wander (periodically), and costs change: a new decomposition every round.
    for (ParticleStore& store : p.stores)
      for (double& x : store.real(Field::coordinates)) {
        x += step(rng);
        x -= std::floor(x);
      }
    const auto keys = keys_of(p);
    const std::uint64_t seed = 99 + static_cast<std::uint64_t>(round);
    const ParticleCost cost = [&](Species s, std::size_t i) {
      // A cost known on every rank from the particle itself (its ID): consistent cuts.
      return 0.5 + static_cast<double>((p[s].ids()[i] * seed) % 17);
    };
    const std::vector<double> costs = cube_costs(keys, cost, 4, comm);
    const Domains domains = cut_domains(costs, 4, ranks);
    moved_total += migrate(p, keys, domains, comm);
    // Every particle now lives on the rank that owns its key, with its own field values.
    const auto after = keys_of(p);
    for (Species s : kAllSpecies) {
      const ParticleStore& store = p[s];
      for (std::size_t i = 0; i < store.size(); ++i) {
        ASSERT_EQ(domains.owner(after[static_cast<int>(s)][i]), rank);
        const std::uint64_t id = store.ids()[i];
        ASSERT_EQ(store.real(Field::masses)[i], mass_of(id));
        ASSERT_EQ(store.vec(Field::velocities, i, 2), velocity_of(id, 2));
      }
    }
    ASSERT_EQ(all_ids(p, comm), ids0) << "round " << round;
    ASSERT_NEAR(total_mass(p, comm), mass0, 1e-12 * mass0);
    if (ranks > 1) {
      EXPECT_LT(imbalance(costs, domains), 1.2) << "round " << round;
    }
  }
  std::size_t moved_all = 0;
  MPI_Allreduce(&moved_total, &moved_all, 1, MPI_UNSIGNED_LONG, MPI_SUM, comm);
  if (ranks > 1) {
    EXPECT_GT(moved_all, 0u);  // the test did move particles between ranks
  }
}

TEST(Metis, MigrationPutsEveryParticleOnItsOwner) {
  const MPI_Comm comm = MPI_COMM_WORLD;
  const int rank = rank_of(comm), ranks = size_of(comm);
  std::mt19937_64 rng(777 + static_cast<unsigned>(rank));
  Particles p = random_particles(rank, 1500, rng);
  const std::vector<std::uint64_t> ids0 = all_ids(p, comm);
  const double mass0 = total_mass(p, comm);
  std::size_t count0 = ids0.size();
  std::uniform_real_distribution<double> step(-0.15, 0.15);
  for (int round = 0; round < 6; ++round) {
    for (ParticleStore& store : p.stores)
      for (double& x : store.real(Field::coordinates)) {
        x += step(rng);
        x -= std::floor(x);
      }
    const auto keys = keys_of(p);
    const int level = 3;
    const std::vector<double> counts = cube_costs(keys, {}, level, comm);
    const std::vector<double> costs = cube_costs(
        keys, [&](Species s, std::size_t i) { return 1.0 + (p[s].ids()[i] % 5); }, level, comm);
    const double mean = std::accumulate(counts.begin(), counts.end(), 0.0) / ranks;
    const Domains domains =
        decompose(DomainMethod::metis, costs, counts, level, ranks, true, 3.0 * mean, comm);
    migrate(p, keys, domains, comm);
    const auto after = keys_of(p);
    std::size_t mine = 0;
    for (Species s : kAllSpecies) {
      const ParticleStore& store = p[s];
      mine += store.size();
      for (std::size_t i = 0; i < store.size(); ++i) {
        ASSERT_EQ(domains.owner(after[static_cast<int>(s)][i]), rank);
        const std::uint64_t id = store.ids()[i];
        ASSERT_EQ(store.real(Field::masses)[i], mass_of(id));
        ASSERT_EQ(store.vec(Field::velocities, i, 0), velocity_of(id, 0));
      }
    }
    ASSERT_EQ(all_ids(p, comm), ids0) << "round " << round;
    ASSERT_NEAR(total_mass(p, comm), mass0, 1e-12 * mass0);
    std::size_t total = 0;
    MPI_Allreduce(&mine, &total, 1, MPI_UNSIGNED_LONG, MPI_SUM, comm);
    ASSERT_EQ(total, count0);
    ASSERT_LE(static_cast<double>(mine), 3.0 * mean);
    if (ranks > 1) {
      EXPECT_LT(imbalance(costs, domains), 1.3) << "round " << round;
    }
  }
}

}  // namespace
}  // namespace stardag
