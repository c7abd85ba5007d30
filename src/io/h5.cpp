#include "h5.hpp"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <stdexcept>
#include <system_error>
#include <thread>

#include "error.hpp"
#include "text.hpp"

namespace evowalk::h5 {

// HDF5's own stack trace would only repeat the exceptions' text. Its exit-time cleanup is off:
// it would try again to close a file whose last write failed (disk full) and crash there, while
// every file evowalk opens is closed by its owner anyway.
void quiet() {
  static const bool cleanup_off = H5dont_atexit() >= 0;
  (void)cleanup_off;
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
}

namespace {

herr_t innermost(unsigned, const H5E_error2_t* error, void* data) {
  if (error->desc != nullptr && error->desc[0] != '\0') {
    *static_cast<std::string*>(data) = error->desc;
  }
  return 0;
}

// HDF5's most specific account of the last failure, or "" if it gave none. A failed system
// call is reported by the system's own words ("No space left on device"), which HDF5 buries in
// a line of file descriptors and buffer addresses.
std::string reason_text() {
  std::string text;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_DOWNWARD, innermost, &text);
  const std::string marker = "error message = '";
  const std::size_t start = text.find(marker);
  if (start != std::string::npos) {
    const std::size_t end = text.find('\'', start + marker.size());
    if (end != std::string::npos)
      return text.substr(start + marker.size(), end - start - marker.size());
  }
  return text;
}

// The same, as " (reason)", or "".
std::string reason() {
  const std::string text = reason_text();
  return text.empty() ? text : cat(" (", text, ")");
}

Handle checked(hid_t id, herr_t (*close)(hid_t), const std::string& what) {
  if (id < 0) throw std::runtime_error(cat("HDF5: cannot ", what));
  return Handle(id, close);
}

void check(herr_t status, const std::string& what) {
  if (status < 0) throw std::runtime_error(cat("HDF5: cannot ", what));
}

Handle variable_string_type() {
  Handle type = checked(H5Tcopy(H5T_C_S1), H5Tclose, "copy the string type");
  check(H5Tset_size(type.id(), H5T_VARIABLE), "make a variable-length string type");
  check(H5Tset_cset(type.id(), H5T_CSET_UTF8), "set the string character set");
  return type;
}

Handle fixed_string_type(std::size_t size) {
  Handle type = checked(H5Tcopy(H5T_C_S1), H5Tclose, "copy the string type");
  check(H5Tset_size(type.id(), size), "make a fixed-length string type");
  check(H5Tset_strpad(type.id(), H5T_STR_NULLTERM), "set the string padding");
  return type;
}

// Strings as evowalk writes them: fixed-length UTF-8, NUL-padded to the longest (never
// variable-length: those live in HDF5's global heap, which has no checksum, and a damaged heap
// crashes the library as it reads). Returns the type and the packed elements.
std::pair<Handle, std::vector<char>> packed_strings(const std::vector<std::string>& strings) {
  std::size_t size = 1;
  for (const auto& s : strings) size = std::max(size, s.size() + 1);
  Handle type = fixed_string_type(size);
  check(H5Tset_cset(type.id(), H5T_CSET_UTF8), "set the string character set");
  std::vector<char> packed(strings.size() * size, '\0');
  for (std::size_t k = 0; k < strings.size(); ++k) {
    std::copy(strings[k].begin(), strings[k].end(),
              packed.begin() + static_cast<std::ptrdiff_t>(k * size));
  }
  return {std::move(type), std::move(packed)};
}

Handle link_creation_plist(const std::string& what) {
  Handle lcpl = checked(H5Pcreate(H5P_LINK_CREATE), H5Pclose, what);
  check(H5Pset_create_intermediate_group(lcpl.id(), 1), what);
  return lcpl;
}

// Reads every string of a string dataset or attribute of type `file_type` and `count` elements;
// `read` performs the H5Dread or H5Aread into memory type and buffer.
template <typename Read>
std::vector<std::string> read_string_elements(hid_t file_type, hsize_t count, hid_t space,
                                              Read read) {
  std::vector<std::string> out;
  // HDF5 converts no strings between character sets, so memory takes the file's.
  const H5T_cset_t cset = H5Tget_cset(file_type);
  if (H5Tis_variable_str(file_type) > 0) {
    Handle type = variable_string_type();
    H5Tset_cset(type.id(), cset);
    std::vector<char*> pointers(count, nullptr);
    if (!read(type.id(), pointers.data())) return {};
    for (char* p : pointers) out.emplace_back(p != nullptr ? p : "");
    H5Dvlen_reclaim(type.id(), space, H5P_DEFAULT, pointers.data());
    return out;
  }
  const std::size_t size = H5Tget_size(file_type);
  Handle type = fixed_string_type(size + 1);
  H5Tset_cset(type.id(), cset);
  std::vector<char> buffer(count * (size + 1), '\0');
  if (!read(type.id(), buffer.data())) return {};
  for (hsize_t k = 0; k < count; ++k) out.emplace_back(buffer.data() + k * (size + 1));
  return out;
}

hsize_t element_count(hid_t space) {
  const hssize_t n = H5Sget_simple_extent_npoints(space);
  return n < 0 ? 0 : static_cast<hsize_t>(n);
}

}  // namespace

