#include "runlog_format.hpp"

#include <algorithm>
#include <limits>
#include <string_view>
#include <utility>

#include "check.hpp"
#include "ga.hpp"
#include "metrics.hpp"
#include "text.hpp"
#include "walker.hpp"

namespace evowalk {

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

std::string shape_text(const std::vector<hsize_t>& dims) {
  std::string text = "(";
  for (std::size_t a = 0; a < dims.size(); ++a) text += cat(a > 0 ? ", " : "", dims[a]);
  return text + ")";
}

namespace {

// The names of a logged enum's values 0, 1, ... (its table is in value order).
template <typename Table>
std::vector<std::string> value_names(const Table& table) {
  std::vector<std::string> names;
  for (std::string_view name : names_of(table)) names.emplace_back(name);
  return names;
}

// The results a dataset of population/ or scenario/ holds a field of.
const std::vector<EvalResult>& results_of(const LogDataset& d, const GenerationRecord& r) {
  return d.presence == LogPresence::kScenarios ? r.scenario_results : r.results;
}

// One field of every result, into the buffer of its type.
template <typename T, typename Field>
const T* result_field(std::vector<T>& buffer, const std::vector<EvalResult>& results, Field field) {
  buffer.resize(results.size());
  std::transform(results.begin(), results.end(), buffer.begin(), field);
  return buffer.data();
}

const void* fill_metric(const LogDataset& d, const GenerationRecord& r, const LogShape&,
                        LogBuffers& b) {
  const RealMetric& m = real_metrics()[static_cast<std::size_t>(d.metric)];
  return result_field(b.reals, results_of(d, r),
                      [&](const EvalResult& e) { return value_of(m, e); });
}

const void* fill_steps(const LogDataset& d, const GenerationRecord& r, const LogShape&,
                       LogBuffers& b) {
  return result_field(b.ints, results_of(d, r), [](const EvalResult& e) { return e.steps; });
}

const void* fill_termination(const LogDataset& d, const GenerationRecord& r, const LogShape&,
                             LogBuffers& b) {
  return result_field(b.bytes, results_of(d, r),
                      [](const EvalResult& e) { return static_cast<std::int8_t>(e.termination); });
}

const void* fill_valid(const LogDataset& d, const GenerationRecord& r, const LogShape&,
                       LogBuffers& b) {
  return result_field(b.bytes, results_of(d, r), [](const EvalResult& e) {
    return static_cast<std::int8_t>(e.valid ? 1 : 0);
  });
}

const void* fill_parents(const LogDataset&, const GenerationRecord& r, const LogShape&,
                         LogBuffers& b) {
  b.ints.resize(2 * r.parents.size());
  for (std::size_t j = 0; j < r.parents.size(); ++j) {
    b.ints[2 * j] = r.parents[j][0];
    b.ints[2 * j + 1] = r.parents[j][1];
  }
  return b.ints.data();
}

// Each island's state but its archive, padded with NaN to the widest.
const void* fill_state(const LogDataset&, const GenerationRecord& r, const LogShape& s,
                       LogBuffers& b) {
  EVOWALK_CHECK(r.algorithm_state.size() == s.islands);
  b.reals.assign(s.islands * s.state_width, std::numeric_limits<double>::quiet_NaN());
  for (hsize_t i = 0; i < s.islands; ++i) {
    const auto fixed = static_cast<std::ptrdiff_t>((*s.state_sizes)[i]);
    EVOWALK_CHECK(std::ssize(r.algorithm_state[i]) >= fixed);
    std::copy(r.algorithm_state[i].begin(), r.algorithm_state[i].begin() + fixed,
              b.reals.begin() + static_cast<std::ptrdiff_t>(i * s.state_width));
  }
  return b.reals.data();
}

// A column of the archive changes the writer put together (LogBuffers::archive).
template <auto member>
const void* fill_archive(const LogDataset&, const GenerationRecord&, const LogShape&,
                         LogBuffers& b) {
  return (b.archive.*member).data();
}

// The genomes of the stored rows, one kept/ row each.
const void* fill_kept_genome(const LogDataset&, const GenerationRecord& r, const LogShape& s,
                             LogBuffers& b) {
  const std::vector<hsize_t> rows = stored_rows(r.genome_kept);
  // A compact record holds the stored rows alone (GenerationRecord::genomes).
  if (static_cast<std::size_t>(r.genomes.rows()) == rows.size()) return r.genomes.data();
  b.reals.resize(rows.size() * s.genes);
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const auto genome = r.genomes.row(static_cast<Eigen::Index>(rows[k]));
    std::copy(genome.begin(), genome.end(),
              b.reals.begin() + static_cast<std::ptrdiff_t>(k * s.genes));
  }
  return b.reals.data();
}

// Column c of kept/'s coordinates (kKeptColumns): generation, island, index.
template <std::size_t c>
const void* fill_kept_column(const LogDataset&, const GenerationRecord& r, const LogShape& s,
                             LogBuffers& b) {
  const std::vector<hsize_t> rows = stored_rows(r.genome_kept);
  b.ints.resize(rows.size());
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const std::array<std::int64_t, 3> columns = {r.generation,
                                                 static_cast<std::int64_t>(rows[k] / s.population),
                                                 static_cast<std::int64_t>(rows[k] % s.population)};
    b.ints[k] = columns[c];
  }
  return b.ints.data();
}

