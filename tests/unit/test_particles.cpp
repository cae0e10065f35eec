#include <gtest/gtest.h>

#include <numeric>
#include <set>

#include "stardag/particles.hpp"
#include "stardag/physics/kinematics.hpp"

namespace stardag {
namespace {

TEST(FieldRegistry, NamesAreGadgetDatasetsAndUnique) {
  std::set<std::string_view> names;
  for (const FieldInfo& f : all_fields()) {
    EXPECT_TRUE(names.insert(f.name).second) << f.name;
    EXPECT_TRUE(f.components == 1 || f.components == 3) << f.name;
  }
  EXPECT_EQ(field_info(Field::coordinates).name, "Coordinates");
  EXPECT_EQ(field_info(Field::internal_energy).name, "InternalEnergy");
  EXPECT_EQ(field_info(Field::particle_ids).type, ValueType::id);
}

TEST(ParticleStore, SpeciesCarryTheirFields) {
  ParticleStore gas(Species::gas), dm(Species::dark_matter);
  gas.resize(4);
  dm.resize(2);
  EXPECT_TRUE(gas.has(Field::density));
  EXPECT_FALSE(dm.has(Field::density));
  EXPECT_EQ(gas.real(Field::coordinates).size(), 12u);
  EXPECT_EQ(dm.real(Field::masses).size(), 2u);
  EXPECT_EQ(gadget_type(Species::stars), 4);
}

TEST(ParticleStore, PermuteMovesEveryColumnTogether) {
  ParticleStore gas(Species::gas);
  gas.resize(3);
  for (std::size_t i = 0; i < 3; ++i) {
    gas.ids()[i] = 10 + i;
    gas.real(Field::density)[i] = 100.0 + i;
    for (int k = 0; k < 3; ++k) gas.vec(Field::coordinates, i, k) = i + 0.1 * k;
  }
  const std::vector<std::size_t> order = {2, 0, 1};
  gas.permute(order);
  EXPECT_EQ(gas.ids()[0], 12u);
  EXPECT_EQ(gas.real(Field::density)[1], 100.0);
  EXPECT_DOUBLE_EQ(gas.vec(Field::coordinates, 0, 2), 2.2);
  EXPECT_DOUBLE_EQ(gas.vec(Field::coordinates, 2, 1), 1.1);
}

// A snapshot's copy: the chosen particles in the chosen order with every field a snapshot
// can hold, and nothing of the internal state.
TEST(ParticleStore, OutputCopyHoldsTheWrittenFieldsOnly) {
  ParticleStore gas(Species::gas);
  gas.resize(4);
  for (std::size_t i = 0; i < 4; ++i) {
    gas.ids()[i] = 20 + i;
    gas.real(Field::internal_energy)[i] = 1.5 + i;
    gas.real(Field::entropy)[i] = 7.0 + i;
    gas.integer(Field::time_bin)[i] = static_cast<std::int64_t>(i);
    for (int k = 0; k < 3; ++k) gas.vec(Field::velocities, i, k) = 10.0 * i + k;
  }
  const std::size_t order[] = {3, 1};
  const ParticleStore copy = gas.output_copy(order);
  ASSERT_EQ(copy.size(), 2u);
  EXPECT_EQ(copy.ids()[0], 23u);
  EXPECT_EQ(copy.ids()[1], 21u);
  EXPECT_EQ(copy.real(Field::internal_energy)[0], 4.5);
  EXPECT_EQ(copy.vec(Field::velocities, 1, 2), 12.0);
  for (const FieldInfo& info : all_fields()) {
    if (!copy.has(info.field) || info.type == ValueType::id) continue;
    const std::size_t size = info.type == ValueType::real ? copy.real(info.field).size()
                                                          : copy.integer(info.field).size();
    EXPECT_EQ(size, info.output == OutputRule::never ? 0u : 2u * info.components) << info.name;
  }
  // With a list of fields, only those (and the IDs); internal ones stay out even if listed.
  const Field fields[] = {Field::velocities, Field::entropy};
  const ParticleStore some = gas.output_copy(order, fields);
  ASSERT_EQ(some.size(), 2u);
  EXPECT_EQ(some.ids()[0], 23u);
  EXPECT_EQ(some.vec(Field::velocities, 0, 1), 31.0);
  EXPECT_TRUE(some.real(Field::internal_energy).empty());
  EXPECT_TRUE(some.real(Field::entropy).empty());
}

TEST(ParticleStore, DroppedColumnsStayOutOfEveryOperation) {
  ParticleStore gas(Species::gas);
  gas.resize(3);
  ASSERT_TRUE(gas.has(Field::metallicity));
  gas.drop(Field::metallicity);
  EXPECT_FALSE(gas.has(Field::metallicity));
  EXPECT_TRUE(gas.has(Field::density));
  gas.resize(5);
  const std::size_t order[] = {4, 0};
  gas.select(order);
  EXPECT_EQ(gas.size(), 2u);
  EXPECT_EQ(gas.real(Field::density).size(), 2u);
  const ParticleStore copy = gas.output_copy(order);
  EXPECT_FALSE(copy.has(Field::metallicity) && !copy.real(Field::metallicity).empty());
  ParticleStore more(Species::gas);
  more.resize(4);
  gas.append(more);  // the other store still has the column: this one keeps without it
  EXPECT_EQ(gas.size(), 6u);
  EXPECT_FALSE(gas.has(Field::metallicity));
  EXPECT_EQ(gas.real(Field::density).size(), 6u);
  more.append(gas);  // and the other way: zeros where the column was dropped
  EXPECT_EQ(more.size(), 10u);
  EXPECT_EQ(more.real(Field::metallicity).size(), 10u);
}

TEST(ParticleStore, SelectLeavesEveryColumnOfTheNewSize) {
  // Integer columns once shared a scratch buffer: every one after the first kept the length
  // of the column before it.
  ParticleStore gas(Species::gas);
  gas.resize(6);
  for (std::size_t i = 0; i < 6; ++i) {
    gas.integer(Field::time_bin)[i] = static_cast<std::int64_t>(i);
    gas.integer(Field::woken_at)[i] = static_cast<std::int64_t>(10 * i);
  }
  const std::size_t order[] = {5, 1};
  gas.select(order);
  for (const FieldInfo& info : all_fields()) {
    if (!gas.has(info.field) || info.type == ValueType::id) continue;
    const std::size_t size = info.type == ValueType::integer
                                 ? gas.integer(info.field).size()
                                 : gas.real(info.field).size() / info.components;
    EXPECT_EQ(size, 2u) << info.name;
  }
  EXPECT_EQ(gas.integer(Field::time_bin)[0], 5);
  EXPECT_EQ(gas.integer(Field::woken_at)[1], 10);
}

TEST(ParticleStore, AppendConcatenates) {
  ParticleStore a(Species::stars), b(Species::stars);
  a.resize(2);
  b.resize(3);
  b.ids()[2] = 7;
  a.append(b);
  EXPECT_EQ(a.size(), 5u);
  EXPECT_EQ(a.ids()[4], 7u);
  EXPECT_EQ(a.real(Field::velocities).size(), 15u);
}

TEST(Kinematics, DriftWrapsIntoThePeriodicBox) {
  std::vector<double> pos = {0.9, 0.5, 0.1}, vel = {1.0, -3.0, -0.2};
  physics::drift(pos, vel, 0.25, {1.0, 2.0, 1.0});
  EXPECT_DOUBLE_EQ(pos[0], 0.15);
  EXPECT_DOUBLE_EQ(pos[1], 1.75);
  EXPECT_DOUBLE_EQ(pos[2], 0.05);
  // Open boundaries: no wrapping.
  std::vector<double> open_pos = {0.9, 0.0, 0.0};
  physics::drift(open_pos, vel, 0.25, {0.0, 0.0, 0.0});
  EXPECT_DOUBLE_EQ(open_pos[0], 1.15);
}

TEST(Kinematics, WrapIsHalfOpen) {
  EXPECT_EQ(physics::wrap(1.0, 1.0), 0.0);
  EXPECT_DOUBLE_EQ(physics::wrap(-0.25, 1.0), 0.75);
  EXPECT_DOUBLE_EQ(physics::wrap(3.5, 1.0), 0.5);
  EXPECT_GE(physics::wrap(-1e-20, 1.0), 0.0);
  EXPECT_LT(physics::wrap(-1e-20, 1.0), 1.0);
}

}  // namespace
}  // namespace stardag

