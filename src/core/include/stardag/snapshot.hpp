#pragma once
// What a snapshot or an IC file holds besides the particles: Gadget's header values.
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "stardag/particles.hpp"

namespace stardag {

struct Header {
  // Box side per dimension; all zero when the file gives none (an open, non-periodic problem).
  std::array<double, 3> box_size{0.0, 0.0, 0.0};
  double time = 0.0;
  double redshift = 0.0;
  double omega0 = 0.0;
  double omega_lambda = 0.0;
  double hubble_param = 1.0;
  int flag_sfr = 0;
  int flag_cooling = 0;
  int flag_stellar_age = 0;
  int flag_metals = 0;
  int flag_feedback = 0;

  // Whether the run that wrote the file was periodic, when the file says so (a stardag
  // snapshot's /Parameters/ics.periodic); Gadget's header has no such field.
  std::optional<bool> periodic;
  // A stardag snapshot's /Parameters/ics.symmetry_breaking: its gas was displaced already,
  // and a run started from it is not displaced again (0 for other files).
  double symmetry_breaking = 0.0;

  bool has_box() const { return box_size[0] > 0.0; }
};

struct Snapshot {
  Header header;
  Particles particles;
};

// A snapshot as a writer reads it, a column at a time, so that a run can write its particles
// without a whole copy of them. Columns hold count(s) particles in file order, components
// interleaved; one built in `scratch` stays valid until the next call.
class SnapshotColumns {
 public:
  virtual ~SnapshotColumns() = default;
  virtual const Header& header() const = 0;
  virtual std::size_t count(Species s) const = 0;
  virtual bool has(Species s, Field f) const = 0;
  virtual std::span<const double> real(Species s, Field f, std::vector<double>& scratch) const = 0;
  virtual std::span<const std::uint64_t> ids(Species s,
                                             std::vector<std::uint64_t>& scratch) const = 0;
};

// The columns of a snapshot held in memory, as they are.
class StoredColumns final : public SnapshotColumns {
 public:
  explicit StoredColumns(const Snapshot& snapshot) : snapshot_(snapshot) {}
  const Header& header() const override { return snapshot_.header; }
  std::size_t count(Species s) const override { return snapshot_.particles[s].size(); }
  bool has(Species s, Field f) const override { return snapshot_.particles[s].has(f); }
  std::span<const double> real(Species s, Field f, std::vector<double>&) const override {
    return snapshot_.particles[s].real(f);
  }
  std::span<const std::uint64_t> ids(Species s, std::vector<std::uint64_t>&) const override {
    return snapshot_.particles[s].ids();
  }

 private:
  const Snapshot& snapshot_;
};

}  // namespace stardag