const void* fill_latest_generation(const LogDataset&, const GenerationRecord& r, const LogShape&,
                                   LogBuffers& b) {
  b.ints.assign(1, r.generation);
  return b.ints.data();
}

// Column c of migration/ (kMigrationColumns), one row per migrant.
template <std::size_t c>
const void* fill_migration(const LogDataset&, const GenerationRecord& r, const LogShape&,
                           LogBuffers& b) {
  if constexpr (c + 1 == kMigrationColumns.size()) {
    b.reals.resize(r.migrations.size());
    for (std::size_t k = 0; k < r.migrations.size(); ++k) b.reals[k] = r.migrations[k].fitness;
    return b.reals.data();
  } else {
    b.ints.resize(r.migrations.size());
    for (std::size_t k = 0; k < r.migrations.size(); ++k) {
      const MigrationRecord& m = r.migrations[k];
      const std::array<std::int64_t, 5> columns = {m.generation, m.source_island, m.source_index,
                                                   m.target_island, m.target_index};
      b.ints[k] = columns[c];
    }
    return b.ints.data();
  }
}

template <std::size_t... c>
std::array<LogFill, sizeof...(c)> migration_fills(std::index_sequence<c...>) {
  return {&fill_migration<c>...};
}

constexpr std::array<const char*, 6> kMigrationMeanings = {
    "the generation the migrant arrived in",
    "the island it left",
    "its index there, in the generation before",
    "the island it joined",
    "its index there",
    "its fitness",
};

// A member of the record that holds the rows as they are logged: an array, or one value.
template <auto member>
const void* fill_array(const LogDataset&, const GenerationRecord& r, const LogShape&, LogBuffers&) {
  return (r.*member).data();
}

template <auto member>
const void* fill_value(const LogDataset&, const GenerationRecord& r, const LogShape&, LogBuffers&) {
  return &(r.*member);
}

// The metrics that schema version 2 added (kMetrics' names); the others are there from version 1.
constexpr std::array<std::string_view, 2> kMetricsOfVersion2 = {"duty_factor", "stride"};

std::int64_t version_of_metric(const RealMetric& m) {
  for (std::string_view added : kMetricsOfVersion2) {
    if (std::string_view(m.name).starts_with(added)) return 2;
  }
  return 1;
}

