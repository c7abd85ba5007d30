// The run log: written through RunLog, read back both through the C API and the readers.
#include "runlog.hpp"

#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/wait.h>

#include <unistd.h>

#include <bit>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "recorder.hpp"
#include "runlog_format.hpp"
#include "test_logs.hpp"
#include "test_support.hpp"

namespace {

using evowalk::EvalResult;
using evowalk::GenerationRecord;
using evowalk::InputError;
using evowalk::RunHeader;
using evowalk::RunLog;
using evowalk::RunStatus;
using evowalk::Termination;
using evowalk::testing::error_of;

constexpr int kIslands = 2;
constexpr int kPopulation = 3;
constexpr int kGenes = 4;
constexpr int kRows = kIslands * kPopulation;
constexpr int kGenerations = 3;
constexpr std::uint64_t kSeed = 0xFEDCBA9876543210ULL;  // above the int64 range on purpose

using evowalk::testing::bits;

// A quiet NaN with a payload, to show the log keeps every bit.
const double kPayloadNaN = std::bit_cast<double>(std::uint64_t{0x7ff8000000000123ULL});

RunHeader header() {
  RunHeader h;
  h.job_text = "[run]\nname = \"runlog\"\nseed = 7\n";
  h.provenance_json = R"({"hosts":["here"],"ranks":1})";
  h.seed = kSeed;
  h.islands = kIslands;
  h.population = kPopulation;
  h.genes.genes = {{"gain", "N m", -1.5, 2.5},
                   {"phase", "rad", 0, 6.25},
                   {"offset", "deg", -30, 30},
                   {"leg_order", "", 0, 3}};
  return h;
}

// Fitness of row (island-major) in each generation: the global best 0.9 first appears at
// generation 1, island 1, index 2, and again (a tie) in generation 2; NaN must never win.
const double kFitness[kGenerations][kRows] = {
    {0.10, 0.20, 0.30, 0.15, 0.25, 0.05},
    {0.40, 0.35, 0.20, 0.10, 0.50, 0.90},
    {0.30, 0.90, std::numeric_limits<double>::quiet_NaN(), 0.90, 0.60, 0.70},
};

// Generation g with a distinct value in every field of every row.
GenerationRecord record(int g) {
  GenerationRecord r;
  r.generation = g;
  r.genomes.resize(kRows, kGenes);
  for (int row = 0; row < kRows; ++row) {
    for (int k = 0; k < kGenes; ++k) r.genomes(row, k) = g * 1000 + row * 10 + k + 0.25;
    EvalResult e;
    e.fitness = kFitness[g][row];
    e.valid = row != 4;
    e.termination = Termination((g + row) % 4);
    e.distance = 100.0 * g + row + 0.5;
    e.speed = 0.01 * g + 0.001 * row;
    e.sim_time = 60.0 + g + row / 8.0;
    e.steps = 1000000007LL * g + row;
    for (int leg = 0; leg < evowalk::kLegs; ++leg)
      e.leg_activity[leg] = 10.0 * leg + g + row / 16.0;
    e.mean_height = 0.5 + g / 32.0 + row / 64.0;
    e.min_height = 0.25 - row / 128.0;
    e.mean_tilt = 3.0 + g + row;
    e.max_tilt = row == 3 ? kPayloadNaN : 20.0 + g + row;
    e.energy = 1e6 * g + row;
    e.cost_of_transport = row == 0 ? std::numeric_limits<double>::infinity() : 1.0 / (row + g + 1);
    e.max_limit_excess = row == 5 ? -0.0 : 0.5 * row;
    r.results.push_back(e);
    // Every origin but migrant (3) in generation 0, which has no migrations: one row of the
    // migration table per immigrant.
    r.origin.push_back(static_cast<std::int8_t>(g == 0 ? row % 3 : (g + row) % 4));
    r.parents.push_back(g == 0 ? std::array<std::int64_t, 2>{-1, -1}
                               : std::array<std::int64_t, 2>{row, 100 * g + row});
  }
  if (g == 1) r.genomes(0, 0) = -0.0;
  if (g == 2) r.genomes(1, 1) = std::numeric_limits<double>::denorm_min();
  r.island_best = {g + 0.5, g + 0.75};
  r.island_mean = {g + 0.125, g + 0.375};
  r.best_fitness = g == 0 ? 0.30 : 0.90;
  r.evaluations = 6 - g;
  r.wall_seconds = 1.5 + g;
  r.evaluation_seconds = 1.25 + g;
  if (g == 1) r.migrations.push_back({1, 0, 2, 1, 0, 0.30});
  if (g == 2) {
    r.migrations.push_back({2, 1, 2, 0, 1, 0.90});
    r.migrations.push_back({2, 0, 0, 1, 2, 0.40});
  }
  return r;
}

// Writes generations 0 .. n-1 and sets the status to complete.
void write_log(const std::string& path, int n = kGenerations) {
  RunLog log = RunLog::create(path, header());
  for (int g = 0; g < n; ++g) log.append(record(g));
  log.set_status(RunStatus::kComplete);
}

void expect_same(const EvalResult& a, const EvalResult& b, const std::string& where) {
  EXPECT_EQ(bits(a.fitness), bits(b.fitness)) << where;
  EXPECT_EQ(a.valid, b.valid) << where;
  EXPECT_EQ(a.termination, b.termination) << where;
  EXPECT_EQ(bits(a.distance), bits(b.distance)) << where;
  EXPECT_EQ(bits(a.speed), bits(b.speed)) << where;
  EXPECT_EQ(bits(a.sim_time), bits(b.sim_time)) << where;
  EXPECT_EQ(a.steps, b.steps) << where;
  for (int leg = 0; leg < evowalk::kLegs; ++leg) {
    EXPECT_EQ(bits(a.leg_activity[leg]), bits(b.leg_activity[leg])) << where;
  }
  EXPECT_EQ(bits(a.mean_height), bits(b.mean_height)) << where;
  EXPECT_EQ(bits(a.min_height), bits(b.min_height)) << where;
  EXPECT_EQ(bits(a.mean_tilt), bits(b.mean_tilt)) << where;
  EXPECT_EQ(bits(a.max_tilt), bits(b.max_tilt)) << where;
  EXPECT_EQ(bits(a.energy), bits(b.energy)) << where;
  EXPECT_EQ(bits(a.cost_of_transport), bits(b.cost_of_transport)) << where;
  EXPECT_EQ(bits(a.max_limit_excess), bits(b.max_limit_excess)) << where;
}

void expect_same(const GenerationRecord& a, const GenerationRecord& b) {
  const std::string where = "generation " + std::to_string(b.generation);
  EXPECT_EQ(a.generation, b.generation);
  ASSERT_EQ(a.genomes.rows(), b.genomes.rows()) << where;
  ASSERT_EQ(a.genomes.cols(), b.genomes.cols()) << where;
  for (Eigen::Index row = 0; row < a.genomes.rows(); ++row) {
    for (Eigen::Index k = 0; k < a.genomes.cols(); ++k) {
      EXPECT_EQ(bits(a.genomes(row, k)), bits(b.genomes(row, k))) << where;
    }
  }
  ASSERT_EQ(a.results.size(), b.results.size()) << where;
  for (std::size_t j = 0; j < a.results.size(); ++j) {
    expect_same(a.results[j], b.results[j], where + " row " + std::to_string(j));
  }
  EXPECT_EQ(a.origin, b.origin) << where;
  EXPECT_EQ(a.parents, b.parents) << where;
  EXPECT_EQ(a.island_best, b.island_best) << where;
  EXPECT_EQ(a.island_mean, b.island_mean) << where;
  EXPECT_EQ(bits(a.best_fitness), bits(b.best_fitness)) << where;
  EXPECT_EQ(a.evaluations, b.evaluations) << where;
  EXPECT_EQ(bits(a.wall_seconds), bits(b.wall_seconds)) << where;
  EXPECT_EQ(bits(a.evaluation_seconds), bits(b.evaluation_seconds)) << where;
  ASSERT_EQ(a.migrations.size(), b.migrations.size()) << where;
  for (std::size_t k = 0; k < a.migrations.size(); ++k) {
    const auto& x = a.migrations[k];
    const auto& y = b.migrations[k];
    EXPECT_EQ(x.generation, y.generation) << where;
    EXPECT_EQ(x.source_island, y.source_island) << where;
    EXPECT_EQ(x.source_index, y.source_index) << where;
    EXPECT_EQ(x.target_island, y.target_island) << where;
    EXPECT_EQ(x.target_index, y.target_index) << where;
    EXPECT_EQ(bits(x.fitness), bits(y.fitness)) << where;
  }
}

// Direct C-API access, independent of the module under test.
class Raw {
 public:
  explicit Raw(const std::string& path, unsigned flags = H5F_ACC_RDONLY)
      : id_(H5Fopen(path.c_str(), flags, H5P_DEFAULT)) {}
  ~Raw() {
    if (id_ >= 0) H5Fclose(id_);
  }
  Raw(const Raw&) = delete;
  Raw& operator=(const Raw&) = delete;
  hid_t id() const { return id_; }

