#include "h5.hpp"

#include <algorithm>
#include <stdexcept>

#include "text.hpp"

namespace evowalk::h5 {
namespace {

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

}  // namespace

File File::create(const std::string& path) {
  // Errors become exceptions with the path; HDF5's own stack trace would only repeat them.
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  hid_t id = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (id < 0) throw std::runtime_error(cat(path, ": cannot create the HDF5 file"));
  return File(Handle(id, H5Fclose), path);
}

void File::write_raw(const std::string& name, hid_t type, const void* data,
                     const std::vector<hsize_t>& dims) {
  const std::string what = cat("write ", name, " to ", path_);
  Handle lcpl = checked(H5Pcreate(H5P_LINK_CREATE), H5Pclose, what);
  check(H5Pset_create_intermediate_group(lcpl.id(), 1), what);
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
  std::vector<const char*> pointers;
  for (const auto& s : strings) pointers.push_back(s.c_str());
  Handle type = variable_string_type();
  write_raw(name, type.id(), pointers.data(), {strings.size()});
}

void File::write_string(const std::string& name, const std::string& text) {
  const char* pointer = text.c_str();
  Handle type = variable_string_type();
  write_raw(name, type.id(), &pointer, {});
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
  const char* pointer = value.c_str();
  Handle type = variable_string_type();
  write_attribute(name, type.id(), &pointer);
}

void File::attribute(const std::string& name, double value) {
  write_attribute(name, H5T_NATIVE_DOUBLE, &value);
}

void File::attribute(const std::string& name, std::int64_t value) {
  write_attribute(name, H5T_NATIVE_INT64, &value);
}

void File::flush() { check(H5Fflush(file_.id(), H5F_SCOPE_GLOBAL), cat("flush ", path_)); }

}  // namespace evowalk::h5