std::vector<LogDataset> make_log_datasets() {
  using enum LogAxis;
  constexpr auto kAlways = LogPresence::kAlways, kScenarios = LogPresence::kScenarios;
  constexpr auto kWithState = LogPresence::kAlgorithmState;
  constexpr auto kHeader = LogRows::kHeader, kGeneration = LogRows::kGeneration;
  using T = LogType;
  std::vector<LogDataset> t;
  const auto add = [&](std::string name, LogType type, LogRows rows, std::vector<LogAxis> axes,
                       LogPresence presence, std::int64_t since, std::string meaning,
                       LogFill fill = nullptr) -> LogDataset& {
    LogDataset& d = t.emplace_back();
    d.name = std::move(name);
    d.type = type;
    d.rows = rows;
    d.axes = std::move(axes);
    d.presence = presence;
    d.since = since;
    d.meaning = std::move(meaning);
    d.fill = fill;
    return d;
  };
  add("job", T::kString, kHeader, {}, kAlways, 1, "the resolved job, as TOML");
  add("provenance", T::kString, kHeader, {}, kAlways, 1,
      "hosts, ranks, threads, library versions, command line and start time, as JSON");
  add("genome/name", T::kString, kHeader, {kGene}, kAlways, 1, "each gene's name");
  add("genome/unit", T::kString, kHeader, {kGene}, kAlways, 1, "each gene's unit (\"1\": none)");
  add("genome/lower", T::kFloat64, kHeader, {kGene}, kAlways, 1, "each gene's lower bound");
  add("genome/upper", T::kFloat64, kHeader, {kGene}, kAlways, 1, "each gene's upper bound");
  add("algorithm/name", T::kString, kHeader, {kIsland}, kWithState, 3,
      "each island's algorithm ([algorithm] kind)");
  add("algorithm/state_size", T::kInt64, kHeader, {kIsland}, kWithState, 3,
      "the values of each island's state in algorithm/state (0 for an algorithm without state)");
  add("algorithm/archive_cells", T::kInt64, kHeader, {kIsland}, LogPresence::kArchive, 6,
      "the cells of each island's archive (0 for none): the end of its state, in archive/");
  add("algorithm/archive_cell_size", T::kInt64, kHeader, {kIsland}, LogPresence::kArchive, 6,
      "the values of one cell of each island's archive");
  add("archive/centre", T::kFloat64, kHeader, {kIsland, kArchiveCells, kDescriptors},
      LogPresence::kArchive, 6,
      "the point of descriptor space each cell of each island's archive stands for (a grid's bin "
      "centres, a CVT's centres), NaN-padded");
  const std::vector<std::string> terminations = value_names(kTerminationNames);
  // The fields of a result, to population/ (the aggregate over the scenarios) or scenario/.
  const auto results = [&](const std::string& group, const std::vector<LogAxis>& axes,
                           LogPresence presence, std::int64_t since, const char* of) {
    for (std::size_t k = 0; k < real_metrics().size(); ++k) {
      const RealMetric& m = real_metrics()[k];
      LogDataset& d =
          add(group + m.name, T::kFloat64, kGeneration, axes, presence,
              std::max(since, version_of_metric(m)),
              k == 0 ? cat("the fitness ", of) : cat("metric ", m.name, " ", of, " (metrics.hpp)"),
              &fill_metric);
      d.metric = static_cast<int>(k);
      d.unit = m.unit;
    }
    add(group + "steps", T::kInt64, kGeneration, axes, presence, since, cat("physics steps ", of),
        &fill_steps);
    add(group + "termination", T::kInt8, kGeneration, axes, presence, since,
        cat("why the episode ", of, " ended: codes of its names attribute"), &fill_termination)
        .names = terminations;
    add(group + "valid", T::kInt8, kGeneration, axes, presence, since,
        cat("1 if the episode ", of, " stayed physical, else 0"), &fill_valid);
  };
  add("population/genome", T::kFloat64, kGeneration, {kIsland, kIndividual, kGene},
      LogPresence::kEveryGenome, 1, "each individual's genes",
      &fill_array<&GenerationRecord::genomes>);
  add("population/genome_kept", T::kInt8, kGeneration, {kIsland, kIndividual},
      LogPresence::kSomeGenomes, 5,
      "what the log keeps of each individual's genome: codes of its names attribute (stored: in "
      "kept/genome; regenerable: its algorithm makes it again from algorithm/state of the "
      "generation before)",
      &fill_array<&GenerationRecord::genome_kept>)
      .names = value_names(kGenomeKeptNames);
  constexpr std::array<const char*, 3> kept_columns = {"generation", "island", "index"};
  const std::array<LogFill, 3> kept_fills = {&fill_kept_column<0>, &fill_kept_column<1>,
                                             &fill_kept_column<2>};
  for (std::size_t c = 0; c < kept_columns.size(); ++c) {
    add(cat("kept/", kept_columns[c]), T::kInt64, LogRows::kKept, {}, LogPresence::kSomeGenomes, 5,
        cat("the ", kept_columns[c], " of a stored genome; one row each, in row order"),
        kept_fills[c]);
  }
  add("kept/genome", T::kFloat64, LogRows::kKept, {kGene}, LogPresence::kSomeGenomes, 5,
      "the stored genome's genes", &fill_kept_genome);
  results("population/", {kIsland, kIndividual}, kAlways, 1, "of each individual");
  add("population/origin", T::kInt8, kGeneration, {kIsland, kIndividual}, kAlways, 1,
      "how each individual came to be: codes of its names attribute",
      &fill_array<&GenerationRecord::origin>)
      .names = value_names(kOriginNames);
  add("population/parents", T::kInt64, kGeneration, {kIsland, kIndividual, kParent}, kAlways, 1,
      "each individual's parents: rows of the generation before, -1 for none", &fill_parents);
  results("scenario/", {kIsland, kIndividual, kScenario}, kScenarios, 2, "in each scenario");
  add("scenario/seed", T::kUint64, kGeneration, {kScenario}, kScenarios, 2,
      "each scenario's seed (terrain and pushes)", &fill_array<&GenerationRecord::scenario_seed>);
  add("scenario/friction_scale", T::kFloat64, kGeneration, {kScenario}, kScenarios, 2,
      "each scenario's friction, as a multiple of the job's",
      &fill_array<&GenerationRecord::scenario_friction>);
  add("scenario/mass_scale", T::kFloat64, kGeneration, {kScenario}, kScenarios, 2,
      "each scenario's masses, as a multiple of the job's",
      &fill_array<&GenerationRecord::scenario_mass>);
  add("scenario/damaged_leg", T::kInt8, kGeneration, {kScenario}, LogPresence::kDrawnDamage, 6,
      "the leg each scenario's damage strikes (`[damage] leg = \"drawn\"`): codes of its names "
      "attribute",
      &fill_array<&GenerationRecord::scenario_damaged_leg>)
      .names = {"front_left", "front_right", "hind_left", "hind_right"};
  add("algorithm/state", T::kFloat64, kGeneration, {kIsland, kState}, LogPresence::kFixedState, 3,
      "each island's algorithm state after the generation (its archive aside), NaN-padded to the "
      "widest; its field_* attributes name its values",
      &fill_state);
  add("latest/state_generation", T::kInt64, LogRows::kLatestState, {}, LogPresence::kLatestState, 7,
      "the generation each row of latest/state holds (row g % 3: generation g)",
      &fill_latest_generation);
  add("latest/state", T::kFloat64, LogRows::kLatestState, {kIsland, kState},
      LogPresence::kLatestState, 7,
      "algorithm/state of the three latest generations alone (`[log] state = \"latest\"`), "
      "each row overwritten every third generation, so a resume continues from the last complete "
      "one; its field_* attributes name its values",
      &fill_state);
  add("archive/changes", T::kInt64, kGeneration, {kIsland}, LogPresence::kArchive, 6,
      "the cells of each island's archive the generation changed: its rows of archive/",
      &fill_archive<&ArchiveChanges::per_island>);
  constexpr std::array<const char*, 3> archive_columns = {"generation", "island", "cell"};
  const std::array<LogFill, 3> archive_fills = {&fill_archive<&ArchiveChanges::generation>,
                                                &fill_archive<&ArchiveChanges::island>,
                                                &fill_archive<&ArchiveChanges::cell>};
  for (std::size_t c = 0; c < archive_columns.size(); ++c) {
    add(cat("archive/", archive_columns[c]), T::kInt64, LogRows::kArchiveChange, {},
        LogPresence::kArchive, 6,
        cat("the ", archive_columns[c],
            " of a changed archive cell; one row each, by generation, island and cell"),
        archive_fills[c]);
  }
  add("archive/value", T::kFloat64, LogRows::kArchiveChange, {kCell}, LogPresence::kArchive, 6,
      "the changed cell's values after the generation, NaN-padded to the widest cell; its field_* "
      "attributes name them. An island's archive after generation g: every cell NaN, then each "
      "row of generations 0 to g in order",
      &fill_archive<&ArchiveChanges::values>);
  add("generation/best_fitness", T::kFloat64, kGeneration, {}, kAlways, 1,
      "the best fitness over every island", &fill_value<&GenerationRecord::best_fitness>);
  add("generation/island_best", T::kFloat64, kGeneration, {kIsland}, kAlways, 1,
      "each island's best fitness", &fill_array<&GenerationRecord::island_best>);
  add("generation/island_mean", T::kFloat64, kGeneration, {kIsland}, kAlways, 1,
      "each island's mean fitness", &fill_array<&GenerationRecord::island_mean>);
  add("generation/evaluations", T::kInt64, kGeneration, {}, kAlways, 1,
      "the evaluations the generation performed", &fill_value<&GenerationRecord::evaluations>);
  add("generation/wall_seconds", T::kFloat64, kGeneration, {}, kAlways, 1,
      "its wall time on rank 0", &fill_value<&GenerationRecord::wall_seconds>);
  add("generation/evaluation_seconds", T::kFloat64, kGeneration, {}, kAlways, 1,
      "the part of it rank 0 spent evaluating (0 when it only wrote the log)",
      &fill_value<&GenerationRecord::evaluation_seconds>);
  const auto fills = migration_fills(std::make_index_sequence<kMigrationColumns.size()>());
  for (std::size_t c = 0; c < kMigrationColumns.size(); ++c) {
    add(cat("migration/", kMigrationColumns[c]),
        c + 1 < kMigrationColumns.size() ? T::kInt64 : T::kFloat64, LogRows::kMigrant, {}, kAlways,
        1, cat(kMigrationMeanings[c], "; one row per immigrant, in generation order"), fills[c]);
  }
  add("latest/generation", T::kInt64, LogRows::kLatest, {}, LogPresence::kEliteGenomes, 5,
      "the generation each row of latest/genome holds (row g % 2: generation g)",
      &fill_latest_generation);
  add("latest/genome", T::kFloat64, LogRows::kLatest, {kIsland, kIndividual, kGene},
      LogPresence::kEliteGenomes, 5,
      "every genome of the two latest generations, overwritten every other generation, so a "
      "resume breeds from the last complete one",
      &fill_array<&GenerationRecord::genomes>);
  add("status", T::kString, kHeader, {}, kAlways, 1,
      "running, complete, stopped or failed (fixed length)");
  add("generations_completed", T::kInt64, kHeader, {}, kAlways, 1,
      "the generations written whole; readers look at no row past them");
  return t;
}

