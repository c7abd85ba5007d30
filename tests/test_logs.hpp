// Reading whole run logs in tests: every dataset and attribute as raw bytes, and the comparison of
// two logs that the determinism guarantee promises; launching the binary under mpiexec.
#pragma once

#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstdint>
#include <cstring>
#include <map>
#include <string>
#include <vector>

namespace evowalk::testing {

// Every dataset of an HDF5 file, by path, as raw bytes.
struct Dataset {
  std::vector<hsize_t> dims;
  std::vector<unsigned char> bytes;
  bool variable_string = false;
  std::string text;  // for string datasets: every element followed by a newline
};

// Every attribute of an HDF5 file, by "object path@attribute name" ("." is the root), as raw
// bytes (variable-length strings as their text, each followed by a NUL).
using Attributes = std::map<std::string, std::vector<unsigned char>>;

// A whole file: its datasets by path, and every attribute of every object.
struct Log : std::map<std::string, Dataset> {
  Attributes attributes;
};

// Opens `path` read-only; with `swmr`, as a SWMR reader, which also opens a log that a killed
// writer left marked open for writing (the plain reader refuses those).
inline hid_t open_for_reading(const std::string& path, bool swmr) {
  return H5Fopen(path.c_str(), swmr ? H5F_ACC_RDONLY | H5F_ACC_SWMR_READ : H5F_ACC_RDONLY,
                 H5P_DEFAULT);
}

inline Attributes read_attributes(const std::string& path, bool swmr = false);

inline Log read_all(const std::string& path, bool swmr = false) {
  Log out;
  hid_t file = open_for_reading(path, swmr);
  EXPECT_GE(file, 0) << path;
  if (file < 0) return out;
  std::vector<std::string> names;
  H5Ovisit2(
      file, H5_INDEX_NAME, H5_ITER_NATIVE,
      [](hid_t, const char* name, const H5O_info_t* info, void* data) -> herr_t {
        if (info->type == H5O_TYPE_DATASET) {
          static_cast<std::vector<std::string>*>(data)->push_back(name);
        }
        return 0;
      },
      &names, H5O_INFO_BASIC);
  for (const auto& name : names) {
    Dataset d;
    hid_t dset = H5Dopen2(file, name.c_str(), H5P_DEFAULT);
    hid_t space = H5Dget_space(dset);
    hid_t type = H5Dget_type(dset);
    const int rank = H5Sget_simple_extent_ndims(space);
    d.dims.assign(static_cast<std::size_t>(rank), 0);
    H5Sget_simple_extent_dims(space, d.dims.data(), nullptr);
    if (H5Tis_variable_str(type) > 0) {
      d.variable_string = true;
      hssize_t n = H5Sget_simple_extent_npoints(space);
      std::vector<char*> strings(static_cast<std::size_t>(n));
      H5Dread(dset, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, strings.data());
      for (char* s : strings) d.text += std::string(s) + '\n';
      H5Dvlen_reclaim(type, space, H5P_DEFAULT, strings.data());
    } else {
      d.bytes.resize(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)) *
                     H5Tget_size(type));
      H5Dread(dset, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, d.bytes.data());
      if (H5Tget_class(type) == H5T_STRING) {
        // Fixed-length strings: each element up to its first NUL, as variable ones are read.
        const std::size_t size = H5Tget_size(type);
        for (std::size_t at = 0; at + size <= d.bytes.size(); at += size) {
          const char* element = reinterpret_cast<const char*>(d.bytes.data() + at);
          d.text += std::string(element, strnlen(element, size)) + '\n';
        }
      }
    }
    H5Tclose(type);
    H5Sclose(space);
    H5Dclose(dset);
    out[name] = std::move(d);
  }
  H5Fclose(file);
  out.attributes = read_attributes(path, swmr);
  return out;
}

