#include "stardag/particles.hpp"

#include <algorithm>
#include <atomic>
#include <cassert>
#include <stdexcept>
#include <string>

namespace stardag {
namespace {

constexpr UnitDims kNone{};
constexpr UnitDims kLength{1, 0, 0};
constexpr UnitDims kVelocity{0, 0, 1};
constexpr UnitDims kMass{0, 1, 0};
constexpr UnitDims kSpecificEnergy{0, 0, 2};
constexpr UnitDims kDensity{-3, 1, 0};
constexpr UnitDims kAcceleration{-1, 0, 2};
constexpr UnitDims kTime{1, 0, -1};
constexpr UnitDims kMassRate{-1, 1, 1};

// The registry: one line per field. Order must match enum Field.
constexpr FieldInfo kFieldTable[] = {
    {Field::coordinates, "Coordinates", ValueType::real, 3, kAllSpeciesMask, OutputRule::always,
     true, kLength, "position"},
    {Field::velocities, "Velocities", ValueType::real, 3, kAllSpeciesMask, OutputRule::always, true,
     kVelocity, "peculiar velocity"},
    {Field::particle_ids, "ParticleIDs", ValueType::id, 1, kAllSpeciesMask, OutputRule::always,
     true, kNone, "unique 64-bit particle identifier"},
    {Field::masses, "Masses", ValueType::real, 1, kAllSpeciesMask, OutputRule::always, false, kMass,
     "particle mass (from MassTable when the dataset is absent)"},
    {Field::internal_energy, "InternalEnergy", ValueType::real, 1, kGas, OutputRule::always, true,
     kSpecificEnergy, "specific internal energy"},
    {Field::density, "Density", ValueType::real, 1, kGas, OutputRule::always, false, kDensity,
     "SPH density"},
    {Field::smoothing_length, "SmoothingLength", ValueType::real, 1, kGas, OutputRule::always,
     false, kLength, "SPH smoothing length (kernel support radius)"},
    {Field::acceleration, "Acceleration", ValueType::real, 3, kAllSpeciesMask,
     OutputRule::accelerations, false, kAcceleration, "total acceleration"},
    {Field::potential, "Potential", ValueType::real, 1, kAllSpeciesMask, OutputRule::accelerations,
     false, kSpecificEnergy, "gravitational potential"},
    {Field::time_step, "TimeStep", ValueType::real, 1, kAllSpeciesMask, OutputRule::accelerations,
     false, kTime, "current individual time step"},
    {Field::electron_abundance, "ElectronAbundance", ValueType::real, 1, kGas, OutputRule::physics,
     false, kNone, "n_e / n_H"},
    {Field::neutral_hydrogen_abundance, "NeutralHydrogenAbundance", ValueType::real, 1, kGas,
     OutputRule::physics, false, kNone, "n_HI / n_H"},
    {Field::star_formation_rate, "StarFormationRate", ValueType::real, 1, kGas, OutputRule::physics,
     false, kMassRate, "instantaneous star formation rate"},
    {Field::metallicity, "Metallicity", ValueType::real, 1, kGas | kStars, OutputRule::physics,
     false, kNone, "metal mass fraction"},
    {Field::stellar_formation_time, "StellarFormationTime", ValueType::real, 1, kStars,
     OutputRule::physics, false, kNone, "time (or scale factor) of formation"},
    {Field::time_bin, "TimeBin", ValueType::integer, 1, kAllSpeciesMask, OutputRule::never, false,
     kNone, "time bin: the step is 2^bin ticks of the integer timeline"},
    {Field::step_begin, "StepBegin", ValueType::integer, 1, kAllSpeciesMask, OutputRule::never,
     false, kNone, "integer time at which the current step began"},
    {Field::entropy, "Entropy", ValueType::real, 1, kGas, OutputRule::never, false, kNone,
     "entropic function A = P / rho^gamma at the middle of the step"},
    {Field::entropy_rate, "RateOfChangeOfEntropy", ValueType::real, 1, kGas, OutputRule::never,
     false, kNone, "dA/dt"},
    {Field::hydro_acceleration, "HydroAcceleration", ValueType::real, 3, kGas, OutputRule::never,
     false, kAcceleration, "SPH acceleration"},
    {Field::grad_h_factor, "GradHFactor", ValueType::real, 1, kGas, OutputRule::never, false, kNone,
     "grad-h correction factor f"},
    {Field::velocity_divergence, "VelocityDivergence", ValueType::real, 1, kGas, OutputRule::never,
     false, kNone, "div v"},
    {Field::velocity_curl, "VelocityCurl", ValueType::real, 1, kGas, OutputRule::never, false,
     kNone, "|curl v|"},
    {Field::max_signal_velocity, "MaxSignalVelocity", ValueType::real, 1, kGas, OutputRule::never,
     false, kVelocity, "largest pair signal velocity"},
    {Field::predicted_divergence, "PredictionDivergence", ValueType::real, 1, kGas,
     OutputRule::never, false, kNone, "div v by which sleeping gas is predicted"},
    {Field::woken_at, "WokenAt", ValueType::integer, 1, kGas, OutputRule::never, false, kNone,
     "tick whose time-bin limiter last shortened the step (-1: never)"},
    {Field::order_key, "OrderKey", ValueType::integer, 1, kAllSpeciesMask, OutputRule::never, false,
     kNone, "Peano-Hilbert key the stores are sorted by, from the position at the last re-keying"},
    {Field::initial_mass, "InitialMass", ValueType::real, 1, kGas | kStars, OutputRule::physics,
     false, kMass, "mass at birth (stars); mass in the initial conditions (gas, with births)",
     kGas},
    {Field::spawn_count, "SpawnCount", ValueType::integer, 1, kGas, OutputRule::never, false, kNone,
     "how many particles the gas particle has spawned (its children's IDs: birth_ids.hpp)", kGas},
};
static_assert(std::size(kFieldTable) == kNumFields, "one registry line per Field");

constexpr bool table_in_order() {
  for (int i = 0; i < kNumFields; ++i)
    if (static_cast<int>(kFieldTable[i].field) != i) return false;
  return true;
}
static_assert(table_in_order(), "kFieldTable must follow the order of enum Field");

}  // namespace

std::string_view species_name(Species s) {
  constexpr std::string_view names[kNumSpecies] = {"gas", "dark_matter", "stars"};
  return names[static_cast<int>(s)];
}

namespace {

// The engine's table and the modules' fields after it; closed once the first store exists (a
// store made before a field would not know to leave its column out).
std::vector<FieldInfo>& field_registry() {
  static std::vector<FieldInfo> fields(std::begin(kFieldTable), std::end(kFieldTable));
  return fields;
}
std::atomic<bool> registry_closed{false};

}  // namespace

const FieldInfo& field_info(Field f) { return field_registry()[static_cast<std::size_t>(f)]; }
std::span<const FieldInfo> all_fields() { return field_registry(); }

Field register_field(FieldInfo info) {
  std::vector<FieldInfo>& fields = field_registry();
  const std::string name(info.name);
  if (registry_closed.load())
    throw std::logic_error("internal: field " + name + " registered after particle stores exist");
  for (const FieldInfo& f : fields)
    if (f.name == info.name)
      throw std::logic_error("internal: field " + name + " registered twice");
  if (fields.size() >= static_cast<std::size_t>(kMaxFields))
    throw std::logic_error("internal: no room for field " + name);
  info.field = static_cast<Field>(fields.size());
  info.on_request = info.species;
  fields.push_back(info);
  return info.field;
}

Field field_named(std::string_view name) {
  for (const FieldInfo& f : field_registry())
    if (f.name == name) return f.field;
  throw std::logic_error("internal: no field named " + std::string(name));
}

ParticleStore::ParticleStore(Species species) : species_(species) {
  registry_closed.store(true);
  for (const FieldInfo& info : all_fields())
    if (info.on_request & species_bit(species)) dropped_ |= std::uint64_t{1} << index(info.field);
}

ParticleStore ParticleStore::empty_like() const {
  ParticleStore out(species_);
  out.dropped_ = dropped_;
  return out;
}

void ParticleStore::request(Field f) {
  const FieldInfo& info = field_info(f);
  if ((info.species & species_bit(species_)) == 0 || has(f)) return;
  dropped_ &= ~(std::uint64_t{1} << index(f));
  const std::size_t n = size_ * static_cast<std::size_t>(info.components);
  if (info.type == ValueType::integer)
    integer_[index(f)].assign(n, 0);
  else
    real_[index(f)].assign(n, 0.0);
}

bool ParticleStore::has(Field f) const {
  return (field_info(f).species & species_bit(species_)) != 0 && !((dropped_ >> index(f)) & 1u);
}

void ParticleStore::drop(Field f) {
  dropped_ |= std::uint64_t{1} << index(f);
  std::vector<double>().swap(real_[index(f)]);
  std::vector<std::int64_t>().swap(integer_[index(f)]);
}

void ParticleStore::resize(std::size_t n) {
  size_ = n;
  for (const FieldInfo& info : all_fields()) {
    if (!has(info.field)) continue;
    if (info.type == ValueType::id)
      ids_.resize(n);
    else if (info.type == ValueType::integer)
      integer_[index(info.field)].resize(n, 0);
    else
      real_[index(info.field)].resize(n * info.components, 0.0);
  }
}

void ParticleStore::permute(std::span<const std::size_t> order) {
  assert(order.size() == size_);
  select(order);
}

void ParticleStore::select(std::span<const std::size_t> order) {
  assert(order.size() <= size_);
  const std::size_t n = order.size();
  std::vector<std::uint64_t> new_ids(n);
  for (std::size_t j = 0; j < n; ++j) new_ids[j] = ids_[order[j]];
  ids_.swap(new_ids);
  for (const FieldInfo& info : all_fields()) {
    if (!has(info.field) || info.type != ValueType::integer) continue;
    auto& column = integer_[index(info.field)];
    // A fresh column each time, as below: a scratch buffer swapped from column to column
    // handed each integer column after the first the previous one's old length.
    std::vector<std::int64_t> fresh(n);
    for (std::size_t j = 0; j < n; ++j) fresh[j] = column[order[j]];
    column.swap(fresh);
  }
  for (const FieldInfo& info : all_fields()) {
    if (!has(info.field) || info.type != ValueType::real) continue;
    auto& column = real_[index(info.field)];
    const int c = info.components;
    // A fresh column of the exact size each time: a scratch buffer shared by fields of 1 and
    // 3 components would leave scalar columns with the capacity of vector ones (64^3: the
    // store grew from 57 to 94 MB over the rebuilds).
    std::vector<double> fresh(static_cast<std::size_t>(c) * n);
    for (std::size_t j = 0; j < n; ++j)
      for (int k = 0; k < c; ++k) fresh[c * j + k] = column[c * order[j] + k];
    column.swap(fresh);
  }
  size_ = n;
}

ParticleStore ParticleStore::output_copy(std::span<const std::size_t> order) const {
  std::vector<Field> fields;
  for (const FieldInfo& info : all_fields())
    if (info.output != OutputRule::never) fields.push_back(info.field);
  return output_copy(order, fields);
}

ParticleStore ParticleStore::output_copy(std::span<const std::size_t> order,
                                         std::span<const Field> fields) const {
  ParticleStore out(species_);
  const std::size_t n = order.size();
  out.size_ = n;
  out.ids_.resize(n);
  for (std::size_t j = 0; j < n; ++j) out.ids_[j] = ids_[order[j]];
  for (const Field f : fields) {
    const FieldInfo& info = field_info(f);
    if (!has(info.field) || info.output == OutputRule::never || info.type == ValueType::id)
      continue;
    const int c = info.components;
    const auto gather = [&](auto& column, const auto& from) {
      column.resize(static_cast<std::size_t>(c) * n);
      for (std::size_t j = 0; j < n; ++j)
        for (int k = 0; k < c; ++k) column[c * j + k] = from[c * order[j] + k];
    };
    if (info.type == ValueType::integer)
      gather(out.integer_[index(info.field)], integer_[index(info.field)]);
    else
      gather(out.real_[index(info.field)], real_[index(info.field)]);
  }
  return out;
}

void ParticleStore::append(const ParticleStore& other) {
  assert(other.species_ == species_);
  ids_.insert(ids_.end(), other.ids_.begin(), other.ids_.end());
  for (const FieldInfo& info : all_fields()) {
    if (!has(info.field) || info.type != ValueType::integer) continue;
    auto& column = integer_[index(info.field)];
    const auto& more = other.integer_[index(info.field)];
    if (!other.has(info.field))  // dropped there: zeros, so the columns keep their sizes
      column.resize(column.size() + other.size_, 0);
    else
      column.insert(column.end(), more.begin(), more.end());
  }
  for (const FieldInfo& info : all_fields()) {
    if (!has(info.field) || info.type != ValueType::real) continue;
    auto& column = real_[index(info.field)];
    const auto& more = other.real_[index(info.field)];
    if (!other.has(info.field))
      column.resize(column.size() + other.size_ * static_cast<std::size_t>(info.components), 0.0);
    else
      column.insert(column.end(), more.begin(), more.end());
  }
  size_ += other.size_;
}

std::size_t ParticleStore::append_copy(const ParticleStore& other, std::size_t i) {
  const std::size_t j = size_;
  resize(size_ + 1);
  ids_[j] = other.ids_[i];
  for (const FieldInfo& info : all_fields()) {
    if (!has(info.field) || !other.has(info.field) || info.type == ValueType::id) continue;
    const auto c = static_cast<std::size_t>(info.components);
    if (info.type == ValueType::integer)
      integer_[index(info.field)][j] = other.integer_[index(info.field)][i];
    else
      for (std::size_t k = 0; k < c; ++k)
        real_[index(info.field)][c * j + k] = other.real_[index(info.field)][c * i + k];
  }
  return j;
}

std::size_t Particles::total() const {
  std::size_t n = 0;
  for (const auto& s : stores) n += s.size();
  return n;
}

}  // namespace stardag