const char* type_text(LogType type) {
  switch (type) {
    case LogType::kFloat64:
      return "float64";
    case LogType::kInt64:
      return "int64";
    case LogType::kUint64:
      return "uint64";
    case LogType::kInt8:
      return "int8";
    case LogType::kString:
      return "string";
  }
  return "unknown";
}

const char* axis_text(LogAxis axis) {
  switch (axis) {
    case LogAxis::kIsland:
      return "i";
    case LogAxis::kIndividual:
      return "p";
    case LogAxis::kGene:
      return "k";
    case LogAxis::kScenario:
      return "s";
    case LogAxis::kParent:
      return "2";
    case LogAxis::kState:
      return "w";
    case LogAxis::kCell:
      return "v";
    case LogAxis::kArchiveCells:
      return "c";
    case LogAxis::kDescriptors:
      return "d";
  }
  return "?";
}

const char* presence_text(LogPresence presence) {
  switch (presence) {
    case LogPresence::kAlways:
      return "every log";
    case LogPresence::kScenarios:
      return "more than one scenario";
    case LogPresence::kAlgorithmState:
      return "an algorithm with state";
    case LogPresence::kFixedState:
      return "an algorithm with state besides an archive";
    case LogPresence::kArchive:
      return "an algorithm with an archive";
    case LogPresence::kEveryGenome:
      return "every genome kept";
    case LogPresence::kSomeGenomes:
      return "some genomes kept";
    case LogPresence::kEliteGenomes:
      return "only elites' genomes kept";
    case LogPresence::kLatestState:
      return "an algorithm with state besides an archive, only the latest kept";
    case LogPresence::kDrawnDamage:
      return "a damaged leg drawn per scenario";
  }
  return "unknown";
}

}  // namespace

