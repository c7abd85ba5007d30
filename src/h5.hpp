#pragma once

#include <hdf5.h>

#include <cstdint>
#include <string>
#include <vector>

// The only module that touches HDF5 ids: a small RAII layer over the C API.
namespace evowalk::h5 {

// Owns one HDF5 id and closes it with the matching H5*close.
class Handle {
 public:
  Handle() = default;
  Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~Handle() { reset(); }
  Handle(Handle&& o) noexcept : id_(o.id_), close_(o.close_) { o.id_ = H5I_INVALID_HID; }
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = o.id_;
      close_ = o.close_;
      o.id_ = H5I_INVALID_HID;
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  hid_t id() const { return id_; }

 private:
  void reset() {
    if (id_ >= 0 && close_ != nullptr) close_(id_);
    id_ = H5I_INVALID_HID;
  }
  hid_t id_ = H5I_INVALID_HID;
  herr_t (*close_)(hid_t) = nullptr;
};

// An HDF5 file opened for writing; dataset paths may name groups that do not exist yet.
class File {
 public:
  // Creates (or truncates) the file; throws std::runtime_error naming the path on failure.
  static File create(const std::string& path);

  void write(const std::string& name, const std::vector<double>& data,
             const std::vector<hsize_t>& dims);
  void write(const std::string& name, const std::vector<std::int64_t>& data,
             const std::vector<hsize_t>& dims);
  void write(const std::string& name, const std::vector<std::int8_t>& data,
             const std::vector<hsize_t>& dims);
  void write_strings(const std::string& name, const std::vector<std::string>& strings);
  void write_string(const std::string& name, const std::string& text);
  void attribute(const std::string& name, const std::string& value);
  void attribute(const std::string& name, double value);
  void attribute(const std::string& name, std::int64_t value);
  void flush();

 private:
  File(Handle file, std::string path) : file_(std::move(file)), path_(std::move(path)) {}
  void write_raw(const std::string& name, hid_t type, const void* data,
                 const std::vector<hsize_t>& dims);
  void write_attribute(const std::string& name, hid_t type, const void* data);
  Handle file_;
  std::string path_;
};

}  // namespace evowalk::h5