namespace stardag {
namespace {

// Columns on request (FieldInfo::on_request) cost nothing until a run asks for them, and a
// store made like another (where particles are received) has exactly its columns.
TEST(ParticleStore, ColumnsOnRequestAreAbsentUntilRequestedAndKeptByEmptyLike) {
  ParticleStore gas(Species::gas);
  gas.resize(5);
  EXPECT_FALSE(gas.has(Field::spawn_count));
  EXPECT_FALSE(gas.has(Field::initial_mass));
  EXPECT_FALSE(gas.empty_like().has(Field::spawn_count));
  gas.request(Field::spawn_count);
  ASSERT_TRUE(gas.has(Field::spawn_count));
  EXPECT_EQ(gas.integer(Field::spawn_count).size(), 5u);
  for (const std::int64_t n : gas.integer(Field::spawn_count)) EXPECT_EQ(n, 0);
  ParticleStore like = gas.empty_like();
  EXPECT_TRUE(like.has(Field::spawn_count));
  EXPECT_FALSE(like.has(Field::initial_mass));
  like.resize(3);
  EXPECT_EQ(like.integer(Field::spawn_count).size(), 3u);
  // Stars carry their initial mass always.
  EXPECT_TRUE(ParticleStore(Species::stars).has(Field::initial_mass));
}

}  // namespace
}  // namespace stardag

namespace stardag {
namespace {

// A module's field: found by its name, on request for every species that carries it; a name
// taken twice or a registration once stores exist is an internal error.
TEST(ParticleStore, ModuleFieldsAreOnRequestAndRegisteredOnlyBeforeStoresExist) {
  const Field spawned = field_named("ExampleSpawnedMass");  // the example module's
  EXPECT_GE(static_cast<int>(spawned), kNumFields);
  ParticleStore gas(Species::gas);
  gas.resize(4);
  EXPECT_FALSE(gas.has(spawned));
  gas.request(spawned);
  EXPECT_EQ(gas.real(spawned).size(), 4u);
  EXPECT_FALSE(ParticleStore(Species::dark_matter).has(spawned));
  FieldInfo late = field_info(spawned);
  late.name = "LateField";
  try {
    register_field(late);
    FAIL() << "a field registered after stores exist was accepted";
  } catch (const std::logic_error& e) {
    EXPECT_NE(std::string(e.what()).find("internal: field LateField registered after"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(field_named("NoSuchField"), std::logic_error);
}

}  // namespace
}  // namespace stardag
