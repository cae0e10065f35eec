#pragma once
// Thin RAII and error-checking layer over the HDF5 C API, shared by the snapshot writer and
// the HDF5 IC reader. Failures throw stardag::Error with a message naming the object at
// fault; callers prefix the file name.
#include <hdf5.h>

#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace stardag::io::h5 {

// Turns off HDF5's own error-stack printing, so a failure shows only our one line. The
// setting is per thread in thread-safe builds, so every entry point calls it.
void silence_errors();

// Owns one HDF5 identifier and closes it with the matching H5*close function.
class Handle {
 public:
  using Closer = herr_t (*)(hid_t);
  Handle() = default;
  Handle(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  Handle(Handle&& other) noexcept
      : id_(std::exchange(other.id_, H5I_INVALID_HID)), closer_(other.closer_) {}
  Handle& operator=(Handle&& other) noexcept {
    if (this != &other) {
      reset();
      id_ = std::exchange(other.id_, H5I_INVALID_HID);
      closer_ = other.closer_;
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle() { reset(); }

  hid_t get() const { return id_; }
  operator hid_t() const { return id_; }
  // Closes now and reports failure; for files, closing is where buffered data reaches disk.
  void close(const std::string& what);

 private:
  void reset() noexcept {
    if (id_ >= 0 && closer_ != nullptr) closer_(id_);
    id_ = H5I_INVALID_HID;
  }
  hid_t id_ = H5I_INVALID_HID;
  Closer closer_ = nullptr;
};

// HDF5's description of the last failure (may be empty); clears HDF5's error stack.
std::string error_detail();
// "<what> failed (<HDF5's innermost error description>)"; clears HDF5's error stack.
std::string failure(const std::string& what);
// Throw stardag::Error(failure(what)) when an HDF5 call reports failure.
hid_t check_id(hid_t id, const std::string& what);
void check(herr_t status, const std::string& what);

Handle property_list(hid_t cls);
Handle open_group(hid_t loc, const std::string& name);
Handle create_group(hid_t loc, const std::string& name);
Handle open_dataset(hid_t loc, const std::string& name);
// A simple dataspace; rank 0 (empty dims) makes a scalar dataspace.
Handle simple_space(std::span<const hsize_t> dims);

// Whether a direct child link `name` of loc exists (no intermediate paths).
bool link_exists(hid_t loc, const std::string& name);
bool attribute_exists(hid_t loc, const std::string& name);

// Attributes. Values are stored little-endian (IEEE doubles, two's-complement integers);
// HDF5 converts on read whatever the stored type.
void write_attribute(hid_t loc, const std::string& name, double value);
void write_attribute(hid_t loc, const std::string& name, int value);
void write_attribute(hid_t loc, const std::string& name, std::span<const double> values);
void write_attribute(hid_t loc, const std::string& name, std::span<const std::uint32_t> values);
void write_attribute(hid_t loc, const std::string& name, std::span<const std::uint64_t> values);
void write_attribute(hid_t loc, const std::string& name, const std::string& value);

// Whether write_attribute(loc, name, value) can store a string of value_size characters.
// Our files use the earliest file format (HDF5's default), where an attribute is one object
// header message and a message must stay under 64 KiB: name, datatype, dataspace and the
// value together.
bool string_fits_attribute(const std::string& name, std::size_t value_size);
// The fixed-length, null-terminated string type write_attribute gives `value`.
Handle string_type(const std::string& value, const std::string& what);

// Reads a numeric attribute of any stored numeric type, converted to double, int64 or
// uint64. The number of elements is whatever the attribute holds (1 for a scalar).
std::vector<double> read_attribute_doubles(hid_t loc, const std::string& name);
std::vector<std::int64_t> read_attribute_int64(hid_t loc, const std::string& name);

// Reads a string attribute (fixed or variable length).
std::string read_attribute_string(hid_t loc, const std::string& name);
// Reads a scalar string dataset (fixed or variable length).
std::string read_dataset_string(hid_t loc, const std::string& name);

// Shape of a dataset (one entry per dimension).
std::vector<hsize_t> dataset_shape(hid_t dataset, const std::string& what);

}  // namespace stardag::io::h5