const std::vector<LogDataset>& log_datasets() {
  static const std::vector<LogDataset> table = make_log_datasets();
  return table;
}

bool log_holds(const LogDataset& d, const LogShape& shape) {
  const GenomePolicy policy = shape.genome_policy;
  switch (d.presence) {
    case LogPresence::kAlways:
      return true;
    case LogPresence::kScenarios:
      return shape.scenarios > 1;
    case LogPresence::kAlgorithmState:
      return shape.state_width > 0 || shape.archive_width > 0;
    case LogPresence::kFixedState:
      return shape.state_width > 0 && shape.state_policy == StatePolicy::kAll;
    case LogPresence::kLatestState:
      return shape.state_width > 0 && shape.state_policy == StatePolicy::kLatest;
    case LogPresence::kArchive:
      return shape.archive_width > 0;
    case LogPresence::kEveryGenome:
      return policy == GenomePolicy::kAll;
    case LogPresence::kSomeGenomes:
      return policy != GenomePolicy::kAll;
    case LogPresence::kEliteGenomes:
      return policy == GenomePolicy::kElites;
    case LogPresence::kDrawnDamage:
      return shape.drawn_damage;
  }
  return false;
}

std::vector<hsize_t> stored_rows(const std::vector<std::int8_t>& genome_kept) {
  std::vector<hsize_t> rows;
  for (std::size_t j = 0; j < genome_kept.size(); ++j) {
    if (genome_kept[j] == static_cast<std::int8_t>(GenomeKept::kStored)) rows.push_back(j);
  }
  return rows;
}

