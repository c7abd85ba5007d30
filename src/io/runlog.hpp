#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "algorithm.hpp"
#include "episode.hpp"
#include "genome.hpp"
#include "island.hpp"
#include "job.hpp"

// The run log, run.h5: written by rank 0 one generation at a time in HDF5 SWMR mode, so a reader
// can follow a live run; read back by `evaluate --from`, `info`, resume and the analysis.
namespace evowalk {

// The log's format version, root attribute `schema_version`. Version 2 added the scenario/
// group (present only with more than one scenario), version 3 the algorithm/ group (present only
// where an island's algorithm has state, such as CMA-ES; a log without it is written as version
// 2, so the GA's logs are what they were), version 4 the root attributes evaluation_budget and
// budget_rule (present only where the run has a budget of evaluations; a log without one keeps
// the version it had before), version 5 the genome policy (`[log] genomes` other than "all": the
// root attribute genome_policy, population/genome_kept, the kept/ group in place of
// population/genome, and for "elites" the latest/ group), version 6 the archive/ group (an
// island's archive, such as MAP-Elites', as the cells each generation changed, in place of its
// whole archive in algorithm/state every generation) and scenario/damaged_leg (each scenario's
// drawn damaged leg), version 7 the state policy (`[log] state = "latest"`: the root attribute
// state_policy and latest/state in place of algorithm/state); readers take versions 1 to 7.
inline constexpr std::int64_t kRunLogSchemaVersion = 7;
inline constexpr std::int64_t kOldestRunLogSchemaVersion = 1;

// What the log holds of one individual's genome (population/genome_kept).
enum class GenomeKept : std::int8_t {
  kDropped = 0,      // not kept: only its fitness and metrics are
  kStored = 1,       // in kept/genome
  kRegenerable = 2,  // not stored: its island's algorithm makes it again from the logged state
};
inline constexpr std::array<Named<GenomeKept>, 3> kGenomeKeptNames = {{
    {GenomeKept::kDropped, "dropped"},
    {GenomeKept::kStored, "stored"},
    {GenomeKept::kRegenerable, "regenerable"},
}};

enum class RunStatus { kRunning, kComplete, kStopped, kFailed };

// "running", "complete", "stopped" or "failed".
const char* run_status_name(RunStatus status);

// What a log states once, at creation.
struct RunHeader {
  std::string job_text;         // the resolved job as TOML
  std::string provenance_json;  // hosts, ranks, threads, library versions, command line, start time
  std::uint64_t seed = 0;
  int islands = 1;
  int population = 1;  // per island
  int scenarios = 1;   // per evaluation; above 1, each scenario's results are logged too
  GeneSpec genes;      // names, units, lower, upper
  // Per island: its algorithm's name and the doubles of state it logs each generation.
  std::vector<std::string> algorithms;
  std::vector<int> state_sizes;
  // Per island: the fields of its state (Algorithm::state_layout()), which the log names in the
  // attributes of algorithm/state (and of archive/value, an archive's); none given, it names none.
  std::vector<std::vector<Algorithm::StateField>> state_layouts;
  // Per island: the archive at the end of its state (Algorithm::archive()), which the log keeps
  // as the cells each generation changed; none given, no island has one.
  std::vector<Algorithm::Archive> archives;
  // Per island: its archive's cell centres (Algorithm::cell_centres()), empty without one.
  std::vector<std::vector<double>> cell_centres;
  bool drawn_damage = false;           // `[damage] leg = "drawn"`: each scenario's leg is logged
  std::int64_t evaluation_budget = 0;  // run.evaluations, 0 for none
  GenomePolicy genome_policy = GenomePolicy::kAll;  // log.genomes
  StatePolicy state_policy = StatePolicy::kAll;     // log.state
};

// How a run with a budget of evaluations ends, as the log's budget_rule attribute says it.
inline constexpr const char* kBudgetRule =
    "whole generations: the run ends with the first generation whose evaluations bring the sum of "
    "generation/evaluations to evaluation_budget or past it";

// One generation of every island, rows island-major: row = island * population + individual.
struct GenerationRecord {
  using Matrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  std::int64_t generation = 0;
  Matrix genomes;  // (islands * population) x genes
  // Per row, what the log keeps of its genome (GenomeKept values), under a genome policy other
  // than "all"; empty: every genome is stored. Rows not stored may be NaN when read back.
  std::vector<std::int8_t> genome_kept;
  std::vector<EvalResult> results;  // fitness and every metric, one per row
  // With several scenarios: every scenario's result, row-major (row * scenarios + k), and what
  // each scenario of the generation was. Empty with one scenario.
  std::vector<EvalResult> scenario_results;
  std::vector<std::uint64_t> scenario_seed;
  std::vector<double> scenario_friction, scenario_mass;
  // Each scenario's damaged leg under `[damage] leg = "drawn"`; empty otherwise.
  std::vector<std::int8_t> scenario_damaged_leg;
  std::vector<std::int8_t> origin;                   // Origin (ga.hpp) values, one per row
  std::vector<std::array<std::int64_t, 2>> parents;  // rows of the previous generation, or -1
  std::vector<double> island_best, island_mean;      // per island
  double best_fitness = 0;                           // best of this generation over all islands
  std::int64_t evaluations = 0;                      // evaluations performed in this generation
  double wall_seconds = 0;                           // wall time of this generation
  double evaluation_seconds = 0;                     // the part of it spent evaluating
  std::vector<MigrationRecord> migrations;           // migrations into this generation
  // Per island, the state its algorithm makes the next generation from (Algorithm::state()),
  // its archive included; empty for an algorithm without state.
  std::vector<std::vector<double>> algorithm_state;
};

// The writer (rank 0). Every generation goes straight to disk; nothing is kept in memory.
class RunLog {
 public:
  // Creates (replacing) the log with every dataset, status "running" and no generation, then
  // starts SWMR writing. It is built as `path`.part and renamed to `path` once its header is
  // complete; on failure nothing is left and std::runtime_error names the file and the cause.
  static RunLog create(const std::string& path, const RunHeader& header);

