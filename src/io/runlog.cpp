#include "runlog.hpp"

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <system_error>

#include "bits.hpp"
#include "check.hpp"
#include "error.hpp"
#include "ga.hpp"
#include "h5.hpp"
#include "names.hpp"
#include "runlog_format.hpp"
#include "runlog_reader.hpp"
#include "text.hpp"

namespace evowalk {
namespace {

constexpr auto kMigrant = static_cast<std::int8_t>(Origin::kMigrant);

}  // namespace

const char* run_status_name(RunStatus status) { return name_of(kRunStatusNames, status); }

struct RunLog::Impl {
  Impl(h5::File f, std::string final_path) : file(std::move(f)), path(std::move(final_path)) {}

  // Creates (`create`) or opens every dataset of log_datasets() the log holds that grows with the
  // generations or the migrants.
  void bind(bool create);
  void set_shape(const RunHeader& header) {
    shape.islands = static_cast<hsize_t>(header.islands);
    shape.population = static_cast<hsize_t>(header.population);
    shape.genes = static_cast<hsize_t>(header.genes.size());
    shape.scenarios = static_cast<hsize_t>(header.scenarios);
    archives = header.archives;
    archives.resize(header.islands);
    state_sizes = header.state_sizes;
    state_sizes.resize(header.islands, 0);
    shape.state_width = 0;
    shape.archive_width = 0;
    for (int i = 0; i < header.islands; ++i) {
      const Algorithm::Archive& a = archives[static_cast<std::size_t>(i)];
      int& size = state_sizes[static_cast<std::size_t>(i)];
      size -= a.cells * a.cell_size;
      EVOWALK_CHECK(size >= 0 && (a.cells > 0) == (a.cell_size > 0));
      shape.state_width = std::max(shape.state_width, static_cast<hsize_t>(size));
      if (a.cells > 0) {
        shape.archive_width = std::max(shape.archive_width, static_cast<hsize_t>(a.cell_size));
      }
    }
    shape.state_sizes = &state_sizes;
    shape.archives = &archives;
    shape.genome_policy = header.genome_policy;
    shape.state_policy = header.state_policy;
    shape.drawn_damage = header.drawn_damage;
    archive_before.clear();
    for (const Algorithm::Archive& a : archives) {
      archive_before.emplace_back(static_cast<std::size_t>(a.cells) * a.cell_size,
                                  std::numeric_limits<double>::quiet_NaN());
    }
  }
  // Names the fields of every island's state in the attributes of algorithm/state, and those of
  // its archive's cells in archive/value's (for readers that decode the state by name); a header
  // without layouts names none.
  void name_state_fields(const RunHeader& header) {
    struct Named {
      std::vector<std::int64_t> island, offset, count, repeat, stride;
      std::vector<std::string> name;
      void add(std::size_t i, const LoggedField& f) {
        island.push_back(static_cast<std::int64_t>(i));
        name.push_back(f.name);
        offset.push_back(f.offset);
        count.push_back(f.count);
        repeat.push_back(f.repeat);
        stride.push_back(f.stride);
      }
      void attach(h5::Dataset& d) const {
        if (name.empty()) return;
        d.attribute(kStateFieldAttributes[0], island);
        d.attribute(kStateFieldAttributes[1], name);
        d.attribute(kStateFieldAttributes[2], offset);
        d.attribute(kStateFieldAttributes[3], count);
        d.attribute(kStateFieldAttributes[4], repeat);
        d.attribute(kStateFieldAttributes[5], stride);
      }
    } state, cell;
    for (std::size_t i = 0; i < header.state_layouts.size(); ++i) {
      const int size = header.state_sizes[i];
      const SplitFields split =
          split_fields(logged_fields(header.state_layouts[i], size), size, archives[i]);
      for (const LoggedField& f : split.state) state.add(i, f);
      for (const LoggedField& f : split.cell) cell.add(i, f);
    }
    if (shape.state_width > 0) {
      state.attach(
          dataset(shape.state_policy == StatePolicy::kAll ? "algorithm/state" : "latest/state"));
    }
    if (shape.archive_width > 0) cell.attach(dataset("archive/value"));
  }
  // The cells of every island's archive that generation `r` changed, into buffers.archive.
  void find_archive_changes(const GenerationRecord& r) {
    ArchiveChanges& c = buffers.archive;
    c = {};
    if (shape.archive_width == 0) return;
    const auto width = static_cast<std::ptrdiff_t>(shape.archive_width);
    for (std::size_t i = 0; i < archives.size(); ++i) {
      const Algorithm::Archive& a = archives[i];
      const std::vector<double>& state = r.algorithm_state[i];
      EVOWALK_CHECK(std::ssize(state) == state_sizes[i] + std::ssize(archive_before[i]));
      std::int64_t changed = 0;
      for (int cell = 0; cell < a.cells; ++cell) {
        const double* now = state.data() + state_sizes[i] + std::ptrdiff_t{cell} * a.cell_size;
        const double* before = archive_before[i].data() + std::ptrdiff_t{cell} * a.cell_size;
        if (std::memcmp(now, before, sizeof(double) * static_cast<std::size_t>(a.cell_size)) == 0) {
          continue;
        }
        c.generation.push_back(r.generation);
        c.island.push_back(static_cast<std::int64_t>(i));
        c.cell.push_back(cell);
        c.values.insert(c.values.end(), now, now + a.cell_size);
        c.values.resize(c.values.size() + static_cast<std::size_t>(width - a.cell_size),
                        std::numeric_limits<double>::quiet_NaN());
        ++changed;
      }
      c.per_island.push_back(changed);
    }
  }
  // After generation `r` was written whole: its archives are what the next one changes.
  void keep_archives(const GenerationRecord& r) {
    for (std::size_t i = 0; i < archives.size(); ++i) {
      if (archive_before[i].empty()) continue;
      const auto first = r.algorithm_state[i].begin() + state_sizes[i];
      std::copy(first, r.algorithm_state[i].end(), archive_before[i].begin());
    }
  }
  h5::Dataset& dataset(const std::string& name) {
    const auto found = std::find_if(datasets.begin(), datasets.end(),
                                    [&](const Bound& b) { return b.spec->name == name; });
    EVOWALK_CHECK(found != datasets.end());
    return found->dataset;
  }

