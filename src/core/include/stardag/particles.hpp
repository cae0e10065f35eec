#pragma once
// Structure-of-arrays particle stores, one per species, and the single field registry that
// drives reading, writing and sorting. The engine's own fields are one line each in kFieldTable
// (particles.cpp) plus an enumerator below; a physics module registers its own after them
// (register_field, through its ModuleEntry: docs/modules.md).
#include <array>
#include <cassert>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace stardag {

// Gadget particle types we keep. Types 2 and 3 of Gadget ICs are collisionless and are read
// into the dark-matter store; type 5 is not supported.
enum class Species : int { gas = 0, dark_matter = 1, stars = 2 };
inline constexpr int kNumSpecies = 3;
inline constexpr std::array<Species, kNumSpecies> kAllSpecies = {Species::gas, Species::dark_matter,
                                                                 Species::stars};
// Gadget type number (the N of PartTypeN) of each species.
constexpr int gadget_type(Species s) {
  constexpr int types[kNumSpecies] = {0, 1, 4};
  return types[static_cast<int>(s)];
}
std::string_view species_name(Species s);

enum class Field : int {
  coordinates,
  velocities,
  particle_ids,
  masses,
  internal_energy,
  density,
  smoothing_length,
  acceleration,
  potential,
  time_step,
  electron_abundance,
  neutral_hydrogen_abundance,
  star_formation_rate,
  metallicity,
  stellar_formation_time,
  time_bin,    // internal: power-of-two time bin of the particle's step
  step_begin,  // internal: integer time at which the particle's current step began
  // internal SPH state of the gas, kept with the particles so that sorting carries it
  entropy,               // A = P / rho^gamma, at the middle of the step (kicked like v)
  entropy_rate,          // dA/dt from the last force computation
  hydro_acceleration,    // SPH part of dv/dt (gravity's is in acceleration)
  grad_h_factor,         // f of Springel & Hernquist (2002)
  velocity_divergence,   // div v from the last density computation
  velocity_curl,         // |curl v| from the last density computation
  max_signal_velocity,   // largest pair signal velocity of the last force computation
  predicted_divergence,  // div v of the last force loop, by which the drift predicts rho and h
  woken_at,              // tick whose limiter last shortened the gas particle's step (-1: none)
  order_key,             // internal: the Peano-Hilbert key the particles are sorted by (see
                         // Simulation::rebuild: made afresh only where a one-rank run would)
  initial_mass,          // a star's mass at birth; a gas particle's mass in the ICs (births)
  spawn_count,           // internal: how many particles a gas particle has spawned (births)
  count_                 // number of fields, keep last
};
inline constexpr int kNumFields = static_cast<int>(Field::count_);  // the engine's own
// Room for the fields physics modules register (register_field) after the engine's own.
inline constexpr int kMaxFields = 64;

enum class ValueType { real, id, integer };

// Which species carry a field.
enum SpeciesMask : unsigned {
  kGas = 1u << 0,
  kDarkMatter = 1u << 1,
  kStars = 1u << 2,
  kAllSpeciesMask = kGas | kDarkMatter | kStars
};
constexpr unsigned species_bit(Species s) { return 1u << static_cast<int>(s); }

// When a field appears in snapshots.
enum class OutputRule {
  always,         // every snapshot
  physics,        // with cooling / star formation on (Flag_Cooling, Flag_Sfr)
  accelerations,  // with output.accelerations
  never,          // internal only
};

// Dimensions in internal length, mass and velocity units (SWIFT-style unit exponents), so the
// snapshot can state each dataset's cgs conversion factor.
struct UnitDims {
  int length = 0;
  int mass = 0;
  int velocity = 0;
};

struct FieldInfo {
  Field field;
  std::string_view name;  // Gadget HDF5 dataset name
  ValueType type;
  int components;
  unsigned species;
  OutputRule output;
  bool required_in_ics;  // an IC without it is rejected (for the species that carry it)
  UnitDims dims;
  std::string_view description;
  // Species whose column exists only once a run asks for it (ParticleStore::request): not
  // allocated by readers and generators, so a run that does not need it never pays for it.
  unsigned on_request = 0;
};

