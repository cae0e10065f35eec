// HDF5 snapshot writer and IC reader: round trips, the header layout other tools rely on,
// and the errors promised for bad files. Runs on any number of MPI ranks (the writer is
// collective); files written by hand are written by rank 0 only.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <mpi.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "stardag/error.hpp"
#include "stardag/io/atomic_file.hpp"
#include "stardag/io/ic_reader.hpp"
#include "stardag/io/snapshot_writer.hpp"

namespace stardag::io {
namespace {

namespace fs = std::filesystem;

int mpi_rank() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}
int mpi_size() {
  int s = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &s);
  return s;
}
void barrier() { MPI_Barrier(MPI_COMM_WORLD); }

// One scratch directory shared by all ranks, made by rank 0.
fs::path& scratch_root() {
  static fs::path root;
  return root;
}

class ScratchEnvironment : public ::testing::Environment {
 public:
  void SetUp() override {
    std::string name;
    if (mpi_rank() == 0) {
      name = (fs::temp_directory_path() / ("stardag_test_hdf5_io_" + std::to_string(getpid())))
                 .string();
      fs::remove_all(name);
      fs::create_directories(name);
    }
    int length = static_cast<int>(name.size());
    MPI_Bcast(&length, 1, MPI_INT, 0, MPI_COMM_WORLD);
    name.resize(length);
    MPI_Bcast(name.data(), length, MPI_CHAR, 0, MPI_COMM_WORLD);
    scratch_root() = name;
  }
  void TearDown() override {
    barrier();
    if (mpi_rank() == 0) fs::remove_all(scratch_root());
  }
};

// A fresh directory per test.
fs::path test_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir = scratch_root() / info->name();
  if (mpi_rank() == 0) fs::create_directories(dir);
  barrier();
  return dir;
}

// Expects f() to throw stardag::Error whose message contains every one of `parts`.
template <typename F>
void expect_error(F&& f, const std::vector<std::string>& parts) {
  try {
    f();
    ADD_FAILURE() << "expected stardag::Error";
  } catch (const Error& e) {
    const std::string what = e.what();
    for (const auto& p : parts) EXPECT_NE(what.find(p), std::string::npos) << what;
  }
}

// Every carried field filled with distinct random values, IDs above 2^32.
Snapshot make_snapshot(std::size_t n_gas, std::size_t n_dm, std::size_t n_stars,
                       unsigned seed = 1) {
  Snapshot snap;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  const std::size_t counts[kNumSpecies] = {n_gas, n_dm, n_stars};
  std::uint64_t next_id = (std::uint64_t{1} << 40) + 7;
  for (Species s : kAllSpecies) {
    ParticleStore& store = snap.particles[s];
    store.resize(counts[static_cast<int>(s)]);
    for (const FieldInfo& info : all_fields()) {
      if (!store.has(info.field) || info.type == ValueType::integer) continue;
      if (info.type == ValueType::id) {
        for (auto& id : store.ids()) id = next_id++ * 3;
      } else {
        for (auto& v : store.real(info.field)) v = uniform(rng);
      }
    }
  }
  snap.header.box_size = {1.5, 2.5, 3.5};
  snap.header.time = 0.25;
  snap.header.redshift = 3.0;
  snap.header.omega0 = 0.3;
  snap.header.omega_lambda = 0.7;
  snap.header.hubble_param = 0.7;
  snap.header.flag_sfr = 1;
  snap.header.flag_cooling = 1;
  snap.header.flag_stellar_age = 1;
  snap.header.flag_metals = 1;
  snap.header.flag_feedback = 1;
  return snap;
}

// This rank's share of `full`: a contiguous block of every species.
Snapshot local_share(const Snapshot& full) {
  Snapshot part;
  part.header = full.header;
  const std::size_t r = mpi_rank(), size = mpi_size();
  for (Species s : kAllSpecies) {
    const ParticleStore& src = full.particles[s];
    ParticleStore& dst = part.particles[s];
    const std::size_t begin = src.size() * r / size, end = src.size() * (r + 1) / size;
    dst.resize(end - begin);
    for (const FieldInfo& info : all_fields()) {
      if (!src.has(info.field) || info.type == ValueType::integer) continue;
      if (info.type == ValueType::id) {
        std::copy(src.ids().begin() + begin, src.ids().begin() + end, dst.ids().begin());
      } else {
        const auto c = static_cast<std::size_t>(info.components);
        auto col = src.real(info.field);
        std::copy(col.begin() + c * begin, col.begin() + c * end, dst.real(info.field).begin());
      }
    }
  }
  return part;
}

