// Peano-Hilbert domains and particle migration. Run on 1, 2 and 3 ranks (mpi.domain.npN).
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include "stardag/cells.hpp"
#include "stardag/domain.hpp"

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

TEST(Domains, EqualCostsGiveEqualSegments) {
  std::vector<double> costs(64, 1.0);  // level 2
  const Domains d = cut_domains(costs, 2, 4);
  ASSERT_EQ(d.ranks(), 4);
  EXPECT_EQ(d.cuts.front(), 0u);
  EXPECT_EQ(d.cuts.back(), kKeyEnd);
  EXPECT_DOUBLE_EQ(imbalance(costs, 2, d), 1.0);
  for (int r = 0; r < 4; ++r) EXPECT_EQ(d.owner(d.cuts[r]), r);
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
  EXPECT_GT(imbalance(costs, 2, d), 2.0);  // unavoidable: 1000 of 1063 in one cube
  for (std::size_t c = 1; c < d.cuts.size(); ++c) EXPECT_LE(d.cuts[c - 1], d.cuts[c]);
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
      EXPECT_LT(imbalance(costs, 4, domains), 1.2) << "round " << round;
    }
  }
  std::size_t moved_all = 0;
  MPI_Allreduce(&moved_total, &moved_all, 1, MPI_UNSIGNED_LONG, MPI_SUM, comm);
  if (ranks > 1) {
    EXPECT_GT(moved_all, 0u);  // the test did move particles between ranks
  }
}

}  // namespace
}  // namespace stardag