WriteError::WriteError(const std::string& file, const std::string& object,
                       const std::string& action, const std::string& reason)
    : std::runtime_error(cat(file, ": ", object.empty() ? "" : cat(object, ": "), action,
                             reason.empty() ? "" : cat(" (", reason, ")"))),
      object_(object),
      reason_(reason) {}

std::vector<hsize_t> Dataset::dims() {
  if (live_ && H5Drefresh(dset_.id()) < 0) fail_read("cannot refresh");
  Handle space(H5Dget_space(dset_.id()), H5Sclose);
  const int rank = space.id() < 0 ? -1 : H5Sget_simple_extent_ndims(space.id());
  if (rank < 0) fail_read("cannot read the extent");
  std::vector<hsize_t> dims(rank);
  H5Sget_simple_extent_dims(space.id(), dims.data(), nullptr);
  return dims;
}

void Dataset::resize(hsize_t rows) {
  Handle space(H5Dget_space(dset_.id()), H5Sclose);
  const int rank = space.id() < 0 ? -1 : H5Sget_simple_extent_ndims(space.id());
  if (rank < 1) fail_write(cat("cannot extend to ", rows, " rows"));
  std::vector<hsize_t> dims(rank);
  H5Sget_simple_extent_dims(space.id(), dims.data(), nullptr);
  dims[0] = rows;
  if (H5Dset_extent(dset_.id(), dims.data()) < 0) {
    fail_write(cat("cannot extend to ", rows, " rows"));
  }
}

void Dataset::write_rows_raw(hid_t type, hsize_t first, hsize_t count, const void* data) {
  const std::string what = cat("cannot write ", count, " rows at row ", first);
  Handle space(H5Dget_space(dset_.id()), H5Sclose);
  const int rank = space.id() < 0 ? -1 : H5Sget_simple_extent_ndims(space.id());
  if (rank < 1) fail_write(what);
  std::vector<hsize_t> start(rank, 0);
  std::vector<hsize_t> extent(rank);
  H5Sget_simple_extent_dims(space.id(), extent.data(), nullptr);
  start[0] = first;
  extent[0] = count;
  Handle memory(H5Screate_simple(rank, extent.data(), nullptr), H5Sclose);
  if (memory.id() < 0 ||
      H5Sselect_hyperslab(space.id(), H5S_SELECT_SET, start.data(), nullptr, extent.data(),
                          nullptr) < 0 ||
      H5Dwrite(dset_.id(), type, memory.id(), space.id(), H5P_DEFAULT, data) < 0) {
    fail_write(what);
  }
}

void Dataset::read_raw(hid_t type, const std::vector<hsize_t>& start,
                       const std::vector<hsize_t>& count, void* out) {
  const std::string what = "cannot read";
  Handle space(H5Dget_space(dset_.id()), H5Sclose);
  const int rank = space.id() < 0 ? -1 : H5Sget_simple_extent_ndims(space.id());
  if (rank != static_cast<int>(start.size()) || start.size() != count.size()) {
    fail_read(cat("cannot read: expected ", count.size(), " axes, found ", rank));
  }
  Handle memory(H5Screate_simple(rank, count.data(), nullptr), H5Sclose);
  if (memory.id() < 0 ||
      H5Sselect_hyperslab(space.id(), H5S_SELECT_SET, start.data(), nullptr, count.data(),
                          nullptr) < 0 ||
      H5Dread(dset_.id(), type, memory.id(), space.id(), H5P_DEFAULT, out) < 0) {
    fail_read(what);
  }
}