// Bitwise comparison of the fields selected by `fields`.
void expect_same_fields(const Snapshot& expected, const Snapshot& actual,
                        const std::vector<Field>& fields) {
  for (Species s : kAllSpecies) {
    const ParticleStore& a = expected.particles[s];
    const ParticleStore& b = actual.particles[s];
    ASSERT_EQ(a.size(), b.size()) << species_name(s);
    for (Field f : fields) {
      if (!a.has(f) || field_info(f).type == ValueType::integer) continue;
      const FieldInfo& info = field_info(f);
      if (info.type == ValueType::id) {
        EXPECT_TRUE(std::equal(a.ids().begin(), a.ids().end(), b.ids().begin()))
            << species_name(s) << " " << info.name;
      } else {
        ASSERT_EQ(a.real(f).size(), b.real(f).size());
        EXPECT_EQ(0, std::memcmp(a.real(f).data(), b.real(f).data(), a.real(f).size_bytes()))
            << species_name(s) << " " << info.name;
      }
    }
  }
}

std::vector<Field> every_field() {
  std::vector<Field> fields;
  for (const FieldInfo& info : all_fields())
    if (info.output != OutputRule::never) fields.push_back(info.field);  // never written
  return fields;
}

// --- small HDF5 helpers for inspecting files and writing them by hand (rank 0 only) ---

struct H5 {
  hid_t id;
  herr_t (*closer)(hid_t);
  H5(hid_t i, herr_t (*c)(hid_t)) : id(i), closer(c) {}
  H5(const H5&) = delete;
  H5& operator=(const H5&) = delete;
  ~H5() {
    if (id >= 0) closer(id);
  }
  operator hid_t() const { return id; }
};

