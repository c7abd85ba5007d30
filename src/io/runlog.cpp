#include "runlog.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string_view>
#include <system_error>

#include "check.hpp"
#include "error.hpp"
#include "ga.hpp"
#include "h5.hpp"
#include "metrics.hpp"
#include "names.hpp"
#include "text.hpp"
#include "walker.hpp"

namespace evowalk {
namespace {

constexpr const char* kSchema = "evowalk-run";
constexpr std::size_t kStatusBytes = 16;      // fixed length of the status string, NUL included
constexpr hsize_t kMigrationChunkRows = 256;  // migrations have no fixed count per generation

constexpr std::array<Named<RunStatus>, 4> kRunStatusNames = {{
    {RunStatus::kRunning, "running"},
    {RunStatus::kComplete, "complete"},
    {RunStatus::kStopped, "stopped"},
    {RunStatus::kFailed, "failed"},
}};

// A real-valued per-individual dataset population/<name>: the fitness, a real metric, or one
// leg's value of a per-leg metric (metrics.hpp).
struct RealMetric {
  std::string name;
  const char* unit;
  double EvalResult::*member;
  int leg = -1;  // >= 0: (r.*legs)[leg], and `member` is unused
  std::array<double, kLegs> EvalResult::*legs = nullptr;
};

// In the order the datasets are created: the fitness, then kMetrics' reals (the counts are
// datasets of their own).
const std::vector<RealMetric>& real_metrics() {
  static const std::vector<RealMetric> metrics = [] {
    std::vector<RealMetric> out = {{"fitness", "1", &EvalResult::fitness}};
    for (const Metric& m : kMetrics) {
      if (m.real != nullptr) out.push_back({m.name, m.unit, m.real});
      for (int leg = 0; m.legs != nullptr && leg < kLegs; ++leg) {
        out.push_back({cat(m.name, "_", kLegNames[leg]), m.unit, nullptr, leg, m.legs});
      }
    }
    return out;
  }();
  return metrics;
}

double value_of(const RealMetric& m, const EvalResult& r) {
  return m.leg >= 0 ? (r.*m.legs)[m.leg] : r.*m.member;
}

double& value_of(const RealMetric& m, EvalResult& r) {
  return m.leg >= 0 ? (r.*m.legs)[m.leg] : r.*m.member;
}

constexpr int kTerminations = static_cast<int>(kTerminationNames.size());

// The names of a logged enum's values 0, 1, ... (its table is in value order).
template <typename Table>
std::vector<std::string> value_names(const Table& table) {
  std::vector<std::string> names;
  for (std::string_view name : names_of(table)) names.emplace_back(name);
  return names;
}

// The migration/ columns; all but the last (fitness) are int64.
constexpr std::array<const char*, 6> kMigrationColumns = {
    "generation", "source_island", "source_index", "target_island", "target_index", "fitness"};

std::string shape_text(const std::vector<hsize_t>& dims) {
  std::string text = "(";
  for (std::size_t a = 0; a < dims.size(); ++a) text += cat(a > 0 ? ", " : "", dims[a]);
  return text + ")";
}

// An existing log opened to read; the constructor validates file, schema and version.
class LogReader {
 public:
  explicit LogReader(const std::string& path) : file_(open_checked(path)) {
    if (!file_.has_attribute("schema")) {
      throw InputError(cat(path, ": not an evowalk run log (no schema attribute)"));
    }
    const std::string schema = file_.string_attribute("schema");
    if (schema != kSchema) {
      throw InputError(cat(path, ": not an evowalk run log (schema is \"", schema,
                           "\", expected \"", kSchema, "\")"));
    }
    const std::int64_t version = file_.int_attribute("schema_version");
    if (version < kOldestRunLogSchemaVersion || version > kRunLogSchemaVersion) {
      throw InputError(cat(path, ": unsupported schema_version ", version, " (this evowalk reads ",
                           kOldestRunLogSchemaVersion, " to ", kRunLogSchemaVersion, ")"));
    }
    islands = count_attribute("islands");
    population = count_attribute("population");
    genes = count_attribute("genes");
    scenarios = file_.has_attribute("scenarios") ? count_attribute("scenarios") : 1;
    if (version >= 3 && file_.exists("algorithm/state_size")) {
      const auto n = static_cast<hsize_t>(islands);
      h5::Dataset sizes = file_.open("algorithm/state_size");
      if (sizes.dims() != std::vector<hsize_t>{n}) {
        throw InputError(cat(path, ": algorithm/state_size: shape ", shape_text(sizes.dims()),
                             ", expected (", n, ")"));
      }
      state_sizes.resize(n);
      sizes.read({0}, {n}, state_sizes.data());
      state_width = 0;
      for (std::int64_t size : state_sizes) {
        if (size < 0) throw InputError(cat(path, ": algorithm/state_size is negative"));
        state_width = std::max(state_width, static_cast<hsize_t>(size));
      }
    }
    generations_ = file_.open("generations_completed").read_scalar<std::int64_t>();
    if (generations_ < 0) {
      throw InputError(cat(path, ": generations_completed is negative (", generations_, ")"));
    }
  }

  const std::string& path() const { return file_.path(); }
  h5::File& file() { return file_; }
  std::int64_t generations() const { return generations_; }