  // Declared first, so it is closed after every dataset.
  h5::File file;
  std::string path;     // where the log lives (the file may have been written under another name)
  bool broken = false;  // a write failed: HDF5 can no longer be trusted to write this file
  LogShape shape;
  std::vector<int> state_sizes;              // per island, besides its archive
  std::vector<Algorithm::Archive> archives;  // per island
  // Per island, its archive after the last generation written (all NaN before the first).
  std::vector<std::vector<double>> archive_before;
  std::int64_t generations = 0;
  hsize_t migration_rows = 0;
  hsize_t kept_rows = 0;     // of kept/
  hsize_t archive_rows = 0;  // of archive/
  struct Bound {
    const LogDataset* spec;
    h5::Dataset dataset;
  };
  std::vector<Bound> datasets;  // in log_datasets() order
  h5::Dataset status, generations_completed;
  LogBuffers buffers;  // for one generation, reused
};

namespace {

// Whether `d` has one entry per individual, and the group it is in.
bool per_individual(const LogDataset& d) {
  return d.axes.size() >= 2 && d.axes[0] == LogAxis::kIsland && d.axes[1] == LogAxis::kIndividual;
}

std::string group_of(const LogDataset& d) { return d.name.substr(0, d.name.find('/')); }

}  // namespace

void RunLog::Impl::bind(bool create) {
  datasets.clear();
  // The names attributes are attached once their group's per-individual datasets exist, as logs
  // have always had them: attached earlier, HDF5 lays the file out otherwise.
  std::vector<std::size_t> unnamed;
  const auto name_them = [&] {
    for (std::size_t k : unnamed) datasets[k].dataset.attribute("names", datasets[k].spec->names);
    unnamed.clear();
  };
  for (const LogDataset& d : log_datasets()) {
    if (d.rows == LogRows::kHeader || !log_holds(d, shape)) {
      continue;
    }
    if (!unnamed.empty() &&
        (!per_individual(d) || group_of(d) != group_of(*datasets[unnamed[0]].spec))) {
      name_them();
    }
    if (!create) {
      datasets.push_back({&d, file.open(d.name)});
      continue;
    }
    const std::vector<hsize_t> row = log_row(d, shape);
    const hsize_t chunk =
        d.rows == LogRows::kMigrant || d.rows == LogRows::kKept || d.rows == LogRows::kArchiveChange
            ? kMigrationChunkRows
            : 1;
    h5::Dataset created;
    // Genes and states are doubles that barely compress: under a genome policy other than
    // "all", which exists to spare the writer, they are stored as they are (latest/, kept/genome,
    // algorithm/state); "all" keeps the layout its logs have always had.
    const bool raw =
        d.rows == LogRows::kLatestState ||
        (shape.genome_policy != GenomePolicy::kAll &&
         (d.rows == LogRows::kLatest || d.name == "kept/genome" || d.name == "algorithm/state"));
    switch (d.type) {
      case LogType::kFloat64:
        created = file.create_extendible<double>(d.name, row, chunk, !raw);
        break;
      case LogType::kInt64:
        created = file.create_extendible<std::int64_t>(d.name, row, chunk);
        break;
      case LogType::kUint64:
        created = file.create_extendible<std::uint64_t>(d.name, row, chunk);
        break;
      case LogType::kInt8:
        created = file.create_extendible<std::int8_t>(d.name, row, chunk);
        break;
      case LogType::kString:
        EVOWALK_CHECK(false);
    }
    if (d.unit != nullptr) created.attribute("unit", std::string(d.unit));
    if (!d.names.empty()) unnamed.push_back(datasets.size());
    datasets.push_back({&d, std::move(created)});
  }
  name_them();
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

namespace {

// Every island's cell centres as archive/centre holds them: islands x cells x dimensions, each
// the largest island's, NaN-padded.
struct CentreTable {
  hsize_t cells = 0, dims = 0;
  std::vector<double> values;
};

CentreTable centre_table(const RunHeader& header) {
  CentreTable t;
  const auto islands = static_cast<std::size_t>(header.islands);
  std::vector<hsize_t> cells(islands, 0), dims(islands, 0);
  for (std::size_t i = 0; i < std::min(islands, header.archives.size()); ++i) {
    cells[i] = static_cast<hsize_t>(header.archives[i].cells);
    if (i < header.cell_centres.size() && cells[i] > 0) {
      EVOWALK_CHECK(header.cell_centres[i].size() % cells[i] == 0);
      dims[i] = header.cell_centres[i].size() / cells[i];
    }
    t.cells = std::max(t.cells, cells[i]);
    t.dims = std::max(t.dims, dims[i]);
  }
  t.values.assign(islands * t.cells * t.dims, std::numeric_limits<double>::quiet_NaN());
  for (std::size_t i = 0; i < islands; ++i) {
    for (hsize_t c = 0; c < cells[i]; ++c) {
      for (hsize_t k = 0; k < dims[i]; ++k) {
        t.values[(i * t.cells + c) * t.dims + k] = header.cell_centres[i][c * dims[i] + k];
      }
    }
  }
  return t;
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
  log->set_shape(header);
  h5::File& file = log->file;
  file.attribute("schema", std::string(kSchema));
  // The oldest version that holds what this log holds, so such logs are laid out as before.
  const bool budget = header.evaluation_budget > 0;
  const bool some_genomes = header.genome_policy != GenomePolicy::kAll;
  const bool archive = log->shape.archive_width > 0;
  const bool state = archive || log->shape.state_width > 0;
  const bool latest_state = header.state_policy != StatePolicy::kAll && log->shape.state_width > 0;
  file.attribute("schema_version", std::int64_t{latest_state                     ? 7
                                                : archive || header.drawn_damage ? 6
                                                : some_genomes                   ? 5
                                                : budget                         ? 4
                                                : state                          ? 3
                                                                                 : 2});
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
  if (some_genomes) {
    file.attribute(kGenomePolicyAttribute,
                   std::string(name_of(kGenomePolicyNames, header.genome_policy)));
  }
  if (latest_state) {
    file.attribute(kStatePolicyAttribute,
                   std::string(name_of(kStatePolicyNames, header.state_policy)));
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
  if (state) {
    file.write_strings("algorithm/name", header.algorithms);
    const std::vector<std::int64_t> sizes(log->state_sizes.begin(), log->state_sizes.end());
    file.write("algorithm/state_size", sizes, {sizes.size()});
  }
  if (archive) {
    std::vector<std::int64_t> cells, cell_sizes;
    for (const Algorithm::Archive& a : log->archives) {
      cells.push_back(a.cells);
      cell_sizes.push_back(a.cell_size);
    }
    file.write("algorithm/archive_cells", cells, {cells.size()});
    file.write("algorithm/archive_cell_size", cell_sizes, {cell_sizes.size()});
    const CentreTable centres = centre_table(header);
    file.write("archive/centre", centres.values, {log->shape.islands, centres.cells, centres.dims});
  }

  log->bind(true);
  if (state) log->name_state_fields(header);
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
  std::vector<std::vector<double>> archive_before;  // the copy's, after its last generation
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
    std::vector<std::int64_t> sizes(header.state_sizes.begin(), header.state_sizes.end());
    sizes.resize(unsigned_of(header.islands), 0);
    std::vector<Algorithm::Archive> archives = header.archives;
    archives.resize(unsigned_of(header.islands));
    for (std::size_t i = 0; i < sizes.size(); ++i) {
      sizes[i] -= std::int64_t{archives[i].cells} * archives[i].cell_size;
    }
    const bool stateless =
        std::all_of(sizes.begin(), sizes.end(), [](std::int64_t size) { return size == 0; });
    if ((old.state_sizes != sizes && !(old.state_sizes.empty() && stateless)) ||
        old.archives != archives) {
      const bool archived = std::any_of(archives.begin(), archives.end(),
                                        [](const Algorithm::Archive& a) { return a.cells > 0; });
      throw InputError(cat(path, ": the log's algorithm states do not fit the run's algorithms",
                           archived && old.archive_width == 0
                               ? " (a log before schema version 6 holds an archive whole in "
                                 "algorithm/state; this evowalk logs it in archive/)"
                               : ""));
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
    if (old.archive_width > 0) {
      const CentreTable centres = centre_table(header);
      h5::Dataset logged = old.file().open("archive/centre");
      std::vector<double> values(centres.values.size());
      const bool fits = logged.dims() == std::vector<hsize_t>{unsigned_of(header.islands),
                                                              centres.cells, centres.dims};
      if (fits) {
        logged.read({0, 0, 0}, logged.dims(), values.data());
      }
      if (!fits || !same_bits(values, centres.values)) {
        throw InputError(cat(path,
                             ": archive/centre: the log's archive cells are not those the "
                             "run's job makes"));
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
    archive_before = std::move(copy.impl_->archive_before);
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
  log->set_shape(header);
  log->bind(false);
  log->status = log->file.open("status");
  log->generations_completed = log->file.open("generations_completed");
  log->generations = log->generations_completed.read_scalar<std::int64_t>();
  log->migration_rows = log->dataset("migration/generation").dims()[0];
  if (header.genome_policy != GenomePolicy::kAll) {
    log->kept_rows = log->dataset("kept/generation").dims()[0];
  }
  if (log->shape.archive_width > 0) {
    log->archive_rows = log->dataset("archive/generation").dims()[0];
    log->archive_before = std::move(archive_before);
  }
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
  const LogShape& shape = log.shape;
  const hsize_t rows = shape.islands * shape.population;
  EVOWALK_CHECK(r.generation == log.generations);
  const auto genome_rows = static_cast<hsize_t>(r.genomes.rows());
  EVOWALK_CHECK((genome_rows == rows || (shape.genome_policy == GenomePolicy::kKeys &&
                                         genome_rows == stored_rows(r.genome_kept).size())) &&
                static_cast<hsize_t>(r.genomes.cols()) == shape.genes);
  EVOWALK_CHECK(r.results.size() == rows && r.origin.size() == rows && r.parents.size() == rows);
  EVOWALK_CHECK(r.island_best.size() == shape.islands && r.island_mean.size() == shape.islands);
  if (shape.scenarios > 1) {
    EVOWALK_CHECK(r.scenario_results.size() == rows * shape.scenarios &&
                  r.scenario_seed.size() == shape.scenarios &&
                  r.scenario_friction.size() == shape.scenarios &&
                  r.scenario_mass.size() == shape.scenarios &&
                  r.scenario_damaged_leg.size() == (shape.drawn_damage ? shape.scenarios : 0));
  }
  EVOWALK_CHECK(shape.genome_policy == GenomePolicy::kAll ? r.genome_kept.empty()
                                                          : r.genome_kept.size() == rows);
  for (const MigrationRecord& m : r.migrations) EVOWALK_CHECK(m.generation == r.generation);
  // Readers find a generation's migration rows by counting immigrants (read_generation).
  EVOWALK_CHECK(std::ssize(r.migrations) == std::count(r.origin.begin(), r.origin.end(), kMigrant));

  // Every dataset is extended to g + 1 rows and row g written, so a failed append can be retried;
  // migration/ likewise by this generation's migrants.
  const auto g = static_cast<hsize_t>(log.generations);
  const hsize_t moved = r.migrations.size();
  const hsize_t stored = stored_rows(r.genome_kept).size();
  EVOWALK_CHECK(r.algorithm_state.size() == shape.islands ||
                shape.state_width + shape.archive_width == 0);
  log.find_archive_changes(r);
  const hsize_t changed = log.buffers.archive.cell.size();
  for (Impl::Bound& bound : log.datasets) {
    const LogDataset& d = *bound.spec;
    hsize_t first = g, count = 1, extent = g + 1;
    switch (d.rows) {
      case LogRows::kMigrant:
        first = log.migration_rows, count = moved, extent = first + count;
        break;
      case LogRows::kKept:
        first = log.kept_rows, count = stored, extent = first + count;
        break;
      case LogRows::kArchiveChange:
        first = log.archive_rows, count = changed, extent = first + count;
        break;
      case LogRows::kLatest:
        // The other row holds the last complete generation until this one is complete.
        first = g % kLatestRows, extent = kLatestRows;
        break;
      case LogRows::kLatestState:
        first = g % kLatestStateRows, extent = kLatestStateRows;
        break;
      case LogRows::kHeader:
      case LogRows::kGeneration:
        break;
    }
    if (count == 0) continue;
    const void* data = d.fill(d, r, shape, log.buffers);
    bound.dataset.resize(extent);
    switch (d.type) {
      case LogType::kFloat64:
        bound.dataset.write_rows(first, count, static_cast<const double*>(data));
        break;
      case LogType::kInt64:
        bound.dataset.write_rows(first, count, static_cast<const std::int64_t*>(data));
        break;
      case LogType::kUint64:
        bound.dataset.write_rows(first, count, static_cast<const std::uint64_t*>(data));
        break;
      case LogType::kInt8:
        bound.dataset.write_rows(first, count, static_cast<const std::int8_t*>(data));
        break;
      case LogType::kString:
        EVOWALK_CHECK(false);
    }
  }
  // The data reaches the file before the count that makes readers look at it.
  log.file.flush();
  log.generations_completed.write_scalar<std::int64_t>(log.generations + 1);
  log.status.write_fixed_string(run_status_name(RunStatus::kRunning));
  log.file.flush();
  log.generations += 1;
  log.migration_rows += moved;
  log.kept_rows += stored;
  log.archive_rows += changed;
  log.keep_archives(r);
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
  log.datasets.clear();
  log.status = h5::Dataset();
  log.generations_completed = h5::Dataset();
  try {
    log.file.close();
  } catch (const h5::WriteError& e) {
    log.broken = true;
    throw std::runtime_error(cat(log.path, ": cannot close the log (", write_failure(e), ")"));
  }
}

std::int64_t RunLog::generations() const { return impl_->generations; }

const std::string& RunLog::path() const { return impl_->path; }

}  // namespace evowalk