H5 open_rw(const fs::path& p) { return {H5Fopen(p.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose}; }
H5 open_ro(const fs::path& p) {
  return {H5Fopen(p.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose};
}

// Number of elements of an attribute and whether its dataspace is scalar.
std::pair<hssize_t, bool> attribute_shape(hid_t loc, const char* obj, const char* name) {
  H5 attr(H5Aopen_by_name(loc, obj, name, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  H5 space(H5Aget_space(attr), H5Sclose);
  return {H5Sget_simple_extent_npoints(space), H5Sget_simple_extent_type(space) == H5S_SCALAR};
}

template <typename T>
std::vector<T> attribute_values(hid_t loc, const char* obj, const char* name, hid_t mem_type) {
  const auto [n, scalar] = attribute_shape(loc, obj, name);
  std::vector<T> v(static_cast<std::size_t>(n));
  H5 attr(H5Aopen_by_name(loc, obj, name, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  EXPECT_GE(H5Aread(attr, mem_type, v.data()), 0) << obj << "/" << name;
  return v;
}

std::string string_attribute(hid_t loc, const char* obj, const char* name) {
  H5 attr(H5Aopen_by_name(loc, obj, name, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  H5 type(H5Aget_type(attr), H5Tclose);
  std::string s(H5Tget_size(type), '\0');
  EXPECT_GE(H5Aread(attr, type, s.data()), 0);
  return s.substr(0, s.find('\0'));
}

void put_attribute(hid_t loc, const char* name, hid_t type, const void* data, hsize_t n,
                   bool scalar = false) {
  if (H5Aexists(loc, name) > 0) H5Adelete(loc, name);
  H5 space(scalar ? H5Screate(H5S_SCALAR) : H5Screate_simple(1, &n, nullptr), H5Sclose);
  H5 attr(H5Acreate2(loc, name, type, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  ASSERT_GE(H5Awrite(attr, type, data), 0) << name;
}

// A Gadget-2 style header: int32 counts, as Gadget writes them.
void put_header(hid_t file, const std::array<int, 6>& this_file, const std::array<int, 6>& total,
                const std::array<double, 6>& mass_table, int num_files) {
  H5 header(H5Gcreate2(file, "Header", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
  put_attribute(header, "NumPart_ThisFile", H5T_NATIVE_INT, this_file.data(), 6);
  put_attribute(header, "NumPart_Total", H5T_NATIVE_INT, total.data(), 6);
  const std::array<int, 6> zero{};
  put_attribute(header, "NumPart_Total_HighWord", H5T_NATIVE_INT, zero.data(), 6);
  put_attribute(header, "MassTable", H5T_NATIVE_DOUBLE, mass_table.data(), 6);
  put_attribute(header, "NumFilesPerSnapshot", H5T_NATIVE_INT, &num_files, 1, true);
  const double box = 10.0, time = 0.5;
  put_attribute(header, "BoxSize", H5T_NATIVE_DOUBLE, &box, 1, true);
  put_attribute(header, "Time", H5T_NATIVE_DOUBLE, &time, 1, true);
}

// A dataset of rows x cols values stored as `file_type`, filled from `values` (as double,
// or as int64 for integer types).
template <typename T>
void put_dataset(hid_t file, const std::string& path, hsize_t rows, hsize_t cols, hid_t file_type,
                 hid_t mem_type, const std::vector<T>& values) {
  const std::string group = path.substr(0, path.find('/'));
  if (H5Lexists(file, group.c_str(), H5P_DEFAULT) <= 0)
    H5Gclose(H5Gcreate2(file, group.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
  const hsize_t dims[2] = {rows, cols};
  H5 space(H5Screate_simple(cols == 1 ? 1 : 2, dims, nullptr), H5Sclose);
  H5 dset(H5Dcreate2(file, path.c_str(), file_type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
          H5Dclose);
  ASSERT_GE(H5Dwrite(dset, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), 0) << path;
}

// A dark-matter-only Gadget-2 style file (single precision, int32 IDs, masses in the
// MassTable) with `n1` type-1 and `n2` type-2 particles, values starting at `first`.
void put_gadget_dm_file(const fs::path& p, int n1, int n2, int first,
                        const std::array<int, 6>& total, int num_files) {
  H5 file(H5Fcreate(p.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
  ASSERT_GE(file.id, 0);
  put_header(file, {0, n1, n2, 0, 0, 0}, total, {0, 0.5, 2.0, 0, 0, 0}, num_files);
  auto put_type = [&](const std::string& group, int n, int start) {
    std::vector<double> pos(3 * n), vel(3 * n);
    std::vector<std::int64_t> ids(n);
    for (int i = 0; i < n; ++i) {
      for (int k = 0; k < 3; ++k) {
        pos[3 * i + k] = start + i + 0.25 * k;
        vel[3 * i + k] = -(start + i) - 0.5 * k;
      }
      ids[i] = start + i;
    }
    put_dataset(file, group + "/Coordinates", n, 3, H5T_IEEE_F32LE, H5T_NATIVE_DOUBLE, pos);
    put_dataset(file, group + "/Velocities", n, 3, H5T_IEEE_F32BE, H5T_NATIVE_DOUBLE, vel);
    put_dataset(file, group + "/ParticleIDs", n, 1, H5T_STD_I32LE, H5T_NATIVE_INT64, ids);
  };
  if (n1 > 0) put_type("PartType1", n1, first);
  if (n2 > 0) put_type("PartType2", n2, first + 1000);
}

// --- atomic files ---

TEST(AtomicFile, PartialPathIsHiddenSibling) {
  EXPECT_EQ(partial_path("dir/name.ext"), fs::path("dir/.name.ext.partial"));
  EXPECT_EQ(partial_path("name.ext"), fs::path(".name.ext.partial"));
}

TEST(AtomicFile, WriteTextFileCreatesDirectoriesAndLeavesNoPartial) {
  const fs::path dir = test_dir();
  if (mpi_rank() == 0) {
    const fs::path target = dir / "a" / "b" / "stats.csv";
    write_text_file(target, "step,time\n0,0\n");
    std::ifstream in(target);
    const std::string text((std::istreambuf_iterator<char>(in)), {});
    EXPECT_EQ(text, "step,time\n0,0\n");
    EXPECT_FALSE(fs::exists(partial_path(target)));
    expect_error([&] { commit_partial(dir / "never_written.txt"); }, {"never_written.txt"});
  }
  barrier();
}

// --- writer + reader ---

TEST(Hdf5Snapshot, RoundTripEveryFieldBitwise) {
  const fs::path dir = test_dir();
  const fs::path path = dir / "out" / "snapshot_0000.hdf5";  // "out" made by the writer
  const Snapshot full = make_snapshot(37, 53, 11);
  SnapshotOptions options;
  options.physics = true;
  options.accelerations = true;
  options.units.length_cm = 3.0e24;
  options.units.mass_g = 2.0e43;
  options.units.velocity_cm_s = 1.0e5;
  options.parameters = {
      {"hydro.gamma", "1.6666667"}, {"output.directory", "out"}, {"empty.value", ""}};
  write_snapshot(path.string(), local_share(full), options);

  EXPECT_TRUE(fs::exists(path));
  EXPECT_FALSE(fs::exists(partial_path(path)));

  const Snapshot back = read_hdf5_ics(path.string());
  expect_same_fields(full, back, every_field());
  EXPECT_EQ(back.header.box_size, full.header.box_size);
  EXPECT_EQ(back.header.time, 0.25);
  EXPECT_EQ(back.header.redshift, 3.0);
  EXPECT_EQ(back.header.omega0, 0.3);
  EXPECT_EQ(back.header.omega_lambda, 0.7);
  EXPECT_EQ(back.header.hubble_param, 0.7);
  EXPECT_EQ(back.header.flag_sfr, 1);
  EXPECT_EQ(back.header.flag_cooling, 1);
  EXPECT_EQ(back.header.flag_stellar_age, 1);
  EXPECT_EQ(back.header.flag_metals, 1);
  EXPECT_EQ(back.header.flag_feedback, 1);

  // The layout outside tools read.
  H5 file = open_ro(path);
  ASSERT_GE(file.id, 0);
  const auto [box_n, box_scalar] = attribute_shape(file, "Header", "BoxSize");
  EXPECT_EQ(box_n, 3);
  EXPECT_FALSE(box_scalar);
  EXPECT_EQ(attribute_values<std::uint32_t>(file, "Header", "NumPart_ThisFile", H5T_NATIVE_UINT32),
            (std::vector<std::uint32_t>{37, 53, 0, 0, 11, 0}));
  EXPECT_EQ(attribute_values<std::uint32_t>(file, "Header", "NumPart_Total", H5T_NATIVE_UINT32),
            (std::vector<std::uint32_t>{37, 53, 0, 0, 11, 0}));
  EXPECT_EQ(attribute_values<int>(file, "Header", "NumFilesPerSnapshot", H5T_NATIVE_INT),
            std::vector<int>{1});
  EXPECT_EQ(attribute_values<int>(file, "Header", "Flag_DoublePrecision", H5T_NATIVE_INT),
            std::vector<int>{1});
  EXPECT_EQ(attribute_values<double>(file, "Header", "MassTable", H5T_NATIVE_DOUBLE),
            std::vector<double>(6, 0.0));
  EXPECT_EQ(attribute_values<double>(file, "Units", "Unit length in cgs (U_L)", H5T_NATIVE_DOUBLE),
            std::vector<double>{3.0e24});
  EXPECT_EQ(attribute_values<double>(file, "Units", "Unit time in cgs (U_t)", H5T_NATIVE_DOUBLE),
            std::vector<double>{3.0e19});
  EXPECT_EQ(attribute_values<double>(file, "Units", "Unit current in cgs (U_I)", H5T_NATIVE_DOUBLE),
            std::vector<double>{1.0});
  EXPECT_EQ(string_attribute(file, "Parameters", "hydro.gamma"), "1.6666667");
  EXPECT_EQ(string_attribute(file, "Parameters", "empty.value"), "");
  // Density: mass / length^3, in SWIFT's exponents of L, M, t.
  const auto rho_cgs =
      attribute_values<double>(file, "PartType0/Density", "to_cgs", H5T_NATIVE_DOUBLE);
  ASSERT_EQ(rho_cgs.size(), 1u);
  EXPECT_DOUBLE_EQ(rho_cgs[0], 2.0e43 / (3.0e24 * 3.0e24 * 3.0e24));
  EXPECT_EQ(
      attribute_values<double>(file, "PartType0/InternalEnergy", "U_L exponent", H5T_NATIVE_DOUBLE),
      std::vector<double>{2.0});
  EXPECT_EQ(
      attribute_values<double>(file, "PartType0/InternalEnergy", "U_t exponent", H5T_NATIVE_DOUBLE),
      std::vector<double>{-2.0});
  EXPECT_GT(H5Lexists(file, "PartType4/StellarFormationTime", H5P_DEFAULT), 0);
  EXPECT_GT(H5Lexists(file, "PartType1/Acceleration", H5P_DEFAULT), 0);
}

TEST(Hdf5Snapshot, CubicBoxIsScalarAndRulesSelectFields) {
  const fs::path dir = test_dir();
  const fs::path path = dir / "snapshot_0001.hdf5";
  Snapshot full = make_snapshot(20, 9, 0);  // no stars: no PartType4
  full.header.box_size = {5.0, 5.0, 5.0};
  write_snapshot(path.string(), local_share(full), SnapshotOptions{});

  H5 file = open_ro(path);
  ASSERT_GE(file.id, 0);
  const auto [n, scalar] = attribute_shape(file, "Header", "BoxSize");
  EXPECT_EQ(n, 1);
  EXPECT_TRUE(scalar);
  EXPECT_GT(H5Lexists(file, "PartType0/SmoothingLength", H5P_DEFAULT), 0);
  EXPECT_LE(H5Lexists(file, "PartType0/ElectronAbundance", H5P_DEFAULT), 0);
  EXPECT_LE(H5Lexists(file, "PartType1/Acceleration", H5P_DEFAULT), 0);
  EXPECT_LE(H5Lexists(file, "PartType4", H5P_DEFAULT), 0);

  const Snapshot back = read_hdf5_ics(path.string());
  EXPECT_EQ(back.header.box_size, (std::array<double, 3>{5.0, 5.0, 5.0}));
  std::vector<Field> written;
  for (const FieldInfo& info : all_fields())
    if (info.output == OutputRule::always) written.push_back(info.field);
  expect_same_fields(full, back, written);
  // Fields the file lacks come back zero.
  for (double v : back.particles[Species::gas].real(Field::electron_abundance)) EXPECT_EQ(v, 0.0);
}

TEST(Hdf5Snapshot, RanksWithoutParticlesTakePart) {
  const fs::path dir = test_dir();
  const fs::path path = dir / "few.hdf5";
  const Snapshot full = make_snapshot(1, 1, 1);  // most ranks hold nothing of some species
  write_snapshot(path.string(), local_share(full), SnapshotOptions{});
  expect_same_fields(full, read_hdf5_ics(path.string()), {Field::coordinates, Field::particle_ids});
}

TEST(Hdf5Snapshot, UnwritableDirectoryFailsCleanly) {
  const fs::path dir = test_dir();
  if (mpi_rank() == 0) std::ofstream(dir / "plain_file") << "x";
  barrier();
  const fs::path path = dir / "plain_file" / "snapshot_0000.hdf5";
  expect_error([&] { write_snapshot(path.string(), local_share(make_snapshot(3, 3, 0)), {}); },
               {"snapshot_0000.hdf5"});
  EXPECT_FALSE(fs::exists(path));
}

TEST(Hdf5Snapshot, Hdf5FailureLeavesNoFile) {
  const fs::path dir = test_dir();
  const fs::path path = dir / "snapshot_0003.hdf5";
  SnapshotOptions options;
  options.parameters = {{"", "an attribute without a name"}};  // HDF5 refuses it
  expect_error([&] { write_snapshot(path.string(), local_share(make_snapshot(5, 5, 5)), options); },
               {path.string(), "attribute"});
  barrier();
  EXPECT_FALSE(fs::exists(path));
  EXPECT_FALSE(fs::exists(partial_path(path)));
}

TEST(Hdf5Snapshot, OverwritesStalePartial) {
  const fs::path dir = test_dir();
  const fs::path path = dir / "snapshot_0002.hdf5";
  if (mpi_rank() == 0) std::ofstream(partial_path(path)) << "left over by a killed run";
  barrier();
  write_snapshot(path.string(), local_share(make_snapshot(4, 4, 4)), {});
  EXPECT_FALSE(fs::exists(partial_path(path)));
  EXPECT_EQ(read_hdf5_ics(path.string()).particles.total(), 12u);
}

// Whether a string attribute `name` of `length` characters (of the type the writer gives
// it), written on a group of a fresh file in the default (earliest) file format between two
// short ones, reads back.
bool string_attribute_round_trips(const fs::path& p, const char* name, std::size_t length) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const std::string value(length, 'v');
  {
    H5 file(H5Fcreate(p.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
    H5 group(H5Gcreate2(file, "Parameters", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
    H5 space(H5Screate(H5S_SCALAR), H5Sclose);
    const std::vector<std::pair<std::string, std::string>> attributes = {
        {"a", "before"}, {name, value}, {"z", "after"}};
    for (const auto& [attr_name, text] : attributes) {
      H5 type(H5Tcopy(H5T_C_S1), H5Tclose);
      H5Tset_size(type, text.size() + 1);
      H5Tset_strpad(type, H5T_STR_NULLTERM);
      H5 attr(H5Acreate2(group, attr_name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT),
              H5Aclose);
      if (attr.id < 0 || H5Awrite(attr, type, text.c_str()) < 0) return false;
    }
  }
  H5 file = open_ro(p);
  H5 group(H5Gopen2(file, "Parameters", H5P_DEFAULT), H5Gclose);
  if (group.id < 0) return false;
  return string_attribute(file, "Parameters", name) == value &&
         string_attribute(file, "Parameters", "z") == "after";
}

// The scalar fixed-length string dataset `name` of /Parameters, or nothing if there is none.
std::optional<std::string> string_dataset(hid_t file, const std::string& name) {
  const std::string path = "Parameters/" + name;
  if (H5Lexists(file, path.c_str(), H5P_DEFAULT) <= 0) return std::nullopt;
  H5 dset(H5Dopen2(file, path.c_str(), H5P_DEFAULT), H5Dclose);
  H5 type(H5Dget_type(dset), H5Tclose);
  H5 space(H5Dget_space(dset), H5Sclose);
  EXPECT_EQ(H5Tget_class(type), H5T_STRING) << name;
  EXPECT_LE(H5Tis_variable_str(type), 0) << name;
  EXPECT_EQ(H5Sget_simple_extent_type(space), H5S_SCALAR) << name;
  std::string s(H5Tget_size(type), '\0');
  EXPECT_GE(H5Dread(dset, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, s.data()), 0) << name;
  return s.substr(0, s.find('\0'));
}

// A value too long for an attribute (a long output.times list) is a string dataset of the
// same name in /Parameters; every value that fits stays an attribute, up to HDF5's limit.
TEST(Hdf5Snapshot, LongParametersAreDatasets) {
  const fs::path dir = test_dir();
  const fs::path path = dir / "snapshot_0000.hdf5";
  // Names of 8 to 15 characters: 8 + 16 (name) + 8 (type) + 8 (space) + length + 1, padded
  // to 8 bytes, below 65536.
  const std::size_t longest = 65487;
  if (mpi_rank() == 0) {
    EXPECT_TRUE(string_attribute_round_trips(dir / "probe.hdf5", "at.limit", longest));
    EXPECT_FALSE(string_attribute_round_trips(dir / "probe.hdf5", "past.limit", longest + 1));
  }
  std::string times = "[0";
  for (int i = 1; i < 10000; ++i) times += ", " + std::to_string(i * 1e-4);
  times += "]";
  SnapshotOptions options;
  options.parameters = {{"hydro.gamma", "1.6666667"},
                        {"at.limit", std::string(longest, 'a')},
                        {"past.limit", std::string(longest + 1, 'p')},
                        {"output.times", times},
                        {"z.after", "written after the datasets"}};
  write_snapshot(path.string(), local_share(make_snapshot(6, 5, 0)), options);

  H5 file = open_ro(path);
  ASSERT_GE(file.id, 0);
  EXPECT_EQ(string_attribute(file, "Parameters", "hydro.gamma"), "1.6666667");
  EXPECT_TRUE(string_attribute(file, "Parameters", "at.limit") == std::string(longest, 'a'));
  EXPECT_EQ(string_attribute(file, "Parameters", "z.after"), "written after the datasets");
  EXPECT_FALSE(string_dataset(file, "at.limit"));
  for (const char* name : {"past.limit", "output.times"}) {
    EXPECT_LE(H5Aexists_by_name(file, "Parameters", name, H5P_DEFAULT), 0) << name;
    EXPECT_TRUE(string_dataset(file, name) == options.parameters.at(name)) << name;
  }
}

// A run started from a stardag snapshot reads the recorded ics.periodic and
// ics.symmetry_breaking in either form.
TEST(Hdf5Ics, RecordedParametersAreReadInEitherForm) {
  const fs::path dir = test_dir();
  const fs::path path = dir / "snapshot_0000.hdf5";
  SnapshotOptions options;
  options.parameters = {{"ics.periodic", "false"}, {"ics.symmetry_breaking", "0.002"}};
  write_snapshot(path.string(), local_share(make_snapshot(6, 5, 0)), options);
  Snapshot back = read_hdf5_ics(path.string());
  EXPECT_EQ(back.header.periodic, std::optional<bool>(false));
  EXPECT_EQ(back.header.symmetry_breaking, 0.002);
  barrier();
  if (mpi_rank() == 0) {
    H5 file = open_rw(path);
    ASSERT_GE(file.id, 0);
    H5 group(H5Gopen2(file, "Parameters", H5P_DEFAULT), H5Gclose);
    for (const auto& [name, value] :
         {std::pair<const char*, const char*>{"ics.periodic", "true"},
          std::pair<const char*, const char*>{"ics.symmetry_breaking", "0.004"}}) {
      ASSERT_GE(H5Adelete(group, name), 0);
      H5 type(H5Tcopy(H5T_C_S1), H5Tclose);
      H5Tset_size(type, std::strlen(value) + 1);
      H5 space(H5Screate(H5S_SCALAR), H5Sclose);
      H5 dset(H5Dcreate2(group, name, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
              H5Dclose);
      ASSERT_GE(H5Dwrite(dset, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, value), 0);
    }
  }
  barrier();
  back = read_hdf5_ics(path.string());
  EXPECT_EQ(back.header.periodic, std::optional<bool>(true));
  EXPECT_EQ(back.header.symmetry_breaking, 0.004);
}

// --- reader errors ---

TEST(Hdf5Ics, TruncatedFileIsAnError) {
  const fs::path dir = test_dir();
  const fs::path good = dir / "good.hdf5";
  const fs::path cut = dir / "cut.hdf5";
  write_snapshot(good.string(), local_share(make_snapshot(200, 300, 0)), {});
  if (mpi_rank() == 0) {
    fs::copy_file(good, cut);
    fs::resize_file(cut, fs::file_size(good) / 2);
  }
  barrier();
  expect_error([&] { read_hdf5_ics(cut.string()); }, {cut.string()});
}

TEST(Hdf5Ics, GarbageIsAnError) {
  const fs::path dir = test_dir();
  const fs::path path = dir / "garbage.hdf5";
  if (mpi_rank() == 0) {
    std::ofstream out(path, std::ios::binary);
    std::mt19937 rng(5);
    for (int i = 0; i < 4096; ++i) out.put(static_cast<char>(rng()));
  }
  barrier();
  expect_error([&] { read_hdf5_ics(path.string()); }, {path.string(), "not an HDF5 file"});
}

TEST(Hdf5Ics, MissingFileIsAnError) {
  const fs::path path = test_dir() / "nowhere.hdf5";
  expect_error([&] { read_hdf5_ics(path.string()); }, {path.string(), "does not exist"});
}

TEST(Hdf5Ics, MissingRequiredDatasetIsNamed) {
  const fs::path dir = test_dir();
  const fs::path path = dir / "ics.hdf5";
  write_snapshot(path.string(), local_share(make_snapshot(10, 10, 0)), {});
  if (mpi_rank() == 0) {
    H5 file = open_rw(path);
    ASSERT_GE(H5Ldelete(file, "PartType0/InternalEnergy", H5P_DEFAULT), 0);
  }
  barrier();
  expect_error([&] { read_hdf5_ics(path.string()); },
               {path.string(), "missing required dataset PartType0/InternalEnergy"});
}

// SWIFT's snapshots name the gas's energies, densities and smoothing lengths in the plural.
TEST(Hdf5Ics, SwiftPluralNamesAreRead) {
  const fs::path dir = test_dir();
  const fs::path path = dir / "swift_snapshot.hdf5";
  const Snapshot full = make_snapshot(10, 4, 0);
  write_snapshot(path.string(), local_share(full), {});
  if (mpi_rank() == 0) {
    H5 file = open_rw(path);
    const std::pair<const char*, const char*> renames[] = {
        {"PartType0/InternalEnergy", "PartType0/InternalEnergies"},
        {"PartType0/Density", "PartType0/Densities"},
        {"PartType0/SmoothingLength", "PartType0/SmoothingLengths"}};
    for (const auto& [from, to] : renames)
      ASSERT_GE(H5Lmove(file, from, file, to, H5P_DEFAULT, H5P_DEFAULT), 0) << from;
  }
  barrier();
  const Snapshot snap = read_hdf5_ics(path.string());
  const ParticleStore& gas = snap.particles[Species::gas];
  const ParticleStore& expected = full.particles[Species::gas];
  ASSERT_EQ(gas.size(), expected.size());
  for (Field f : {Field::internal_energy, Field::density, Field::smoothing_length}) {
    for (std::size_t i = 0; i < gas.size(); ++i) {
      EXPECT_EQ(gas.real(f)[i], expected.real(f)[i]) << static_cast<int>(f) << " row " << i;
      EXPECT_NE(gas.real(f)[i], 0.0);  // read, not left at zero
    }
  }
}

TEST(Hdf5Ics, RowCountDisagreeingWithHeaderIsAnError) {
  const fs::path dir = test_dir();
  const fs::path path = dir / "ics.hdf5";
  write_snapshot(path.string(), local_share(make_snapshot(0, 8, 0)), {});
  if (mpi_rank() == 0) {
    H5 file = open_rw(path);
    H5 header(H5Gopen2(file, "Header", H5P_DEFAULT), H5Gclose);
    const std::uint32_t counts[6] = {0, 9, 0, 0, 0, 0};
    put_attribute(header, "NumPart_ThisFile", H5T_NATIVE_UINT32, counts, 6);
    put_attribute(header, "NumPart_Total", H5T_NATIVE_UINT32, counts, 6);
  }
  barrier();
  expect_error([&] { read_hdf5_ics(path.string()); },
               {path.string(), "PartType1/Coordinates has 8 rows but NumPart_ThisFile[1] = 9"});
}

TEST(Hdf5Ics, MissingHeaderIsAnError) {
  const fs::path dir = test_dir();
  const fs::path path = dir / "noheader.hdf5";
  if (mpi_rank() == 0) {
    H5 file(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
    H5Gclose(H5Gcreate2(file, "PartType1", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT));
  }
  barrier();
  expect_error([&] { read_hdf5_ics(path.string()); }, {path.string(), "/Header"});
}

TEST(Hdf5Ics, GadgetSinglePrecisionWithMassTable) {
  const fs::path dir = test_dir();
  const fs::path path = dir / "gadget.hdf5";
  if (mpi_rank() == 0) put_gadget_dm_file(path, 4, 3, 0, {0, 4, 3, 0, 0, 0}, 1);
  barrier();
  const Snapshot snap = read_hdf5_ics(path.string());
  const ParticleStore& dm = snap.particles[Species::dark_matter];
  ASSERT_EQ(dm.size(), 7u);  // types 1 and 2 both become dark matter
  EXPECT_EQ(snap.particles[Species::gas].size(), 0u);
  EXPECT_EQ(snap.header.box_size, (std::array<double, 3>{10.0, 10.0, 10.0}));
  EXPECT_EQ(snap.header.time, 0.5);
  EXPECT_EQ(snap.header.hubble_param, 1.0);  // absent: default
  for (std::size_t i = 0; i < 7; ++i) {
    const bool type2 = i >= 4;
    const double start = type2 ? 1000.0 + (i - 4) : static_cast<double>(i);
    EXPECT_EQ(dm.real(Field::masses)[i], type2 ? 2.0 : 0.5);
    EXPECT_EQ(dm.ids()[i], static_cast<std::uint64_t>(start));
    EXPECT_EQ(dm.vec(Field::coordinates, i, 2), start + 0.5);  // exact in float
    EXPECT_EQ(dm.vec(Field::velocities, i, 1), -start - 0.5);  // big-endian float
  }
}

TEST(Hdf5Ics, NoMassesAndNoMassTableIsAnError) {
  const fs::path dir = test_dir();
  const fs::path path = dir / "nomass.hdf5";
  if (mpi_rank() == 0) {
    put_gadget_dm_file(path, 4, 0, 0, {0, 4, 0, 0, 0, 0}, 1);
    H5 file = open_rw(path);
    H5 header(H5Gopen2(file, "Header", H5P_DEFAULT), H5Gclose);
    const double zero[6] = {};
    put_attribute(header, "MassTable", H5T_NATIVE_DOUBLE, zero, 6);
  }
  barrier();
  expect_error([&] { read_hdf5_ics(path.string()); }, {path.string(), "PartType1/Masses"});
}

TEST(Hdf5Ics, BlackHolesAreRejected) {
  const fs::path dir = test_dir();
  const fs::path path = dir / "bh.hdf5";
  if (mpi_rank() == 0) {
    put_gadget_dm_file(path, 2, 0, 0, {0, 2, 0, 0, 0, 1}, 1);
    H5 file = open_rw(path);
    H5 header(H5Gopen2(file, "Header", H5P_DEFAULT), H5Gclose);
    const int counts[6] = {0, 2, 0, 0, 0, 1};
    put_attribute(header, "NumPart_ThisFile", H5T_NATIVE_INT, counts, 6);
  }
  barrier();
  expect_error([&] { read_hdf5_ics(path.string()); },
               {path.string(), "particle type 5 (black holes) is not supported"});
}

TEST(Hdf5Ics, NegativeIdsAreRejected) {
  const fs::path dir = test_dir();
  const fs::path path = dir / "negid.hdf5";
  if (mpi_rank() == 0) {
    put_gadget_dm_file(path, 2, 0, 0, {0, 2, 0, 0, 0, 0}, 1);
    H5 file = open_rw(path);
    ASSERT_GE(H5Ldelete(file, "PartType1/ParticleIDs", H5P_DEFAULT), 0);
    put_dataset(file, "PartType1/ParticleIDs", 2, 1, H5T_STD_I64LE, H5T_NATIVE_INT64,
                std::vector<std::int64_t>{5, -1});
  }
  barrier();
  expect_error([&] { read_hdf5_ics(path.string()); }, {"PartType1/ParticleIDs", "negative"});
}

TEST(Hdf5Ics, MultiFileIcsAreConcatenated) {
  const fs::path dir = test_dir();
  if (mpi_rank() == 0) {
    put_gadget_dm_file(dir / "ics.0.hdf5", 3, 1, 0, {0, 5, 2, 0, 0, 0}, 2);
    put_gadget_dm_file(dir / "ics.1.hdf5", 2, 1, 100, {0, 5, 2, 0, 0, 0}, 2);
  }
  barrier();
  for (const std::string name : {"ics.0.hdf5", "ics", "ics.hdf5"}) {
    const Snapshot snap = read_hdf5_ics((dir / name).string());
    const ParticleStore& dm = snap.particles[Species::dark_matter];
    ASSERT_EQ(dm.size(), 7u) << name;
    // File by file, type by type within a file.
    const std::vector<std::uint64_t> ids{0, 1, 2, 1000, 100, 101, 1100};
    EXPECT_TRUE(std::equal(ids.begin(), ids.end(), dm.ids().begin())) << name;
    EXPECT_EQ(dm.real(Field::masses)[3], 2.0);
    EXPECT_EQ(dm.real(Field::masses)[4], 0.5);
    EXPECT_EQ(dm.vec(Field::coordinates, 5, 1), 101.25);
  }
}

TEST(Hdf5Ics, MultiFileTotalsMustAgree) {
  const fs::path dir = test_dir();
  if (mpi_rank() == 0) {
    put_gadget_dm_file(dir / "ics.0.hdf5", 3, 0, 0, {0, 6, 0, 0, 0, 0}, 2);
    put_gadget_dm_file(dir / "ics.1.hdf5", 2, 0, 100, {0, 6, 0, 0, 0, 0}, 2);
    put_gadget_dm_file(dir / "short.0.hdf5", 3, 0, 0, {0, 3, 0, 0, 0, 0}, 2);
  }
  barrier();
  expect_error([&] { read_hdf5_ics((dir / "ics.0.hdf5").string()); },
               {"ics.0.hdf5", "NumPart_Total[1] = 6"});
  expect_error([&] { read_hdf5_ics((dir / "short").string()); }, {"short.1.hdf5", "not exist"});
}

}  // namespace
}  // namespace stardag::io

// The writer is collective, so MPI must be up around the whole test run.
int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  ::testing::InitGoogleTest(&argc, argv);
  ::testing::AddGlobalTestEnvironment(new stardag::io::ScratchEnvironment);
  // Only rank 0 reports, so the output is readable under mpirun.
  if (stardag::io::mpi_rank() != 0) {
    auto& listeners = ::testing::UnitTest::GetInstance()->listeners();
    delete listeners.Release(listeners.default_result_printer());
  }
  const int result = RUN_ALL_TESTS();
  // Every rank's verdict counts.
  int worst = 0;
  MPI_Allreduce(&result, &worst, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  MPI_Finalize();
  return worst;
}