  // Rewrites the log at `path` with `header` and the first `generations` complete generations of
  // the existing log there (all of them if nullopt), then continues it; for resuming after an
  // interruption or kill -9, when the old file may still be marked open by a dead SWMR writer.
  // Throws InputError if the old log is unreadable or holds fewer generations.
  static RunLog resume(const std::string& path, const RunHeader& header,
                       std::optional<std::int64_t> generations = std::nullopt);

  RunLog(RunLog&&) noexcept;
  RunLog& operator=(RunLog&&) noexcept;
  ~RunLog();

  // Writes generation `record.generation` (which must be generations()) to every dataset, then
  // sets status "running" and generations_completed and flushes, so a SWMR reader sees it whole.
  // A failed write (disk full) throws std::runtime_error naming the log, the cause and what the
  // log still holds, and leaves the log broken: no further write is attempted.
  void append(const GenerationRecord& record);

  // Writes the status and flushes; a failure throws and leaves the log broken, as append's.
  void set_status(RunStatus status);

  // Marks the log failed if it can still be written; never throws (for error paths).
  void mark_failed() noexcept;

  // Whether a write failed.
  bool broken() const;

  // Closes the log now, throwing std::runtime_error if what HDF5 still held cannot be written;
  // the log is unusable afterwards. Destruction closes it too, silently.
  void close();

  // Complete generations in the log.
  std::int64_t generations() const;

  const std::string& path() const;

 private:
  struct Impl;
  explicit RunLog(std::unique_ptr<Impl> impl);
  // Creates the log in `file_path`, reporting it as `path`.
  static RunLog create_at(const std::string& file_path, const std::string& path,
                          const RunHeader& header);
  void write(const GenerationRecord& record);
  std::unique_ptr<Impl> impl_;
};

// The HDF5 library evowalk writes its logs with, such as "HDF5 library version: 1.10.8".
const char* hdf5_version();

// What `info` shows about a log.
struct RunInfo {
  std::string status;        // as stored: running, complete, stopped or failed
  std::int64_t generations;  // complete generations
  std::string job_text;
  std::string provenance_json;
  std::string evowalk_version;
  std::string git_commit;
  int islands;
  int population;
  int genes;
  int scenarios;
  std::uint64_t seed;
  std::vector<std::string> gene_names;
  // Over the complete generations: the best fitness logged (NaN if there is none), the
  // evaluations performed and the wall time they took.
  double best_fitness;
  std::int64_t evaluations;
  double wall_seconds;
  std::vector<double> generation_best;  // generation/best_fitness of every complete generation
  std::vector<std::int64_t> generation_evaluations;  // generation/evaluations of each of them
  std::string genome_policy;  // log.genomes as the log says it: "all", "keys" or "elites"
  std::string state_policy;   // log.state: "all" or "latest"
  // The file is still marked open by its writer: a live run, or one killed before it closed the
  // log (even after it wrote status "complete"), which the run directory's free lock tells.
  bool left_open = false;
};

// Reads a log's header and status (closed or live). Every reader throws InputError naming the
// file if it is missing, not HDF5, not an evowalk run log, of another schema_version, or damaged.
RunInfo read_run_info(const std::string& path);

// What the log keeps of that individual's genome; range errors as read_genome.
GenomeKept read_genome_kept(const std::string& path, std::int64_t g, int island, int index);

// The genome of individual `index` of `island` in generation `g`; throws InputError naming the
// argument and its valid range if one is out of range, and saying so if the log did not store it
// (read_genome_kept).
Genome read_genome(const std::string& path, std::int64_t g, int island, int index);

// The logged fitness of one individual; range errors as read_genome.
double read_fitness(const std::string& path, std::int64_t g, int island, int index);

// The logged fitness of every individual of `island` in generations 0 to `generations` - 1,
// generation-major; range errors as read_genome.
std::vector<double> read_island_fitness(const std::string& path, int island,
                                        std::int64_t generations);

// The archive of `island` after generation `g` as its algorithm keeps it (Algorithm::archive):
// cells x cell_size values, every value of an empty cell NaN. Throws InputError if the island
// keeps no archive in archive/ (a log of schema 6 on), and range errors as read_genome.
struct LoggedArchive {
  int cells = 0;
  int cell_size = 0;
  std::vector<double> values;
};
LoggedArchive read_archive(const std::string& path, int island, std::int64_t g);

// Everything logged about generation `g` (genomes, results, origin, parents, statistics,
// migrations); range errors as read_genome.
GenerationRecord read_generation(const std::string& path, std::int64_t g);

// Whether the log at `path` still holds generation g's algorithm state (always, but under
// log.state = "latest", which keeps the latest generations').
bool holds_state(const std::string& path, std::int64_t g);

struct Location {
  std::int64_t generation;
  int island;
  int index;
  double fitness;
};

// The individual with the best fitness, over every generation or only `generation`, over every
// island or only `island`; ties go to the earliest generation, island and index, NaN never wins.
// Throws InputError if the log has no complete generation or an argument is out of range.
Location find_best(const std::string& path, std::optional<std::int64_t> generation,
                   std::optional<int> island);

}  // namespace evowalk