const FieldInfo& field_info(Field f);
// The engine's fields, then those the modules registered, in registration order.
std::span<const FieldInfo> all_fields();
// A physics module's field (install_modules registers them before any store exists): its
// column exists only where the module requests it (on request for every species that carries
// it), so runs without the module neither allocate nor write it. Throws std::logic_error for a
// name already taken, no room left, or a registration after the first store was made.
Field register_field(FieldInfo info);
// The field whose dataset name is `name`; std::logic_error when there is none.
Field field_named(std::string_view name);

// One species' particles. Every field the species carries is a contiguous column of
// size() * components values (components interleaved per particle).
class ParticleStore {
 public:
  explicit ParticleStore(Species species);

  Species species() const { return species_; }
  std::size_t size() const { return size_; }
  // Whether the species carries the field (and it was not dropped).
  bool has(Field f) const;
  void resize(std::size_t n);
  // Frees a column the run has no use for: has(f) is false from then on, so that no copy,
  // sort or exchange keeps it.
  void drop(Field f);
  // Makes a column the species carries on request (FieldInfo::on_request), or one dropped,
  // exist again, zero-filled.
  void request(Field f);
  // An empty store of the same species with the same columns (those dropped or not yet
  // requested stay absent): where particles of this one are gathered or received.
  ParticleStore empty_like() const;

  // Inline: the per-particle loops of the step (drift, kicks, statistics) call these for
  // every particle. Asserts that the species has the field and that it is of the type.
  std::span<double> real(Field f) {
    assert(has(f) && field_info(f).type == ValueType::real);
    return real_[index(f)];
  }
  std::span<const double> real(Field f) const {
    assert(has(f) && field_info(f).type == ValueType::real);
    return real_[index(f)];
  }
  std::span<std::uint64_t> ids() { return ids_; }
  std::span<const std::uint64_t> ids() const { return ids_; }
  std::span<std::int64_t> integer(Field f) {
    assert(has(f) && field_info(f).type == ValueType::integer);
    return integer_[index(f)];
  }
  std::span<const std::int64_t> integer(Field f) const {
    assert(has(f) && field_info(f).type == ValueType::integer);
    return integer_[index(f)];
  }

  // Convenience for 3-vectors: element k of particle i.
  double& vec(Field f, std::size_t i, int k) { return real_[index(f)][3 * i + k]; }
  double vec(Field f, std::size_t i, int k) const { return real_[index(f)][3 * i + k]; }

  // Reorder all columns so that new position j holds old particle order[j].
  void permute(std::span<const std::size_t> order);
  // Keep only the particles order[0], order[1], ... in that order.
  void select(std::span<const std::size_t> order);
  // A copy of the particles `order`, in that order, with only the fields a snapshot can hold
  // (output rule other than never); the internal columns of the copy stay empty.
  ParticleStore output_copy(std::span<const std::size_t> order) const;
  // The same with only those of `fields` (IDs always).
  ParticleStore output_copy(std::span<const std::size_t> order,
                            std::span<const Field> fields) const;
  // Append the particles of another store of the same species.
  void append(const ParticleStore& other);
  // Append one particle of another store (of any species): its ID and the fields both carry;
  // the others are zero. Returns its index here.
  std::size_t append_copy(const ParticleStore& other, std::size_t i);

 private:
  static std::size_t index(Field f) { return static_cast<std::size_t>(f); }
  Species species_;
  std::size_t size_ = 0;
  std::uint64_t dropped_ = 0;  // bit per Field
  static_assert(kMaxFields <= 64 && kNumFields <= kMaxFields);
  std::array<std::vector<double>, kMaxFields> real_;
  std::array<std::vector<std::int64_t>, kMaxFields> integer_;
  std::vector<std::uint64_t> ids_;
};

struct Particles {
  std::array<ParticleStore, kNumSpecies> stores{ParticleStore(Species::gas),
                                                ParticleStore(Species::dark_matter),
                                                ParticleStore(Species::stars)};
  ParticleStore& operator[](Species s) { return stores[static_cast<int>(s)]; }
  const ParticleStore& operator[](Species s) const { return stores[static_cast<int>(s)]; }
  std::size_t total() const;
};

}  // namespace stardag