std::vector<hsize_t> log_row(const LogDataset& d, const LogShape& shape) {
  std::vector<hsize_t> row;
  for (LogAxis axis : d.axes) {
    // The extents of the axes of the datasets that grow; a header dataset's are its writer's.
    const std::array<hsize_t, 9> extents = {shape.islands,
                                            shape.population,
                                            shape.genes,
                                            shape.scenarios,
                                            2,
                                            shape.state_width,
                                            shape.archive_width,
                                            0,
                                            0};
    row.push_back(extents[static_cast<std::size_t>(axis)]);
  }
  return row;
}

std::vector<LoggedField> logged_fields(const std::vector<Algorithm::StateField>& layout,
                                       int state_size) {
  const auto record_of = [](const Algorithm::StateField& f) {
    const auto slash = f.name.find('/');
    return f.repeat > 1 && slash != std::string::npos ? f.name.substr(0, slash) : std::string();
  };
  std::vector<LoggedField> fields;
  std::int64_t offset = 0;
  for (std::size_t first = 0; first < layout.size();) {
    // The fields of one record: this one, and those after it of the same record and repeat.
    const std::string record = record_of(layout[first]);
    std::size_t end = first + 1;
    while (!record.empty() && end < layout.size() && record_of(layout[end]) == record &&
           layout[end].repeat == layout[first].repeat) {
      ++end;
    }
    std::int64_t size = 0;
    for (std::size_t f = first; f < end; ++f) size += layout[f].count;
    std::int64_t within = 0;
    for (std::size_t f = first; f < end; ++f) {
      const Algorithm::StateField& field = layout[f];
      EVOWALK_CHECK(field.count >= 0 && field.repeat >= 1);
      fields.push_back({field.name, offset + within, field.count, field.repeat, size});
      within += field.count;
    }
    offset += size * layout[first].repeat;
    first = end;
  }
  EVOWALK_CHECK(offset == state_size);
  return fields;
}

SplitFields split_fields(const std::vector<LoggedField>& fields, int state_size,
                         const Algorithm::Archive& archive) {
  const std::int64_t fixed =
      state_size - static_cast<std::int64_t>(archive.cells) * archive.cell_size;
  EVOWALK_CHECK(fixed >= 0);
  SplitFields split;
  for (const LoggedField& f : fields) {
    if (f.offset < fixed) {
      split.state.push_back(f);
      continue;
    }
    // A field of the archive is one of its cells' record (state_layout()'s last fields).
    EVOWALK_CHECK(f.repeat == archive.cells && f.stride == archive.cell_size);
    split.cell.push_back({f.name, f.offset - fixed, f.count, f.repeat, f.stride});
  }
  return split;
}

std::string log_datasets_markdown() {
  std::string text =
      "| dataset | type | shape | in | since | meaning |\n"
      "| --- | --- | --- | --- | --- | --- |\n";
  for (const LogDataset& d : log_datasets()) {
    std::vector<std::string> axes;
    if (d.rows == LogRows::kGeneration) axes.emplace_back("g");
    if (d.rows == LogRows::kMigrant) axes.emplace_back("m");
    if (d.rows == LogRows::kKept) axes.emplace_back("n");
    if (d.rows == LogRows::kLatest) axes.emplace_back("2");
    if (d.rows == LogRows::kLatestState) axes.emplace_back("3");
    if (d.rows == LogRows::kArchiveChange) axes.emplace_back("a");
    for (LogAxis axis : d.axes) axes.emplace_back(axis_text(axis));
    std::string shape = "[";
    for (std::size_t a = 0; a < axes.size(); ++a) shape += cat(a > 0 ? ", " : "", axes[a]);
    shape += "]";
    std::string meaning = d.meaning;
    if (d.unit != nullptr) meaning += cat("; unit attribute \"", d.unit, "\"");
    text += cat("| `", d.name, "` | ", type_text(d.type), " | ", shape, " | ",
                presence_text(d.presence), " | ", d.since, " | ", meaning, " |\n");
  }
  return text;
}

}  // namespace evowalk
