#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "episode.hpp"
#include "island.hpp"
#include "names.hpp"
#include "registry.hpp"

namespace evowalk {

// The most generations a run may ask for; run.generations' default where a budget is set.
inline constexpr int kMaxGenerations = 10'000'000;
// The largest budget of evaluations a run may ask for (run.evaluations).
inline constexpr std::int64_t kMaxEvaluationBudget = std::int64_t{1} << 50;

// The `[run]` table. A run ends with the first generation that reaches any of its three limits.
struct RunConfig {
  std::string name = "evowalk";  // the run's directory under the output directory
  std::uint64_t seed = 1;
  // Generations at most, the initial population included; kMaxGenerations where the job sets a
  // budget and not this.
  int generations = 300;
  double fitness_threshold = 0.95;  // the run completes once the best fitness reaches it
  std::string output = "out";       // output directory, relative to the working directory
  // A budget of evaluations (each scenario of each individual evaluated is one; elites carried
  // over unevaluated cost nothing), 0 for none: the run ends with the generation whose
  // evaluations bring the total to the budget or past it. That generation is evaluated whole,
  // so a run spends its budget plus less than one generation's evaluations.
  std::int64_t evaluations = 0;
};

// The limit that ends a run whose last generation is `generations` - 1, with best fitness `best`
// so far and `spent` evaluations: "fitness_threshold", "evaluations" or "generations" (in the
// order the run loop asks), or "" if it has reached none.
const char* reached_limit(const RunConfig& run, double best, std::int64_t spent,
                          std::int64_t generations);

// The limits of the `[run]` table of resolved TOML `resolved` (a log's job): generations,
// fitness_threshold and evaluations, the defaults where it lacks them; the other fields are left
// at their defaults. Throws InputError if the text is not TOML.
RunConfig run_limits(const std::string& resolved);

// Whether rank 0, which writes the log, also evaluates its share of each generation.
enum class WriterRank : std::uint8_t {
  kAuto = 0,    // it does, until its writing costs more than its share would cost the others
  kAlways = 1,  // it never evaluates (with more than one rank): a writer rank from the start
  kNever = 2,   // it always evaluates its share
};
inline constexpr std::array<Named<WriterRank>, 3> kWriterRankNames = {{
    {WriterRank::kAuto, "auto"},
    {WriterRank::kAlways, "always"},
    {WriterRank::kNever, "never"},
}};

// The `[parallel]` table: how a run uses its ranks and cores. The log is the same bits whatever
// these say, so a run may resume with other values.
struct ParallelConfig {
  int threads = 0;  // OpenMP threads per rank; 0: OMP_NUM_THREADS or all cores
  WriterRank writer_rank = WriterRank::kAuto;
};

// What the log keeps of each genome (`[log] genomes`); every individual's fitness and metrics
// are kept whatever it says.
enum class GenomePolicy : std::uint8_t {
  kAll = 0,     // every genome of every generation (population/genome)
  kKeys = 1,    // only those the algorithm cannot regenerate from its logged state and stream key
  kElites = 2,  // only each island's elites and the generation's best
};
inline constexpr std::array<Named<GenomePolicy>, 3> kGenomePolicyNames = {{
    {GenomePolicy::kAll, "all"},
    {GenomePolicy::kKeys, "keys"},
    {GenomePolicy::kElites, "elites"},
}};

// What the log keeps of each island's algorithm state besides its archive (`[log] state`).
enum class StatePolicy : std::uint8_t {
  kAll = 0,     // every generation's (algorithm/state)
  kLatest = 1,  // the two latest generations' (latest/state), all a resume needs
};
inline constexpr std::array<Named<StatePolicy>, 2> kStatePolicyNames = {{
    {StatePolicy::kAll, "all"},
    {StatePolicy::kLatest, "latest"},
}};

// The `[log]` table.
struct LogConfig {
  GenomePolicy genomes = GenomePolicy::kAll;
  StatePolicy state = StatePolicy::kAll;
};

// The `[algorithm]` table: which search method makes each generation of each island.
struct AlgorithmConfig {
  AlgorithmKind kind;                  // the registry's first, the GA
  std::vector<AlgorithmKind> islands;  // one per island, or empty: every island runs `kind`