inline Attributes read_attributes(const std::string& path, bool swmr) {
  Attributes out;
  hid_t file = open_for_reading(path, swmr);
  EXPECT_GE(file, 0) << path;
  if (file < 0) return out;
  struct Visit {
    hid_t file;
    Attributes* out;
  } visit{file, &out};
  H5Ovisit2(
      file, H5_INDEX_NAME, H5_ITER_NATIVE,
      [](hid_t, const char* name, const H5O_info_t*, void* data) -> herr_t {
        auto* v = static_cast<Visit*>(data);
        hid_t object = H5Oopen(v->file, name, H5P_DEFAULT);
        const hsize_t count = static_cast<hsize_t>(H5Aget_num_attrs(object));
        for (hsize_t k = 0; k < count; ++k) {
          hid_t attr =
              H5Aopen_by_idx(object, ".", H5_INDEX_NAME, H5_ITER_INC, k, H5P_DEFAULT, H5P_DEFAULT);
          char attr_name[256] = {};
          H5Aget_name(attr, sizeof attr_name - 1, attr_name);
          hid_t type = H5Aget_type(attr);
          hid_t space = H5Aget_space(attr);
          const auto n = static_cast<std::size_t>(H5Sget_simple_extent_npoints(space));
          std::vector<unsigned char> bytes;
          if (H5Tis_variable_str(type) > 0) {
            std::vector<char*> strings(n);
            H5Aread(attr, type, strings.data());
            for (char* s : strings) bytes.insert(bytes.end(), s, s + std::strlen(s) + 1);
            H5Dvlen_reclaim(type, space, H5P_DEFAULT, strings.data());
          } else {
            bytes.resize(n * H5Tget_size(type));
            H5Aread(attr, type, bytes.data());
          }
          (*v->out)[std::string(name) + "@" + attr_name] = std::move(bytes);
          H5Sclose(space);
          H5Tclose(type);
          H5Aclose(attr);
        }
        H5Oclose(object);
        return 0;
      },
      &visit, H5O_INFO_BASIC);
  H5Fclose(file);
  return out;
}

template <typename T>
std::vector<T> values(const Dataset& d) {
  std::vector<T> v(d.bytes.size() / sizeof(T));
  std::memcpy(v.data(), d.bytes.data(), d.bytes.size());
  return v;
}

// What a log holds that no rerun reproduces, so that two runs of the same job differ in it: left
// out of expect_same_run.
// - Timing: generation/wall_seconds and generation/evaluation_seconds.
// - Provenance: the provenance dataset (hosts, ranks, threads, command line, start time) and the
//   root attributes evowalk_version and git_commit (the build that wrote the log: the reference
//   logs of tests/reference were written by an older one).
// No other attribute holds either, so every other attribute, of the root and of every dataset
// (units, the names of codes), must be the same bits.
inline bool is_timing_or_provenance(const std::string& dataset) {
  return dataset == "provenance" || dataset == "generation/wall_seconds" ||
         dataset == "generation/evaluation_seconds";
}
inline bool is_provenance_attribute(const std::string& attribute) {
  return attribute == ".@evowalk_version" || attribute == ".@git_commit";
}

// Every dataset and every attribute of two logs is the same bits, timing and provenance aside.
inline void expect_same_run(const Log& a, const Log& b) {
  ASSERT_GT(a.size(), 20u);
  EXPECT_EQ(a.size(), b.size());
  for (const auto& [name, data] : b) EXPECT_TRUE(a.count(name)) << "only in the second: " << name;
  for (const auto& [name, data] : a) {
    if (is_timing_or_provenance(name)) continue;
    ASSERT_TRUE(b.count(name)) << name;
    EXPECT_EQ(data.dims, b.at(name).dims) << name;
    EXPECT_EQ(data.bytes, b.at(name).bytes) << name;
    EXPECT_EQ(data.text, b.at(name).text) << name;
  }
  ASSERT_GE(a.attributes.size(), 8u);  // the root's schema, version, seed and counts at least
  for (const auto& [name, bytes] : b.attributes) {
    EXPECT_TRUE(a.attributes.count(name)) << "attribute only in the second: " << name;
  }
  for (const auto& [name, bytes] : a.attributes) {
    if (is_provenance_attribute(name)) continue;
    ASSERT_TRUE(b.attributes.count(name)) << "attribute " << name;
    EXPECT_EQ(bytes, b.attributes.at(name)) << "attribute " << name;
  }
}

// Leaves `path` as a writer killed between its last write and its close leaves it: marked open.
inline void open_for_writing_and_die(const std::string& path) {
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    const hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
    H5Pset_libver_bounds(fapl, H5F_LIBVER_LATEST, H5F_LIBVER_LATEST);
    const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR | H5F_ACC_SWMR_WRITE, fapl);
    if (file < 0) _exit(1);
    std::raise(SIGKILL);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
}

#ifdef EVOWALK_MPIEXEC  // defined for the tests that launch MPI runs
// mpiexec as root on a machine with fewer cores than ranks, OpenMP threads free to spread.
// Open MPI's plugins are unloaded at MPI_Finalize with memory still held, which LeakSanitizer
// cannot attribute (their frames are gone), so leak checking is off for MPI runs in the
// sanitizer build; every other check stays on.
inline std::string mpiexec(int ranks, const std::string& wrapper = "") {
  std::string command = "ASAN_OPTIONS=\"${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0\" ";
  command += "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 ";
  command += wrapper;
  command += " ";
  command += EVOWALK_MPIEXEC;
  command += " -n ";
  command += std::to_string(ranks);
  command += " --oversubscribe --bind-to none";
  return command;
}
#endif

}  // namespace evowalk::testing