void Dataset::write_scalar_raw(hid_t type, const void* data) {
  if (H5Dwrite(dset_.id(), type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0) {
    fail_write("cannot write");
  }
}

void Dataset::read_scalar_raw(hid_t type, void* out) {
  Handle space(H5Dget_space(dset_.id()), H5Sclose);
  if (space.id() < 0 || H5Sget_simple_extent_npoints(space.id()) != 1) {
    fail_read("expected a single value");
  }
  if (H5Dread(dset_.id(), type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out) < 0) {
    fail_read("cannot read");
  }
}

void Dataset::write_fixed_string(const std::string& text) {
  Handle file_type(H5Dget_type(dset_.id()), H5Tclose);
  const std::size_t size = file_type.id() < 0 ? 0 : H5Tget_size(file_type.id());
  if (H5Tis_variable_str(file_type.id()) != 0 || text.size() >= size) {
    fail_write(cat("cannot store \"", text, "\" (", size, "-byte string)"));
  }
  std::vector<char> buffer(size, '\0');
  std::copy(text.begin(), text.end(), buffer.begin());
  write_scalar_raw(file_type.id(), buffer.data());
}

std::string Dataset::read_string() {
  std::vector<std::string> strings = read_strings();
  if (strings.size() != 1) fail_read(cat("expected one string, found ", strings.size()));
  return strings[0];
}

std::vector<std::string> Dataset::read_strings() {
  Handle type(H5Dget_type(dset_.id()), H5Tclose);
  Handle space(H5Dget_space(dset_.id()), H5Sclose);
  if (type.id() < 0 || space.id() < 0 || H5Tget_class(type.id()) != H5T_STRING) {
    fail_read("is not a string");
  }
  bool ok = true;
  auto strings =
      read_string_elements(type.id(), element_count(space.id()), space.id(), [&](hid_t t, void* b) {
        ok = H5Dread(dset_.id(), t, H5S_ALL, H5S_ALL, H5P_DEFAULT, b) >= 0;
        return ok;
      });
  if (!ok) fail_read("cannot read");
  return strings;
}

void Dataset::attribute(const std::string& name, const std::string& value) {
  const auto [type, packed] = packed_strings({value});
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle attr(H5Acreate2(dset_.id(), name.c_str(), type.id(), space.id(), H5P_DEFAULT, H5P_DEFAULT),
              H5Aclose);
  if (attr.id() < 0 || H5Awrite(attr.id(), type.id(), packed.data()) < 0) {
    fail_write(cat("cannot write attribute ", name));
  }
}

void Dataset::attribute(const std::string& name, const std::vector<std::string>& values) {
  const auto [type, packed] = packed_strings(values);
  const hsize_t size = values.size();
  Handle space(H5Screate_simple(1, &size, nullptr), H5Sclose);
  Handle attr(H5Acreate2(dset_.id(), name.c_str(), type.id(), space.id(), H5P_DEFAULT, H5P_DEFAULT),
              H5Aclose);
  if (attr.id() < 0 || H5Awrite(attr.id(), type.id(), packed.data()) < 0) {
    fail_write(cat("cannot write attribute ", name));
  }
}

void Dataset::attribute(const std::string& name, const std::vector<std::int64_t>& values) {
  const hsize_t size = values.size();
  Handle space(H5Screate_simple(1, &size, nullptr), H5Sclose);
  Handle attr(
      H5Acreate2(dset_.id(), name.c_str(), H5T_STD_I64LE, space.id(), H5P_DEFAULT, H5P_DEFAULT),
      H5Aclose);
  if (attr.id() < 0 || H5Awrite(attr.id(), H5T_NATIVE_INT64, values.data()) < 0) {
    fail_write(cat("cannot write attribute ", name));
  }
}

void Dataset::fail_write(const std::string& what) const {
  throw WriteError(file_, name_, what, reason_text());
}

void Dataset::fail_read(const std::string& what) const {
  throw InputError(cat(file_, ": ", name_, ": ", what, reason()));
}

File File::create(const std::string& path) {
  quiet();
  hid_t id = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (id < 0) throw std::runtime_error(cat(path, ": cannot create the HDF5 file"));
  return File(Handle(id, H5Fclose), path);
}

File File::create_latest(const std::string& path) {
  quiet();
  const std::string what = cat(path, ": cannot create the HDF5 file");
  Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  if (fapl.id() < 0 || H5Pset_libver_bounds(fapl.id(), H5F_LIBVER_LATEST, H5F_LIBVER_LATEST) < 0) {
    throw std::runtime_error(what);
  }
  hid_t id = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.id());
  if (id < 0) throw WriteError(path, "", "cannot create the HDF5 file", reason_text());
  return File(Handle(id, H5Fclose), path);
}