  bool exists(const std::string& name) const {
    std::size_t slash = 0;
    while ((slash = name.find('/', slash + 1)) != std::string::npos) {
      if (H5Lexists(id_, name.substr(0, slash).c_str(), H5P_DEFAULT) <= 0) return false;
    }
    return H5Lexists(id_, name.c_str(), H5P_DEFAULT) > 0;
  }

  std::vector<hsize_t> dims(const std::string& name, std::vector<hsize_t>* max_dims = nullptr) {
    hid_t d = H5Dopen2(id_, name.c_str(), H5P_DEFAULT);
    hid_t s = H5Dget_space(d);
    std::vector<hsize_t> out(static_cast<std::size_t>(std::max(0, H5Sget_simple_extent_ndims(s))));
    std::vector<hsize_t> max(out.size());
    H5Sget_simple_extent_dims(s, out.data(), max.data());
    if (max_dims != nullptr) *max_dims = max;
    H5Sclose(s);
    H5Dclose(d);
    return out;
  }

  template <typename T>
  std::vector<T> read(const std::string& name, hid_t memory_type) {
    std::vector<hsize_t> d = dims(name);
    hsize_t n = 1;
    for (hsize_t x : d) n *= x;
    std::vector<T> out(n);
    hid_t dset = H5Dopen2(id_, name.c_str(), H5P_DEFAULT);
    EXPECT_GE(H5Dread(dset, memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()), 0) << name;
    H5Dclose(dset);
    return out;
  }

  // A string dataset or root attribute (`attribute` true), fixed or variable length.
  std::vector<std::string> strings(const std::string& name, bool attribute = false) {
    hid_t obj = attribute ? H5Aopen(id_, name.c_str(), H5P_DEFAULT)
                          : H5Dopen2(id_, name.c_str(), H5P_DEFAULT);
    return strings_of(obj, attribute);
  }

  // A string attribute `attr` of dataset `name`.
  std::vector<std::string> attribute_strings(const std::string& name, const std::string& attr) {
    hid_t dset = H5Dopen2(id_, name.c_str(), H5P_DEFAULT);
    hid_t a = H5Aopen(dset, attr.c_str(), H5P_DEFAULT);
    H5Dclose(dset);
    return strings_of(a, true);
  }

  template <typename T>
  T attribute(const std::string& name, hid_t memory_type) {
    T value{};
    hid_t a = H5Aopen(id_, name.c_str(), H5P_DEFAULT);
    EXPECT_GE(H5Aread(a, memory_type, &value), 0) << name;
    H5Aclose(a);
    return value;
  }

 private:
  static std::vector<std::string> strings_of(hid_t obj, bool attribute) {
    EXPECT_GE(obj, 0);
    hid_t type = attribute ? H5Aget_type(obj) : H5Dget_type(obj);
    hid_t space = attribute ? H5Aget_space(obj) : H5Dget_space(obj);
    const auto n = static_cast<std::size_t>(H5Sget_simple_extent_npoints(space));
    std::vector<std::string> out;
    hid_t memory = H5Tcopy(H5T_C_S1);
    H5Tset_cset(memory, H5Tget_cset(type));
    if (H5Tis_variable_str(type) > 0) {
      H5Tset_size(memory, H5T_VARIABLE);
      std::vector<char*> p(n);
      attribute ? H5Aread(obj, memory, p.data())
                : H5Dread(obj, memory, H5S_ALL, H5S_ALL, H5P_DEFAULT, p.data());
      for (char* s : p) out.emplace_back(s);
      H5Dvlen_reclaim(memory, space, H5P_DEFAULT, p.data());
    } else {
      const std::size_t size = H5Tget_size(type) + 1;
      H5Tset_size(memory, size);
      std::vector<char> buf(n * size);
      attribute ? H5Aread(obj, memory, buf.data())
                : H5Dread(obj, memory, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data());
      for (std::size_t k = 0; k < n; ++k) out.emplace_back(buf.data() + k * size);
    }
    H5Tclose(memory);
    H5Sclose(space);
    H5Tclose(type);
    attribute ? H5Aclose(obj) : H5Dclose(obj);
    return out;
  }

