// HDF5 initial conditions (and snapshots) in the Gadget / SWIFT layout, possibly split over
// NAME.0.hdf5 ... NAME.(N-1).hdf5. Everything read is driven by the field registry.
#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <new>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "hdf5_util.hpp"
#include "stardag/error.hpp"
#include "stardag/io/ic_reader.hpp"

namespace stardag::io {
namespace {

namespace fs = std::filesystem;
using h5::Handle;

constexpr int kNumGadgetTypes = 6;
using TypeCounts = std::array<std::uint64_t, kNumGadgetTypes>;

// What one file's /Header says.
struct FileHeader {
  TypeCounts this_file{};
  std::optional<TypeCounts> total;  // NumPart_Total with its high word, when present
  std::array<double, kNumGadgetTypes> mass_table{};
  std::int64_t num_files = 1;
  Header header;
};

// Gadget types 2 and 3 are collisionless like dark matter; 5 (black holes) we do not model.
std::optional<Species> species_of_type(int type) {
  switch (type) {
    case 0:
      return Species::gas;
    case 1:
    case 2:
    case 3:
      return Species::dark_matter;
    case 4:
      return Species::stars;
    default:
      return std::nullopt;
  }
}

std::string group_name(int type) { return "PartType" + std::to_string(type); }

double scalar_double(hid_t group, const std::string& name, double fallback) {
  if (!h5::attribute_exists(group, name)) return fallback;
  const std::vector<double> v = h5::read_attribute_doubles(group, name);
  if (v.size() != 1) fail("attribute Header/{} has {} values, expected 1", name, v.size());
  return v[0];
}

int scalar_int(hid_t group, const std::string& name, int fallback) {
  if (!h5::attribute_exists(group, name)) return fallback;
  const std::vector<std::int64_t> v = h5::read_attribute_int64(group, name);
  if (v.size() != 1) fail("attribute Header/{} has {} values, expected 1", name, v.size());
  return static_cast<int>(v[0]);
}

// Particle counts. Gadget-2 stores them as 32-bit ints, signed or not: a negative 32-bit
// value is an unsigned count above 2^31.
TypeCounts read_counts(hid_t group, const std::string& name) {
  const std::vector<std::int64_t> v = h5::read_attribute_int64(group, name);
  if (v.size() != kNumGadgetTypes)
    fail("attribute Header/{} has {} values, expected {}", name, v.size(), kNumGadgetTypes);
  TypeCounts counts{};
  for (int t = 0; t < kNumGadgetTypes; ++t) {
    if (v[t] < INT32_MIN) fail("attribute Header/{}[{}] = {} is negative", name, t, v[t]);
    counts[t] = v[t] >= 0 ? static_cast<std::uint64_t>(v[t])
                          : static_cast<std::uint64_t>(v[t]) & 0xffffffffu;
  }
  return counts;
}

FileHeader read_file_header(hid_t file) {
  if (!h5::link_exists(file, "Header")) fail("missing group /Header");
  Handle group = h5::open_group(file, "Header");
  FileHeader fh;
  if (!h5::attribute_exists(group, "NumPart_ThisFile"))
    fail("missing attribute Header/NumPart_ThisFile");
  fh.this_file = read_counts(group, "NumPart_ThisFile");

  if (h5::attribute_exists(group, "NumPart_Total")) {
    const TypeCounts low = read_counts(group, "NumPart_Total");
    TypeCounts high{};
    if (h5::attribute_exists(group, "NumPart_Total_HighWord"))
      high = read_counts(group, "NumPart_Total_HighWord");
    TypeCounts total{};
    // Codes that store 64-bit totals in NumPart_Total (Gadget-4) make the high word redundant.
    for (int t = 0; t < kNumGadgetTypes; ++t)
      total[t] = low[t] > 0xffffffffu ? low[t] : low[t] | (high[t] << 32);
    fh.total = total;
  }

  if (h5::attribute_exists(group, "MassTable")) {
    const std::vector<double> m = h5::read_attribute_doubles(group, "MassTable");
    if (m.size() != kNumGadgetTypes)
      fail("attribute Header/MassTable has {} values, expected {}", m.size(), kNumGadgetTypes);
    std::copy(m.begin(), m.end(), fh.mass_table.begin());
  }

  fh.num_files = scalar_int(group, "NumFilesPerSnapshot", 1);
  if (fh.num_files < 1)
    fail("attribute Header/NumFilesPerSnapshot = {} must be at least 1", fh.num_files);

  Header& h = fh.header;
  if (h5::attribute_exists(group, "BoxSize")) {
    const std::vector<double> box = h5::read_attribute_doubles(group, "BoxSize");
    if (box.size() == 1)
      h.box_size = {box[0], box[0], box[0]};
    else if (box.size() == 3)
      h.box_size = {box[0], box[1], box[2]};
    else
      fail("attribute Header/BoxSize has {} values, expected 1 or 3", box.size());
  }
  h.time = scalar_double(group, "Time", h.time);
  h.redshift = scalar_double(group, "Redshift", h.redshift);
  h.omega0 = scalar_double(group, "Omega0", h.omega0);
  h.omega_lambda = scalar_double(group, "OmegaLambda", h.omega_lambda);
  h.hubble_param = scalar_double(group, "HubbleParam", h.hubble_param);
  h.flag_sfr = scalar_int(group, "Flag_Sfr", h.flag_sfr);
  h.flag_cooling = scalar_int(group, "Flag_Cooling", h.flag_cooling);
  h.flag_stellar_age = scalar_int(group, "Flag_StellarAge", h.flag_stellar_age);
  h.flag_metals = scalar_int(group, "Flag_Metals", h.flag_metals);
  h.flag_feedback = scalar_int(group, "Flag_Feedback", h.flag_feedback);
  // Gadget's entropy ICs hold A = P / rho^gamma in InternalEnergy; converting needs the
  // density, so we refuse rather than misread them.
  if (fh.this_file[0] > 0 && scalar_int(group, "Flag_Entropy_ICs", 0) != 0)
    fail(
        "attribute Header/Flag_Entropy_ICs = 1 (entropy instead of internal energy) is not "
        "supported; give InternalEnergy");
  return fh;
}

// One dataset to read for one registry field, after its shape has been checked.
struct Column {
  const FieldInfo* info;
  std::string path;  // group/dataset as the file names it
  Handle dataset;
  int rank;
  bool signed_ids;
};

// SWIFT's snapshots name these fields in the plural (its IC files use Gadget's names), so a
// SWIFT snapshot can start a run; Gadget's name wins when a file holds both.
std::string_view plural_name(Field field) {
  switch (field) {
    case Field::internal_energy:
      return "InternalEnergies";
    case Field::density:
      return "Densities";
    case Field::smoothing_length:
      return "SmoothingLengths";
    default:
      return {};
  }
}

// The name under which the group holds the field, or "" if it holds none.
std::string dataset_name(hid_t group, const FieldInfo& info) {
  if (h5::link_exists(group, std::string(info.name))) return std::string(info.name);
  const std::string_view plural = plural_name(info.field);
  if (!plural.empty() && h5::link_exists(group, std::string(plural))) return std::string(plural);
  return {};
}

// Checks that a dataset has `rows` rows of info.components values of an acceptable type.
Column check_column(hid_t group, const std::string& group_name, const std::string& dataset,
                    const FieldInfo& info, std::uint64_t rows, int type) {
  const std::string path = group_name + "/" + dataset;
  Column column{&info, path, h5::open_dataset(group, dataset), 0, false};
  const std::vector<hsize_t> dims = h5::dataset_shape(column.dataset, path);
  column.rank = static_cast<int>(dims.size());
  if (column.rank < 1 || column.rank > 2)
    fail("{} has {} dimensions, expected {}", path, column.rank, info.components == 1 ? 1 : 2);
  if (dims[0] != rows)
    fail("{} has {} rows but NumPart_ThisFile[{}] = {}", path, dims[0], type, rows);
  const hsize_t comps = column.rank == 1 ? 1 : dims[1];
  if (comps != static_cast<hsize_t>(info.components))
    fail("{} has {} columns, expected {}", path, comps, info.components);

  Handle dtype(h5::check_id(H5Dget_type(column.dataset), "reading the type of " + path), H5Tclose);
  const H5T_class_t cls = H5Tget_class(dtype);
  if (info.type == ValueType::id) {
    if (cls != H5T_INTEGER) fail("{} must hold integers", path);
    column.signed_ids = H5Tget_sign(dtype) == H5T_SGN_2;
  } else if (cls != H5T_FLOAT && cls != H5T_INTEGER) {
    fail("{} must hold numbers", path);
  }
  return column;
}

// Reads rows [begin, begin + count) of a checked column into dest, converting to mem_type.
void read_rows(const Column& column, const std::string& path, hsize_t begin, hsize_t count,
               hid_t mem_type, void* dest) {
  if (count == 0) return;
  const std::string what = "reading dataset " + path;
  const auto comps = static_cast<hsize_t>(column.info->components);
  Handle file_space(h5::check_id(H5Dget_space(column.dataset), what), H5Sclose);
  const hsize_t start[2] = {begin, 0};
  const hsize_t block[2] = {count, comps};
  h5::check(H5Sselect_hyperslab(file_space, H5S_SELECT_SET, start, nullptr, block, nullptr), what);
  Handle mem_space = h5::simple_space(std::span<const hsize_t>(block, column.rank));
  if (H5Dread(column.dataset, mem_type, mem_space, file_space, H5P_DEFAULT, dest) < 0)
    fail("{} (file truncated or corrupt?)", h5::failure(what));
}

// Appends rows [begin, begin + count) of group PartType<type> (which has `rows` rows) to
// store. Taking a row range lets a parallel reader give each rank its own share.
void read_group_rows(hid_t file, int type, std::uint64_t rows, std::uint64_t begin,
                     std::uint64_t count, double table_mass, ParticleStore& store) {
  const std::string name = group_name(type);
  if (!h5::link_exists(file, name))
    fail("missing group {} (NumPart_ThisFile[{}] = {})", name, type, rows);
  Handle group = h5::open_group(file, name);

  // First check every dataset, so that a bad header never makes us allocate for it.
  std::vector<Column> columns;
  bool mass_from_table = false;
  for (const FieldInfo& info : all_fields()) {
    // Internal fields are never in files of ours; a same-named dataset of another code is ignored.
    if (!store.has(info.field) || info.output == OutputRule::never) continue;
    const std::string path = name + "/" + std::string(info.name);
    if (const std::string dataset = dataset_name(group, info); !dataset.empty()) {
      columns.push_back(check_column(group, name, dataset, info, rows, type));
    } else if (info.field == Field::masses) {
      if (!(table_mass > 0.0))
        fail("missing dataset {} and MassTable[{}] = {} gives no mass either", path, type,
             table_mass);
      mass_from_table = true;
    } else if (info.required_in_ics) {
      const std::string_view plural = plural_name(info.field);
      fail("missing required dataset {}{}", path,
           plural.empty() ? std::string() : " (or " + std::string(plural) + ")");
    }
  }

  const std::size_t first = store.size();
  store.resize(first + count);  // fields absent from the file stay zero
  for (const Column& column : columns) {
    const FieldInfo& info = *column.info;
    const std::string& path = column.path;
    if (info.type == ValueType::id) {
      std::uint64_t* dest = store.ids().data() + first;
      // Signed IDs are read as int64 into the same bits, then checked non-negative.
      read_rows(column, path, begin, count,
                column.signed_ids ? H5T_NATIVE_INT64 : H5T_NATIVE_UINT64, dest);
      if (column.signed_ids) {
        for (std::uint64_t i = 0; i < count; ++i)
          if (dest[i] >> 63)
            fail("{} holds a negative ID ({}) at row {}", path, static_cast<std::int64_t>(dest[i]),
                 begin + i);
      }
    } else {
      double* dest = store.real(info.field).data() + first * info.components;
      read_rows(column, path, begin, count, H5T_NATIVE_DOUBLE, dest);
    }
  }
  if (mass_from_table) {
    auto masses = store.real(Field::masses);
    std::fill(masses.begin() + first, masses.end(), table_mass);
  }
}

Handle open_file(const std::string& name) {
  if (!fs::exists(name)) fail("file {} does not exist", name);
  if (fs::is_directory(name)) fail("{} is a directory, not an HDF5 file", name);
  if (!std::ifstream(name, std::ios::binary)) fail("cannot open file {} for reading", name);
  if (H5Fis_hdf5(name.c_str()) <= 0) fail("file {} is not an HDF5 file", name);
  Handle access = h5::property_list(H5P_FILE_ACCESS);
  // Some parallel file systems have no file locks; reading must not depend on them.
  h5::check(H5Pset_file_locking(access, true, true), "setting up HDF5 file access");
  const hid_t id = H5Fopen(name.c_str(), H5F_ACC_RDONLY, access);
  if (id < 0)
    fail("file {} is not a readable HDF5 file (truncated or corrupt?): {}", name,
         h5::error_detail());
  return Handle(id, H5Fclose);
}

// Reads one file's particles, appending them to snapshot; returns its header.
FileHeader read_one_file(const std::string& name, Snapshot& snapshot, Share share) {
  Handle file = open_file(name);
  try {
    const FileHeader fh = read_file_header(file);
    for (int type = 0; type < kNumGadgetTypes; ++type) {
      const std::uint64_t n = fh.this_file[type];
      if (n == 0) continue;
      const std::optional<Species> species = species_of_type(type);
      if (!species)
        fail("particle type 5 (black holes) is not supported (NumPart_ThisFile[5] = {})", n);
      read_group_rows(file, type, n, share.begin(n), share.end(n) - share.begin(n),
                      fh.mass_table[type], snapshot.particles[*species]);
    }
    return fh;
  } catch (const Error& e) {
    fail("file {}: {}", name, e.what());
  }
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// The stem NAME of a multi-file set NAME.0.hdf5, NAME.1.hdf5, ..., or nothing for one file.
std::optional<std::string> multi_file_stem(const std::string& path) {
  if (ends_with(path, ".0.hdf5")) return path.substr(0, path.size() - 7);
  if (fs::exists(path)) return std::nullopt;
  if (fs::exists(path + ".0.hdf5")) return path;
  if (ends_with(path, ".hdf5")) {
    const std::string stem = path.substr(0, path.size() - 5);
    if (fs::exists(stem + ".0.hdf5")) return stem;
  }
  return std::nullopt;  // open_file reports the missing file
}

// A value recorded in a stardag snapshot's /Parameters: a string attribute, or a string
// dataset of that name for a value too long for an attribute (the snapshot writer's two
// forms); nothing if the file does not record the key.
std::optional<std::string> written_parameter(hid_t file, const std::string& key) {
  if (!h5::link_exists(file, "Parameters")) return std::nullopt;
  Handle group = h5::open_group(file, "Parameters");
  if (h5::attribute_exists(group, key)) return h5::read_attribute_string(group, key);
  if (h5::link_exists(group, key)) return h5::read_dataset_string(group, key);
  return std::nullopt;
}

// A stardag snapshot records in /Parameters whether its run was periodic: one of an open
// run has a BoxSize (the box it was set up in) that must not make its restart periodic.
std::optional<bool> written_periodic(const std::string& name) {
  Handle file = open_file(name);
  try {
    const std::optional<std::string> written = written_parameter(file, "ics.periodic");
    if (!written) return std::nullopt;
    const std::string& value = *written;
    if (value == "true") return true;
    if (value == "false") return false;
    fail("Parameters/ics.periodic = '{}' is neither true nor false", value);
  } catch (const Error& e) {
    fail("file {}: {}", name, e.what());
  }
}

// How far the run that wrote a stardag snapshot displaced its gas at load (0 if the file
// does not say).
double written_symmetry_breaking(const std::string& name) {
  Handle file = open_file(name);
  try {
    const std::optional<std::string> written = written_parameter(file, "ics.symmetry_breaking");
    if (!written) return 0.0;
    const std::string& value = *written;
    char* end = nullptr;
    const double fraction = std::strtod(value.c_str(), &end);
    if (end == value.c_str() || *end != '\0' || !(fraction >= 0.0))
      fail("Parameters/ics.symmetry_breaking = '{}' is not a fraction", value);
    return fraction;
  } catch (const Error& e) {
    fail("file {}: {}", name, e.what());
  }
}

}  // namespace

Snapshot read_hdf5_ics(const std::string& path, Share share) {
  h5::silence_errors();
  Snapshot snapshot;
  try {
    const std::optional<std::string> stem = multi_file_stem(path);
    const std::string first_name = stem ? *stem + ".0.hdf5" : path;
    const FileHeader first = read_one_file(first_name, snapshot, share);
    if (!stem && first.num_files > 1)
      fail(
          "file {}: Header/NumFilesPerSnapshot = {}, but a multi-file set must be named "
          "NAME.0.hdf5, NAME.1.hdf5, ...",
          path, first.num_files);

    TypeCounts sum = first.this_file;
    for (std::int64_t i = 1; i < first.num_files; ++i) {
      const std::string name = *stem + "." + std::to_string(i) + ".hdf5";
      if (!fs::exists(name))
        fail("file {} does not exist (Header/NumFilesPerSnapshot = {} in {})", name,
             first.num_files, first_name);
      const FileHeader fh = read_one_file(name, snapshot, share);
      for (int t = 0; t < kNumGadgetTypes; ++t) sum[t] += fh.this_file[t];
    }

    if (first.total) {
      for (int t = 0; t < kNumGadgetTypes; ++t)
        if ((*first.total)[t] != sum[t])
          fail(
              "file {}: Header/NumPart_Total[{}] = {} (with NumPart_Total_HighWord), but the "
              "{} file(s) hold {} particles of type {}",
              first_name, t, (*first.total)[t], first.num_files, sum[t], t);
    }
    snapshot.header = first.header;
    snapshot.header.periodic = written_periodic(first_name);
    snapshot.header.symmetry_breaking = written_symmetry_breaking(first_name);
  } catch (const std::bad_alloc&) {
    fail("file {}: not enough memory to hold its particles", path);
  } catch (const std::length_error&) {
    fail("file {}: not enough memory to hold its particles", path);
  }
  return snapshot;
}

}  // namespace stardag::io
