#pragma once

#include <hdf5.h>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

// The only module that touches HDF5 ids: a small RAII layer over the C API.
namespace evowalk::h5 {

// Turns HDF5's own error printing off on the calling thread (its error stacks are per thread):
// errors become exceptions naming the path instead. Every opening calls it; a thread that writes
// a file another thread opened calls it before its first write.
void quiet();

// Metadata reads a SWMR reader attempts before it gives up on a damaged file (see open_read).
inline constexpr unsigned kSwmrReadAttempts = 25;

// A write that failed: a std::runtime_error naming the file, the object and the action, which
// also keeps the object and the cause apart ("No space left on device", or HDF5's reason).
class WriteError : public std::runtime_error {
 public:
  WriteError(const std::string& file, const std::string& object, const std::string& action,
             const std::string& reason);
  const std::string& object() const { return object_; }  // dataset path, or "" for the file
  const std::string& reason() const { return reason_; }  // may be empty

 private:
  std::string object_;
  std::string reason_;
};

// Owns one HDF5 id and closes it with the matching H5*close.
class Handle {
 public:
  Handle() = default;
  Handle(hid_t id, herr_t (*closer)(hid_t)) : id_(id), close_(closer) {}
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
  // Closes the id now; the close function's result (negative on failure).
  herr_t close() {
    const herr_t status = id_ >= 0 && close_ != nullptr ? close_(id_) : 0;
    id_ = H5I_INVALID_HID;
    return status;
  }

 private:
  void reset() {
    if (id_ >= 0 && close_ != nullptr) close_(id_);
    id_ = H5I_INVALID_HID;
  }
  hid_t id_ = H5I_INVALID_HID;
  herr_t (*close_)(hid_t) = nullptr;
};

// The element types of datasets: T in memory, and in the file as little-endian standard types,
// so a log's bytes do not depend on the machine that wrote it.
template <typename T>
constexpr bool kElement = std::is_same_v<T, double> || std::is_same_v<T, std::int64_t> ||
                          std::is_same_v<T, std::uint64_t> || std::is_same_v<T, std::int8_t>;

// The HDF5 type of T in memory.
template <typename T>
requires kElement<T> hid_t memory_type() {
  if constexpr (std::is_same_v<T, double>) return H5T_NATIVE_DOUBLE;
  if constexpr (std::is_same_v<T, std::int64_t>) return H5T_NATIVE_INT64;
  if constexpr (std::is_same_v<T, std::uint64_t>) return H5T_NATIVE_UINT64;
  if constexpr (std::is_same_v<T, std::int8_t>) return H5T_NATIVE_INT8;
}

// The HDF5 type T is stored as.
template <typename T>
requires kElement<T> hid_t file_type() {
  if constexpr (std::is_same_v<T, double>) return H5T_IEEE_F64LE;
  if constexpr (std::is_same_v<T, std::int64_t>) return H5T_STD_I64LE;
  if constexpr (std::is_same_v<T, std::uint64_t>) return H5T_STD_U64LE;
  if constexpr (std::is_same_v<T, std::int8_t>) return H5T_STD_I8LE;
}

// One open dataset. Errors name the file and the dataset: WriteError when writing,
// evowalk::InputError when reading (what is read is input).
class Dataset {
 public:
  Dataset() = default;

  // The dataset's path in its file.
  const std::string& name() const { return name_; }

  // The current extent; in a file opened as a SWMR reader, refreshed from the file first
  // (H5Drefresh). HDF5 1.10.8 shares one open file between all opens in a process, and a
  // refresh can then read stale data while another id holds the same dataset open: keep
  // long-lived ids and these readers in different processes.
  std::vector<hsize_t> dims();

  // Sets the length of the first axis (created unlimited), keeping the others.
  void resize(hsize_t rows);

  // Writes rows [first, first + count) of the first axis, every element of each row.
  template <typename T>
  void write_rows(hsize_t first, hsize_t count, const T* data) {
    write_rows_raw(memory_type<T>(), first, count, data);
  }

  // Reads the block at corner `start` of extent `count` (one entry per axis) into `out`.
  template <typename T>
  void read(const std::vector<hsize_t>& start, const std::vector<hsize_t>& count, T* out) {
    read_raw(memory_type<T>(), start, count, out);
  }

  // Writes and reads a scalar (rank 0) dataset.
  template <typename T>
  void write_scalar(T value) {
    write_scalar_raw(memory_type<T>(), &value);
  }
  template <typename T>
  T read_scalar() {
    T value{};
    read_scalar_raw(memory_type<T>(), &value);
    return value;
  }

  // Writes `text` to a fixed-length string dataset; throws if it does not fit.
  void write_fixed_string(const std::string& text);

  // Reads a scalar string dataset, fixed or variable length.
  std::string read_string();

  // Reads a one-dimensional string dataset, fixed or variable length.
  std::vector<std::string> read_strings();

  // Attaches a string attribute or a one-dimensional array of strings (before SWMR writing).
  void attribute(const std::string& name, const std::string& value);
  void attribute(const std::string& name, const std::vector<std::string>& values);
  // Attaches a one-dimensional array of int64 (before SWMR writing).
  void attribute(const std::string& name, const std::vector<std::int64_t>& values);