  hid_t id_;
};

// The file's storage type of a dataset.
struct TypeInfo {
  H5T_class_t cls;
  std::size_t size;
  H5T_sign_t sign;  // integers only
  H5T_order_t order;
  bool variable_string;
};

TypeInfo type_of(hid_t file, const std::string& name) {
  hid_t d = H5Dopen2(file, name.c_str(), H5P_DEFAULT);
  hid_t t = H5Dget_type(d);
  TypeInfo info{H5Tget_class(t), H5Tget_size(t), H5T_SGN_ERROR, H5Tget_order(t), false};
  if (info.cls == H5T_INTEGER) info.sign = H5Tget_sign(t);
  if (info.cls == H5T_STRING) info.variable_string = H5Tis_variable_str(t) > 0;
  H5Tclose(t);
  H5Dclose(d);
  return info;
}

struct Storage {
  std::vector<hsize_t> chunk;
  bool deflate;
};

Storage storage_of(hid_t file, const std::string& name) {
  hid_t d = H5Dopen2(file, name.c_str(), H5P_DEFAULT);
  hid_t p = H5Dget_create_plist(d);
  Storage s{{}, false};
  if (H5Pget_layout(p) == H5D_CHUNKED) {
    s.chunk.resize(8);
    s.chunk.resize(static_cast<std::size_t>(H5Pget_chunk(p, 8, s.chunk.data())));
  }
  for (int f = 0; f < H5Pget_nfilters(p); ++f) {
    unsigned flags = 0;
    std::size_t n = 0;
    unsigned config = 0;
    if (H5Pget_filter2(p, static_cast<unsigned>(f), &flags, &n, nullptr, 0, nullptr, &config) ==
        H5Z_FILTER_DEFLATE) {
      s.deflate = true;
    }
  }
  H5Pclose(p);
  H5Dclose(d);
  return s;
}

std::string read_status(const std::string& path) {
  Raw f(path, H5F_ACC_RDONLY | H5F_ACC_SWMR_READ);
  auto s = f.strings("status");
  return s.size() == 1 ? s[0] : "(not one string)";
}

std::int64_t read_completed(const std::string& path) {
  Raw f(path, H5F_ACC_RDONLY | H5F_ACC_SWMR_READ);
  auto v = f.read<std::int64_t>("generations_completed", H5T_NATIVE_INT64);
  return v.size() == 1 ? v[0] : -1;
}

class RunLogTest : public ::testing::Test {
 protected:
  void SetUp() override { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }
  std::string path(const std::string& name) const { return dir_.path(name); }
  evowalk::testing::ScratchDir dir_;
};

// Every per-individual metric dataset the layout promises, by name.
const std::vector<std::string> kRealMetrics = {"fitness",
                                               "distance",
                                               "speed",
                                               "sim_time",
                                               "leg_activity_front_left",
                                               "leg_activity_front_right",
                                               "leg_activity_hind_left",
                                               "leg_activity_hind_right",
                                               "mean_height",
                                               "min_height",
                                               "mean_tilt",
                                               "max_tilt",
                                               "energy",
                                               "cost_of_transport",
                                               "max_limit_excess"};

TEST_F(RunLogTest, EveryDatasetHasItsShapeTypeAndChunking) {
  const std::string file = path("run.h5");
  write_log(file);
  Raw f(file);
  ASSERT_GE(f.id(), 0) << "a closed log opens without SWMR";
  const hsize_t g = kGenerations, i = kIslands, p = kPopulation, k = kGenes;
  struct Expected {
    std::string name;
    H5T_class_t cls;
    std::size_t size;
    std::vector<hsize_t> dims;
    bool per_generation;  // extendible along g, one generation per chunk
  };
  std::vector<Expected> expected = {
      {"population/genome", H5T_FLOAT, 8, {g, i, p, k}, true},
      {"population/steps", H5T_INTEGER, 8, {g, i, p}, true},
      {"population/termination", H5T_INTEGER, 1, {g, i, p}, true},
      {"population/valid", H5T_INTEGER, 1, {g, i, p}, true},
      {"population/origin", H5T_INTEGER, 1, {g, i, p}, true},
      {"population/parents", H5T_INTEGER, 8, {g, i, p, 2}, true},
      {"generation/best_fitness", H5T_FLOAT, 8, {g}, true},
      {"generation/island_best", H5T_FLOAT, 8, {g, i}, true},
      {"generation/island_mean", H5T_FLOAT, 8, {g, i}, true},
      {"generation/evaluations", H5T_INTEGER, 8, {g}, true},
      {"generation/wall_seconds", H5T_FLOAT, 8, {g}, true},
      {"generation/evaluation_seconds", H5T_FLOAT, 8, {g}, true},
      {"genome/lower", H5T_FLOAT, 8, {k}, false},
      {"genome/upper", H5T_FLOAT, 8, {k}, false},
      {"generations_completed", H5T_INTEGER, 8, {}, false},
  };
  for (const auto& m : kRealMetrics) {
    expected.push_back({"population/" + m, H5T_FLOAT, 8, {g, i, p}, true});
  }
  for (const char* c :
       {"generation", "source_island", "source_index", "target_island", "target_index"}) {
    expected.push_back({std::string("migration/") + c, H5T_INTEGER, 8, {3}, false});
  }
  expected.push_back({"migration/fitness", H5T_FLOAT, 8, {3}, false});

  for (const auto& e : expected) {
    ASSERT_TRUE(f.exists(e.name)) << e.name;
    std::vector<hsize_t> max_dims;
    EXPECT_EQ(f.dims(e.name, &max_dims), e.dims) << e.name;
    const TypeInfo t = type_of(f.id(), e.name);
    EXPECT_EQ(t.cls, e.cls) << e.name;
    EXPECT_EQ(t.size, e.size) << e.name;
    EXPECT_EQ(t.order, H5T_ORDER_LE) << e.name;
    if (e.cls == H5T_INTEGER) {
      EXPECT_EQ(t.sign, H5T_SGN_2) << e.name;
    }
    const Storage s = storage_of(f.id(), e.name);
    if (e.per_generation || e.name.starts_with("migration/")) {
      ASSERT_FALSE(max_dims.empty()) << e.name;
      EXPECT_EQ(max_dims[0], H5S_UNLIMITED) << e.name;
      EXPECT_TRUE(s.deflate) << e.name;
      ASSERT_EQ(s.chunk.size(), e.dims.size()) << e.name;
      for (std::size_t a = 1; a < e.dims.size(); ++a) EXPECT_EQ(s.chunk[a], e.dims[a]) << e.name;
    }
    if (e.per_generation) {
      EXPECT_EQ(s.chunk[0], 1u) << e.name;
    }
  }
  // Strings: fixed-length scalars (no variable-length ones: HDF5 keeps those in its global
  // heap, which has no checksum, and crashes on a damaged one), the names arrays likewise.
  for (const char* name : {"job", "provenance", "genome/name", "genome/unit"}) {
    EXPECT_EQ(type_of(f.id(), name).cls, H5T_STRING) << name;
    EXPECT_FALSE(type_of(f.id(), name).variable_string) << name;
  }
  for (const char* name : {"job", "provenance"}) EXPECT_TRUE(f.dims(name).empty()) << name;
  EXPECT_EQ(type_of(f.id(), "status").cls, H5T_STRING);
  EXPECT_FALSE(type_of(f.id(), "status").variable_string);
  EXPECT_TRUE(f.dims("status").empty());
  EXPECT_EQ(f.dims("genome/name"), std::vector<hsize_t>{k});
  // SWMR needs the latest file format: superblock version 2 or later.
  H5F_info2_t info;
  ASSERT_GE(H5Fget_info2(f.id(), &info), 0);
  EXPECT_GE(info.super.version, 2u);
}

// Every dataset of the file at `path`, by name.
std::set<std::string> dataset_names(const std::string& path) {
  Raw f(path);
  std::set<std::string> names;
  H5Ovisit2(
      f.id(), H5_INDEX_NAME, H5_ITER_NATIVE,
      [](hid_t, const char* name, const H5O_info_t* info, void* out) -> herr_t {
        if (info->type == H5O_TYPE_DATASET) static_cast<std::set<std::string>*>(out)->insert(name);
        return 0;
      },
      &names, H5O_INFO_BASIC);
  return names;
}

// The datasets log_datasets() says a log of that shape holds.
std::set<std::string> table_names(const evowalk::LogShape& shape) {
  std::set<std::string> names;
  for (const evowalk::LogDataset& d : evowalk::log_datasets()) {
    if (evowalk::log_holds(d, shape)) names.insert(d.name);
  }
  return names;
}

// A log of that many scenarios, with or without a state besides an archive, and with or without
// an archive.
evowalk::LogShape shape_of(hsize_t scenarios, bool state, bool archive = false,
                           evowalk::GenomePolicy policy = evowalk::GenomePolicy::kAll) {
  evowalk::LogShape shape;
  shape.scenarios = scenarios;
  shape.state_width = state ? 1 : 0;
  shape.archive_width = archive ? 1 : 0;
  shape.genome_policy = policy;
  return shape;
}

TEST_F(RunLogTest, TheLogHoldsTheDatasetsOfTheTableAndNoOther) {
  const std::string plain = path("plain.h5");
  write_log(plain);
  EXPECT_EQ(dataset_names(plain), table_names(shape_of(1, false)));

  // Two scenarios and a state on island 0 only: the scenario/ and algorithm/ groups too.
  constexpr int kScenarios = 2;
  RunHeader h = header();
  h.scenarios = kScenarios;
  h.algorithms = {"cmaes", "ga"};
  h.state_sizes = {3, 0};
  const std::string full = path("full.h5");
  {
    RunLog log = RunLog::create(full, h);
    for (int g = 0; g < kGenerations; ++g) {
      GenerationRecord r = record(g);
      for (const EvalResult& e : r.results)
        r.scenario_results.insert(r.scenario_results.end(), kScenarios, e);
      r.scenario_seed = {11u + g, 12u + g};
      r.scenario_friction = {0.5, 1.5};
      r.scenario_mass = {1.0, 2.0};
      r.algorithm_state = {{0.25 + g, 0.5, 0.75}, {}};
      log.append(r);
    }
    log.set_status(RunStatus::kComplete);
  }
  EXPECT_EQ(dataset_names(full), table_names(shape_of(kScenarios, true)));
  EXPECT_EQ(evowalk::read_generation(full, 2).algorithm_state[0],
            (std::vector<double>{2.25, 0.5, 0.75}));
  EXPECT_EQ(evowalk::read_generation(full, 1).scenario_seed, (std::vector<std::uint64_t>{12, 13}));
}

// An island's archive (here 4 cells of 2 values after 1 value of other state) is logged as the
// cells each generation changed, in archive/, and read back whole after every generation, also
// from a log rewritten to resume, which then goes on logging only what changes.
TEST_F(RunLogTest, AnArchiveIsLoggedAsTheCellsEachGenerationChanged) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  RunHeader h = header();
  h.algorithms = {"map_elites", "ga"};
  h.state_sizes = {1 + 4 * 2, 0};
  h.archives = {{4, 2}, {}};
  std::vector<std::vector<double>> states = {{0.5, kNaN, kNaN, 1, 2, kNaN, kNaN, kNaN, kNaN}};
  states.push_back(states.back());
  states.back()[0] = 0.25;
  states.back()[7] = 3, states.back()[8] = 4;  // cell 3
  states.push_back(states.back());
  states.back()[3] = 5, states.back()[4] = -0.0;  // cell 1 again, and only a sign bit apart
  const std::string file = path("archive.h5");
  const auto write = [&](RunLog& log, int from) {
    for (int g = from; g < kGenerations; ++g) {
      GenerationRecord r = record(g);
      r.algorithm_state = {states[static_cast<std::size_t>(g)], {}};
      log.append(r);
    }
  };
  {
    RunLog log = RunLog::create(file, h);
    write(log, 0);
  }
  EXPECT_EQ(dataset_names(file), table_names(shape_of(1, true, true)));
  const auto expect_archive = [&](const std::string& at) {
    const auto a = evowalk::testing::read_all(at);
    using evowalk::testing::values;
    EXPECT_EQ(values<std::int64_t>(a.at("archive/changes")),
              (std::vector<std::int64_t>{1, 0, 1, 0, 1, 0}));
    EXPECT_EQ(values<std::int64_t>(a.at("archive/cell")), (std::vector<std::int64_t>{1, 3, 1}));
    EXPECT_EQ(values<std::int64_t>(a.at("archive/generation")),
              (std::vector<std::int64_t>{0, 1, 2}));
    EXPECT_EQ(values<double>(a.at("algorithm/state")).size(), kGenerations * 2u);
    for (int g = 0; g < kGenerations; ++g) {
      const auto read = evowalk::read_generation(at, g).algorithm_state;
      const auto& written = states[static_cast<std::size_t>(g)];
      ASSERT_EQ(read[0].size(), written.size());
      EXPECT_EQ(std::memcmp(read[0].data(), written.data(), sizeof(double) * written.size()), 0)
          << g;
      EXPECT_TRUE(read[1].empty());
    }
  };
  expect_archive(file);
  {
    RunLog log = RunLog::resume(file, h, 1);
    write(log, 1);
  }
  expect_archive(file);
}

