// IDs of particles born during a run: unique over parents and spawn counts, never an IC ID,
// invertible, and refused at their limits with errors naming the particle.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include "stardag/birth_ids.hpp"
#include "stardag/counter_random.hpp"
#include "stardag/error.hpp"

namespace stardag {
namespace {

// The message of the stardag::Error `action` throws ("" when it throws none).
template <typename Action>
std::string error_of(Action action) {
  try {
    action();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

// Parents at both ends of the IC range (0 and consecutive IDs as ICs number them, the last
// IDs below the limit) and scattered over it.
std::vector<std::uint64_t> parents() {
  std::vector<std::uint64_t> out;
  for (std::uint64_t id = 0; id < 3000; ++id) out.push_back(id);
  for (std::uint64_t id = kInitialIdLimit - 3000; id < kInitialIdLimit; ++id) out.push_back(id);
  for (std::uint64_t k = 0; k < 3000; ++k) out.push_back(mix64(k) % kInitialIdLimit);
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

// The first and the last spawn counts a parent may use.
std::vector<std::uint64_t> spawn_counts() {
  std::vector<std::uint64_t> out;
  for (std::uint64_t n = 1; n <= 60; ++n) out.push_back(n);
  for (std::uint64_t n = kMaxSpawnCount - 59; n <= kMaxSpawnCount; ++n) out.push_back(n);
  return out;
}

TEST(BirthIds, TheSplitLeavesRoomForEveryChildBelowTheEngineIds) {
  EXPECT_EQ(kInitialIdLimit, std::uint64_t{1} << 40);
  EXPECT_EQ(kMaxSpawnCount, (std::uint64_t{1} << 23) - 1);
  EXPECT_EQ(child_id(kInitialIdLimit - 1, kMaxSpawnCount), kEngineIdBegin - 1);
  EXPECT_EQ(child_id(0, 1), kInitialIdLimit);
}

TEST(BirthIds, ChildrenAreUniqueAndNeverAnIcId) {
  const std::vector<std::uint64_t> ics = parents();
  std::vector<std::uint64_t> all = ics;
  for (std::uint64_t parent : ics)
    for (std::uint64_t n : spawn_counts()) {
      const std::uint64_t id = child_id(parent, n);
      ASSERT_FALSE(is_initial_id(id)) << parent << " " << n;  // so no IC ID, not only these
      ASSERT_LT(id, kEngineIdBegin) << parent << " " << n;
      all.push_back(id);
    }
  EXPECT_EQ(all.size(), ics.size() * (1 + spawn_counts().size()));
  std::sort(all.begin(), all.end());
  const auto repeated = std::adjacent_find(all.begin(), all.end());
  EXPECT_EQ(repeated, all.end()) << "ID " << *repeated << " given twice";
}

TEST(BirthIds, AChildIdGivesBackItsParentAndSpawnCount) {
  for (std::uint64_t parent : parents()) {
    EXPECT_EQ(lineage_of(parent), (IdLineage{parent, 0}));
    for (std::uint64_t n : spawn_counts())
      ASSERT_EQ(lineage_of(child_id(parent, n)), (IdLineage{parent, n})) << parent << " " << n;
  }
}

TEST(BirthIds, AChildThatSpawnsIsAnInternalErrorNamingIt) {
  const std::uint64_t child = child_id(5, 3);
  const std::string message = error_of([&] { child_id(child, 1); });
  EXPECT_NE(message.find("internal:"), std::string::npos) << message;
  EXPECT_NE(message.find(std::to_string(child)), std::string::npos) << message;
  EXPECT_NE(message.find("spawn 3 of particle 5"), std::string::npos) << message;
}

TEST(BirthIds, SpawnCountZeroIsAnInternalError) {
  const std::string message = error_of([] { child_id(77, 0); });
  EXPECT_NE(message.find("internal:"), std::string::npos) << message;
  EXPECT_NE(message.find("particle 77"), std::string::npos) << message;
}

TEST(BirthIds, SpawningPastTheLimitIsAnErrorNamingTheParticleAndTheLimit) {
  EXPECT_EQ(error_of([] { child_id(77, kMaxSpawnCount); }), "");
  const std::string message = error_of([] { child_id(77, kMaxSpawnCount + 1); });
  EXPECT_EQ(message.find("internal:"), std::string::npos) << message;
  EXPECT_NE(message.find("particle 77"), std::string::npos) << message;
  EXPECT_NE(message.find(std::to_string(kMaxSpawnCount)), std::string::npos) << message;
  EXPECT_NE(message.find("2^23 - 1"), std::string::npos) << message;
}

TEST(BirthIds, LargestIdLooksAtEverySpecies) {
  Particles particles;
  EXPECT_EQ(largest_id(particles), 0u);
  particles[Species::gas].resize(3);
  particles[Species::stars].resize(2);
  const std::uint64_t gas[] = {4, 9, 1}, stars[] = {12, 3};
  std::copy(std::begin(gas), std::end(gas), particles[Species::gas].ids().begin());
  std::copy(std::begin(stars), std::end(stars), particles[Species::stars].ids().begin());
  EXPECT_EQ(largest_id(particles), 12u);
}

TEST(BirthIds, IcsLeaveRoomWhenEveryIdIsBelowTheLimit) {
  EXPECT_EQ(error_of([] { check_ids_leave_room_for_births(0, "file ic.hdf5"); }), "");
  EXPECT_EQ(error_of([] { check_ids_leave_room_for_births(kInitialIdLimit - 1, "file ic.hdf5"); }),
            "");
}

TEST(BirthIds, IcsWithAnIdAtTheLimitAreRefusedNamingTheFileTheIdAndTheLimit) {
  for (std::uint64_t id : {kInitialIdLimit, kEngineIdBegin, ~std::uint64_t{0}}) {
    const std::string message =
        error_of([&] { check_ids_leave_room_for_births(id, "file ic.hdf5"); });
    EXPECT_EQ(message.rfind("file ic.hdf5: ", 0), 0u) << message;
    EXPECT_NE(message.find("ID " + std::to_string(id)), std::string::npos) << message;
    EXPECT_NE(message.find("2^40 = 1099511627776"), std::string::npos) << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  }
}

}  // namespace
}  // namespace stardag
