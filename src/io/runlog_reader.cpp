#include "runlog_reader.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>

#include "ga.hpp"

namespace evowalk {
namespace {

constexpr int kTerminations = static_cast<int>(kTerminationNames.size());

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
  if (log.file().exists("scenario/damaged_leg")) {
    r.scenario_damaged_leg.resize(k);
    log.open("scenario/damaged_leg", {k}).read({g, 0}, {1, k}, r.scenario_damaged_leg.data());
    for (std::int8_t leg : r.scenario_damaged_leg) {
      if (leg < 0 || leg > 3) {
        throw InputError(cat(log.path(), ": scenario/damaged_leg of generation ", g, " holds ",
                             int{leg}, ", not a leg (0 to 3): the log is damaged"));
      }
    }
  }
}

}  // namespace

std::vector<std::int8_t> LogReader::genome_kept(std::int64_t g) {
  const hsize_t islands_u = unsigned_of(islands), population_u = unsigned_of(population);
  std::vector<std::int8_t> codes(islands_u * population_u);
  open("population/genome_kept", {islands_u, population_u})
      .read({unsigned_of(g), 0, 0}, {1, islands_u, population_u}, codes.data());
  for (std::int8_t code : codes) {
    if (code < 0 || code >= static_cast<std::int8_t>(kGenomeKeptNames.size())) {
      throw InputError(cat(path(), ": population/genome_kept of generation ", g, " holds code ",
                           int{code}, ", expected 0 to ", kGenomeKeptNames.size() - 1));
    }
  }
  return codes;
}

void LogReader::read_archive_shape() {
  const auto n = unsigned_of(islands);
  std::array<std::vector<std::int64_t>, 2> columns;
  constexpr std::array<const char*, 2> kNames = {"algorithm/archive_cells",
                                                 "algorithm/archive_cell_size"};
  for (std::size_t c = 0; c < columns.size(); ++c) {
    h5::Dataset d = file_.open(kNames[c]);
    if (d.dims() != std::vector<hsize_t>{n}) {
      throw InputError(
          cat(path(), ": ", kNames[c], ": shape ", shape_text(d.dims()), ", expected (", n, ")"));
    }
    columns[c].resize(n);
    d.read({0}, {n}, columns[c].data());
  }
  constexpr std::int64_t kMostValues = std::int64_t{1} << 31;
  for (std::size_t i = 0; i < n; ++i) {
    const std::int64_t cells = columns[0][i], size = columns[1][i];
    if (cells < 0 || size < 0 || (cells > 0) != (size > 0) || cells * size >= kMostValues) {
      throw InputError(cat(path(), ": island ", i, "'s archive has ", cells, " cells of ", size,
                           " values: the log is damaged"));
    }
    archives[i] = {static_cast<int>(cells), static_cast<int>(size)};
    if (cells > 0) archive_width = std::max(archive_width, static_cast<hsize_t>(size));
  }
}

const std::vector<std::vector<double>>& LogReader::archives_after(std::int64_t g) {
  check_generation(g);
  const hsize_t n = unsigned_of(islands);
  if (archive_width > 0 && archive_changes_.empty()) {
    archive_changes_.resize(unsigned_of(generations_) * n);
    open("archive/changes", {n})
        .read({0, 0}, {unsigned_of(generations_), n}, archive_changes_.data());
  }
  if (g < archives_generation_ || archives_.empty()) {
    archives_.clear();
    for (const Algorithm::Archive& a : archives) {
      archives_.emplace_back(static_cast<std::size_t>(a.cells) * a.cell_size,
                             std::numeric_limits<double>::quiet_NaN());
    }
    archives_generation_ = -1;
    archive_row_ = 0;
  }
  if (archive_width == 0) return archives_;
  const hsize_t total = open("archive/generation", {}, false).dims()[0];
  std::array<std::vector<std::int64_t>, 3> where;
  constexpr std::array<const char*, 3> kColumns = {"archive/generation", "archive/island",
                                                   "archive/cell"};
  std::vector<double> values;
  for (std::int64_t at = archives_generation_ + 1; at <= g; ++at) {
    const auto first = static_cast<std::ptrdiff_t>(unsigned_of(at) * n);
    hsize_t count = 0;
    for (hsize_t i = 0; i < n; ++i) {
      const std::int64_t changed = archive_changes_[static_cast<std::size_t>(first) + i];
      const std::int64_t most = archives[i].cells;
      if (changed < 0 || changed > most) {
        throw InputError(cat(path(), ": archive/changes of generation ", at, ", island ", i, " is ",
                             changed, ", expected 0 to ", most, ": the log is damaged"));
      }
      count += unsigned_of(changed);
    }
    if (count == 0) continue;
    if (archive_row_ + count > total) {
      throw InputError(cat(path(), ": archive/: ", total, " rows, but generation ", at,
                           "'s changes need rows ", archive_row_, " to ", archive_row_ + count - 1,
                           ": the log is damaged"));
    }
    for (std::size_t c = 0; c < where.size(); ++c) {
      where[c].resize(count);
      open(kColumns[c], {}, false).read({archive_row_}, {count}, where[c].data());
    }
    values.resize(count * archive_width);
    open("archive/value", {archive_width}, false)
        .read({archive_row_, 0}, {count, archive_width}, values.data());
    hsize_t k = 0;
    for (hsize_t i = 0; i < n; ++i) {
      const Algorithm::Archive& a = archives[i];
      const std::int64_t changed = archive_changes_[static_cast<std::size_t>(first) + i];
      for (std::int64_t j = 0; j < changed; ++j, ++k) {
        const std::int64_t cell = where[2][k];
        if (where[0][k] != at || where[1][k] != static_cast<std::int64_t>(i) || cell < 0 ||
            cell >= a.cells) {
          throw InputError(cat(path(), ": archive/ row ", archive_row_ + k, " is generation ",
                               where[0][k], ", island ", where[1][k], ", cell ", cell,
                               ", expected generation ", at, ", island ", i, " and a cell below ",
                               a.cells, ": the log is damaged"));
        }
        std::copy_n(values.begin() + static_cast<std::ptrdiff_t>(k * archive_width), a.cell_size,
                    archives_[i].begin() + static_cast<std::ptrdiff_t>(cell * a.cell_size));
      }
    }
    archive_row_ += count;
  }
  archives_generation_ = g;
  return archives_;
}

