#pragma once

#include <hdf5.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "episode.hpp"
#include "names.hpp"
#include "runlog.hpp"

// The run log's format, shared by its writer (runlog.cpp) and its readers (runlog_reader.cpp):
// the one table of the datasets the writer writes, and the helpers both sides spell names with.
namespace evowalk {

inline constexpr const char* kSchema = "evowalk-run";
inline constexpr std::size_t kStatusBytes = 16;  // fixed length of the status, NUL included
// Migrations and kept genomes have no fixed count per generation.
inline constexpr hsize_t kMigrationChunkRows = 256;

inline constexpr std::array<Named<RunStatus>, 4> kRunStatusNames = {{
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
const std::vector<RealMetric>& real_metrics();

double value_of(const RealMetric& m, const EvalResult& r);
double& value_of(const RealMetric& m, EvalResult& r);

// The migration/ columns; all but the last (fitness) are int64.
inline constexpr std::array<const char*, 6> kMigrationColumns = {
    "generation", "source_island", "source_index", "target_island", "target_index", "fitness"};

// "(3, 4)".
std::string shape_text(const std::vector<hsize_t>& dims);

inline hsize_t unsigned_of(std::int64_t v) { return static_cast<hsize_t>(v); }
inline hsize_t unsigned_of(int v) { return static_cast<hsize_t>(v); }

// Which logs hold a dataset.
enum class LogPresence {
  kAlways,
  kScenarios,       // more than one scenario per evaluation: the scenario/ group (version 2 on)
  kAlgorithmState,  // an island's algorithm has state: the algorithm/ group (version 3 on)
  kFixedState,      // an island's algorithm has state besides an archive: algorithm/state
  kArchive,         // an island's algorithm has an archive: the archive/ group (version 6 on)
  kEveryGenome,     // log.genomes = "all": population/genome
  kSomeGenomes,     // any other genome policy: population/genome_kept and kept/ (version 5 on)
  kEliteGenomes,    // log.genomes = "elites": latest/, the last generation whole for resume
  kLatestState,     // log.state = "latest" and a state besides an archive: latest/state (7 on)
  kDrawnDamage,     // `[damage] leg = "drawn"`: scenario/damaged_leg (version 6 on)
};

// What a dataset's first axis counts: nothing (written whole when the log is created), the
// generations (one row each, extended as they are appended), the migrants (one row each),
// the kept genomes (one row each, under a genome policy other than "all"), or the two latest
// generations (two rows, each overwritten every other generation), or the changed cells of the
// islands' archives (one row each), or the three latest generations' states (three rows, each
// overwritten every third generation: a resume from the last complete generation checks its
// state against the one before, which a generation cut short cannot have touched).
enum class LogRows { kHeader, kGeneration, kMigrant, kKept, kLatest, kArchiveChange, kLatestState };
inline constexpr hsize_t kLatestStateRows = 3;

// An axis of a dataset besides its first: islands, individuals per island, genes, scenarios,
// the two parents, an island's algorithm state besides its archive (the widest island's size,
// NaN-padded), the values of one cell of an archive (the widest island's cell, NaN-padded), the
// cells of an archive and the dimensions of a cell's centre (the largest island's, NaN-padded;
// in header datasets only).
enum class LogAxis {
  kIsland,
  kIndividual,
  kGene,
  kScenario,
  kParent,
  kState,
  kCell,
  kArchiveCells,
  kDescriptors
};

enum class LogType { kFloat64, kInt64, kUint64, kInt8, kString };

// The extents of one log's axes.
struct LogShape {
  hsize_t islands = 0, population = 0, genes = 0, scenarios = 1;
  hsize_t state_width = 0;                        // the widest island's state besides its archive
  hsize_t archive_width = 0;                      // the widest island's archive cell
  const std::vector<int>* state_sizes = nullptr;  // per island, besides its archive
  const std::vector<Algorithm::Archive>* archives = nullptr;  // per island
  GenomePolicy genome_policy = GenomePolicy::kAll;
  StatePolicy state_policy = StatePolicy::kAll;
  bool drawn_damage = false;
};

// The cells of the islands' archives that one generation changed, island by island and in
// cell order within an island, as archive/ logs them.
struct ArchiveChanges {
  std::vector<std::int64_t> per_island;  // how many cells of each island changed
  std::vector<std::int64_t> generation, island, cell;
  std::vector<double> values;  // each changed cell's values after the change, NaN-padded
};

// Buffers a generation's rows are put together in, reused from one generation to the next.
struct LogBuffers {
  std::vector<double> reals;
  std::vector<std::int64_t> ints;
  std::vector<std::int8_t> bytes;
  ArchiveChanges archive;  // put together before the datasets are written
};

struct LogDataset;
// The rows of one generation of a dataset (of its migrants, for migration/), in the dataset's
// type: pointing into the record, or into the buffers it filled.
using LogFill = const void* (*)(const LogDataset&, const GenerationRecord&, const LogShape&,
                                LogBuffers&);

// One dataset of the log: what it is called, holds and means, in which logs. The writer creates
// and appends every dataset of the table that its log holds, in table order, and nothing else.
struct LogDataset {
  std::string name;
  LogType type;
  LogRows rows;
  std::vector<LogAxis> axes;  // after the first axis (all of them for a header dataset)
  LogPresence presence;
  std::int64_t since;   // the schema version that added it
  std::string meaning;  // one line, for docs/log.md
  LogFill fill = nullptr;
  int metric = -1;                 // its entry of real_metrics(), if it is one
  const char* unit = nullptr;      // its `unit` attribute
  std::vector<std::string> names;  // its `names` attribute: the names of its codes 0, 1, ...
};

// Every dataset of the log, in the order the writer creates them.
const std::vector<LogDataset>& log_datasets();

// Whether a log of that shape holds dataset `d`.
bool log_holds(const LogDataset& d, const LogShape& shape);

// The rows kept/ holds of a generation under its genome policy: those `genome_kept` says are
// stored, in row order.
std::vector<hsize_t> stored_rows(const std::vector<std::int8_t>& genome_kept);

// The two rows of latest/: generation g is in row g % 2.
inline constexpr hsize_t kLatestRows = 2;
// The root attribute that names the genome policy (absent: "all").
inline constexpr const char* kGenomePolicyAttribute = "genome_policy";
inline constexpr const char* kStatePolicyAttribute = "state_policy";

// The extents of `d`'s axes after the first, in `shape`.
std::vector<hsize_t> log_row(const LogDataset& d, const LogShape& shape);

// One field of an island's state as the log names it: value k of occurrence r is at
// offset + r * stride + k of the island's state, for k < count and r < repeat.
struct LoggedField {
  std::string name;
  std::int64_t offset, count, repeat, stride;
};

// The fields of a state_layout(), placed: a record (consecutive fields of one "record/" prefix
// and one repeat above 1) is interleaved, its fields' stride the record's size. Checks that they
// cover `state_size` values.
std::vector<LoggedField> logged_fields(const std::vector<Algorithm::StateField>& layout,
                                       int state_size);

// The state's fields of an island with `archive` (Algorithm::archive()) split in two: those of
// algorithm/state (the first `state_size` - cells x cell_size values), and those of one archive
// cell in archive/value (offsets within the cell, repeat the cells, stride the cell's size).
struct SplitFields {
  std::vector<LoggedField> state, cell;
};
SplitFields split_fields(const std::vector<LoggedField>& fields, int state_size,
                         const Algorithm::Archive& archive);

// The attributes of algorithm/state (and of archive/value) that name its fields: one entry per
// field of every island, in island order.
inline constexpr std::array<const char*, 6> kStateFieldAttributes = {
    "field_island", "field_name", "field_offset", "field_count", "field_repeat", "field_stride"};

// The table as docs/log.md shows it (tests/test_runlog.cpp holds the page to it).
std::string log_datasets_markdown();

}  // namespace evowalk