  // Opens a dataset of shape (g, row...) holding at least every complete generation; with
  // `per_generation` false, of shape (n, row...) for any n.
  h5::Dataset open(const std::string& name, const std::vector<hsize_t>& row,
                   bool per_generation = true) {
    h5::Dataset d = file_.open(name);
    const std::vector<hsize_t> dims = d.dims();
    bool ok = dims.size() == row.size() + 1 &&
              (!per_generation || dims[0] >= static_cast<hsize_t>(generations_));
    for (std::size_t a = 0; ok && a < row.size(); ++a) ok = dims[a + 1] == row[a];
    if (!ok) {
      std::string expected = per_generation ? cat("(>= ", generations_) : std::string("(n");
      for (hsize_t extent : row) expected += cat(", ", extent);
      throw InputError(
          cat(path(), ": ", name, ": shape ", shape_text(dims), ", expected ", expected, ")"));
    }
    return d;
  }

  void check_generation(std::int64_t g) const {
    if (generations_ == 0) {
      throw InputError(cat(path(), ": generation ", g,
                           " is out of range: the log has no complete generation yet"));
    }
    if (g < 0 || g >= generations_) {
      throw InputError(cat(path(), ": generation ", g,
                           " is out of range: the log has generations 0 to ", generations_ - 1));
    }
  }

  void check_island(int island) const {
    if (island < 0 || island >= islands) {
      throw InputError(cat(path(), ": island ", island,
                           " is out of range: the log has islands 0 to ", islands - 1));
    }
  }

  // All three coordinates of one individual.
  void check_individual(std::int64_t g, int island, int index) const {
    check_generation(g);
    check_island(island);
    check_index(index);
  }

  void check_index(int index) const {
    if (index < 0 || index >= population) {
      throw InputError(cat(path(), ": index ", index,
                           " is out of range: each island has individuals 0 to ", population - 1));
    }
  }

  int islands = 0;
  int population = 0;
  int genes = 0;
  int scenarios = 1;
  std::vector<std::int64_t> state_sizes;  // per island; empty: no algorithm/ group
  hsize_t state_width = 0;                // the largest of them

 private:
  static h5::File open_checked(const std::string& path) {
    std::error_code error;
    if (!std::filesystem::exists(path, error)) throw InputError(cat(path, ": no such file"));
    if (!h5::File::is_hdf5(path)) throw InputError(cat(path, ": not an HDF5 file"));
    return h5::File::open_read(path);
  }

  int count_attribute(const char* name) {
    const std::int64_t value = file_.int_attribute(name);
    if (value < 1 || value > std::numeric_limits<int>::max()) {
      throw InputError(
          cat(path(), ": attribute ", name, " is ", value, ", expected a positive count"));
    }
    return static_cast<int>(value);
  }