hsize_t LogReader::first_kept(std::int64_t g) {
  if (kept_before_.empty()) {
    kept_before_.push_back(0);
    for (std::int64_t before = 0; before < generations_; ++before) {
      kept_before_.push_back(kept_before_.back() + stored_rows(genome_kept(before)).size());
    }
    const hsize_t total = open("kept/generation", {}, false).dims()[0];
    if (total < kept_before_.back()) {
      throw InputError(cat(path(), ": kept/: ", total, " rows, but population/genome_kept stores ",
                           kept_before_.back(), " genomes: the log is damaged"));
    }
  }
  return kept_before_[static_cast<std::size_t>(g)];
}

bool LogReader::holds_state(std::int64_t g) {
  if (state_policy == StatePolicy::kAll || state_width == 0) return true;
  std::int64_t held = -1;
  open("latest/state_generation", {}, false).read({unsigned_of(g) % kLatestStateRows}, {1}, &held);
  return held == g;
}

namespace {

// Generation g's genomes under a genome policy other than "all": the stored ones from kept/
// (whose coordinates must be theirs), those of latest/ where it holds the generation, NaN for
// the rest.
void read_kept_genomes(LogReader& log, hsize_t g, GenerationRecord& r) {
  const auto generation = static_cast<std::int64_t>(g);
  const hsize_t islands = unsigned_of(log.islands), population = unsigned_of(log.population);
  const hsize_t genes = unsigned_of(log.genes);
  r.genomes.setConstant(std::numeric_limits<double>::quiet_NaN());
  r.genome_kept = log.genome_kept(generation);
  if (log.genome_policy == GenomePolicy::kElites) {
    std::int64_t held = -1;
    log.open("latest/generation", {}, false).read({g % kLatestRows}, {1}, &held);
    if (held == generation) {
      log.open("latest/genome", {islands, population, genes}, false)
          .read({g % kLatestRows, 0, 0, 0}, {1, islands, population, genes}, r.genomes.data());
    }
  }
  const std::vector<hsize_t> rows = stored_rows(r.genome_kept);
  if (rows.empty()) return;
  const hsize_t first = log.first_kept(generation), count = rows.size();
  std::vector<double> kept(count * genes);
  log.open("kept/genome", {genes}, false).read({first, 0}, {count, genes}, kept.data());
  std::array<std::vector<std::int64_t>, 3> where;
  constexpr std::array<const char*, 3> kColumns = {"kept/generation", "kept/island", "kept/index"};
  for (std::size_t c = 0; c < where.size(); ++c) {
    where[c].resize(count);
    log.open(kColumns[c], {}, false).read({first}, {count}, where[c].data());
  }
  for (hsize_t k = 0; k < count; ++k) {
    const std::array<hsize_t, 3> expected = {g, rows[k] / population, rows[k] % population};
    for (std::size_t c = 0; c < where.size(); ++c) {
      if (where[c][k] != static_cast<std::int64_t>(expected[c])) {
        throw InputError(cat(log.path(), ": ", kColumns[c], " row ", first + k, " is ", where[c][k],
                             ", expected ", expected[c], ": the log is damaged"));
      }
    }
    r.genomes.row(static_cast<Eigen::Index>(rows[k])) =
        Eigen::Map<const Eigen::RowVectorXd>(kept.data() + k * genes, log.genes);
  }
}

}  // namespace