// Row r of generation g under the test's genome policy: stored where (g + r) % 3 == 0,
// regenerable ("keys") or dropped ("elites") elsewhere.
std::vector<std::int8_t> kept_codes(int g, evowalk::GenomePolicy policy) {
  using evowalk::GenomeKept;
  std::vector<std::int8_t> codes;
  for (int row = 0; row < kRows; ++row) {
    const GenomeKept other =
        policy == evowalk::GenomePolicy::kKeys ? GenomeKept::kRegenerable : GenomeKept::kDropped;
    codes.push_back(static_cast<std::int8_t>((g + row) % 3 == 0 ? GenomeKept::kStored : other));
  }
  return codes;
}

// Under "keys" and "elites" the log holds the table's datasets for that policy: the stored
// genomes in kept/, NaN for the others when read back (but latest/'s last two generations,
// whole), and every fitness; read_genome refuses a genome it does not store, and a kept/ row
// whose coordinates are not its own is refused as damage. A compact record (the stored rows
// alone, as the run gives it under "keys") is logged as the whole one.
TEST_F(RunLogTest, AGenomePolicyStoresTheKeptGenomesAndRefusesTheOthers) {
  for (const auto policy : {evowalk::GenomePolicy::kKeys, evowalk::GenomePolicy::kElites}) {
    const bool keys = policy == evowalk::GenomePolicy::kKeys;
    SCOPED_TRACE(keys ? "keys" : "elites");
    const std::string file = path(keys ? "keys.h5" : "elites.h5");
    RunHeader h = header();
    h.genome_policy = policy;
    constexpr int kLonger = 4;
    {
      RunLog log = RunLog::create(file, h);
      for (int g = 0; g < kLonger; ++g) {
        GenerationRecord r = record(g % kGenerations);
        r.generation = g;
        r.migrations.clear();
        std::replace(r.origin.begin(), r.origin.end(), std::int8_t{3}, std::int8_t{2});
        r.genome_kept = kept_codes(g, policy);
        if (keys && g % 2 == 1) {
          GenerationRecord::Matrix compact(0, kGenes);
          for (int row = 0; row < kRows; ++row) {
            if ((g + row) % 3 != 0) continue;
            compact.conservativeResize(compact.rows() + 1, kGenes);
            compact.row(compact.rows() - 1) = r.genomes.row(row);
          }
          r.genomes = compact;
        }
        log.append(r);
      }
      log.set_status(RunStatus::kComplete);
    }
    const std::set<std::string> expected = table_names(shape_of(1, false, false, policy));
    EXPECT_EQ(dataset_names(file), expected);
    EXPECT_FALSE(expected.count("population/genome"));
    EXPECT_EQ(expected.count("latest/genome"), keys ? 0u : 1u);
    for (int g = 0; g < kLonger; ++g) {
      const GenerationRecord written = record(g % kGenerations);
      const GenerationRecord r = evowalk::read_generation(file, g);
      EXPECT_EQ(r.genome_kept, kept_codes(g, policy));
      for (int row = 0; row < kRows; ++row) {
        const bool whole = !keys && g + 2 >= kLonger;  // in latest/
        for (int k = 0; k < kGenes; ++k) {
          if ((g + row) % 3 == 0 || whole) {
            EXPECT_EQ(bits(r.genomes(row, k)), bits(written.genomes(row, k))) << g << row << k;
          } else {
            EXPECT_TRUE(std::isnan(r.genomes(row, k))) << g << row << k;
          }
        }
        EXPECT_EQ(bits(r.results[row].fitness), bits(written.results[row].fitness));
        EXPECT_EQ(evowalk::read_genome_kept(file, g, row / kPopulation, row % kPopulation),
                  static_cast<evowalk::GenomeKept>(kept_codes(g, policy)[row]));
      }
    }
    EXPECT_EQ(evowalk::read_genome(file, 3, 1, 0), (evowalk::Genome{30.25, 31.25, 32.25, 33.25}));
    EXPECT_CONTAINS(error_of([&] { evowalk::read_genome(file, 3, 0, 2); }),
                    "the genome of generation 3, island 0, index 2 was not kept");
    EXPECT_EQ(evowalk::read_run_info(file).genome_policy, keys ? "keys" : "elites");

    // Generation 2's first stored row (row 1) said to be island 1's.
    {
      const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
      ASSERT_GE(f, 0);
      const hid_t d = H5Dopen2(f, "kept/island", H5P_DEFAULT);
      const hid_t space = H5Dget_space(d);
      const hsize_t start[1] = {4}, count[1] = {1};
      H5Sselect_hyperslab(space, H5S_SELECT_SET, start, nullptr, count, nullptr);
      const hid_t memory = H5Screate_simple(1, count, nullptr);
      const std::int64_t wrong = 1;
      EXPECT_GE(H5Dwrite(d, H5T_NATIVE_INT64, memory, space, H5P_DEFAULT, &wrong), 0);
      H5Sclose(memory);
      H5Sclose(space);
      H5Dclose(d);
      H5Fclose(f);
    }
    EXPECT_CONTAINS(error_of([&] { evowalk::read_generation(file, 2); }),
                    "kept/island row 4 is 1, expected 0: the log is damaged");
  }
}

// docs/log.md shows the table as log_datasets_markdown() writes it, so that the page, and the
// analysis's test that reads it (analysis/tests/test_every_dataset.py), follow the writer.
TEST(LogDatasets, DocsLogMdShowsTheTable) {
  const std::string page = std::string(EVOWALK_SOURCE_DIR) + "/docs/log.md";
  std::ifstream in(page);
  ASSERT_TRUE(in) << page;
  std::stringstream text;
  text << in.rdbuf();
  const std::string table = evowalk::log_datasets_markdown();
  if (text.str().find(table) == std::string::npos) {
    const std::string expected = ::testing::TempDir() + "log_datasets.md";
    std::ofstream(expected) << table;
    ADD_FAILURE() << page << " does not hold the table of src/io/runlog_format.cpp: replace its "
                  << "table with " << expected;
  }
}