 private:
  friend class File;
  Dataset(Handle dset, std::string file, std::string name, bool live)
      : dset_(std::move(dset)), file_(std::move(file)), name_(std::move(name)), live_(live) {}
  void write_rows_raw(hid_t type, hsize_t first, hsize_t count, const void* data);
  void read_raw(hid_t type, const std::vector<hsize_t>& start, const std::vector<hsize_t>& count,
                void* out);
  void write_scalar_raw(hid_t type, const void* data);
  void read_scalar_raw(hid_t type, void* out);
  [[noreturn]] void fail_write(const std::string& what) const;
  [[noreturn]] void fail_read(const std::string& what) const;
  Handle dset_;
  std::string file_;
  std::string name_;
  bool live_ = false;
};

// An HDF5 file; dataset paths may name groups that do not exist yet.
class File {
 public:
  // Creates (or truncates) the file; throws std::runtime_error naming the path on failure.
  static File create(const std::string& path);

  // Creates (or truncates) the file in the latest format (HDF5 1.10), as SWMR writing requires.
  static File create_latest(const std::string& path);

  // Opens an existing file as a SWMR writer; throws std::runtime_error naming the path.
  static File open_swmr_write(const std::string& path);

  // Opens an existing file to read: as a SWMR reader where the file allows it (a live log, or
  // one whose writer died), read-only otherwise. Throws InputError naming the path.
  static File open_read(const std::string& path);

  // Whether `path` exists and is an HDF5 file.
  static bool is_hdf5(const std::string& path);

  // Whether the readable HDF5 file `path` is marked open by a writer: a live one, or one killed
  // before it closed the file. Readers that do not use SWMR (h5py's default) refuse such a file.
  static bool marked_open(const std::string& path);

  // Writes a whole dataset of shape `dims` (scalar if empty); large ones chunked and deflated.
  void write(const std::string& name, const std::vector<double>& data,
             const std::vector<hsize_t>& dims);
  void write(const std::string& name, const std::vector<std::int64_t>& data,
             const std::vector<hsize_t>& dims);
  void write(const std::string& name, const std::vector<std::int8_t>& data,
             const std::vector<hsize_t>& dims);
  // Writes a one-dimensional or a scalar variable-length UTF-8 string dataset.
  void write_strings(const std::string& name, const std::vector<std::string>& strings);
  void write_string(const std::string& name, const std::string& text);
  // Attaches a scalar attribute to the root group.
  void attribute(const std::string& name, const std::string& value);
  void attribute(const std::string& name, double value);
  void attribute(const std::string& name, std::int64_t value);
  void attribute(const std::string& name, std::uint64_t value);
  // Writes everything buffered to the file (H5Fflush); throws std::runtime_error on failure.
  void flush();
  // Closes the file now (every dataset of it must be closed already); throws WriteError if
  // HDF5 cannot write what it still holds. Destruction closes it too, but cannot report.
  void close();

  // Creates an empty dataset of shape (0, row...) whose first axis can grow without limit,
  // stored in chunks of `chunk_rows` rows, shuffled and deflated unless `deflate` is false.
  template <typename T>
  Dataset create_extendible(const std::string& name, const std::vector<hsize_t>& row,
                            hsize_t chunk_rows, bool deflate = true) {
    return create_extendible_raw(name, file_type<T>(), row, chunk_rows, deflate);
  }

  // Creates a scalar dataset holding `value`.
  template <typename T>
  Dataset create_scalar(const std::string& name, T value) {
    Dataset d = create_scalar_raw(name, file_type<T>());
    d.write_scalar(value);
    return d;
  }

  // Creates a scalar fixed-length ASCII string dataset of `size` bytes holding `text`.
  Dataset create_fixed_string(const std::string& name, std::size_t size, const std::string& text);

  // Switches to SWMR writing: from now on no object or attribute may be created, and every
  // flush leaves the file readable by SWMR readers.
  void start_swmr_write();

  // Opens an existing dataset; throws InputError (a file being read) or std::runtime_error.
  Dataset open(const std::string& name);

  // Whether the object at `name` exists (every group on the way included).
  bool exists(const std::string& name);

  // Root attributes: whether one exists, and its value; reads throw InputError naming the
  // attribute if it is missing or of another kind.
  bool has_attribute(const std::string& name);
  std::string string_attribute(const std::string& name);
  std::int64_t int_attribute(const std::string& name);
  std::uint64_t uint_attribute(const std::string& name);
  double double_attribute(const std::string& name);

  // The path the file was opened or created with.
  const std::string& path() const { return path_; }

 private:
  File(Handle file, std::string path, bool reading = false, bool live = false)
      : file_(std::move(file)), path_(std::move(path)), reading_(reading), live_(live) {}
  void write_raw(const std::string& name, hid_t type, const void* data,
                 const std::vector<hsize_t>& dims);
  void write_attribute(const std::string& name, hid_t type, const void* data);
  Dataset create_extendible_raw(const std::string& name, hid_t type,
                                const std::vector<hsize_t>& row, hsize_t chunk_rows, bool deflate);
  Dataset create_scalar_raw(const std::string& name, hid_t type);
  Handle open_attribute(const std::string& name, H5T_class_t expected, const char* kind);
  Handle file_;
  std::string path_;
  bool reading_ = false;  // opened to read: failures are bad input
  bool live_ = false;     // opened as a SWMR reader: datasets refresh before reporting extents
};

}  // namespace evowalk::h5
