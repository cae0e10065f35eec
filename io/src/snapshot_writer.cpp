#include "stardag/io/snapshot_writer.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <functional>
#include <limits>
#include <optional>
#include <system_error>

#include "hdf5_util.hpp"
#include "stardag/error.hpp"
#include "stardag/io/atomic_file.hpp"
#include "stardag/io/collective.hpp"

namespace stardag::io {
namespace {

namespace fs = std::filesystem;
using h5::Handle;

constexpr int kNumGadgetTypes = 6;
// MPI-IO counts are ints: keep every rank's share of one H5Dwrite under 2 GiB.
constexpr std::uint64_t kMaxBytesPerWrite = std::uint64_t{1} << 30;

// Where each rank's particles go in the file, per species.
struct Layout {
  std::array<std::uint64_t, kNumSpecies> local{};
  std::array<std::uint64_t, kNumSpecies> offset{};     // rows written by lower ranks
  std::array<std::uint64_t, kNumSpecies> total{};      // rows of the dataset
  std::array<std::uint64_t, kNumSpecies> max_local{};  // fixes the number of collective calls
};

Layout make_layout(const SnapshotColumns& columns, MPI_Comm comm) {
  Layout layout;
  for (Species s : kAllSpecies) layout.local[static_cast<int>(s)] = columns.count(s);
  MPI_Exscan(layout.local.data(), layout.offset.data(), kNumSpecies, MPI_UINT64_T, MPI_SUM, comm);
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  if (rank == 0) layout.offset.fill(0);  // MPI_Exscan leaves rank 0's result undefined
  MPI_Allreduce(layout.local.data(), layout.total.data(), kNumSpecies, MPI_UINT64_T, MPI_SUM, comm);
  MPI_Allreduce(layout.local.data(), layout.max_local.data(), kNumSpecies, MPI_UINT64_T, MPI_MAX,
                comm);
  return layout;
}

// Every rank makes the same HDF5 calls in the same order, as parallel HDF5 requires of calls
// that change the file's metadata and of collective writes. After each call the ranks agree on
// whether it failed anywhere, so that all of them stop at the same call: one rank alone
// leaving the sequence (a write that failed on the ranks whose data hit a full disk) would
// leave the others waiting in the next collective call.
struct Collective {
  MPI_Comm comm;
  void operator()(const std::function<void()>& f) const { agree(comm, f); }
  template <typename Value>
  void attribute(hid_t loc, const std::string& name, const Value& value) const {
    agree(comm, [&] { h5::write_attribute(loc, name, value); });
  }
  Handle group(hid_t loc, const std::string& name) const {
    Handle g;
    agree(comm, [&] { g = h5::create_group(loc, name); });
    return g;
  }
};

bool selected(const FieldInfo& info, const SnapshotOptions& options) {
  switch (info.output) {
    case OutputRule::always:
      return true;
    case OutputRule::physics:
      return options.physics;
    case OutputRule::accelerations:
      return options.accelerations;
    case OutputRule::never:
      return false;
  }
  return false;
}

void write_header(const Collective& c, hid_t file, const Header& header, const Layout& layout) {
  Handle group = c.group(file, "Header");
  const auto& box = header.box_size;
  if (box[0] == box[1] && box[1] == box[2])
    c.attribute(group, "BoxSize", box[0]);
  else
    c.attribute(group, "BoxSize", std::span<const double>(box));
  c.attribute(group, "Time", header.time);
  c.attribute(group, "Redshift", header.redshift);

  std::array<std::uint64_t, kNumGadgetTypes> counts{};
  for (Species s : kAllSpecies) counts[gadget_type(s)] = layout.total[static_cast<int>(s)];
  std::array<std::uint32_t, kNumGadgetTypes> low{};
  std::array<std::uint32_t, kNumGadgetTypes> high{};
  for (int t = 0; t < kNumGadgetTypes; ++t) {
    low[t] = static_cast<std::uint32_t>(counts[t] & 0xffffffffu);
    high[t] = static_cast<std::uint32_t>(counts[t] >> 32);
  }
  // Gadget's 32-bit NumPart_ThisFile cannot hold more than 2^32 - 1 particles of a type in
  // one file; beyond that we store 64-bit counts, as SWIFT does.
  const bool fits = std::all_of(high.begin(), high.end(), [](std::uint32_t h) { return h == 0; });
  if (fits)
    c.attribute(group, "NumPart_ThisFile", std::span<const std::uint32_t>(low));
  else
    c.attribute(group, "NumPart_ThisFile", std::span<const std::uint64_t>(counts));
  c.attribute(group, "NumPart_Total", std::span<const std::uint32_t>(low));
  c.attribute(group, "NumPart_Total_HighWord", std::span<const std::uint32_t>(high));
  const std::array<double, kNumGadgetTypes> mass_table{};  // we always write Masses
  c.attribute(group, "MassTable", std::span<const double>(mass_table));
  c.attribute(group, "NumFilesPerSnapshot", 1);
  c.attribute(group, "Omega0", header.omega0);
  c.attribute(group, "OmegaLambda", header.omega_lambda);
  c.attribute(group, "HubbleParam", header.hubble_param);
  c.attribute(group, "Flag_Sfr", header.flag_sfr);
  c.attribute(group, "Flag_Cooling", header.flag_cooling);
  c.attribute(group, "Flag_StellarAge", header.flag_stellar_age);
  c.attribute(group, "Flag_Metals", header.flag_metals);
  c.attribute(group, "Flag_Feedback", header.flag_feedback);
  c.attribute(group, "Flag_DoublePrecision", 1);
  // Gadget-2 requires this attribute to read a file as ICs; we store internal energy.
  c.attribute(group, "Flag_Entropy_ICs", 0);
}

void write_units(const Collective& c, hid_t file, const Units& units) {
  Handle group = c.group(file, "Units");
  // SWIFT's names (yt's SWIFT frontend) ...
  c.attribute(group, "Unit length in cgs (U_L)", units.length_cm);
  c.attribute(group, "Unit mass in cgs (U_M)", units.mass_g);
  c.attribute(group, "Unit time in cgs (U_t)", units.time_s());
  c.attribute(group, "Unit velocity in cgs (U_V)", units.velocity_cm_s);
  c.attribute(group, "Unit current in cgs (U_I)", 1.0);
  c.attribute(group, "Unit temperature in cgs (U_T)", 1.0);
  // ... and Gadget's parameter names (yt's Gadget/OWLS HDF5 frontends read these).
  c.attribute(group, "UnitLength_in_cm", units.length_cm);
  c.attribute(group, "UnitMass_in_g", units.mass_g);
  c.attribute(group, "UnitVelocity_in_cm_per_s", units.velocity_cm_s);
  c.attribute(group, "UnitTime_in_s", units.time_s());
}

// A parameter value too long for an attribute (an output.times list of thousands of times):
// a scalar dataset of the same name in /Parameters, of the string type the attribute would
// have had. Fixed-length in contiguous storage and without timestamps, so that the file's
// bytes depend on the value alone: a variable-length string would live in a global heap
// collection, whose unused space HDF5 may leave uncleared (it clears it only when built with
// H5_CLEAR_MEMORY), and the later file format that dense attribute storage needs would change
// every snapshot's bytes. Rank 0 writes the value, the other ranks select nothing.
void write_string_dataset(const Collective& c, hid_t group, const std::string& name,
                          const std::string& value) {
  const std::string what = "writing dataset '" + name + "'";
  int rank = 0;
  MPI_Comm_rank(c.comm, &rank);
  Handle dataset;
  c([&] {
    Handle type = h5::string_type(value, what);
    Handle file_space = h5::simple_space({});
    Handle create = h5::property_list(H5P_DATASET_CREATE);
    h5::check(H5Pset_obj_track_times(create, false), what);
    dataset = Handle(h5::check_id(H5Dcreate2(group, name.c_str(), type, file_space, H5P_DEFAULT,
                                             create, H5P_DEFAULT),
                                  what),
                     H5Dclose);
    Handle mem_space = h5::simple_space({});
    if (rank != 0) {
      h5::check(H5Sselect_none(file_space), what);
      h5::check(H5Sselect_none(mem_space), what);
    }
    Handle transfer = h5::property_list(H5P_DATASET_XFER);
    h5::check(H5Pset_dxpl_mpio(transfer, H5FD_MPIO_COLLECTIVE), what);
    h5::check(H5Dwrite(dataset, type, mem_space, file_space, transfer, value.c_str()), what);
  });
  c([&] { dataset.close(what); });
}

void write_parameters(const Collective& c, hid_t file,
                      const std::map<std::string, std::string>& parameters) {
  Handle group = c.group(file, "Parameters");
  try {
    for (const auto& [key, value] : parameters) {
      if (h5::string_fits_attribute(key, value.size()))
        c.attribute(group, key, value);
      else
        write_string_dataset(c, group, key, value);
    }
  } catch (const Error& e) {
    fail("group /Parameters: {}", e.what());
  }
}

// SWIFT's per-dataset unit metadata: exponents of the base units L, M, t, I, T and the
// factor converting stored values to cgs. Our dims are in L, M and V = L / t.
void write_unit_attributes(const Collective& c, hid_t dataset, const FieldInfo& info,
                           const Units& units) {
  const UnitDims& d = info.dims;
  const double to_cgs = std::pow(units.length_cm, d.length) * std::pow(units.mass_g, d.mass) *
                        std::pow(units.velocity_cm_s, d.velocity);
  auto one = [&](const char* name, double value) {
    const double values[1] = {value};
    c.attribute(dataset, name, std::span<const double>(values));
  };
  one("U_L exponent", d.length + d.velocity);
  one("U_M exponent", d.mass);
  one("U_t exponent", -d.velocity);
  one("U_I exponent", 0.0);
  one("U_T exponent", 0.0);
  one("Conversion factor to CGS (not including cosmological corrections)", to_cgs);
  c.attribute(dataset, "to_cgs", to_cgs);
  c.attribute(dataset, "Description", std::string(info.description));
}

// One registry field of one species: every rank writes its rows [offset, offset + local) of
// the global dataset collectively, ranks without particles selecting nothing.
void write_column(const Collective& c, hid_t group, const std::string& group_name,
                  const FieldInfo& info, Species species, const SnapshotColumns& columns,
                  const Layout& layout, const Units& units) {
  const std::string what = "writing dataset " + group_name + "/" + std::string(info.name);
  const int s = static_cast<int>(species);
  const auto comps = static_cast<hsize_t>(info.components);
  const bool is_id = info.type == ValueType::id;
  const hid_t file_type = is_id ? H5T_STD_U64LE : H5T_IEEE_F64LE;
  const hid_t mem_type = is_id ? H5T_NATIVE_UINT64 : H5T_NATIVE_DOUBLE;
  const std::size_t value_size = is_id ? sizeof(std::uint64_t) : sizeof(double);
  const int rank = comps == 1 ? 1 : 2;
  std::vector<double> real_scratch;
  std::vector<std::uint64_t> id_scratch;
  const void* data = nullptr;
  Handle file_space, create, dataset, transfer;
  c([&] {
    data = is_id ? static_cast<const void*>(columns.ids(species, id_scratch).data())
                 : static_cast<const void*>(columns.real(species, info.field, real_scratch).data());
    const hsize_t file_dims[2] = {layout.total[s], comps};
    file_space = h5::simple_space(std::span<const hsize_t>(file_dims, rank));
    // No modification times in the file, so that equal runs give byte-identical snapshots.
    create = h5::property_list(H5P_DATASET_CREATE);
    h5::check(H5Pset_obj_track_times(create, false), what);
    dataset = Handle(h5::check_id(H5Dcreate2(group, std::string(info.name).c_str(), file_type,
                                             file_space, H5P_DEFAULT, create, H5P_DEFAULT),
                                  what),
                     H5Dclose);
    transfer = h5::property_list(H5P_DATASET_XFER);
    h5::check(H5Pset_dxpl_mpio(transfer, H5FD_MPIO_COLLECTIVE), what);
  });

  const std::uint64_t rows_per_call =
      std::max<std::uint64_t>(1, kMaxBytesPerWrite / (comps * value_size));
  const std::uint64_t calls = (layout.max_local[s] + rows_per_call - 1) / rows_per_call;
  const std::uint64_t local = layout.local[s];
  for (std::uint64_t call = 0; call < calls; ++call) {
    c([&] {
      const std::uint64_t begin = std::min(local, call * rows_per_call);
      const std::uint64_t count = std::min(rows_per_call, local - begin);
      const hsize_t mem_dims[2] = {std::max<hsize_t>(count, 1), comps};
      Handle mem_space = h5::simple_space(std::span<const hsize_t>(mem_dims, rank));
      if (count == 0) {
        h5::check(H5Sselect_none(file_space), what);
        h5::check(H5Sselect_none(mem_space), what);
      } else {
        const hsize_t start[2] = {layout.offset[s] + begin, 0};
        const hsize_t block[2] = {count, comps};
        h5::check(H5Sselect_hyperslab(file_space, H5S_SELECT_SET, start, nullptr, block, nullptr),
                  what);
      }
      // HDF5 wants a non-null buffer even for an empty selection.
      static const std::uint64_t dummy = 0;
      const void* buffer = count == 0 ? static_cast<const void*>(&dummy)
                                      : static_cast<const char*>(data) + begin * comps * value_size;
      h5::check(H5Dwrite(dataset, mem_type, mem_space, file_space, transfer, buffer), what);
    });
  }
  write_unit_attributes(c, dataset, info, units);
  c([&] { dataset.close(what); });
}

void write_file(const std::string& file_name, const SnapshotColumns& columns,
                const SnapshotOptions& options, const Layout& layout, MPI_Comm comm) {
  const Collective c{comm};
  Handle file;
  c([&] {
    Handle access = h5::property_list(H5P_FILE_ACCESS);
    h5::check(H5Pset_fapl_mpio(access, comm, MPI_INFO_NULL), "setting up parallel HDF5");
    // Metadata written collectively rather than by independent small writes: scales better.
    h5::check(H5Pset_coll_metadata_write(access, true), "setting up parallel HDF5");
    // Some parallel file systems have no file locks; writing must not depend on them.
    h5::check(H5Pset_file_locking(access, true, true), "setting up parallel HDF5");
    file = Handle(h5::check_id(H5Fcreate(file_name.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, access),
                               "creating file " + file_name),
                  H5Fclose);
  });
  try {
    write_header(c, file, columns.header(), layout);
    write_units(c, file, options.units);
    write_parameters(c, file, options.parameters);
    for (Species species : kAllSpecies) {
      if (layout.total[static_cast<int>(species)] == 0) continue;
      const std::string group_name = "PartType" + std::to_string(gadget_type(species));
      Handle group = c.group(file, group_name);
      for (const FieldInfo& info : all_fields()) {
        if (!columns.has(species, info.field) || !selected(info, options)) continue;
        write_column(c, group, group_name, info, species, columns, layout, options.units);
      }
    }
    // The metadata reaches the disk here, so that a full disk shows up while the file can
    // still be closed (below) rather than in the close itself.
    c([&] { h5::check(H5Fflush(file, H5F_SCOPE_GLOBAL), "flushing file " + file_name); });
  } catch (const Error&) {
    // Every rank is here, at the same failed call, with its datasets and groups closed. The
    // close still writes the metadata, and on a full disk that fails; HDF5 1.10 then keeps the
    // file's identifier pointing at freed memory, and its clean-up in MPI_Finalize crashes.
    // The file is discarded anyway: emptying it first frees the space the close needs.
    int rank = 0;
    MPI_Comm_rank(comm, &rank);
    if (rank == 0) ::truncate(file_name.c_str(), 0);
    MPI_Barrier(comm);
    file = Handle();
    throw;
  }
  c([&] { file.close("closing file " + file_name); });
}

// An upper bound of the file's size: the data, and a generous allowance for HDF5's
// metadata (measured: 16 KB for a file of 7 datasets and 52 parameters).
std::uint64_t size_bound(const SnapshotColumns& columns, const SnapshotOptions& options,
                         const Layout& layout) {
  std::uint64_t bytes = 64 << 10;
  for (Species species : kAllSpecies) {
    const std::uint64_t rows = layout.total[static_cast<int>(species)];
    if (rows == 0) continue;
    for (const FieldInfo& info : all_fields()) {
      if (!columns.has(species, info.field) || !selected(info, options)) continue;
      bytes += rows * static_cast<std::uint64_t>(info.components) * 8 + (4 << 10);
    }
  }
  for (const auto& [key, value] : options.parameters) {
    bytes += 512 + key.size() + value.size();
    if (!h5::string_fits_attribute(key, value.size())) bytes += 4 << 10;  // a dataset's headers
  }
  return bytes;
}

// A write past the file size limit (ulimit -f) fails, and the failed file cannot even be
// closed cleanly by HDF5 (its close extends the file to its full size), so a file that may
// not fit under the limit is refused before it is begun.
std::string check_size_limit(const std::string& path, std::uint64_t bound) {
  rlimit limit{};
  if (getrlimit(RLIMIT_FSIZE, &limit) != 0 || limit.rlim_cur == RLIM_INFINITY ||
      bound <= limit.rlim_cur)
    return {};
  return fmt::format(
      "cannot write snapshot {}: it may need up to {} bytes, more than the file size limit "
      "(ulimit -f) of {} bytes",
      path, bound, static_cast<std::uint64_t>(limit.rlim_cur));
}

}  // namespace

void write_snapshot(const std::string& path, const SnapshotColumns& columns,
                    const SnapshotOptions& options, MPI_Comm comm) {
  h5::silence_errors();
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  const fs::path final_path(path);
  const fs::path partial = partial_path(final_path);

  std::string error;
  if (rank == 0 && !final_path.parent_path().empty()) {
    std::error_code ec;
    fs::create_directories(final_path.parent_path(), ec);
    if (ec)
      error = fmt::format("cannot write snapshot {}: cannot create directory {}: {}", path,
                          final_path.parent_path().string(), ec.message());
  }
  if (auto message = first_error(comm, error)) throw Error(*message);

  const Layout layout = make_layout(columns, comm);
  error = check_size_limit(path, size_bound(columns, options, layout));
  if (auto message = first_error(comm, error)) throw Error(*message);
  try {
    write_file(partial.string(), columns, options, layout, comm);
  } catch (const std::exception& e) {
    error = fmt::format("cannot write snapshot {}: {}", path, e.what());
  }
  if (auto message = first_error(comm, error)) {
    if (rank == 0) {
      std::error_code ec;
      fs::remove(partial, ec);
    }
    throw Error(*message);
  }

  if (rank == 0) {
    try {
      commit_partial(final_path);
    } catch (const Error& e) {
      error = fmt::format("cannot write snapshot {}: {}", path, e.what());
      std::error_code ec;
      fs::remove(partial, ec);
    }
  }
  // Also the barrier after which every rank sees the file under its final name.
  if (auto message = first_error(comm, error)) throw Error(*message);
}

}  // namespace stardag::io
