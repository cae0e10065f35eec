// Counter-based random numbers: pure functions of (key, stream) and of (id, tick, stream),
// uniform and uncorrelated between streams and between consecutive keys, IDs and ticks
// (particle IDs usually are consecutive).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "stardag/counter_random.hpp"

namespace stardag {
namespace {

constexpr int kKeys = 200000;

TEST(CounterRandom, IsAPureFunctionInTheUnitInterval) {
  for (std::uint64_t key : {0ULL, 1ULL, 42ULL, ~0ULL}) {
    for (std::uint64_t stream = 0; stream < 3; ++stream) {
      const double u = counter_uniform(key, stream);
      EXPECT_EQ(u, counter_uniform(key, stream));
      EXPECT_GE(u, 0.0);
      EXPECT_LT(u, 1.0);
    }
  }
  static_assert(counter_uniform(7, 1) == counter_uniform(7, 1));
}

TEST(CounterRandom, ConsecutiveKeysGiveUniformIndependentStreams) {
  std::vector<double> a(kKeys), b(kKeys);
  for (int i = 0; i < kKeys; ++i) {
    a[i] = counter_uniform(static_cast<std::uint64_t>(i) + 1, 0);
    b[i] = counter_uniform(static_cast<std::uint64_t>(i) + 1, 1);
  }
  // Mean 1/2 and variance 1/12, each to 5 standard errors.
  double mean = 0.0, var = 0.0, cross = 0.0, lag = 0.0;
  for (int i = 0; i < kKeys; ++i) mean += a[i] / kKeys;
  for (int i = 0; i < kKeys; ++i) {
    var += (a[i] - 0.5) * (a[i] - 0.5) / kKeys;
    cross += (a[i] - 0.5) * (b[i] - 0.5) / kKeys;
    if (i > 0) lag += (a[i] - 0.5) * (a[i - 1] - 0.5) / kKeys;
  }
  const double n = kKeys;
  EXPECT_NEAR(mean, 0.5, 5.0 * std::sqrt(1.0 / 12.0 / n));
  EXPECT_NEAR(var, 1.0 / 12.0, 5.0 * std::sqrt(1.0 / 180.0 / n));
  // Correlations between streams and between neighbouring keys: zero within 5 / sqrt(n) of
  // the variance (the standard error of a product of independent uniforms is 1/12/sqrt(n)).
  EXPECT_LT(std::abs(cross), 5.0 / 12.0 / std::sqrt(n));
  EXPECT_LT(std::abs(lag), 5.0 / 12.0 / std::sqrt(n));
  // Ten equal bins: chi-square with 9 degrees of freedom below its 99.9% point, 27.9.
  std::vector<double> bins(10, 0.0);
  for (double u : a) bins[static_cast<int>(u * 10)] += 1.0;
  double chi2 = 0.0;
  for (double count : bins) chi2 += (count - n / 10) * (count - n / 10) / (n / 10);
  EXPECT_LT(chi2, 27.9);
}

// mix64 is SplitMix64's output function: seeded with 1234567, SplitMix64 (state += golden
// gamma, then the finaliser) gives the sequence published with the generator's Rosetta Code
// task, a reference independent of this code.
TEST(CounterRandom, Mix64IsTheSplitMix64Finaliser) {
  constexpr std::uint64_t kGamma = 0x9e3779b97f4a7c15ULL;
  const std::uint64_t published[] = {6457827717110365317ULL, 3203168211198807973ULL,
                                     9817491932198370423ULL, 4593380528125082431ULL,
                                     16408922859458223821ULL};
  for (std::uint64_t k = 0; k < 5; ++k) EXPECT_EQ(mix64(1234567 + k * kGamma), published[k]);
}

// ---- The (id, tick, stream) form ----

constexpr std::size_t kDraws = 1000000;
constexpr RandomStream kStreams[] = {RandomStream::symmetry_breaking, RandomStream::star_formation,
                                     RandomStream::winds, RandomStream::example_spawning};

TEST(CounterRandomIdTickStream, GivesTheSameBitsInEveryCallAndAtCompileTime) {
  constexpr std::uint64_t at_compile_time =
      counter_bits(123456789, 1ULL << 40, RandomStream::winds);
  static_assert(counter_uniform(123456789, 1ULL << 40, RandomStream::winds) ==
                static_cast<double>(at_compile_time >> 11) * 0x1.0p-53);
  // volatile: computed at run time, from inputs the compiler cannot see.
  volatile std::uint64_t id = 123456789, tick = 1ULL << 40;
  EXPECT_EQ(counter_bits(id, tick, RandomStream::winds), at_compile_time);
  for (int call = 0; call < 3; ++call)
    for (RandomStream stream : kStreams)
      for (std::uint32_t draw = 0; draw < 3; ++draw) {
        const std::uint64_t bits = counter_bits(id, tick, stream, draw);
        EXPECT_EQ(bits, counter_bits(id, tick, stream, draw));
        const double u = counter_uniform(id, tick, stream, draw);
        EXPECT_EQ(u, counter_uniform(id, tick, stream, draw));
        EXPECT_GE(u, 0.0);
        EXPECT_LT(u, 1.0);
      }
}

// Changing any one of id, tick, stream or draw changes the word (each is a bijection of it).
TEST(CounterRandomIdTickStream, EveryArgumentChangesTheWord) {
  const std::uint64_t base = counter_bits(7, 9, RandomStream::star_formation, 0);
  EXPECT_NE(counter_bits(8, 9, RandomStream::star_formation, 0), base);
  EXPECT_NE(counter_bits(7, 10, RandomStream::star_formation, 0), base);
  EXPECT_NE(counter_bits(7, 9, RandomStream::winds, 0), base);
  EXPECT_NE(counter_bits(7, 9, RandomStream::star_formation, 1), base);
  // Swapped id and tick are different triples too.
  EXPECT_NE(counter_bits(9, 7, RandomStream::star_formation, 0), base);
}

// Chi-square of kDraws uniforms in 64 equal bins (63 degrees of freedom), two-sided at a
// p-value of 1e-9 on each side: scipy.stats.chi2.isf(1e-9, 63) = 155.07 and
// chi2.ppf(1e-9, 63) = 16.92. Too even a spread (a lattice, as a Weyl sequence gives) fails
// as well as too uneven a one.
template <typename Draw>
void expect_uniform(Draw draw) {
  std::vector<double> bins(64, 0.0);
  for (std::size_t i = 0; i < kDraws; ++i) bins[static_cast<std::size_t>(draw(i) * 64.0)] += 1.0;
  const double expected = static_cast<double>(kDraws) / 64.0;
  double chi2 = 0.0;
  for (double count : bins) chi2 += (count - expected) * (count - expected) / expected;
  EXPECT_LT(chi2, 155.07);
  EXPECT_GT(chi2, 16.92);
}

TEST(CounterRandomIdTickStream, ConsecutiveIdsAtOneTickAreUniform) {
  for (RandomStream stream : kStreams)
    expect_uniform([stream](std::size_t i) { return counter_uniform(i + 1, 4096, stream); });
  // ID 0 and up (ICs that number from 0), at tick 0.
  expect_uniform([](std::size_t i) { return counter_uniform(i, 0, RandomStream::star_formation); });
}

TEST(CounterRandomIdTickStream, ConsecutiveTicksOfOneIdAreUniform) {
  for (RandomStream stream : kStreams)
    expect_uniform([stream](std::size_t i) { return counter_uniform(42, i, stream); });
  // Step ends of a particle in bin 20: multiples of 2^20, whose low 20 bits are all zero.
  expect_uniform(
      [](std::size_t i) { return counter_uniform(42, (i + 1) << 20, RandomStream::winds); });
}

// Every bit of the word is set in half the draws, to 5 standard errors (0.5 / sqrt(n)): the
// low bits too, which a module taking the word modulo a small number relies on.
TEST(CounterRandomIdTickStream, EveryBitIsBalanced) {
  std::vector<double> ones(64, 0.0);
  for (std::size_t i = 0; i < kDraws; ++i) {
    const std::uint64_t bits = counter_bits(i + 1, 1000 + i / 1000, RandomStream::star_formation);
    for (int b = 0; b < 64; ++b) ones[b] += static_cast<double>((bits >> b) & 1);
  }
  const double n = static_cast<double>(kDraws);
  for (int b = 0; b < 64; ++b)
    EXPECT_NEAR(ones[b] / n, 0.5, 5.0 * 0.5 / std::sqrt(n)) << "bit " << b;
}

// Pearson's r of two series of uniforms; independent series give r within a few 1/sqrt(n)
// of 0 (its standard error for independent variables).
double pearson(const std::vector<double>& a, const std::vector<double>& b) {
  const double n = static_cast<double>(a.size());
  double mean_a = 0.0, mean_b = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    mean_a += a[i] / n;
    mean_b += b[i] / n;
  }
  double ab = 0.0, aa = 0.0, bb = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    ab += (a[i] - mean_a) * (b[i] - mean_b);
    aa += (a[i] - mean_a) * (a[i] - mean_a);
    bb += (b[i] - mean_b) * (b[i] - mean_b);
  }
  return ab / std::sqrt(aa * bb);
}