TEST(LogDatasets, StateFieldsArePlacedOneAfterTheOtherAndRecordsInterleaved) {
  // A mean of 2, a count, then 3 cells of (fitness, genome of 2).
  const std::vector<evowalk::Algorithm::StateField> layout = {
      {"mean", 2}, {"updates", 1}, {"cell/fitness", 1, 3}, {"cell/genome", 2, 3}};
  const std::vector<evowalk::LoggedField> fields = evowalk::logged_fields(layout, 12);
  ASSERT_EQ(fields.size(), 4u);
  const std::vector<std::array<std::int64_t, 4>> placed = {
      {0, 2, 1, 2}, {2, 1, 1, 1}, {3, 1, 3, 3}, {4, 2, 3, 3}};
  for (std::size_t f = 0; f < fields.size(); ++f) {
    EXPECT_EQ(fields[f].name, layout[f].name);
    EXPECT_EQ((std::array<std::int64_t, 4>{fields[f].offset, fields[f].count, fields[f].repeat,
                                           fields[f].stride}),
              placed[f])
        << fields[f].name;
  }
}

TEST(LogDatasets, EveryNameIsUniqueAndEveryGrowingDatasetIsFilled) {
  std::set<std::string> names;
  for (const evowalk::LogDataset& d : evowalk::log_datasets()) {
    EXPECT_TRUE(names.insert(d.name).second) << d.name;
    EXPECT_EQ(d.fill != nullptr, d.rows != evowalk::LogRows::kHeader) << d.name;
    EXPECT_FALSE(d.meaning.empty()) << d.name;
    EXPECT_EQ(d.meaning.find('|'), std::string::npos) << d.name;
  }
}

TEST_F(RunLogTest, ValuesAreBitEqualToWhatWasWritten) {
  const std::string file = path("run.h5");
  write_log(file);
  Raw f(file);
  const auto genome = f.read<double>("population/genome", H5T_NATIVE_DOUBLE);
  const auto steps = f.read<std::int64_t>("population/steps", H5T_NATIVE_INT64);
  const auto termination = f.read<std::int8_t>("population/termination", H5T_NATIVE_INT8);
  const auto valid = f.read<std::int8_t>("population/valid", H5T_NATIVE_INT8);
  const auto origin = f.read<std::int8_t>("population/origin", H5T_NATIVE_INT8);
  const auto parents = f.read<std::int64_t>("population/parents", H5T_NATIVE_INT64);
  const auto best = f.read<double>("generation/best_fitness", H5T_NATIVE_DOUBLE);
  const auto island_best = f.read<double>("generation/island_best", H5T_NATIVE_DOUBLE);
  const auto island_mean = f.read<double>("generation/island_mean", H5T_NATIVE_DOUBLE);
  const auto evaluations = f.read<std::int64_t>("generation/evaluations", H5T_NATIVE_INT64);
  const auto wall = f.read<double>("generation/wall_seconds", H5T_NATIVE_DOUBLE);
  const auto eval_seconds = f.read<double>("generation/evaluation_seconds", H5T_NATIVE_DOUBLE);
  std::vector<std::vector<double>> metrics;
  for (const auto& m : kRealMetrics) {
    metrics.push_back(f.read<double>("population/" + m, H5T_NATIVE_DOUBLE));
  }
  for (int g = 0; g < kGenerations; ++g) {
    const GenerationRecord r = record(g);
    for (int row = 0; row < kRows; ++row) {
      const std::size_t at = static_cast<std::size_t>(g * kRows + row);
      for (int k = 0; k < kGenes; ++k) {
        EXPECT_EQ(bits(genome[at * kGenes + static_cast<std::size_t>(k)]), bits(r.genomes(row, k)));
      }
      const EvalResult& e = r.results[static_cast<std::size_t>(row)];
      const std::vector<double> want = {e.fitness,         e.distance,          e.speed,
                                        e.sim_time,        e.leg_activity[0],   e.leg_activity[1],
                                        e.leg_activity[2], e.leg_activity[3],   e.mean_height,
                                        e.min_height,      e.mean_tilt,         e.max_tilt,
                                        e.energy,          e.cost_of_transport, e.max_limit_excess};
      for (std::size_t m = 0; m < kRealMetrics.size(); ++m) {
        EXPECT_EQ(bits(metrics[m][at]), bits(want[m]))
            << kRealMetrics[m] << " g " << g << " row " << row;
      }
      EXPECT_EQ(steps[at], e.steps);
      EXPECT_EQ(termination[at], static_cast<std::int8_t>(e.termination));
      EXPECT_EQ(valid[at], e.valid ? 1 : 0);
      EXPECT_EQ(origin[at], r.origin[static_cast<std::size_t>(row)]);
      EXPECT_EQ(parents[2 * at], r.parents[static_cast<std::size_t>(row)][0]);
      EXPECT_EQ(parents[2 * at + 1], r.parents[static_cast<std::size_t>(row)][1]);
    }
    const auto ug = static_cast<std::size_t>(g);
    EXPECT_EQ(bits(best[ug]), bits(r.best_fitness));
    for (std::size_t i = 0; i < kIslands; ++i) {
      EXPECT_EQ(bits(island_best[ug * kIslands + i]), bits(r.island_best[i]));
      EXPECT_EQ(bits(island_mean[ug * kIslands + i]), bits(r.island_mean[i]));
    }
    EXPECT_EQ(evaluations[ug], r.evaluations);
    EXPECT_EQ(bits(wall[ug]), bits(r.wall_seconds));
    EXPECT_EQ(bits(eval_seconds[ug]), bits(r.evaluation_seconds));
  }
  // The special values made it through shuffle and deflate unchanged.
  EXPECT_TRUE(std::signbit(genome[static_cast<std::size_t>(1 * kRows * kGenes)]));
  EXPECT_EQ(bits(metrics[11][3]), bits(kPayloadNaN));

  EXPECT_EQ(f.read<std::int64_t>("migration/generation", H5T_NATIVE_INT64),
            (std::vector<std::int64_t>{1, 2, 2}));
  EXPECT_EQ(f.read<std::int64_t>("migration/source_island", H5T_NATIVE_INT64),
            (std::vector<std::int64_t>{0, 1, 0}));
  EXPECT_EQ(f.read<std::int64_t>("migration/source_index", H5T_NATIVE_INT64),
            (std::vector<std::int64_t>{2, 2, 0}));
  EXPECT_EQ(f.read<std::int64_t>("migration/target_island", H5T_NATIVE_INT64),
            (std::vector<std::int64_t>{1, 0, 1}));
  EXPECT_EQ(f.read<std::int64_t>("migration/target_index", H5T_NATIVE_INT64),
            (std::vector<std::int64_t>{0, 1, 2}));
  EXPECT_EQ(f.read<double>("migration/fitness", H5T_NATIVE_DOUBLE),
            (std::vector<double>{0.30, 0.90, 0.40}));

  const RunHeader h = header();
  EXPECT_EQ(f.strings("job"), std::vector<std::string>{h.job_text});
  EXPECT_EQ(f.strings("provenance"), std::vector<std::string>{h.provenance_json});
  EXPECT_EQ(f.strings("genome/name"),
            (std::vector<std::string>{"gain", "phase", "offset", "leg_order"}));
  EXPECT_EQ(f.strings("genome/unit"), (std::vector<std::string>{"N m", "rad", "deg", ""}));
  EXPECT_EQ(f.read<double>("genome/lower", H5T_NATIVE_DOUBLE),
            (std::vector<double>{-1.5, 0, -30, 0}));
  EXPECT_EQ(f.read<double>("genome/upper", H5T_NATIVE_DOUBLE),
            (std::vector<double>{2.5, 6.25, 30, 3}));
  EXPECT_EQ(f.attribute_strings("population/termination", "names"),
            (std::vector<std::string>{"target_reached", "no_progress", "max_time", "blow_up"}));
  EXPECT_EQ(f.attribute_strings("population/origin", "names"),
            (std::vector<std::string>{"random", "elite", "offspring", "migrant"}));
  EXPECT_EQ(f.attribute_strings("population/speed", "unit"), std::vector<std::string>{"m/s"});
}

