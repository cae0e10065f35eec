#include "hdf5_util.hpp"

#include "stardag/error.hpp"

namespace stardag::io::h5 {

void silence_errors() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

void Handle::close(const std::string& what) {
  if (id_ < 0 || closer_ == nullptr) return;
  const herr_t status = closer_(std::exchange(id_, H5I_INVALID_HID));
  check(status, what);
}

std::string error_detail() {
  // The innermost entry of HDF5's error stack says what actually went wrong (e.g. the errno
  // of a failed open); the outer ones only repeat the call chain.
  std::string detail;
  H5Ewalk2(
      H5E_DEFAULT, H5E_WALK_DOWNWARD,
      [](unsigned, const H5E_error2_t* entry, void* out) -> herr_t {
        if (entry->desc != nullptr && entry->desc[0] != '\0')
          *static_cast<std::string*>(out) = entry->desc;
        return 0;
      },
      &detail);
  H5Eclear2(H5E_DEFAULT);
  return detail;
}

std::string failure(const std::string& what) {
  const std::string detail = error_detail();
  return detail.empty() ? what + " failed" : what + " failed (" + detail + ")";
}

hid_t check_id(hid_t id, const std::string& what) {
  if (id < 0) throw Error(failure(what));
  return id;
}

void check(herr_t status, const std::string& what) {
  if (status < 0) throw Error(failure(what));
}

Handle property_list(hid_t cls) {
  return Handle(check_id(H5Pcreate(cls), "creating an HDF5 property list"), H5Pclose);
}

Handle open_group(hid_t loc, const std::string& name) {
  return Handle(check_id(H5Gopen2(loc, name.c_str(), H5P_DEFAULT), "opening group " + name),
                H5Gclose);
}

Handle create_group(hid_t loc, const std::string& name) {
  Handle create = property_list(H5P_GROUP_CREATE);
  check(H5Pset_obj_track_times(create, false), "creating group " + name);
  return Handle(check_id(H5Gcreate2(loc, name.c_str(), H5P_DEFAULT, create, H5P_DEFAULT),
                         "creating group " + name),
                H5Gclose);
}

Handle open_dataset(hid_t loc, const std::string& name) {
  return Handle(check_id(H5Dopen2(loc, name.c_str(), H5P_DEFAULT), "opening dataset " + name),
                H5Dclose);
}

Handle simple_space(std::span<const hsize_t> dims) {
  const hid_t id = dims.empty()
                       ? H5Screate(H5S_SCALAR)
                       : H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
  return Handle(check_id(id, "creating an HDF5 dataspace"), H5Sclose);
}

bool link_exists(hid_t loc, const std::string& name) {
  const htri_t exists = H5Lexists(loc, name.c_str(), H5P_DEFAULT);
  if (exists < 0) fail("looking up {} failed", name);
  return exists > 0;
}

bool attribute_exists(hid_t loc, const std::string& name) {
  const htri_t exists = H5Aexists(loc, name.c_str());
  if (exists < 0) fail("looking up attribute {} failed", name);
  return exists > 0;
}

namespace {

void write_attribute_raw(hid_t loc, const std::string& name, hid_t file_type, hid_t mem_type,
                         std::span<const hsize_t> dims, const void* data) {
  const std::string what = "writing attribute '" + name + "'";
  Handle space = simple_space(dims);
  Handle attr(
      check_id(H5Acreate2(loc, name.c_str(), file_type, space, H5P_DEFAULT, H5P_DEFAULT), what),
      H5Aclose);
  check(H5Awrite(attr, mem_type, data), what);
  attr.close(what);
}

// Opens an attribute and returns its element count, checking it is numeric.
Handle open_numeric_attribute(hid_t loc, const std::string& name, hsize_t& count) {
  const std::string what = "reading attribute " + name;
  Handle attr(check_id(H5Aopen(loc, name.c_str(), H5P_DEFAULT), what), H5Aclose);
  Handle type(check_id(H5Aget_type(attr), what), H5Tclose);
  const H5T_class_t cls = H5Tget_class(type);
  if (cls != H5T_INTEGER && cls != H5T_FLOAT) fail("attribute {} is not numeric", name);
  Handle space(check_id(H5Aget_space(attr), what), H5Sclose);
  const hssize_t n = H5Sget_simple_extent_npoints(space);
  if (n < 0) fail("{} failed", what);
  count = static_cast<hsize_t>(n);
  return attr;
}

template <typename T>
std::vector<T> read_numeric_attribute(hid_t loc, const std::string& name, hid_t mem_type) {
  hsize_t count = 0;
  Handle attr = open_numeric_attribute(loc, name, count);
  std::vector<T> values(count);
  if (count > 0) check(H5Aread(attr, mem_type, values.data()), "reading attribute " + name);
  return values;
}

}  // namespace

void write_attribute(hid_t loc, const std::string& name, double value) {
  write_attribute_raw(loc, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {}, &value);
}

void write_attribute(hid_t loc, const std::string& name, int value) {
  write_attribute_raw(loc, name, H5T_STD_I32LE, H5T_NATIVE_INT, {}, &value);
}

void write_attribute(hid_t loc, const std::string& name, std::span<const double> values) {
  const hsize_t dims[1] = {values.size()};
  write_attribute_raw(loc, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, dims, values.data());
}

void write_attribute(hid_t loc, const std::string& name, std::span<const std::uint32_t> values) {
  const hsize_t dims[1] = {values.size()};
  write_attribute_raw(loc, name, H5T_STD_U32LE, H5T_NATIVE_UINT32, dims, values.data());
}

void write_attribute(hid_t loc, const std::string& name, std::span<const std::uint64_t> values) {
  const hsize_t dims[1] = {values.size()};
  write_attribute_raw(loc, name, H5T_STD_U64LE, H5T_NATIVE_UINT64, dims, values.data());
}

Handle string_type(const std::string& value, const std::string& what) {
  // Fixed-length and null-terminated (the terminator included in the size), as SWIFT writes
  // strings; h5py and yt read these directly.
  Handle type(check_id(H5Tcopy(H5T_C_S1), what), H5Tclose);
  check(H5Tset_size(type, value.size() + 1), what);
  check(H5Tset_strpad(type, H5T_STR_NULLTERM), what);
  return type;
}

void write_attribute(hid_t loc, const std::string& name, const std::string& value) {
  const std::string what = "writing attribute '" + name + "'";
  Handle type = string_type(value, what);
  write_attribute_raw(loc, name, type, type, {}, value.c_str());
}

bool string_fits_attribute(const std::string& name, std::size_t value_size) {
  // The version 1 attribute message HDF5 writes for such an attribute (H5O_attr_size): 8
  // bytes of sizes, then the null-terminated name, the datatype message (8 bytes for a
  // string) and the dataspace message (8 for a scalar), each padded to 8 bytes, then the
  // value with its terminator. A version 1 object header stores the message's size padded to
  // 8 bytes in 16 bits, so that must stay below 64 KiB. (HDF5 1.10.8 checks the unpadded size
  // only: up to 7 bytes more are written with a size of 0 and the group cannot be opened
  // again.) The unit test Hdf5Snapshot.LongParametersAreDatasets checks the bound against the
  // library on both sides.
  auto padded = [](std::size_t n) { return (n + 7) / 8 * 8; };
  const std::size_t message = 8 + padded(name.size() + 1) + 8 + 8 + value_size + 1;
  return padded(message) < std::size_t{64} << 10;
}

std::vector<double> read_attribute_doubles(hid_t loc, const std::string& name) {
  return read_numeric_attribute<double>(loc, name, H5T_NATIVE_DOUBLE);
}

std::vector<std::int64_t> read_attribute_int64(hid_t loc, const std::string& name) {
  return read_numeric_attribute<std::int64_t>(loc, name, H5T_NATIVE_INT64);
}

std::string read_attribute_string(hid_t loc, const std::string& name) {
  const std::string what = "reading attribute " + name;
  Handle attr(check_id(H5Aopen(loc, name.c_str(), H5P_DEFAULT), what), H5Aclose);
  Handle type(check_id(H5Aget_type(attr), what), H5Tclose);
  if (H5Tget_class(type) != H5T_STRING) fail("attribute {} is not a string", name);
  if (H5Tis_variable_str(type) > 0) {
    Handle mem(check_id(H5Tcopy(H5T_C_S1), what), H5Tclose);
    check(H5Tset_size(mem, H5T_VARIABLE), what);
    char* text = nullptr;
    check(H5Aread(attr, mem, &text), what);
    std::string value = text != nullptr ? text : "";
    H5free_memory(text);
    return value;
  }
  const std::size_t size = H5Tget_size(type);
  std::string value(size, '\0');
  if (size > 0) check(H5Aread(attr, type, value.data()), what);
  value.resize(value.find('\0') == std::string::npos ? size : value.find('\0'));
  return value;
}

std::string read_dataset_string(hid_t loc, const std::string& name) {
  const std::string what = "reading dataset " + name;
  Handle dataset = open_dataset(loc, name);
  Handle type(check_id(H5Dget_type(dataset), what), H5Tclose);
  if (H5Tget_class(type) != H5T_STRING) fail("dataset {} is not a string", name);
  Handle space(check_id(H5Dget_space(dataset), what), H5Sclose);
  if (H5Sget_simple_extent_npoints(space) != 1) fail("dataset {} is not one string", name);
  if (H5Tis_variable_str(type) > 0) {
    Handle mem(check_id(H5Tcopy(H5T_C_S1), what), H5Tclose);
    check(H5Tset_size(mem, H5T_VARIABLE), what);
    char* text = nullptr;
    check(H5Dread(dataset, mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, &text), what);
    std::string value = text != nullptr ? text : "";
    H5free_memory(text);
    return value;
  }
  const std::size_t size = H5Tget_size(type);
  std::string value(size, '\0');
  if (size > 0) check(H5Dread(dataset, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, value.data()), what);
  value.resize(value.find('\0') == std::string::npos ? size : value.find('\0'));
  return value;
}

std::vector<hsize_t> dataset_shape(hid_t dataset, const std::string& what) {
  Handle space(check_id(H5Dget_space(dataset), "reading the shape of " + what), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(space);
  if (rank < 0) fail("reading the shape of {} failed", what);
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  if (rank > 0 && H5Sget_simple_extent_dims(space, dims.data(), nullptr) < 0)
    fail("reading the shape of {} failed", what);
  return dims;
}

}  // namespace stardag::io::h5