// The (id, tick) pairs the correlations are taken over: 1000 consecutive IDs at each of 1000
// consecutive step ends of bin 10, so that both neighbours in ID and in tick are present.
struct IdTick {
  std::uint64_t id, tick;
};
IdTick pair_number(std::size_t i) { return {1 + i % 1000, (1 + i / 1000) << 10}; }

template <typename Draw>
std::vector<double> series(Draw draw) {
  std::vector<double> out(kDraws);
  for (std::size_t i = 0; i < kDraws; ++i) out[i] = draw(pair_number(i));
  return out;
}

const double kLimit = 5.0 / std::sqrt(static_cast<double>(kDraws));

TEST(CounterRandomIdTickStream, StreamsAndDrawsAreUncorrelated) {
  std::vector<std::vector<double>> draws;
  for (RandomStream stream : kStreams)
    for (std::uint32_t draw = 0; draw < 2; ++draw)
      draws.push_back(
          series([=](IdTick p) { return counter_uniform(p.id, p.tick, stream, draw); }));
  for (std::size_t a = 0; a < draws.size(); ++a)
    for (std::size_t b = a + 1; b < draws.size(); ++b)
      EXPECT_LT(std::abs(pearson(draws[a], draws[b])), kLimit) << "series " << a << ", " << b;
}

TEST(CounterRandomIdTickStream, NeighbouringTicksAndIdsAreUncorrelated) {
  const auto at = [](std::uint64_t id_shift, std::uint64_t tick_shift) {
    return series([=](IdTick p) {
      return counter_uniform(p.id + id_shift, p.tick + tick_shift, RandomStream::star_formation);
    });
  };
  const std::vector<double> here = at(0, 0);
  EXPECT_LT(std::abs(pearson(here, at(1, 0))), kLimit) << "next ID";
  EXPECT_LT(std::abs(pearson(here, at(0, 1))), kLimit) << "next tick";
  EXPECT_LT(std::abs(pearson(here, at(0, 1 << 10))), kLimit) << "next step of bin 10";
  EXPECT_LT(std::abs(pearson(here, at(1, 1 << 10))), kLimit) << "next ID, next step";
}

}  // namespace
}  // namespace stardag