  h5::File file_;
  std::int64_t generations_ = 0;
};

hsize_t unsigned_of(std::int64_t v) { return static_cast<hsize_t>(v); }
hsize_t unsigned_of(int v) { return static_cast<hsize_t>(v); }

constexpr auto kMigrant = static_cast<std::int8_t>(Origin::kMigrant);

// The immigrants of generations 0 to g - 1: the rows of the migration table before generation
// g's. Reads their origins a block of generations at a time.
hsize_t migrants_before(LogReader& log, std::int64_t g) {
  const hsize_t islands = unsigned_of(log.islands), population = unsigned_of(log.population);
  h5::Dataset origin = log.open("population/origin", {islands, population});
  constexpr hsize_t kBlock = 64;
  std::vector<std::int8_t> values;
  hsize_t migrants = 0;
  for (hsize_t start = 0; start < unsigned_of(g); start += kBlock) {
    const hsize_t n = std::min(kBlock, unsigned_of(g) - start);
    values.resize(n * islands * population);
    origin.read({start, 0, 0}, {n, islands, population}, values.data());
    migrants += static_cast<hsize_t>(std::count(values.begin(), values.end(), kMigrant));
  }
  return migrants;
}

// Every result of generation g in `group`/ (population/, or scenario/ with its scenario axis):
// one dataset per metric of shape (g, row...), entries in row-major order.
std::vector<EvalResult> read_results(LogReader& log, const std::string& group,
                                     const std::vector<hsize_t>& row, hsize_t g) {
  hsize_t cells = 1;
  for (hsize_t extent : row) cells *= extent;
  std::vector<hsize_t> offset(row.size() + 1, 0), count = row;
  offset[0] = g;
  count.insert(count.begin(), 1);
  std::vector<EvalResult> results(cells);
  std::vector<double> reals(cells);
  for (const RealMetric& m : real_metrics()) {
    log.open(cat(group, "/", m.name), row).read(offset, count, reals.data());
    for (hsize_t j = 0; j < cells; ++j) value_of(m, results[j]) = reals[j];
  }
  std::vector<std::int64_t> steps(cells);
  log.open(group + "/steps", row).read(offset, count, steps.data());
  std::vector<std::int8_t> termination(cells), valid(cells);
  log.open(group + "/termination", row).read(offset, count, termination.data());
  log.open(group + "/valid", row).read(offset, count, valid.data());
  for (hsize_t j = 0; j < cells; ++j) {
    if (termination[j] < 0 || termination[j] >= kTerminations) {
      throw InputError(cat(log.path(), ": ", group, "/termination: value ",
                           static_cast<int>(termination[j]), " (generation ", g, ", entry ", j,
                           ") is not a termination reason"));
    }
    results[j].steps = steps[j];
    results[j].termination = Termination(termination[j]);
    results[j].valid = valid[j] != 0;
  }
  return results;
}

// The scenario/ datasets of generation g (a log with several scenarios).
void read_scenarios(LogReader& log, hsize_t g, GenerationRecord& r) {
  const hsize_t k = unsigned_of(log.scenarios);
  r.scenario_results =
      read_results(log, "scenario", {unsigned_of(log.islands), unsigned_of(log.population), k}, g);
  r.scenario_seed.resize(k);
  r.scenario_friction.resize(k);
  r.scenario_mass.resize(k);
  log.open("scenario/seed", {k}).read({g, 0}, {1, k}, r.scenario_seed.data());
  log.open("scenario/friction_scale", {k}).read({g, 0}, {1, k}, r.scenario_friction.data());
  log.open("scenario/mass_scale", {k}).read({g, 0}, {1, k}, r.scenario_mass.data());
}

// Generation `generation`; its migration rows start at `first_migration` if the caller knows
// (reading generations in order), else they are counted.
GenerationRecord read_generation(LogReader& log, std::int64_t generation,
                                 std::optional<hsize_t> first_migration = std::nullopt) {
  log.check_generation(generation);
  const hsize_t g = unsigned_of(generation);
  const hsize_t islands = unsigned_of(log.islands), population = unsigned_of(log.population);
  const hsize_t genes = unsigned_of(log.genes), rows = islands * population;
  GenerationRecord r;
  r.generation = generation;
  r.genomes.resize(static_cast<Eigen::Index>(rows), log.genes);
  log.open("population/genome", {islands, population, genes})
      .read({g, 0, 0, 0}, {1, islands, population, genes}, r.genomes.data());

  r.results = read_results(log, "population", {islands, population}, g);
  if (log.scenarios > 1) read_scenarios(log, g, r);
  r.algorithm_state.assign(islands, {});
  if (log.state_width > 0) {
    const hsize_t w = log.state_width;
    std::vector<double> state(islands * w);
    log.open("algorithm/state", {islands, w}).read({g, 0, 0}, {1, islands, w}, state.data());
    for (hsize_t i = 0; i < islands; ++i) {
      const auto first = state.begin() + static_cast<std::ptrdiff_t>(i * w);
      r.algorithm_state[i].assign(first, first + log.state_sizes[i]);
    }
  }
  r.origin.resize(rows);
  log.open("population/origin", {islands, population})
      .read({g, 0, 0}, {1, islands, population}, r.origin.data());
  std::vector<std::int64_t> parents(2 * rows);
  log.open("population/parents", {islands, population, 2})
      .read({g, 0, 0, 0}, {1, islands, population, 2}, parents.data());
  r.parents.resize(rows);
  for (hsize_t j = 0; j < rows; ++j) r.parents[j] = {parents[2 * j], parents[2 * j + 1]};

  log.open("generation/best_fitness", {}).read({g}, {1}, &r.best_fitness);
  r.island_best.resize(islands);
  r.island_mean.resize(islands);
  log.open("generation/island_best", {islands}).read({g, 0}, {1, islands}, r.island_best.data());
  log.open("generation/island_mean", {islands}).read({g, 0}, {1, islands}, r.island_mean.data());
  log.open("generation/evaluations", {}).read({g}, {1}, &r.evaluations);
  log.open("generation/wall_seconds", {}).read({g}, {1}, &r.wall_seconds);
  log.open("generation/evaluation_seconds", {}).read({g}, {1}, &r.evaluation_seconds);

  // One migration row per immigrant, in generation order, and the immigrants of a generation are
  // its individuals of origin migrant: so generation g's rows are the next ones after those of
  // the generations before it. Rows past the complete generations' (of a generation being
  // written, or one a full disk cut short) may hold anything, and are never looked at.
  const auto count = static_cast<hsize_t>(std::count(r.origin.begin(), r.origin.end(), kMigrant));
  const hsize_t first = first_migration ? *first_migration : migrants_before(log, generation);
  if (count > 0) {
    const hsize_t total = log.open("migration/generation", {}, false).dims()[0];
    if (first + count > total) {
      throw InputError(cat(log.path(), ": migration/: ", total, " rows, but generation ",
                           generation, "'s immigrants need rows ", first, " to ", first + count - 1,
                           ": the log is damaged"));
    }
    std::array<std::vector<std::int64_t>, 5> ints;
    for (std::size_t c = 0; c < ints.size(); ++c) {
      ints[c].resize(count);
      log.open(cat("migration/", kMigrationColumns[c]), {}, false)
          .read({first}, {count}, ints[c].data());
    }
    std::vector<double> fitness(count);
    log.open("migration/fitness", {}, false).read({first}, {count}, fitness.data());
    for (hsize_t k = 0; k < count; ++k) {
      if (ints[0][k] != generation) {
        throw InputError(cat(log.path(), ": migration/generation: row ", first + k, " is ",
                             ints[0][k], ", expected ", generation, ": the log is damaged"));
      }
      r.migrations.push_back(
          {ints[0][k], ints[1][k], ints[2][k], ints[3][k], ints[4][k], fitness[k]});
    }
  }
  return r;
}

}  // namespace

const char* run_status_name(RunStatus status) { return name_of(kRunStatusNames, status); }

struct RunLog::Impl {
  Impl(h5::File f, std::string final_path) : file(std::move(f)), path(std::move(final_path)) {}