File File::open_swmr_write(const std::string& path) {
  quiet();
  const std::string what = cat(path, ": cannot open the HDF5 file for writing");
  Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  if (fapl.id() < 0 || H5Pset_libver_bounds(fapl.id(), H5F_LIBVER_LATEST, H5F_LIBVER_LATEST) < 0) {
    throw std::runtime_error(what);
  }
  // A reader that is opening the file (evowalk info, the analysis following a live run) holds
  // HDF5's file lock for a moment, and the writer's open fails with EAGAIN meanwhile: it tries
  // again for up to about 2 s.
  hid_t id = -1;
  std::string why;
  for (int attempt = 0; attempt < 100; ++attempt) {
    id = H5Fopen(path.c_str(), H5F_ACC_RDWR | H5F_ACC_SWMR_WRITE, fapl.id());
    if (id >= 0) break;
    why = reason();
    if (why.find("Resource temporarily unavailable") == std::string::npos) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (id < 0) throw std::runtime_error(cat(what, why));
  return File(Handle(id, H5Fclose), path);
}

File File::open_read(const std::string& path) {
  quiet();
  // A SWMR reader retries a metadata read whose checksum fails, in case the writer was
  // rewriting it, sleeping twice as long each time; HDF5's default of 100 attempts makes a
  // damaged file hang its reader for ever. kSwmrReadAttempts attempts wait about 30 ms in all.
  Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  if (fapl.id() < 0 || H5Pset_metadata_read_attempts(fapl.id(), kSwmrReadAttempts) < 0) {
    throw std::runtime_error(cat(path, ": cannot set up the HDF5 reader"));
  }
  hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDONLY | H5F_ACC_SWMR_READ, fapl.id());
  const bool live = id >= 0;
  // Files not in the latest format, or written without SWMR, refuse SWMR readers.
  if (!live) id = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (id < 0) throw InputError(cat(path, ": cannot open the HDF5 file", reason()));
  File file(Handle(id, H5Fclose), path, true, live);
  // HDF5 checks a file's size against its superblock only when it is not opened as a SWMR
  // reader; a truncated log would otherwise fail later, reading past its end.
  haddr_t eoa = 0;
  std::error_code error;
  const std::uintmax_t size = std::filesystem::file_size(path, error);
  if (H5Fget_eoa(id, &eoa) < 0 || error) {
    throw InputError(cat(path, ": cannot read the size of the HDF5 file", reason()));
  }
  if (size < eoa) {
    throw InputError(cat(path, ": the file is truncated (", size, " bytes, its superblock says ",
                         eoa, "): damaged or copied incompletely"));
  }
  return file;
}

bool File::is_hdf5(const std::string& path) {
  quiet();
  return H5Fis_hdf5(path.c_str()) > 0;
}

bool File::marked_open(const std::string& path) {
  quiet();
  // HDF5 1.10 refuses a plain read-only open of a file whose superblock marks it open for
  // writing, and has no call that reads the mark itself.
  const hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (id < 0) return true;
  H5Fclose(id);
  return false;
}

void File::write_raw(const std::string& name, hid_t type, const void* data,
                     const std::vector<hsize_t>& dims) {
  const std::string what = cat("write ", name, " to ", path_);
  Handle lcpl = link_creation_plist(what);
  Handle space =
      checked(dims.empty() ? H5Screate(H5S_SCALAR)
                           : H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr),
              H5Sclose, what);
  Handle dcpl = checked(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, what);
  hsize_t elements = 1;
  for (hsize_t d : dims) elements *= d;
  // Larger arrays are chunked and compressed; trajectories compress several times over.
  if (!dims.empty() && elements >= 4096 && dims[0] > 0) {
    std::vector<hsize_t> chunk = dims;
    hsize_t row = elements / dims[0];
    chunk[0] = std::max<hsize_t>(1, std::min<hsize_t>(dims[0], 65536 / std::max<hsize_t>(1, row)));
    check(H5Pset_chunk(dcpl.id(), static_cast<int>(chunk.size()), chunk.data()), what);
    check(H5Pset_deflate(dcpl.id(), 4), what);
  }
  Handle dset = checked(
      H5Dcreate2(file_.id(), name.c_str(), type, space.id(), lcpl.id(), dcpl.id(), H5P_DEFAULT),
      H5Dclose, what);
  check(H5Dwrite(dset.id(), type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), what);
}