TEST_F(RunLogTest, RootAttributes) {
  const std::string file = path("run.h5");
  write_log(file);
  Raw f(file);
  EXPECT_EQ(f.strings("schema", true), std::vector<std::string>{"evowalk-run"});
  EXPECT_EQ(f.attribute<std::int64_t>("schema_version", H5T_NATIVE_INT64), 2);
  EXPECT_EQ(f.strings("evowalk_version", true), std::vector<std::string>{EVOWALK_VERSION});
  EXPECT_EQ(f.strings("git_commit", true), std::vector<std::string>{EVOWALK_GIT_COMMIT});
  EXPECT_EQ(f.attribute<std::uint64_t>("seed", H5T_NATIVE_UINT64), kSeed);
  EXPECT_EQ(f.attribute<std::int64_t>("islands", H5T_NATIVE_INT64), kIslands);
  EXPECT_EQ(f.attribute<std::int64_t>("population", H5T_NATIVE_INT64), kPopulation);
  EXPECT_EQ(f.attribute<std::int64_t>("genes", H5T_NATIVE_INT64), kGenes);
}

TEST_F(RunLogTest, StatusAndGenerationsCompletedFollowTheWriter) {
  const std::string file = path("run.h5");
  {
    RunLog log = RunLog::create(file, header());
    EXPECT_EQ(log.generations(), 0);
    EXPECT_EQ(read_status(file), "running");
    EXPECT_EQ(read_completed(file), 0);
    for (int g = 0; g < kGenerations; ++g) {
      log.append(record(g));
      EXPECT_EQ(log.generations(), g + 1);
      EXPECT_EQ(read_status(file), "running");
      EXPECT_EQ(read_completed(file), g + 1);
    }
    log.set_status(RunStatus::kStopped);
    EXPECT_EQ(read_status(file), "stopped");
    log.set_status(RunStatus::kFailed);
    EXPECT_EQ(read_status(file), "failed");
    log.set_status(RunStatus::kComplete);
    EXPECT_EQ(read_status(file), "complete");
  }
  EXPECT_EQ(read_status(file), "complete");
  EXPECT_EQ(read_completed(file), kGenerations);
  EXPECT_STREQ(evowalk::run_status_name(RunStatus::kRunning), "running");
  EXPECT_STREQ(evowalk::run_status_name(RunStatus::kComplete), "complete");
  EXPECT_STREQ(evowalk::run_status_name(RunStatus::kStopped), "stopped");
  EXPECT_STREQ(evowalk::run_status_name(RunStatus::kFailed), "failed");
}

// The run loop's recorder hands each generation to a writer thread: the log holds every one, in
// order and bit for bit, with the status written after the last; an error path still writes the
// generations handed over (they are complete) before it marks the log failed.
TEST_F(RunLogTest, TheWriterThreadLogsEveryGenerationHandedToIt) {
  const evowalk::EvaluationCost cost;
  for (const RunStatus end : {RunStatus::kComplete, RunStatus::kFailed}) {
    const std::string file = path(std::string("run_") + evowalk::run_status_name(end) + ".h5");
    {
      evowalk::LogRecorder recorder(RunLog::create(file, header()));
      for (int g = 0; g < kGenerations; ++g) {
        const GenerationRecord r = record(g);
        recorder.generation({r, cost, 0.0, 0.0, 0, kGenerations, 0, 0.0, 0, 0, 0});
      }
      if (end == RunStatus::kFailed) {
        recorder.fail();
      } else {
        recorder.finish(end);
      }
      EXPECT_GT(recorder.writer_seconds(), 0);
    }
    EXPECT_EQ(read_status(file), evowalk::run_status_name(end));
    EXPECT_EQ(read_completed(file), kGenerations);
    for (int g = 0; g < kGenerations; ++g)
      expect_same(evowalk::read_generation(file, g), record(g));
  }
}

TEST_F(RunLogTest, ReadersReturnWhatWasWritten) {
  const std::string file = path("run.h5");
  write_log(file);
  const evowalk::RunInfo info = evowalk::read_run_info(file);
  EXPECT_EQ(info.status, "complete");
  EXPECT_EQ(info.generations, kGenerations);
  EXPECT_EQ(info.job_text, header().job_text);
  EXPECT_EQ(info.provenance_json, header().provenance_json);
  EXPECT_EQ(info.evowalk_version, EVOWALK_VERSION);
  EXPECT_EQ(info.git_commit, EVOWALK_GIT_COMMIT);
  EXPECT_EQ(info.islands, kIslands);
  EXPECT_EQ(info.population, kPopulation);
  EXPECT_EQ(info.genes, kGenes);
  EXPECT_EQ(info.seed, kSeed);
  EXPECT_EQ(info.gene_names, (std::vector<std::string>{"gain", "phase", "offset", "leg_order"}));

  for (int g = 0; g < kGenerations; ++g) {
    const GenerationRecord r = record(g);
    for (int island = 0; island < kIslands; ++island) {
      for (int index = 0; index < kPopulation; ++index) {
        const int row = island * kPopulation + index;
        const evowalk::Genome genome = evowalk::read_genome(file, g, island, index);
        ASSERT_EQ(genome.size(), static_cast<std::size_t>(kGenes));
        for (int k = 0; k < kGenes; ++k) {
          EXPECT_EQ(bits(genome[static_cast<std::size_t>(k)]), bits(r.genomes(row, k)));
        }
        EXPECT_EQ(bits(evowalk::read_fitness(file, g, island, index)), bits(kFitness[g][row]));
      }
    }
    expect_same(evowalk::read_generation(file, g), r);
  }
}

TEST_F(RunLogTest, FindBestBreaksTiesByEarliestAndIgnoresNaN) {
  const std::string file = path("run.h5");
  write_log(file);
  auto expect_at = [&](std::optional<std::int64_t> g, std::optional<int> i, std::int64_t eg, int ei,
                       int ep, double ef) {
    const evowalk::Location l = evowalk::find_best(file, g, i);
    EXPECT_EQ(l.generation, eg);
    EXPECT_EQ(l.island, ei);
    EXPECT_EQ(l.index, ep);
    EXPECT_EQ(l.fitness, ef);
  };
  expect_at(std::nullopt, std::nullopt, 1, 1, 2, 0.90);  // the tie in generation 2 comes later
  expect_at(0, std::nullopt, 0, 0, 2, 0.30);
  expect_at(2, std::nullopt, 2, 0, 1, 0.90);  // island 0 comes before island 1
  expect_at(std::nullopt, 0, 2, 0, 1, 0.90);
  expect_at(std::nullopt, 1, 1, 1, 2, 0.90);
  expect_at(0, 1, 0, 1, 1, 0.25);
  expect_at(2, 0, 2, 0, 1, 0.90);  // NaN at index 2 does not win
}

TEST_F(RunLogTest, OutOfRangeArgumentsNameTheArgumentAndTheRange) {
  const std::string file = path("run.h5");
  write_log(file);
  using evowalk::find_best;
  using evowalk::read_fitness;
  using evowalk::read_genome;
  std::string e = error_of([&] { read_genome(file, 3, 0, 0); });
  EXPECT_CONTAINS(e, file);
  EXPECT_CONTAINS(e, "generation 3 is out of range: the log has generations 0 to 2");
  EXPECT_CONTAINS(error_of([&] { read_genome(file, -1, 0, 0); }), "generation -1 is out of range");
  EXPECT_CONTAINS(error_of([&] { read_genome(file, 0, 2, 0); }),
                  "island 2 is out of range: the log has islands 0 to 1");
  EXPECT_CONTAINS(error_of([&] { read_genome(file, 0, -1, 0); }), "island -1 is out of range");
  EXPECT_CONTAINS(error_of([&] { read_fitness(file, 0, 0, 3); }),
                  "index 3 is out of range: each island has individuals 0 to 2");
  EXPECT_CONTAINS(error_of([&] { read_fitness(file, 0, 0, -1); }), "index -1 is out of range");
  EXPECT_CONTAINS(error_of([&] { find_best(file, 7, std::nullopt); }),
                  "generation 7 is out of range");
  EXPECT_CONTAINS(error_of([&] { find_best(file, std::nullopt, 5); }), "island 5 is out of range");
  EXPECT_CONTAINS(error_of([&] { evowalk::read_generation(file, 3); }),
                  "generation 3 is out of range");

  const std::string empty = path("empty.h5");
  { RunLog log = RunLog::create(empty, header()); }
  EXPECT_CONTAINS(error_of([&] { find_best(empty, std::nullopt, std::nullopt); }),
                  "the log has no complete generation yet");
  EXPECT_CONTAINS(error_of([&] { read_genome(empty, 0, 0, 0); }),
                  "generation 0 is out of range: the log has no complete generation yet");
  EXPECT_EQ(evowalk::read_run_info(empty).generations, 0);
  EXPECT_EQ(evowalk::read_run_info(empty).status, "running");
}