  // The algorithm of island i.
  AlgorithmKind of_island(int i) const { return islands.empty() ? kind : islands[i]; }
  // Whether any island runs `algorithm`.
  bool uses(AlgorithmKind algorithm) const {
    return islands.empty() ? kind == algorithm
                           : std::find(islands.begin(), islands.end(), algorithm) != islands.end();
  }
};

// Limits on what a job may ask for, each refused with a message that names it.
inline constexpr std::size_t kMaxJobBytes = std::size_t{1} << 20;  // size of a job file
inline constexpr int kMaxKeyParts = 64;                  // dotted parts of one key (a.b.c is 3)
inline constexpr std::size_t kMaxSweepPoints = 100'000;  // points of a sweep, repeats included
inline constexpr std::size_t kMaxNameLength = 100;       // run.name

// One axis of a sweep: a job key and the values it takes.
struct SweepAxis {
  std::string key;                  // dotted job key, such as "ga.mutation_rate"
  std::vector<std::string> values;  // each as TOML text, such as "0.05" or "\"full\""
};

// The `[sweep]` table. Its points are the Cartesian product of the axes' values (the first axis
// in the file varying slowest), each run `repeats` times with run.seed + repeat as the seed.
struct SweepConfig {
  bool enabled = false;  // the job has a [sweep] table; without one it is a single run
  std::vector<SweepAxis> axes;
  int repeats = 1;
  int ranks_per_run = 1;  // ranks of each group that runs points one after another
};

// A job file as read: everything it resolves to, and its text.
struct Job {
  std::string path;
  std::string text;                    // as given
  std::vector<std::string> overrides;  // the --set assignments applied to it
  RunConfig run;
  AlgorithmConfig algorithm;
  IslandSettings island;     // population, elitism, reevaluation: every algorithm reads them
  AlgorithmConfigs configs;  // each registered algorithm's own table, whichever islands run it
  IslandConfig islands;
  ParallelConfig parallel;
  LogConfig log;
  EvalSettings eval;
  SweepConfig sweep;  // for a sweep, the fields above are those of its job before any point

  // Plug-in P's own settings.
  template <typename P>
  const typename P::Config& config() const {
    return config_of<P>(configs);
  }
};

// The number of points of a sweep job (the product of its axes' lengths times its repeats),
// counted without building them; at most kMaxSweepPoints (the job reader refuses more).
std::size_t sweep_point_count(const SweepConfig& sweep);

// Whether `name` is a plain directory name: 1 to kMaxNameLength letters, digits and . _ - + = , @,
// not starting with '.' or '-'.
bool plain_name(std::string_view name);

// "table.key" -> value text of every key of a job, as resolved_toml(job, kEveryKey) writes it
// (controller.ranges.<gene> too).
std::map<std::string, std::string> job_keys(const Job& job);

// What the field tables say of one key of a job: its default as resolved TOML text and, for a
// number or an integer, the range it is read in (at the defaults of the keys before it).
struct KeySpec {
  std::string key;  // "table.key"
  std::string fallback;
  std::optional<std::array<double, 2>> range;
};
// Every key but the controller's gene ranges, in resolved order.
std::vector<KeySpec> key_specs();

// How a job differs from the job of an existing log, key by key (both resolved TOML, read as
// jobs and compared through the field tables): in keys
// that change nothing the log holds (run.output, parallel.threads, parallel.writer_rank: the log
// is the same bits whatever the thread count and whoever evaluates; the table of an algorithm no
// island of either job reads), in the keys that only say
// how far a run goes (run.generations, run.fitness_threshold, run.evaluations), or in any other.
struct JobDifference {
  std::vector<std::string> neutral;
  std::vector<std::string> extent;
  std::vector<std::string> other;
  bool none() const { return neutral.empty() && extent.empty() && other.empty(); }
};
JobDifference compare_jobs(const std::string& logged, const std::string& wanted);
// The same of a log's job and a job as read (its text is resolved_toml's), and of two jobs as
// read (which differ in their keys alone).
JobDifference compare_jobs(const std::string& logged, const Job& wanted);
JobDifference compare_jobs(const Job& logged, const Job& wanted);

// "a, b, c".
std::string key_list(const std::vector<std::string>& keys);

// Reads and validates a job file, with `overrides` ("dotted.key=value", as --set gives them)
// applied first. Every key has a default; unknown keys, wrong types and out-of-range or
// inconsistent values throw InputError naming file, line, key and expectation.
Job load_job(const std::string& path, const std::vector<std::string>& overrides = {});

// Same, from TOML text; `source` names it in error messages.
Job parse_job(std::string_view text, std::string_view source,
              const std::vector<std::string>& overrides = {});

// Which keys resolved_toml writes. kLogged leaves out the tables and keys added after the first
// logs were written while they hold their defaults, so that a job that leaves them alone
// resolves, and is logged, as it did before they existed; kEveryKey writes them all.
enum class ResolvedKeys { kLogged, kEveryKey };

// The job with every key resolved, as TOML that parse_job reads back to the same job.
std::string resolved_toml(const Job& job, ResolvedKeys keys = ResolvedKeys::kLogged);

}  // namespace evowalk
