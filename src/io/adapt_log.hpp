#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "episode.hpp"
#include "names.hpp"
#include "trial_and_error.hpp"

// The log of one adaptation (`evowalk adapt --out ADAPT.h5`): everything the adaptation is a
// function of (the damaged walker's job, the map's filled cells, the method and its settings),
// so that a replay needs this file alone, and everything it did (each trial and the model's
// predictions after it). docs/log.md lists its datasets.
namespace evowalk {

inline constexpr const char* kAdaptSchema = "evowalk-adapt";
inline constexpr std::int64_t kAdaptSchemaVersion = 1;

// How the trials are chosen: Intelligent Trial and Error, or one of its baselines.
enum class AdaptMethod : std::int8_t {
  kTrialAndError = 0,  // the map and a Gaussian process (trial_and_error.hpp)
  kMapBest = 1,        // the map's best elite, unadapted: one trial
  kRandom = 2,         // elites of the map drawn uniformly, without repeats
  kGa = 3,             // the job's GA from scratch on the damaged walker, one trial an evaluation
};

inline constexpr std::array<Named<AdaptMethod>, 4> kAdaptMethodNames = {{
    {AdaptMethod::kTrialAndError, "ite"},
    {AdaptMethod::kMapBest, "best"},
    {AdaptMethod::kRandom, "random"},
    {AdaptMethod::kGa, "ga"},
}};

// Why the trials ended.
enum class AdaptStop : std::int8_t {
  kReached = 0,    // ite: the best trial reached alpha x the best prediction
  kTrials = 1,     // the most trials were spent
  kExhausted = 2,  // every elite of the map was tried
};

inline constexpr std::array<Named<AdaptStop>, 3> kAdaptStopNames = {{
    {AdaptStop::kReached, "reached"},
    {AdaptStop::kTrials, "trials"},
    {AdaptStop::kExhausted, "exhausted"},
}};

// What an adaptation is a function of.
struct AdaptInputs {
  AdaptMethod method = AdaptMethod::kTrialAndError;
  std::string job_text;        // the damaged walker's job, resolved (resolved_toml)
  std::string map_path;        // as given, for the record
  std::string map_job_text;    // the map's job as its log holds it
  std::uint64_t map_seed = 0;  // the map run's seed, which keys the trials' scenarios
  int map_island = 0;
  std::int64_t map_generation = 0;       // the archive after this generation
  std::vector<std::string> descriptors;  // names
  std::vector<double> lower, upper;      // each descriptor's range, which scales it into [0, 1]
  std::vector<std::string> gene_names;
  // The map's filled cells, in cell order: each one's index in the archive, its elite's
  // descriptor values (cells x descriptors), fitness and genome (cells x genes).
  std::vector<std::int64_t> cells;
  std::vector<double> descriptor_values, fitness, genomes;
  TrialAndErrorSettings settings;
  int trials = 20;         // the most trials
  std::uint64_t seed = 1;  // keys the random and GA baselines' draws
  int ga_population = 5;   // the GA baseline's population
  bool operator==(const AdaptInputs&) const = default;
};

// The most trials an adaptation may make.
inline constexpr int kMaxAdaptTrials = 100'000;

// What is wrong with the settings of `in`, or "": each problem names the option and, in
// brackets, the log's attribute ("--trials (max_trials): 0 is out of range (1 .. 100000)").
std::string adapt_settings_problem(const AdaptInputs& in);

// What an adaptation did, trial by trial.
struct AdaptTrials {
  std::vector<std::int64_t> map_row;  // the trial's row of the inputs' cells; -1 for a GA trial
  std::vector<double> genomes;        // trials x genes
  std::vector<EvalResult> results;    // over the job's scenarios, aggregated
  // The model's mean and sd at the trial's cell before it (NaN but for ite), and its best mean
  // over the map after it (NaN but for ite).
  std::vector<double> predicted_mean, predicted_sd, best_prediction;
  // ite: the model's mean and sd at every cell after each trial (trials x cells).
  std::vector<double> model_mean, model_sd;
  AdaptStop stop = AdaptStop::kTrials;
  double wall_seconds = 0;
  std::string command;  // the command line, for the record
  int trials() const { return static_cast<int>(results.size()); }
};

// Writes a new log at `path` (it must not exist: an adaptation never overwrites a file); throws
// InputError naming the path if it exists or its directory does not.
void write_adapt_log(const std::string& path, const AdaptInputs& inputs, const AdaptTrials& trials);

struct AdaptLog {
  AdaptInputs inputs;
  AdaptTrials trials;
};

// Whether `path` is an HDF5 file of the adaptation log's schema (for commands that take a run log
// or an adaptation's).
bool is_adapt_log(const std::string& path);

// Reads an adaptation's log back; throws InputError naming the file and what is wrong if it is
// not an adaptation log of a version this evowalk reads, or is damaged.
AdaptLog read_adapt_log(const std::string& path);

}  // namespace evowalk