// Writes an HDF5 file with the given root attributes (string or integer values).
void write_fake(const std::string& path, const std::string& schema, std::int64_t version) {
  hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  hid_t space = H5Screate(H5S_SCALAR);
  if (!schema.empty()) {
    hid_t type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, schema.size());
    hid_t a = H5Acreate2(f, "schema", type, space, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(a, type, schema.c_str());
    H5Aclose(a);
    H5Tclose(type);
  }
  if (version != 0) {
    hid_t a = H5Acreate2(f, "schema_version", H5T_STD_I32LE, space, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(a, H5T_NATIVE_INT64, &version);
    H5Aclose(a);
  }
  H5Sclose(space);
  H5Fclose(f);
}

TEST_F(RunLogTest, BadFilesAreInputErrorsNamingTheProblem) {
  const std::string missing = path("missing.h5");
  const std::string text = dir_.file("text.h5", "this is not HDF5\n");
  const std::string bare = path("bare.h5");
  write_fake(bare, "", 0);
  const std::string trajectory = path("trajectory.h5");
  write_fake(trajectory, "evowalk-trajectory", 1);
  const std::string future = path("future.h5");
  write_fake(future, "evowalk-run", 99);

  const std::vector<std::pair<std::string, std::string>> cases = {
      {missing, "no such file"},
      {text, "not an HDF5 file"},
      {bare, "not an evowalk run log (no schema attribute)"},
      {trajectory, "schema is \"evowalk-trajectory\", expected \"evowalk-run\""},
      {future, "unsupported schema_version 99 (this evowalk reads 1 to 7)"},
  };
  for (const auto& [file, problem] : cases) {
    for (const std::string& e :
         {error_of([&] { evowalk::read_run_info(file); }),
          error_of([&] { evowalk::read_genome(file, 0, 0, 0); }),
          error_of([&] { evowalk::read_fitness(file, 0, 0, 0); }),
          error_of([&] { evowalk::find_best(file, std::nullopt, std::nullopt); }),
          error_of([&] { evowalk::read_generation(file, 0); })}) {
      EXPECT_CONTAINS(e, file + ": ");
      EXPECT_CONTAINS(e, problem);
    }
  }
}

TEST_F(RunLogTest, ADamagedLogIsAnInputErrorNamingTheDataset) {
  const std::string file = path("run.h5");
  write_log(file);
  {
    Raw f(file, H5F_ACC_RDWR);
    ASSERT_GE(H5Ldelete(f.id(), "population/fitness", H5P_DEFAULT), 0);
  }
  const std::string e = error_of([&] { evowalk::read_fitness(file, 0, 0, 0); });
  EXPECT_CONTAINS(e, file + ": population/fitness: cannot open the dataset");
  EXPECT_EQ(evowalk::read_genome(file, 0, 0, 0).size(), static_cast<std::size_t>(kGenes));
}

TEST_F(RunLogTest, WriteFailuresNameTheFile) {
  const std::string file = path("no_such_dir/run.h5");
  try {
    RunLog::create(file, header());
    ADD_FAILURE() << "created a log in a missing directory";
  } catch (const InputError&) {
    ADD_FAILURE() << "a write failure is not bad input";
  } catch (const std::runtime_error& e) {
    EXPECT_CONTAINS(std::string(e.what()),
                    file + ": cannot create the log (No such file or directory)");
    EXPECT_FALSE(std::filesystem::exists(file + ".part"));
  }
}

TEST_F(RunLogTest, AReaderInTheWritersProcessSeesEachGeneration) {
  const std::string file = path("run.h5");
  RunLog log = RunLog::create(file, header());
  for (int g = 0; g < kGenerations; ++g) {
    log.append(record(g));
    const evowalk::RunInfo info = evowalk::read_run_info(file);
    EXPECT_EQ(info.generations, g + 1);
    EXPECT_EQ(info.status, "running");
    expect_same(evowalk::read_generation(file, g), record(g));
    EXPECT_CONTAINS(error_of([&] { evowalk::read_fitness(file, g + 1, 0, 0); }), "is out of range");
  }
}

// A byte through a pipe; false if the other end closed first.
bool send(int fd) { return write(fd, "x", 1) == 1; }
bool receive(int fd) {
  char c = 0;
  return read(fd, &c, 1) == 1;
}

// A writer in a child process: it creates the log, then appends generation g at the (g+1)-th
// step() and sets the status to complete at the step after the last generation.
class ChildWriter {
 public:
  explicit ChildWriter(const std::string& file) {
    int to_writer[2], to_parent[2];
    if (pipe(to_writer) != 0 || pipe(to_parent) != 0) return;
    pid_ = fork();
    if (pid_ == 0) {
      close(to_writer[1]);
      close(to_parent[0]);
      _exit(run(file, to_writer[0], to_parent[1]));
    }
    close(to_writer[0]);
    close(to_parent[1]);
    to_writer_ = to_writer[1];
    from_writer_ = to_parent[0];
    ok_ = pid_ > 0 && receive(from_writer_);
  }
  ~ChildWriter() { finish(); }
  ChildWriter(const ChildWriter&) = delete;
  ChildWriter& operator=(const ChildWriter&) = delete;

  // Whether the log was created.
  bool ok() const { return ok_; }
  // Has the writer take its next step and waits for it; false if it died.
  bool step() { return send(to_writer_) && receive(from_writer_); }
  // Waits for the writer to exit (it has closed the log then) and returns its exit code.
  int finish() {
    if (pid_ <= 0) return -1;
    close(to_writer_);
    close(from_writer_);
    int status = 0;
    const bool waited = waitpid(pid_, &status, 0) == pid_;
    pid_ = -1;
    return waited && WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }

 private:
  static int run(const std::string& file, int in, int out) {
    try {
      RunLog log = RunLog::create(file, header());
      send(out);
      for (int g = 0; g < kGenerations; ++g) {
        if (!receive(in)) return 2;
        log.append(record(g));
        send(out);
      }
      if (!receive(in)) return 2;
      log.set_status(RunStatus::kComplete);
      send(out);
      return 0;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "writer: %s\n", e.what());
      return 1;
    }
  }
  pid_t pid_ = -1;
  int to_writer_ = -1, from_writer_ = -1;
  bool ok_ = false;
};

