// Reading whole run logs in tests: every dataset and attribute as raw bytes, the comparison of two
// logs that the determinism guarantee promises, and of the generations a log held before it was
// interrupted; launching the binary under mpiexec.
#pragma once

#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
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

// Complete generations in the run log at `path` now (its generations_completed): 0 while it does
// not exist or cannot be read. For polling a live run, it reads as a SWMR reader and takes no
// file lock: a reader that holds HDF5's lock at the instant a run opens its log to resume it
// makes that open fail (EAGAIN, "Resource temporarily unavailable"), and a test's polling must
// not cause what it tests.
inline std::int64_t generations_in(const std::string& path) {
  if (!std::filesystem::exists(path)) return 0;
  H5E_auto2_t report = nullptr;
  void* report_data = nullptr;
  H5Eget_auto2(H5E_DEFAULT, &report, &report_data);
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // a file being created is no error
  const hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_file_locking(fapl, false, true);
  H5Pset_metadata_read_attempts(fapl, 10);  // not HDF5's 100 retries, which take minutes
  hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY | H5F_ACC_SWMR_READ, fapl);
  if (file < 0) file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl);  // written without SWMR
  std::int64_t generations = 0;
  if (file >= 0) {
    const hid_t dataset = H5Dopen2(file, "generations_completed", H5P_DEFAULT);
    if (dataset < 0 ||
        H5Dread(dataset, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, &generations) < 0) {
      generations = 0;
    }
    if (dataset >= 0) H5Dclose(dataset);
    H5Fclose(file);
  }
  H5Pclose(fapl);
  H5Eset_auto2(H5E_DEFAULT, report, report_data);
  return generations;
}

template <typename T>
std::vector<T> values(const Dataset& d) {
  std::vector<T> v(d.bytes.size() / sizeof(T));
  std::memcpy(v.data(), d.bytes.data(), d.bytes.size());
  return v;
}

// Every island's archive after every complete generation of a log, rebuilt from archive/ as its
// readers must (every cell NaN, then each row in order) and laid out as algorithm/state held
// archives before they were logged as changes: values[(g * islands + i) * dims[2] + k].
struct ArchiveStates {
  std::vector<std::size_t> dims;  // generations, islands, the largest archive's values
  std::vector<double> values;
};

inline ArchiveStates archive_states(const std::map<std::string, Dataset>& log) {
  const auto changes = values<std::int64_t>(log.at("archive/changes"));
  const auto cells = values<std::int64_t>(log.at("algorithm/archive_cells"));
  const auto sizes = values<std::int64_t>(log.at("algorithm/archive_cell_size"));
  const auto cell = values<std::int64_t>(log.at("archive/cell"));
  const auto value = values<double>(log.at("archive/value"));
  const std::size_t width = log.at("archive/value").dims[1], islands = cells.size();
  std::size_t widest = 0;
  for (std::size_t i = 0; i < islands; ++i) {
    widest = std::max(widest, static_cast<std::size_t>(cells[i] * sizes[i]));
  }
  const std::size_t generations = changes.size() / islands;
  ArchiveStates out{{generations, islands, widest},
                    std::vector<double>(generations * islands * widest,
                                        std::numeric_limits<double>::quiet_NaN())};
  std::vector<double> now(islands * widest, std::numeric_limits<double>::quiet_NaN());
  std::size_t row = 0;
  for (std::size_t g = 0; g < generations; ++g) {
    for (std::size_t i = 0; i < islands; ++i) {
      for (std::int64_t k = 0; k < changes[g * islands + i]; ++k, ++row) {
        const auto c = static_cast<std::size_t>(cell[row] * sizes[i]);
        std::copy_n(value.begin() + static_cast<std::ptrdiff_t>(row * width), sizes[i],
                    now.begin() + static_cast<std::ptrdiff_t>(i * widest + c));
      }
    }
    std::copy(now.begin(), now.end(),
              out.values.begin() + static_cast<std::ptrdiff_t>(g * islands * widest));
  }
  return out;
}