void File::write(const std::string& name, const std::vector<double>& data,
                 const std::vector<hsize_t>& dims) {
  write_raw(name, H5T_NATIVE_DOUBLE, data.data(), dims);
}

void File::write(const std::string& name, const std::vector<std::int64_t>& data,
                 const std::vector<hsize_t>& dims) {
  write_raw(name, H5T_NATIVE_INT64, data.data(), dims);
}

void File::write(const std::string& name, const std::vector<std::int8_t>& data,
                 const std::vector<hsize_t>& dims) {
  write_raw(name, H5T_NATIVE_INT8, data.data(), dims);
}

void File::write_strings(const std::string& name, const std::vector<std::string>& strings) {
  const auto [type, packed] = packed_strings(strings);
  write_raw(name, type.id(), packed.data(), {strings.size()});
}

void File::write_string(const std::string& name, const std::string& text) {
  const auto [type, packed] = packed_strings({text});
  write_raw(name, type.id(), packed.data(), {});
}

void File::write_attribute(const std::string& name, hid_t type, const void* data) {
  const std::string what = cat("write attribute ", name, " to ", path_);
  Handle space = checked(H5Screate(H5S_SCALAR), H5Sclose, what);
  Handle attr =
      checked(H5Acreate2(file_.id(), name.c_str(), type, space.id(), H5P_DEFAULT, H5P_DEFAULT),
              H5Aclose, what);
  check(H5Awrite(attr.id(), type, data), what);
}

void File::attribute(const std::string& name, const std::string& value) {
  const auto [type, packed] = packed_strings({value});
  write_attribute(name, type.id(), packed.data());
}

void File::attribute(const std::string& name, double value) {
  write_attribute(name, H5T_NATIVE_DOUBLE, &value);
}

void File::attribute(const std::string& name, std::int64_t value) {
  write_attribute(name, H5T_NATIVE_INT64, &value);
}

void File::attribute(const std::string& name, std::uint64_t value) {
  write_attribute(name, H5T_NATIVE_UINT64, &value);
}

void File::close() {
  if (file_.close() < 0) throw WriteError(path_, "", "cannot close", reason_text());
}

void File::flush() {
  if (H5Fflush(file_.id(), H5F_SCOPE_GLOBAL) < 0) {
    throw WriteError(path_, "", "cannot flush", reason_text());
  }
}

Dataset File::create_extendible_raw(const std::string& name, hid_t type,
                                    const std::vector<hsize_t>& row, hsize_t chunk_rows,
                                    bool deflate) {
  const std::string what = cat(path_, ": ", name, ": cannot create the dataset");
  std::vector<hsize_t> dims = {0};
  dims.insert(dims.end(), row.begin(), row.end());
  std::vector<hsize_t> max_dims = dims;
  max_dims[0] = H5S_UNLIMITED;
  std::vector<hsize_t> chunk = dims;
  chunk[0] = std::max<hsize_t>(1, chunk_rows);
  const int rank = static_cast<int>(dims.size());
  Handle lcpl = link_creation_plist(what);
  Handle space(H5Screate_simple(rank, dims.data(), max_dims.data()), H5Sclose);
  Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  if (space.id() < 0 || dcpl.id() < 0 || H5Pset_chunk(dcpl.id(), rank, chunk.data()) < 0 ||
      (deflate && (H5Pset_shuffle(dcpl.id()) < 0 || H5Pset_deflate(dcpl.id(), 4) < 0))) {
    throw std::runtime_error(cat(what, reason()));
  }
  hid_t id =
      H5Dcreate2(file_.id(), name.c_str(), type, space.id(), lcpl.id(), dcpl.id(), H5P_DEFAULT);
  if (id < 0) throw std::runtime_error(cat(what, reason()));
  return Dataset(Handle(id, H5Dclose), path_, name, false);
}

Dataset File::create_scalar_raw(const std::string& name, hid_t type) {
  const std::string what = cat(path_, ": ", name, ": cannot create the dataset");
  Handle lcpl = link_creation_plist(what);
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  // Space allocated now: allocating it later would change the object header under SWMR.
  if (space.id() < 0 || dcpl.id() < 0 || H5Pset_alloc_time(dcpl.id(), H5D_ALLOC_TIME_EARLY) < 0) {
    throw std::runtime_error(cat(what, reason()));
  }
  hid_t id =
      H5Dcreate2(file_.id(), name.c_str(), type, space.id(), lcpl.id(), dcpl.id(), H5P_DEFAULT);
  if (id < 0) throw std::runtime_error(cat(what, reason()));
  return Dataset(Handle(id, H5Dclose), path_, name, false);
}

