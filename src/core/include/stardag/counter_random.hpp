#pragma once
// Counter-based random numbers: a pure function of a key (a particle ID) and a stream, so a
// particle draws the same numbers whatever the threads, ranks or order of evaluation.
#include <cstdint>

namespace stardag {

// Steele, Lea & Flood (2014)'s SplitMix64 finaliser: a bijection of 64-bit words whose
// outputs for consecutive inputs pass BigCrush.
constexpr std::uint64_t mix64(std::uint64_t z) {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// Uniform in [0, 1) with 53 random bits, for (key, stream).
constexpr double counter_uniform(std::uint64_t key, std::uint64_t stream) {
  const std::uint64_t bits = mix64(mix64(key) ^ mix64(stream + 0x632be59bd9b4e019ULL));
  return static_cast<double>(bits >> 11) * 0x1.0p-53;
}

// The users of the (id, tick, stream) form below, one value each, so that two modules never
// draw the same numbers by accident. A value is fixed for good once a module uses it:
// renumbering one would change every run of that module. Add new users at the end.
enum class RandomStream : std::uint32_t {
  // Reserved: ics.symmetry_breaking draws once, before the first tick, with the two-argument
  // form above (stream = the axis 0, 1, 2), kept so its displacements stay bitwise the same.
  symmetry_breaking = 1,
  star_formation = 2,    // one draw per gas particle per step: does it form a star?
  winds = 3,             // does it enter the wind, and in which direction
  example_spawning = 4,  // the example module (issue 18), which spawns particles at random
};

// The 64 random bits of particle `id` at timeline tick `tick`, for `stream`; `draw` numbers
// the independent draws one stream makes per particle and tick (a wind's probability and two
// angles: draws 0, 1, 2). Use the tick at which the particle's step ends: it is the same for
// the particle whatever the threads and ranks, and differs from step to step.
//
// Why the combination is sound: each argument passes through the bijection mix64 before it
// is combined, and each combination (an exclusive or with the other, mixed, word) is followed
// by mix64 again. With any two of (id, tick, stream word) held fixed, the word is therefore a
// bijection of the third: triples that differ in one argument never give the same word, and
// consecutive IDs or ticks (words differing in their low bits) reach the output through
// three rounds of the finaliser, each of which spreads a one-bit change over the whole word.
// Triples that differ in more than one argument give unrelated words, equal only by chance
// (2^-64 a pair), as independent random words would. The fixed constants added to tick and
// stream (any odd words) keep (a, b) and (b, a) apart. The stream is mixed in last, into a
// word in which id and tick are already spread, as the two-argument form mixes its stream
// into a mixed key.
constexpr std::uint64_t counter_bits(std::uint64_t id, std::uint64_t tick, RandomStream stream,
                                     std::uint32_t draw = 0) {
  const std::uint64_t stream_word = (static_cast<std::uint64_t>(stream) << 32) | draw;
  const std::uint64_t id_and_tick = mix64(mix64(id) ^ mix64(tick + 0xd1b54a32d192ed03ULL));
  return mix64(id_and_tick ^ mix64(stream_word + 0x8cb92ba72f3d8dd7ULL));
}

// Uniform in [0, 1) with 53 random bits, for (id, tick, stream, draw) as in counter_bits.
constexpr double counter_uniform(std::uint64_t id, std::uint64_t tick, RandomStream stream,
                                 std::uint32_t draw = 0) {
  return static_cast<double>(counter_bits(id, tick, stream, draw) >> 11) * 0x1.0p-53;
}

}  // namespace stardag