TEST_F(RunLogTest, ALiveFollowerInAnotherProcessSeesGenerationsAppear) {
  const std::string file = path("run.h5");
  ChildWriter writer(file);
  ASSERT_TRUE(writer.ok()) << "the writer died before creating the log";

  // A follower that keeps file and datasets open, as a live plot would, refreshing before reads.
  Raw live(file, H5F_ACC_RDONLY | H5F_ACC_SWMR_READ);
  ASSERT_GE(live.id(), 0) << "a SWMR reader can open the log while it is written";
  hid_t completed = H5Dopen2(live.id(), "generations_completed", H5P_DEFAULT);
  hid_t fitness = H5Dopen2(live.id(), "population/fitness", H5P_DEFAULT);
  hid_t status = H5Dopen2(live.id(), "status", H5P_DEFAULT);
  auto live_completed = [&] {
    std::int64_t n = -1;
    EXPECT_GE(H5Drefresh(completed), 0);
    H5Dread(completed, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, &n);
    return n;
  };
  // The fitness of generation g, or nothing if the dataset has no row g yet.
  auto live_fitness = [&](hsize_t g) {
    EXPECT_GE(H5Drefresh(fitness), 0);
    hid_t space = H5Dget_space(fitness);
    hsize_t dims[3] = {0, 0, 0};
    H5Sget_simple_extent_dims(space, dims, nullptr);
    std::vector<double> values;
    if (g < dims[0]) {
      const hsize_t start[3] = {g, 0, 0}, count[3] = {1, kIslands, kPopulation};
      H5Sselect_hyperslab(space, H5S_SELECT_SET, start, nullptr, count, nullptr);
      hid_t memory = H5Screate_simple(3, count, nullptr);
      values.resize(kRows);
      EXPECT_GE(H5Dread(fitness, H5T_NATIVE_DOUBLE, memory, space, H5P_DEFAULT, values.data()), 0);
      H5Sclose(memory);
    }
    H5Sclose(space);
    return values;
  };
  auto live_status = [&] {
    EXPECT_GE(H5Drefresh(status), 0);
    char text[32] = {};
    hid_t type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, sizeof text);
    H5Dread(status, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, text);
    H5Tclose(type);
    return std::string(text);
  };
  EXPECT_EQ(live_completed(), 0);
  EXPECT_TRUE(live_fitness(0).empty());
  EXPECT_EQ(live_status(), "running");

  for (int g = 0; g < kGenerations; ++g) {
    ASSERT_TRUE(writer.step()) << "the writer died at generation " << g;
    EXPECT_EQ(live_completed(), g + 1);
    const std::vector<double> values = live_fitness(static_cast<hsize_t>(g));
    ASSERT_EQ(values.size(), static_cast<std::size_t>(kRows)) << "generation " << g;
    for (int row = 0; row < kRows; ++row) {
      EXPECT_EQ(bits(values[static_cast<std::size_t>(row)]), bits(kFitness[g][row]));
    }
    EXPECT_TRUE(live_fitness(static_cast<hsize_t>(g + 1)).empty());
    EXPECT_EQ(live_status(), "running");
  }
  ASSERT_TRUE(writer.step());
  EXPECT_EQ(live_status(), "complete");
  EXPECT_EQ(writer.finish(), 0);
  H5Dclose(completed);
  H5Dclose(fitness);
  H5Dclose(status);
}

TEST_F(RunLogTest, TheReadersFollowALiveLogInAnotherProcess) {
  const std::string file = path("run.h5");
  ChildWriter writer(file);
  ASSERT_TRUE(writer.ok()) << "the writer died before creating the log";
  EXPECT_EQ(evowalk::read_run_info(file).generations, 0);
  for (int g = 0; g < kGenerations; ++g) {
    ASSERT_TRUE(writer.step()) << "the writer died at generation " << g;
    const evowalk::RunInfo info = evowalk::read_run_info(file);
    EXPECT_EQ(info.generations, g + 1);
    EXPECT_EQ(info.status, "running");
    expect_same(evowalk::read_generation(file, g), record(g));
    EXPECT_EQ(evowalk::find_best(file, std::nullopt, std::nullopt).fitness, g == 0 ? 0.30 : 0.90);
    EXPECT_CONTAINS(error_of([&] { evowalk::read_fitness(file, g + 1, 0, 0); }), "is out of range");
  }
  ASSERT_TRUE(writer.step());
  EXPECT_EQ(evowalk::read_run_info(file).status, "complete");
  EXPECT_EQ(writer.finish(), 0);
  EXPECT_EQ(evowalk::read_run_info(file).status, "complete");
}

// Writes generations 0 .. n-1 in a child process that is then killed before closing the file.
void write_and_die(const std::string& file, int n) {
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    try {
      RunLog log = RunLog::create(file, header());
      for (int g = 0; g < n; ++g) log.append(record(g));
      std::raise(SIGKILL);
    } catch (...) {
    }
    _exit(1);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
}

TEST_F(RunLogTest, ALogWhoseWriterWasKilledStaysReadableAndResumable) {
  const std::string file = path("run.h5");
  write_and_die(file, 2);
  const evowalk::RunInfo info = evowalk::read_run_info(file);
  EXPECT_EQ(info.status, "running");
  EXPECT_EQ(info.generations, 2);
  expect_same(evowalk::read_generation(file, 1), record(1));

  {
    RunLog log = RunLog::resume(file, header());
    EXPECT_EQ(log.generations(), 2);
    log.append(record(2));
    log.set_status(RunStatus::kComplete);
  }
  EXPECT_FALSE(std::filesystem::exists(file + ".part"));
  EXPECT_EQ(evowalk::read_run_info(file).status, "complete");
  for (int g = 0; g < kGenerations; ++g) expect_same(evowalk::read_generation(file, g), record(g));
  Raw plain(file);
  EXPECT_GE(plain.id(), 0) << "the resumed log was closed cleanly";
  EXPECT_EQ(plain.dims("migration/generation"), std::vector<hsize_t>{3});
}

// A generation cut short (a full disk during its flush) may leave the migration table longer
// than its complete generations, its last rows zeros: a generation's rows are found by counting
// immigrants, so readers and resume never look at them.
TEST_F(RunLogTest, MigrationRowsPastTheCompleteGenerationsAreNeverRead) {
  const std::string file = path("run.h5");
  write_log(file, 2);
  {
    Raw f(file, H5F_ACC_RDWR);
    for (const char* column : {"generation", "source_island", "source_index", "target_island",
                               "target_index", "fitness"}) {
      const hid_t d = H5Dopen2(f.id(), (std::string("migration/") + column).c_str(), H5P_DEFAULT);
      const hsize_t rows = 4;  // 1 written, 3 of nothing but the fill value
      EXPECT_GE(H5Dset_extent(d, &rows), 0) << column;
      H5Dclose(d);
    }
  }
  for (int g = 0; g < 2; ++g) expect_same(evowalk::read_generation(file, g), record(g));
  {
    RunLog log = RunLog::resume(file, header());
    log.append(record(2));
  }
  for (int g = 0; g < kGenerations; ++g) expect_same(evowalk::read_generation(file, g), record(g));
  Raw plain(file);
  EXPECT_EQ(plain.dims("migration/generation"), std::vector<hsize_t>{3});
}

TEST_F(RunLogTest, ResumeCanDropLaterGenerationsAndRefusesAnotherShape) {
  const std::string file = path("run.h5");
  write_log(file);
  {
    RunLog log = RunLog::resume(file, header(), 1);
    EXPECT_EQ(log.generations(), 1);
    log.append(record(1));
  }
  EXPECT_EQ(evowalk::read_run_info(file).generations, 2);
  EXPECT_EQ(evowalk::read_run_info(file).status, "running");
  expect_same(evowalk::read_generation(file, 1), record(1));
  {
    Raw f(file);
    EXPECT_EQ(f.dims("population/fitness")[0], 2u);
    EXPECT_EQ(f.read<std::int64_t>("migration/generation", H5T_NATIVE_INT64),
              std::vector<std::int64_t>{1});
  }
  EXPECT_CONTAINS(error_of([&] { RunLog::resume(file, header(), 3); }),
                  "cannot resume after 3 generations: the log has 2 complete generations");
  RunHeader other = header();
  other.population = 4;
  EXPECT_CONTAINS(error_of([&] { RunLog::resume(file, other); }),
                  "the log holds 2 islands x 3 individuals x 4 genes, the run has 2 x 4 x 4");
  EXPECT_EQ(evowalk::read_run_info(file).generations, 2) << "a refused resume changes nothing";
}

TEST_F(RunLogTest, CreateReplacesALogWhoseWriterWasKilled) {
  const std::string file = path("run.h5");
  write_and_die(file, 2);
  write_log(file, 1);
  EXPECT_EQ(evowalk::read_run_info(file).generations, 1);
  EXPECT_EQ(evowalk::read_run_info(file).status, "complete");
}

TEST_F(RunLogTest, H5dumpReadsTheHeader) {
  if (std::system("command -v h5dump > /dev/null 2>&1") != 0) GTEST_SKIP() << "no h5dump";
  const std::string file = path("run.h5");
  write_log(file);
  FILE* pipe = popen(("h5dump -H '" + file + "' 2>&1").c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string output;
  char buf[4096];
  while (std::size_t n = std::fread(buf, 1, sizeof buf, pipe)) output.append(buf, n);
  const int status = pclose(pipe);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << output;
  for (const char* part : {"GROUP \"population\"", "DATASET \"fitness\"", "DATASET \"status\"",
                           "ATTRIBUTE \"schema\"", "DATASET \"leg_activity_hind_right\""}) {
    EXPECT_CONTAINS(output, part);
  }
}

}  // namespace