// The values of `dataset` (doubles) at `start` along its first axes, whole along its last,
// changed in place by `change`: a damaged log.
inline void change_values(const std::string& log, const char* dataset, std::vector<hsize_t> start,
                          const std::function<void(std::vector<double>&)>& change) {
  const hid_t file = H5Fopen(log.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(file, 0) << log;
  const hid_t dset = H5Dopen2(file, dataset, H5P_DEFAULT);
  const hid_t space = H5Dget_space(dset);
  std::vector<hsize_t> dims(start.size()), count(start.size(), 1);
  ASSERT_EQ(H5Sget_simple_extent_ndims(space), static_cast<int>(start.size())) << dataset;
  H5Sget_simple_extent_dims(space, dims.data(), nullptr);
  ASSERT_LT(start[0], dims[0]) << dataset;
  count.back() = dims.back();
  start.back() = 0;
  H5Sselect_hyperslab(space, H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr);
  const hid_t memory = H5Screate_simple(static_cast<int>(count.size()), count.data(), nullptr);
  std::vector<double> values(dims.back());
  EXPECT_GE(H5Dread(dset, H5T_NATIVE_DOUBLE, memory, space, H5P_DEFAULT, values.data()), 0);
  change(values);
  EXPECT_GE(H5Dwrite(dset, H5T_NATIVE_DOUBLE, memory, space, H5P_DEFAULT, values.data()), 0);
  H5Sclose(memory);
  H5Sclose(space);
  H5Dclose(dset);
  H5Fclose(file);
}

// Row `row` of archive/value (one changed cell), changed by `change`.
inline void change_archive_row(const std::string& log, hsize_t row,
                               const std::function<void(std::vector<double>&)>& change) {
  change_values(log, "archive/value", {row, 0}, change);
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

// The number of complete generations a log says it holds (its generations_completed).
inline std::int64_t generations_of(const Log& log) {
  EXPECT_TRUE(log.count("generations_completed"));
  if (!log.count("generations_completed")) return 0;
  const auto& bytes = log.at("generations_completed").bytes;
  std::int64_t n = 0;
  EXPECT_EQ(bytes.size(), sizeof n);
  if (bytes.size() == sizeof n) std::memcpy(&n, bytes.data(), sizeof n);
  return n;
}

// Whether a dataset has a row per generation (its first axis): population/, generation/,
// scenario/ and algorithm/state. (migration/ has a row per migrant.)
inline bool has_generation_axis(const std::string& name) {
  for (const char* group : {"population/", "generation/", "scenario/"}) {
    if (name.rfind(group, 0) == 0) return true;
  }
  return name == "algorithm/state";
}

// `after` holds the first `generations` generations of `before` unchanged, bit for bit, timings
// included: every row of every dataset with a generation axis, and the migrations into them (the
// first rows of migration/, one per immigrant of those generations). A run that resumed `before`
// kept them; one that computed them again would have other wall times.
inline void expect_generations_kept(const Log& before, std::int64_t generations, const Log& after) {
  ASSERT_GT(generations, 0);
  ASSERT_TRUE(before.count("population/origin"));
  const auto rows = static_cast<std::size_t>(generations);
  int checked = 0;
  for (const auto& [name, data] : before) {
    if (!has_generation_axis(name)) continue;
    SCOPED_TRACE(name);
    ASSERT_TRUE(after.count(name));
    const Dataset& kept = after.at(name);
    ASSERT_FALSE(data.dims.empty());
    ASSERT_GE(data.dims[0], rows);
    ASSERT_GE(kept.dims[0], rows);
    EXPECT_EQ(std::vector<hsize_t>(data.dims.begin() + 1, data.dims.end()),
              std::vector<hsize_t>(kept.dims.begin() + 1, kept.dims.end()));
    const std::size_t row_bytes = data.bytes.size() / data.dims[0];
    ASSERT_GE(kept.bytes.size(), rows * row_bytes);
    EXPECT_TRUE(
        std::equal(data.bytes.begin(), data.bytes.begin() + rows * row_bytes, kept.bytes.begin()))
        << "the first " << generations << " generations changed";
    ++checked;
  }
  EXPECT_GT(checked, 20);
  EXPECT_TRUE(before.count("generation/wall_seconds"));
  // The migrations: one row per immigrant (origin 3) of the kept generations, in order.
  const Dataset& origin = before.at("population/origin");
  const std::size_t per_generation = origin.bytes.size() / origin.dims[0];
  const auto migrants = static_cast<std::size_t>(std::count(
      origin.bytes.begin(), origin.bytes.begin() + rows * per_generation, std::uint8_t{3}));
  for (const auto& [name, data] : before) {
    if (name.rfind("migration/", 0) != 0) continue;
    SCOPED_TRACE(name);
    ASSERT_TRUE(after.count(name));
    const std::size_t size =
        data.dims.empty() || data.dims[0] == 0 ? 8 : data.bytes.size() / data.dims[0];
    ASSERT_GE(data.bytes.size(), migrants * size);
    ASSERT_GE(after.at(name).bytes.size(), migrants * size);
    EXPECT_TRUE(std::equal(data.bytes.begin(), data.bytes.begin() + migrants * size,
                           after.at(name).bytes.begin()))
        << "a migration into the first " << generations << " generations changed";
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