Dataset File::create_fixed_string(const std::string& name, std::size_t size,
                                  const std::string& text) {
  Handle type = fixed_string_type(size);
  Dataset d = create_scalar_raw(name, type.id());
  d.write_fixed_string(text);
  return d;
}

void File::start_swmr_write() {
  if (H5Fstart_swmr_write(file_.id()) < 0) {
    throw WriteError(path_, "", "cannot start SWMR writing", reason_text());
  }
}

Dataset File::open(const std::string& name) {
  hid_t id = exists(name) ? H5Dopen2(file_.id(), name.c_str(), H5P_DEFAULT) : H5I_INVALID_HID;
  if (id < 0) {
    const std::string message = cat(path_, ": ", name, ": cannot open the dataset", reason());
    if (reading_) throw InputError(message);
    throw std::runtime_error(message);
  }
  return Dataset(Handle(id, H5Dclose), path_, name, live_);
}

bool File::exists(const std::string& name) {
  // H5Lexists fails rather than answering when a group on the way is missing.
  for (std::size_t slash = name.find('/');; slash = name.find('/', slash + 1)) {
    const std::string prefix = name.substr(0, slash);
    if (H5Lexists(file_.id(), prefix.c_str(), H5P_DEFAULT) <= 0) return false;
    if (slash == std::string::npos) return true;
  }
}

bool File::has_attribute(const std::string& name) {
  return H5Aexists(file_.id(), name.c_str()) > 0;
}

Handle File::open_attribute(const std::string& name, H5T_class_t expected, const char* kind) {
  if (!has_attribute(name)) throw InputError(cat(path_, ": no attribute ", name));
  Handle attr(H5Aopen(file_.id(), name.c_str(), H5P_DEFAULT), H5Aclose);
  Handle type(attr.id() < 0 ? H5I_INVALID_HID : H5Aget_type(attr.id()), H5Tclose);
  Handle space(attr.id() < 0 ? H5I_INVALID_HID : H5Aget_space(attr.id()), H5Sclose);
  if (type.id() < 0 || space.id() < 0 || H5Tget_class(type.id()) != expected ||
      H5Sget_simple_extent_npoints(space.id()) != 1) {
    throw InputError(cat(path_, ": attribute ", name, " is not ", kind));
  }
  return attr;
}

std::string File::string_attribute(const std::string& name) {
  Handle attr = open_attribute(name, H5T_STRING, "a string");
  Handle type(H5Aget_type(attr.id()), H5Tclose);
  Handle space(H5Aget_space(attr.id()), H5Sclose);
  bool ok = true;
  auto strings = read_string_elements(type.id(), 1, space.id(), [&](hid_t t, void* b) {
    ok = H5Aread(attr.id(), t, b) >= 0;
    return ok;
  });
  if (!ok || strings.size() != 1) throw InputError(cat(path_, ": cannot read attribute ", name));
  return strings[0];
}

std::int64_t File::int_attribute(const std::string& name) {
  Handle attr = open_attribute(name, H5T_INTEGER, "an integer");
  std::int64_t value = 0;
  if (H5Aread(attr.id(), H5T_NATIVE_INT64, &value) < 0) {
    throw InputError(cat(path_, ": cannot read attribute ", name, reason()));
  }
  return value;
}

std::uint64_t File::uint_attribute(const std::string& name) {
  Handle attr = open_attribute(name, H5T_INTEGER, "an integer");
  std::uint64_t value = 0;
  if (H5Aread(attr.id(), H5T_NATIVE_UINT64, &value) < 0) {
    throw InputError(cat(path_, ": cannot read attribute ", name, reason()));
  }
  return value;
}

double File::double_attribute(const std::string& name) {
  Handle attr = open_attribute(name, H5T_FLOAT, "a number");
  double value = 0;
  if (H5Aread(attr.id(), H5T_NATIVE_DOUBLE, &value) < 0) {
    throw InputError(cat(path_, ": cannot read attribute ", name, reason()));
  }
  return value;
}

}  // namespace evowalk::h5