  // Creates (`create`) or opens every dataset but status and generations_completed.
  void bind(bool create);
  void set_state_sizes(const RunHeader& header) {
    state_sizes = header.state_sizes;
    state_sizes.resize(header.islands, 0);
    state_width = 0;
    for (int size : state_sizes) state_width = std::max(state_width, static_cast<hsize_t>(size));
  }
  template <typename T>
  h5::Dataset dataset(bool create, const std::string& name, const std::vector<hsize_t>& row,
                      hsize_t chunk_rows = 1) {
    return create ? file.create_extendible<T>(name, row, chunk_rows) : file.open(name);
  }

  // Declared first, so it is closed after every dataset.
  h5::File file;
  std::string path;     // where the log lives (the file may have been written under another name)
  bool broken = false;  // a write failed: HDF5 can no longer be trusted to write this file
  hsize_t islands = 0, population = 0, genes = 0;
  std::int64_t generations = 0;
  hsize_t migration_rows = 0;
  h5::Dataset genome, steps, termination, valid, origin, parents;
  std::vector<h5::Dataset> metrics;  // in real_metrics() order
  h5::Dataset best_fitness, island_best, island_mean, evaluations, wall_seconds, evaluation_seconds;
  std::array<h5::Dataset, kMigrationColumns.size()> migration;
  h5::Dataset status, generations_completed;
  hsize_t scenarios = 1;
  std::vector<h5::Dataset> scenario_metrics;  // in real_metrics() order; none for one scenario
  h5::Dataset scenario_steps, scenario_termination, scenario_valid;
  h5::Dataset scenario_seed, scenario_friction, scenario_mass;
  std::vector<int> state_sizes;  // per island; all 0: no algorithm/ group
  hsize_t state_width = 0;       // the largest of them
  h5::Dataset algorithm_state;
  // Buffers for one generation, reused.
  std::vector<double> reals;
  std::vector<std::int64_t> ints;
  std::vector<std::int8_t> bytes;
};

void RunLog::Impl::bind(bool create) {
  const hsize_t i = islands, p = population;
  genome = dataset<double>(create, "population/genome", {i, p, genes});
  metrics.clear();
  for (const RealMetric& m : real_metrics()) {
    metrics.push_back(dataset<double>(create, cat("population/", m.name), {i, p}));
    if (create) metrics.back().attribute("unit", std::string(m.unit));
  }
  steps = dataset<std::int64_t>(create, "population/steps", {i, p});
  termination = dataset<std::int8_t>(create, "population/termination", {i, p});
  valid = dataset<std::int8_t>(create, "population/valid", {i, p});
  origin = dataset<std::int8_t>(create, "population/origin", {i, p});
  parents = dataset<std::int64_t>(create, "population/parents", {i, p, 2});
  if (create) {
    termination.attribute("names", value_names(kTerminationNames));
    origin.attribute("names", value_names(kOriginNames));
  }
  scenario_metrics.clear();
  if (scenarios > 1) {
    const hsize_t k = scenarios;
    for (const RealMetric& m : real_metrics()) {
      scenario_metrics.push_back(dataset<double>(create, cat("scenario/", m.name), {i, p, k}));
      if (create) scenario_metrics.back().attribute("unit", std::string(m.unit));
    }
    scenario_steps = dataset<std::int64_t>(create, "scenario/steps", {i, p, k});
    scenario_termination = dataset<std::int8_t>(create, "scenario/termination", {i, p, k});
    scenario_valid = dataset<std::int8_t>(create, "scenario/valid", {i, p, k});
    if (create) scenario_termination.attribute("names", value_names(kTerminationNames));
    scenario_seed = dataset<std::uint64_t>(create, "scenario/seed", {k});
    scenario_friction = dataset<double>(create, "scenario/friction_scale", {k});
    scenario_mass = dataset<double>(create, "scenario/mass_scale", {k});
  }
  if (state_width > 0) {
    algorithm_state = dataset<double>(create, "algorithm/state", {i, state_width});
  }
  best_fitness = dataset<double>(create, "generation/best_fitness", {});
  island_best = dataset<double>(create, "generation/island_best", {i});
  island_mean = dataset<double>(create, "generation/island_mean", {i});
  evaluations = dataset<std::int64_t>(create, "generation/evaluations", {});
  wall_seconds = dataset<double>(create, "generation/wall_seconds", {});
  evaluation_seconds = dataset<double>(create, "generation/evaluation_seconds", {});
  for (std::size_t c = 0; c < migration.size(); ++c) {
    const std::string name = cat("migration/", kMigrationColumns[c]);
    migration[c] = c + 1 < migration.size()
                       ? dataset<std::int64_t>(create, name, {}, kMigrationChunkRows)
                       : dataset<double>(create, name, {}, kMigrationChunkRows);
  }
}

RunLog::RunLog(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
RunLog::RunLog(RunLog&&) noexcept = default;
RunLog& RunLog::operator=(RunLog&&) noexcept = default;
RunLog::~RunLog() = default;

namespace {

// The cause of a failed write in the words of a message: the system's or HDF5's reason, and what
// the user can do about it.
std::string write_failure(const h5::WriteError& e) {
  std::string text = e.object().empty() ? e.reason() : cat(e.object(), ": ", e.reason());
  if (e.reason().find("No space left") != std::string::npos) text += "; free some space";
  return text;
}

}  // namespace

RunLog RunLog::create(const std::string& path, const RunHeader& header) {
  // Built beside its final name and moved into place with its header complete, so that a kill or
  // a failure at any moment leaves either no log or a readable one.
  const std::string part = path + ".part";
  try {
    RunLog log = create_at(part, path, header);
    std::filesystem::rename(part, path);
    return log;
  } catch (const h5::WriteError& e) {
    std::error_code ignored;
    std::filesystem::remove(part, ignored);
    throw std::runtime_error(cat(path, ": cannot create the log (", write_failure(e), ")"));
  } catch (...) {
    std::error_code ignored;
    std::filesystem::remove(part, ignored);
    throw;
  }
}

RunLog RunLog::create_at(const std::string& file_path, const std::string& path,
                         const RunHeader& header) {
  EVOWALK_CHECK(header.islands > 0 && header.population > 0 && header.genes.size() > 0);
  auto log = std::make_unique<Impl>(h5::File::create_latest(file_path), path);
  log->islands = static_cast<hsize_t>(header.islands);
  log->population = static_cast<hsize_t>(header.population);
  log->genes = static_cast<hsize_t>(header.genes.size());
  log->scenarios = static_cast<hsize_t>(header.scenarios);
  log->set_state_sizes(header);
  h5::File& file = log->file;
  file.attribute("schema", std::string(kSchema));
  // The oldest version that holds what this log holds, so such logs are laid out as before.
  const bool budget = header.evaluation_budget > 0;
  file.attribute("schema_version", std::int64_t{budget ? 4 : log->state_width > 0 ? 3 : 2});
  file.attribute("evowalk_version", std::string(EVOWALK_VERSION));
  file.attribute("git_commit", std::string(EVOWALK_GIT_COMMIT));
  file.attribute("seed", header.seed);
  file.attribute("islands", std::int64_t{header.islands});
  file.attribute("population", std::int64_t{header.population});
  file.attribute("genes", static_cast<std::int64_t>(header.genes.size()));
  // Only where there is a scenario axis, so that a one-scenario log is laid out as before it.
  if (header.scenarios > 1) file.attribute("scenarios", std::int64_t{header.scenarios});
  if (budget) {
    file.attribute("evaluation_budget", header.evaluation_budget);
    file.attribute("budget_rule", std::string(kBudgetRule));
  }
  file.write_string("job", header.job_text);
  file.write_string("provenance", header.provenance_json);

  std::vector<std::string> names, units;
  std::vector<double> lower, upper;
  for (const Gene& gene : header.genes.genes) {
    names.push_back(gene.name);
    units.push_back(gene.unit);
    lower.push_back(gene.lower);
    upper.push_back(gene.upper);
  }
  file.write_strings("genome/name", names);
  file.write_strings("genome/unit", units);
  file.write("genome/lower", lower, {lower.size()});
  file.write("genome/upper", upper, {upper.size()});
  if (log->state_width > 0) {
    file.write_strings("algorithm/name", header.algorithms);
    const std::vector<std::int64_t> sizes(header.state_sizes.begin(), header.state_sizes.end());
    file.write("algorithm/state_size", sizes, {sizes.size()});
  }

  log->bind(true);
  log->status =
      file.create_fixed_string("status", kStatusBytes, run_status_name(RunStatus::kRunning));
  log->generations_completed = file.create_scalar<std::int64_t>("generations_completed", 0);
  // SWMR forbids creating objects and attributes from here on; everything above is final.
  file.start_swmr_write();
  return RunLog(std::move(log));
}

RunLog RunLog::resume(const std::string& path, const RunHeader& header,
                      std::optional<std::int64_t> generations) {
  // A dead SWMR writer leaves the file marked open, and HDF5 1.10 has no call to clear that
  // mark, so the complete generations are copied to a fresh file that then takes the old one's
  // place; the copy also drops a half-written generation.
  const std::string part = path + ".part";
  try {
    LogReader old(path);
    if (old.islands != header.islands || old.population != header.population ||
        old.genes != header.genes.size()) {
      throw InputError(cat(path, ": the log holds ", old.islands, " islands x ", old.population,
                           " individuals x ", old.genes, " genes, the run has ", header.islands,
                           " x ", header.population, " x ", header.genes.size()));
    }
    if (old.scenarios != header.scenarios) {
      throw InputError(cat(path, ": the log holds ", old.scenarios,
                           " scenarios per evaluation, the run has ", header.scenarios));
    }
    const std::vector<std::int64_t> sizes(header.state_sizes.begin(), header.state_sizes.end());
    const bool stateless =
        std::all_of(sizes.begin(), sizes.end(), [](std::int64_t size) { return size == 0; });
    if (old.state_sizes != sizes && !(old.state_sizes.empty() && stateless)) {
      throw InputError(cat(path, ": the log's algorithm states do not fit the run's algorithms"));
    }
    if (old.file().exists("algorithm/name")) {
      const std::vector<std::string> names = old.file().open("algorithm/name").read_strings();
      if (names != header.algorithms) {
        std::string logged, wanted;
        for (const std::string& name : names) logged += cat(logged.empty() ? "" : ", ", name);
        for (const std::string& name : header.algorithms) {
          wanted += cat(wanted.empty() ? "" : ", ", name);
        }
        throw InputError(cat(path, ": algorithm/name says the islands run ", logged,
                             ", but the log's job runs ", wanted));
      }
    }
    const std::int64_t n = generations.value_or(old.generations());
    if (n < 0 || n > old.generations()) {
      throw InputError(cat(path, ": cannot resume after ", n, " generations: the log has ",
                           old.generations(), " complete generations"));
    }
    RunLog copy = create_at(part, path, header);
    hsize_t migrations = 0;
    for (std::int64_t g = 0; g < n; ++g) {
      const GenerationRecord record = read_generation(old, g, migrations);
      migrations += record.migrations.size();
      copy.write(record);
    }
    // Only a copy that is whole on disk may take the old log's place.
    copy.close();
  } catch (const h5::WriteError& e) {
    std::error_code ignored;
    std::filesystem::remove(part, ignored);
    throw std::runtime_error(cat(path, ": cannot rewrite the log to resume it (", write_failure(e),
                                 "); it is unchanged"));
  } catch (...) {
    std::error_code ignored;
    std::filesystem::remove(part, ignored);
    throw;
  }
  std::error_code error;
  std::filesystem::rename(part, path, error);
  if (error) {
    throw std::runtime_error(
        cat(path, ": cannot replace the log with its copy ", part, " (", error.message(), ")"));
  }

  auto log = std::make_unique<Impl>(h5::File::open_swmr_write(path), path);
  log->islands = static_cast<hsize_t>(header.islands);
  log->population = static_cast<hsize_t>(header.population);
  log->genes = static_cast<hsize_t>(header.genes.size());
  log->scenarios = static_cast<hsize_t>(header.scenarios);
  log->set_state_sizes(header);
  log->bind(false);
  log->status = log->file.open("status");
  log->generations_completed = log->file.open("generations_completed");
  log->generations = log->generations_completed.read_scalar<std::int64_t>();
  log->migration_rows = log->migration[0].dims()[0];
  return RunLog(std::move(log));
}

void RunLog::append(const GenerationRecord& r) {
  Impl& log = *impl_;
  EVOWALK_CHECK(!log.broken);
  h5::quiet();  // the log may be written from a thread other than the one that opened it
  try {
    write(r);
  } catch (const h5::WriteError& e) {
    log.broken = true;
    const std::int64_t g = log.generations;
    throw std::runtime_error(cat(log.path, ": cannot log generation ", g, " (", write_failure(e),
                                 "); the log keeps ",
                                 g == 0 ? std::string("no complete generation")
                                        : cat("generations 0 to ", g - 1, " complete"),
                                 ": run the same command to resume"));
  }
}

void RunLog::write(const GenerationRecord& r) {
  Impl& log = *impl_;
  const hsize_t rows = log.islands * log.population;
  EVOWALK_CHECK(r.generation == log.generations);
  EVOWALK_CHECK(static_cast<hsize_t>(r.genomes.rows()) == rows &&
                static_cast<hsize_t>(r.genomes.cols()) == log.genes);
  EVOWALK_CHECK(r.results.size() == rows && r.origin.size() == rows && r.parents.size() == rows);
  EVOWALK_CHECK(r.island_best.size() == log.islands && r.island_mean.size() == log.islands);
  for (const MigrationRecord& m : r.migrations) EVOWALK_CHECK(m.generation == r.generation);
  // Readers find a generation's migration rows by counting immigrants (read_generation).
  EVOWALK_CHECK(std::ssize(r.migrations) == std::count(r.origin.begin(), r.origin.end(), kMigrant));

  // Every dataset is extended to g + 1 rows and row g written, so a failed append can be retried.
  const auto g = static_cast<hsize_t>(log.generations);
  auto put = [g](h5::Dataset& d, const auto* data) {
    d.resize(g + 1);
    d.write_rows(g, 1, data);
  };
  put(log.genome, r.genomes.data());
  // Every metric of `results`, row-major, to one dataset each.
  auto put_results = [&](const std::vector<EvalResult>& results, std::vector<h5::Dataset>& metrics,
                         h5::Dataset& steps, h5::Dataset& termination, h5::Dataset& valid) {
    const std::size_t n = results.size();
    log.reals.resize(n);
    for (std::size_t k = 0; k < metrics.size(); ++k) {
      for (std::size_t j = 0; j < n; ++j) log.reals[j] = value_of(real_metrics()[k], results[j]);
      put(metrics[k], log.reals.data());
    }
    log.ints.resize(n);
    for (std::size_t j = 0; j < n; ++j) log.ints[j] = results[j].steps;
    put(steps, log.ints.data());
    log.bytes.resize(n);
    for (std::size_t j = 0; j < n; ++j)
      log.bytes[j] = static_cast<std::int8_t>(results[j].termination);
    put(termination, log.bytes.data());
    for (std::size_t j = 0; j < n; ++j) log.bytes[j] = results[j].valid ? 1 : 0;
    put(valid, log.bytes.data());
  };
  put_results(r.results, log.metrics, log.steps, log.termination, log.valid);
  if (log.scenarios > 1) {
    EVOWALK_CHECK(r.scenario_results.size() == rows * log.scenarios &&
                  r.scenario_seed.size() == log.scenarios &&
                  r.scenario_friction.size() == log.scenarios &&
                  r.scenario_mass.size() == log.scenarios);
    put_results(r.scenario_results, log.scenario_metrics, log.scenario_steps,
                log.scenario_termination, log.scenario_valid);
    put(log.scenario_seed, r.scenario_seed.data());
    put(log.scenario_friction, r.scenario_friction.data());
    put(log.scenario_mass, r.scenario_mass.data());
  }
  put(log.origin, r.origin.data());
  log.ints.resize(2 * rows);
  for (hsize_t j = 0; j < rows; ++j) {
    log.ints[2 * j] = r.parents[j][0];
    log.ints[2 * j + 1] = r.parents[j][1];
  }
  put(log.parents, log.ints.data());

  if (log.state_width > 0) {
    // Each island's state, padded with NaN to the widest.
    EVOWALK_CHECK(r.algorithm_state.size() == log.islands);
    log.reals.assign(log.islands * log.state_width, std::numeric_limits<double>::quiet_NaN());
    for (hsize_t i = 0; i < log.islands; ++i) {
      EVOWALK_CHECK(std::ssize(r.algorithm_state[i]) == log.state_sizes[i]);
      std::copy(r.algorithm_state[i].begin(), r.algorithm_state[i].end(),
                log.reals.begin() + static_cast<std::ptrdiff_t>(i * log.state_width));
    }
    put(log.algorithm_state, log.reals.data());
  }
  put(log.best_fitness, &r.best_fitness);
  put(log.island_best, r.island_best.data());
  put(log.island_mean, r.island_mean.data());
  put(log.evaluations, &r.evaluations);
  put(log.wall_seconds, &r.wall_seconds);
  put(log.evaluation_seconds, &r.evaluation_seconds);

  const hsize_t moved = r.migrations.size();
  if (moved > 0) {
    log.ints.resize(moved);
    log.reals.resize(moved);
    for (std::size_t c = 0; c + 1 < log.migration.size(); ++c) {
      for (hsize_t k = 0; k < moved; ++k) {
        const MigrationRecord& m = r.migrations[k];
        const std::array<std::int64_t, 5> columns = {m.generation, m.source_island, m.source_index,
                                                     m.target_island, m.target_index};
        log.ints[k] = columns[c];
      }
      log.migration[c].resize(log.migration_rows + moved);
      log.migration[c].write_rows(log.migration_rows, moved, log.ints.data());
    }
    for (hsize_t k = 0; k < moved; ++k) log.reals[k] = r.migrations[k].fitness;
    log.migration.back().resize(log.migration_rows + moved);
    log.migration.back().write_rows(log.migration_rows, moved, log.reals.data());
  }
  // The data reaches the file before the count that makes readers look at it.
  log.file.flush();
  log.generations_completed.write_scalar<std::int64_t>(log.generations + 1);
  log.status.write_fixed_string(run_status_name(RunStatus::kRunning));
  log.file.flush();
  log.generations += 1;
  log.migration_rows += moved;
}

void RunLog::set_status(RunStatus status) {
  Impl& log = *impl_;
  EVOWALK_CHECK(!log.broken);
  h5::quiet();
  try {
    log.status.write_fixed_string(run_status_name(status));
    log.file.flush();
  } catch (const h5::WriteError& e) {
    log.broken = true;
    throw std::runtime_error(cat(log.path, ": cannot mark the log ", run_status_name(status), " (",
                                 write_failure(e), ")"));
  }
}

void RunLog::mark_failed() noexcept {
  if (impl_->broken) return;
  try {
    set_status(RunStatus::kFailed);
  } catch (...) {
    // The failure being reported matters more; the log still holds its complete generations.
  }
}

bool RunLog::broken() const { return impl_->broken; }

void RunLog::close() {
  Impl& log = *impl_;
  // Every dataset first: HDF5 defers closing a file while objects of it are open.
  for (h5::Dataset* d : {&log.genome,
                         &log.steps,
                         &log.termination,
                         &log.valid,
                         &log.origin,
                         &log.parents,
                         &log.best_fitness,
                         &log.island_best,
                         &log.island_mean,
                         &log.evaluations,
                         &log.wall_seconds,
                         &log.evaluation_seconds,
                         &log.status,
                         &log.generations_completed,
                         &log.scenario_steps,
                         &log.scenario_termination,
                         &log.scenario_valid,
                         &log.scenario_seed,
                         &log.scenario_friction,
                         &log.scenario_mass,
                         &log.algorithm_state}) {
    *d = h5::Dataset();
  }
  log.metrics.clear();
  log.scenario_metrics.clear();
  for (auto& column : log.migration) column = h5::Dataset();
  try {
    log.file.close();
  } catch (const h5::WriteError& e) {
    log.broken = true;
    throw std::runtime_error(cat(log.path, ": cannot close the log (", write_failure(e), ")"));
  }
}

std::int64_t RunLog::generations() const { return impl_->generations; }

const std::string& RunLog::path() const { return impl_->path; }

namespace {

RunInfo read_logged_info(const std::string& path) {
  LogReader log(path);
  h5::File& file = log.file();
  RunInfo info;
  info.status = file.open("status").read_string();
  if (!parse_name(kRunStatusNames, info.status)) {
    throw InputError(cat(path, ": status is \"", printable(info.status),
                         "\", not running, complete, stopped or failed: the log is damaged"));
  }
  info.generations = log.generations();
  info.job_text = file.open("job").read_string();
  info.provenance_json = file.open("provenance").read_string();
  info.evowalk_version = file.string_attribute("evowalk_version");
  info.git_commit = file.string_attribute("git_commit");
  info.islands = log.islands;
  info.population = log.population;
  info.genes = log.genes;
  info.scenarios = log.scenarios;
  info.seed = file.uint_attribute("seed");
  info.gene_names = file.open("genome/name").read_strings();
  const auto g = unsigned_of(info.generations);
  std::vector<double> best(g);
  std::vector<double> wall(g);
  std::vector<std::int64_t> evaluations(g);
  if (g > 0) {
    log.open("generation/best_fitness", {}).read({0}, {g}, best.data());
    log.open("generation/wall_seconds", {}).read({0}, {g}, wall.data());
    log.open("generation/evaluations", {}).read({0}, {g}, evaluations.data());
  }
  info.best_fitness = std::numeric_limits<double>::quiet_NaN();
  for (double b : best) {
    if (std::isnan(info.best_fitness) || b > info.best_fitness) info.best_fitness = b;
  }
  info.evaluations = std::accumulate(evaluations.begin(), evaluations.end(), std::int64_t{0});
  info.wall_seconds = std::accumulate(wall.begin(), wall.end(), 0.0);
  info.generation_best = std::move(best);
  info.generation_evaluations = std::move(evaluations);
  return info;
}

}  // namespace

const char* hdf5_version() { return H5_VERS_INFO; }

RunInfo read_run_info(const std::string& path) {
  RunInfo info = read_logged_info(path);
  // Asked once the reader above has closed the file: HDF5 refuses to open a file twice in one
  // process with different flags.
  info.left_open = h5::File::marked_open(path);
  return info;
}

Genome read_genome(const std::string& path, std::int64_t g, int island, int index) {
  LogReader log(path);
  log.check_individual(g, island, index);
  const hsize_t genes = unsigned_of(log.genes);
  Genome genome(genes);
  log.open("population/genome", {unsigned_of(log.islands), unsigned_of(log.population), genes})
      .read({unsigned_of(g), unsigned_of(island), unsigned_of(index), 0}, {1, 1, 1, genes},
            genome.data());
  return genome;
}

double read_fitness(const std::string& path, std::int64_t g, int island, int index) {
  LogReader log(path);
  log.check_individual(g, island, index);
  double fitness = 0;
  log.open("population/fitness", {unsigned_of(log.islands), unsigned_of(log.population)})
      .read({unsigned_of(g), unsigned_of(island), unsigned_of(index)}, {1, 1, 1}, &fitness);
  return fitness;
}

GenerationRecord read_generation(const std::string& path, std::int64_t g) {
  LogReader log(path);
  return read_generation(log, g);
}

Location find_best(const std::string& path, std::optional<std::int64_t> generation,
                   std::optional<int> island) {
  LogReader log(path);
  if (log.generations() == 0) {
    throw InputError(cat(path, ": the log has no complete generation yet"));
  }
  if (generation) log.check_generation(*generation);
  if (island) log.check_island(*island);
  const std::int64_t g0 = generation.value_or(0);
  const std::int64_t g1 = generation ? *generation + 1 : log.generations();
  const int i0 = island.value_or(0);
  const int i1 = island ? *island + 1 : log.islands;
  const hsize_t population = unsigned_of(log.population);
  const hsize_t count = unsigned_of(i1 - i0);
  h5::Dataset fitness = log.open("population/fitness", {unsigned_of(log.islands), population});
  // One generation at a time: memory stays flat however long the run.
  std::vector<double> values(count * population);
  std::optional<Location> best;
  for (std::int64_t g = g0; g < g1; ++g) {
    fitness.read({unsigned_of(g), unsigned_of(i0), 0}, {1, count, population}, values.data());
    for (hsize_t k = 0; k < values.size(); ++k) {
      const double f = values[k];
      if (!best || f > best->fitness || (std::isnan(best->fitness) && !std::isnan(f))) {
        best =
            Location{g, i0 + static_cast<int>(k / population), static_cast<int>(k % population), f};
      }
    }
  }
  return *best;
}

}  // namespace evowalk