GenerationRecord read_generation(LogReader& log, std::int64_t generation,
                                 std::optional<hsize_t> first_migration) {
  log.check_generation(generation);
  const hsize_t g = unsigned_of(generation);
  const hsize_t islands = unsigned_of(log.islands), population = unsigned_of(log.population);
  const hsize_t genes = unsigned_of(log.genes), rows = islands * population;
  GenerationRecord r;
  r.generation = generation;
  r.genomes.resize(static_cast<Eigen::Index>(rows), log.genes);
  if (log.genome_policy == GenomePolicy::kAll) {
    log.open("population/genome", {islands, population, genes})
        .read({g, 0, 0, 0}, {1, islands, population, genes}, r.genomes.data());
  } else {
    read_kept_genomes(log, g, r);
  }

  r.results = read_results(log, "population", {islands, population}, g);
  if (log.scenarios > 1) read_scenarios(log, g, r);
  r.algorithm_state.assign(islands, {});
  if (log.state_width > 0) {
    const hsize_t w = log.state_width;
    std::vector<double> state(islands * w, std::numeric_limits<double>::quiet_NaN());
    if (log.state_policy == StatePolicy::kAll) {
      log.open("algorithm/state", {islands, w}).read({g, 0, 0}, {1, islands, w}, state.data());
    } else if (log.holds_state(generation)) {
      log.open("latest/state", {islands, w}, false)
          .read({g % kLatestStateRows, 0, 0}, {1, islands, w}, state.data());
    }
    for (hsize_t i = 0; i < islands; ++i) {
      const auto first = state.begin() + static_cast<std::ptrdiff_t>(i * w);
      r.algorithm_state[i].assign(first, first + log.state_sizes[i]);
    }
  }
  if (log.archive_width > 0) {
    const std::vector<std::vector<double>>& archives = log.archives_after(generation);
    for (hsize_t i = 0; i < islands; ++i) {
      r.algorithm_state[i].insert(r.algorithm_state[i].end(), archives[i].begin(),
                                  archives[i].end());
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
  info.genome_policy = name_of(kGenomePolicyNames, log.genome_policy);
  info.state_policy = name_of(kStatePolicyNames, log.state_policy);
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

GenomeKept read_genome_kept(const std::string& path, std::int64_t g, int island, int index) {
  LogReader log(path);
  log.check_individual(g, island, index);
  if (log.genome_policy == GenomePolicy::kAll) return GenomeKept::kStored;
  return static_cast<GenomeKept>(
      log.genome_kept(g)[unsigned_of(island) * unsigned_of(log.population) + unsigned_of(index)]);
}

Genome read_genome(const std::string& path, std::int64_t g, int island, int index) {
  LogReader log(path);
  log.check_individual(g, island, index);
  const hsize_t genes = unsigned_of(log.genes);
  Genome genome(genes);
  if (log.genome_policy != GenomePolicy::kAll) {
    const std::vector<std::int8_t> codes = log.genome_kept(g);
    const hsize_t row = unsigned_of(island) * unsigned_of(log.population) + unsigned_of(index);
    if (codes[row] != static_cast<std::int8_t>(GenomeKept::kStored)) {
      throw InputError(
          cat(path, ": the genome of generation ", g, ", island ", island, ", index ", index,
              " was not kept (log.genomes = \"", name_of(kGenomePolicyNames, log.genome_policy),
              "\" keeps ",
              log.genome_policy == GenomePolicy::kElites
                  ? "the genomes of each island's elites and each generation's best only"
                  : "only the genomes its algorithm cannot make again",
              "; population/genome_kept says which); only its fitness and metrics are logged"));
    }
    const std::vector<hsize_t> stored = stored_rows(codes);
    const hsize_t k =
        log.first_kept(g) +
        static_cast<hsize_t>(std::lower_bound(stored.begin(), stored.end(), row) - stored.begin());
    log.open("kept/genome", {genes}, false).read({k, 0}, {1, genes}, genome.data());
    return genome;
  }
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

std::vector<double> read_island_fitness(const std::string& path, int island,
                                        std::int64_t generations) {
  LogReader log(path);
  log.check_island(island);
  if (generations > 0) log.check_generation(generations - 1);
  const hsize_t n = unsigned_of(generations), population = unsigned_of(log.population);
  std::vector<double> fitness(n * population);
  if (n > 0) {
    log.open("population/fitness", {unsigned_of(log.islands), population})
        .read({0, unsigned_of(island), 0}, {n, 1, population}, fitness.data());
  }
  return fitness;
}

LoggedArchive read_archive(const std::string& path, int island, std::int64_t g) {
  LogReader log(path);
  log.check_island(island);
  log.check_generation(g);
  const Algorithm::Archive shape = log.archives[static_cast<std::size_t>(island)];
  if (shape.cells == 0) {
    throw InputError(cat(path, ": island ", island,
                         " keeps no archive in archive/ (a MAP-Elites island, in a log of schema "
                         "6 on)"));
  }
  return {shape.cells, shape.cell_size, log.archives_after(g)[static_cast<std::size_t>(island)]};
}

GenerationRecord read_generation(const std::string& path, std::int64_t g) {
  LogReader log(path);
  return read_generation(log, g);
}

bool holds_state(const std::string& path, std::int64_t g) {
  LogReader log(path);
  log.check_generation(g);
  return log.holds_state(g);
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
