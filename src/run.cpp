#include "run.hpp"

#include <H5public.h>
#include <omp.h>
#include <sys/resource.h>
#include <unistd.h>

#include <LinearMath/btScalar.h>
#include <toml++/toml.h>
#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <iterator>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
#include <type_traits>

#include "check.hpp"
#include "error.hpp"
#include "island.hpp"
#include "lock.hpp"
#include "text.hpp"

namespace evowalk {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double seconds_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

std::string provenance_json(const RunOptions& options, int threads, int ranks) {
  char host[256] = {};
  gethostname(host, sizeof host - 1);
  char start[64];
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  std::strftime(start, sizeof start, "%Y-%m-%dT%H:%M:%SZ", &utc);
  return cat(
      "{\"hosts\":[", json_string(host), "],\"ranks\":", ranks, ",\"threads\":", threads,
      ",\"command_line\":", json_string(options.command_line),
      ",\"start_time\":", json_string(start), ",\"evowalk_version\":", json_string(EVOWALK_VERSION),
      ",\"git_commit\":", json_string(EVOWALK_GIT_COMMIT),
      ",\"libraries\":{\"bullet\":", btGetVersion(),
      ",\"bullet_double_precision\":", btIsDoublePrecision(),
      ",\"hdf5\":", json_string(H5_VERS_INFO), ",\"eigen\":\"", EIGEN_WORLD_VERSION, ".",
      EIGEN_MAJOR_VERSION, ".", EIGEN_MINOR_VERSION, "\",\"tomlplusplus\":\"", TOML_LIB_MAJOR, ".",
      TOML_LIB_MINOR, ".", TOML_LIB_PATCH, "\",\"openmp\":", _OPENMP, "}}");
}

// Resident memory of this process now, in MB (0 where /proc is not available).
double resident_mb() {
  long pages = 0;
  long resident = 0;
  if (FILE* f = std::fopen("/proc/self/statm", "r")) {
    if (std::fscanf(f, "%ld %ld", &pages, &resident) != 2) resident = 0;
    std::fclose(f);
  }
  return static_cast<double>(resident) * static_cast<double>(sysconf(_SC_PAGESIZE)) / 1048576.0;
}

std::string clock_text(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "--:--:--";
  const auto s = static_cast<long long>(seconds + 0.5);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%02lld:%02lld:%02lld", s / 3600, s / 60 % 60, s % 60);
  return buf;
}

// Sends the results this rank evaluated to every rank and receives theirs: afterwards every
// rank holds every result. Rank r evaluated entries r, r + R, r + 2R, ... of `all` (the same
// length on every rank), in that order; `mine` holds them. Returns the bytes received.
std::int64_t share_results(Transport& transport, const std::vector<EvalResult>& mine,
                           std::vector<EvalResult>& all) {
  static_assert(std::is_trivially_copyable_v<EvalResult>);
  std::vector<unsigned char> local(mine.size() * sizeof(EvalResult));
  if (!mine.empty()) std::memcpy(local.data(), mine.data(), local.size());
  const std::vector<unsigned char> received = transport.allgather(local);
  EVOWALK_CHECK(received.size() == all.size() * sizeof(EvalResult));
  // The contributions arrive in rank order: rank r's j-th result is entry r + j R.
  const auto ranks = static_cast<std::size_t>(transport.size());
  std::size_t offset = 0;
  for (std::size_t r = 0; r < ranks; ++r) {
    for (std::size_t k = r; k < all.size(); k += ranks) {
      std::memcpy(&all[k], received.data() + offset, sizeof(EvalResult));
      offset += sizeof(EvalResult);
    }
  }
  return static_cast<std::int64_t>(received.size() - local.size());
}

// Rank 0 makes the run's directory and takes its lock; the ranks agree on the outcome before
// anything else, so that all of them refuse together (a lock held elsewhere: RunBusy).
std::optional<DirectoryLock> take_run_directory(const fs::path& dir, const RunOptions& options,
                                                Transport& transport) {
  std::optional<DirectoryLock> lock;
  LockHolder holder;
  bool busy = false;
  std::string error;
  if (transport.rank() == 0) {
    try {
      std::error_code failure;
      fs::create_directories(dir, failure);
      if (failure) {
        throw InputError(
            cat(dir.string(), ": cannot create the run directory (", failure.message(), ")"));
      }
      lock = DirectoryLock::try_acquire(dir.string(), &holder);
      busy = !lock;
    } catch (const InputError& e) {
      const std::string where = !options.run_dir.empty() ? std::string("the sweep's --out")
                                : !options.out.empty()   ? cat("--out ", options.out)
                                                         : std::string("run.output");
      error = cat(e.what(), "; choose a writable directory (", where, ")");
    }
  }
  if (transport.any(busy)) {
    const std::string who = transport.rank() == 0 ? holder.text() : std::string("see rank 0");
    throw RunBusy(cat(dir.string(), ": another evowalk is writing this run: ", who,
                      "; wait for it to end, or stop it with SIGTERM or SIGUSR1 (it finishes its "
                      "generation first)"),
                  who);
  }
  if (transport.any(!error.empty())) {
    throw InputError(transport.rank() == 0 ? error : "rank 0 cannot use the run directory");
  }
  return lock;
}

// A log that cannot be read back is left as it is; the message says how to go on.
[[noreturn]] void refuse_damaged(const std::string& path, const std::string& problem) {
  throw InputError(cat(problem, "; ", path,
                       " cannot be resumed and is left as it is: --restart replaces it with a "
                       "new run"));
}

// OpenMP threads per rank when the job does not say: OMP_NUM_THREADS where it is set, otherwise
// this process's cores shared out among the ranks on this node.
int default_threads(const Transport& transport) {
  const char* set = std::getenv("OMP_NUM_THREADS");
  if (set != nullptr && *set != '\0') return omp_get_max_threads();
  return std::max(1, omp_get_num_procs() / std::max(1, transport.ranks_on_node()));
}

// Where a run starts, given what its directory holds.
struct Start {
  bool already_complete = false;  // the log holds this run, complete: nothing to do
  std::int64_t resume_from = 0;   // complete generations of the log to keep and continue from
  RunInfo info;                   // of the existing log, if any
};

// The first generation of `log` (0-based) whose best fitness reaches `threshold`, if any.
std::optional<std::int64_t> threshold_generation(const RunInfo& log, double threshold) {
  for (std::size_t g = 0; g < log.generation_best.size(); ++g) {
    if (log.generation_best[g] >= threshold) return static_cast<std::int64_t>(g);
  }
  return std::nullopt;
}

// Compares the job with the log already at `path` (if any): the same run is resumed (or is
// complete already); one that differs only in how far it goes (run.generations,
// run.fitness_threshold) continues the log if the log is the beginning of that run, bit for bit
// as if it had been asked for from the start; any other difference is refused, unless `restart`.
Start decide_start(const Job& job, const std::string& resolved, const std::string& path,
                   bool restart) {
  Start start;
  if (!fs::exists(path) || restart) return start;
  try {
    start.info = read_run_info(path);
  } catch (const InputError& e) {
    refuse_damaged(path, e.what());
  }
  const RunInfo& log = start.info;
  const JobDifference diff = compare_jobs(log.job_text, resolved);
  if (!diff.other.empty()) {
    throw InputError(
        cat(path, ": holds a run of a different job (keys that differ: ", key_list(diff.other),
            diff.extent.empty() ? "" : cat(", ", key_list(diff.extent)),
            "); only run.generations and run.fitness_threshold may change, to extend a run; choose "
            "another run.name or --out, or --restart to replace the log with a new run"));
  }
  const bool extended = !diff.extent.empty();
  if (!extended && log.status == "complete") {
    start.already_complete = true;
    return start;
  }
  if (extended) {
    // The log must be the beginning of the run this job asks for: no earlier generation may
    // reach the new threshold, and the log may not be longer than the new generations.
    const std::optional<std::int64_t> reached =
        threshold_generation(log, job.run.fitness_threshold);
    std::string conflict;
    if (log.generations > job.run.generations) {
      conflict = cat("the log holds ", log.generations,
                     " generations, more than run.generations = ", job.run.generations);
    } else if (reached && *reached + 1 < log.generations) {
      conflict =
          cat("generation ", *reached,
              " of the log already reaches run.fitness_threshold = ", job.run.fitness_threshold,
              ", so this job's run ends there");
    }
    if (!conflict.empty()) {
      throw InputError(cat(path, ": cannot extend the run to this job: ", conflict,
                           "; choose another run.name or --out, or --restart to replace the log"));
    }
  }
  start.resume_from = log.generations;
  return start;
}

volatile std::sig_atomic_t stop_signal = 0;

constexpr int kStopSignals[] = {SIGTERM, SIGUSR1, SIGINT};

void set_handler(int signal, void (*handler)(int)) {
  struct sigaction action {};
  action.sa_handler = handler;
  sigemptyset(&action.sa_mask);
  sigaction(signal, &action, nullptr);
}

// Only async-signal-safe calls: sigaction, raise, write.
extern "C" void request_stop(int signal) {
  if (signal == SIGINT && stop_signal == SIGINT) {
    // A second Ctrl-C aborts at once; the log resumes from its last complete generation.
    set_handler(SIGINT, SIG_DFL);
    raise(SIGINT);
    return;
  }
  if (signal == SIGINT) {
    constexpr char kNote[] =
        "\nevowalk: Ctrl-C: stopping after the current generation (Ctrl-C again aborts)\n";
    [[maybe_unused]] const ssize_t written = write(STDERR_FILENO, kNote, sizeof kNote - 1);
  }
  stop_signal = signal;
}

// What each stop signal did before install_stop_handlers, for release_stop_handlers.
struct sigaction inherited[std::size(kStopSignals)];

}  // namespace

bool stop_requested() { return stop_signal != 0; }

void install_stop_handlers() {
  for (std::size_t k = 0; k < std::size(kStopSignals); ++k) {
    sigaction(kStopSignals[k], nullptr, &inherited[k]);
    // A signal the process was started with ignored stays ignored (as a shell does for the
    // SIGINT of a background job): whoever started it meant that.
    if (inherited[k].sa_handler != SIG_IGN) set_handler(kStopSignals[k], request_stop);
  }
  // The launcher (src/launcher.cpp) started this program with them blocked.
  sigset_t stops;
  sigemptyset(&stops);
  for (int signal : kStopSignals) sigaddset(&stops, signal);
  sigprocmask(SIG_UNBLOCK, &stops, nullptr);
}

void release_stop_handlers() {
  for (std::size_t k = 0; k < std::size(kStopSignals); ++k) {
    sigaction(kStopSignals[k], &inherited[k], nullptr);
  }
  if (stop_signal != 0) raise(stop_signal);
}

RunSummary run_job(const Job& job, const RunOptions& options, Transport& transport) {
  const auto run_start = Clock::now();
  const int rank = transport.rank();
  const bool writer = rank == 0;  // rank 0 alone writes the log and prints
  const std::string resolved = resolved_toml(job);
  const fs::path dir =
      !options.run_dir.empty()
          ? fs::path(options.run_dir)
          : fs::path(options.out.empty() ? job.run.output : options.out) / job.run.name;
  RunSummary summary;
  summary.path = (dir / "run.h5").string();

  // Held by rank 0 until the run returns: nobody else may read the log to resume it meanwhile.
  const std::optional<DirectoryLock> lock = take_run_directory(dir, options, transport);
  const Start start = decide_start(job, resolved, summary.path, options.restart);
  if (start.already_complete) {
    summary.status = RunStatus::kComplete;
    summary.already_complete = true;
    summary.generations = start.info.generations;
    summary.best_fitness = start.info.best_fitness;
    summary.evaluations = start.info.evaluations;
    return summary;
  }
  const std::int64_t resume_from = start.resume_from;
  if (resume_from > 0) summary.evaluations_before = start.info.evaluations;

  const int threads = job.parallel.threads > 0 ? job.parallel.threads : default_threads(transport);
  const GeneSpec& genes = job.eval.genes;
  const int n = job.ga.population;
  const int islands = job.islands.count;
  const std::uint64_t seed = job.run.seed;

  RunHeader header;
  header.job_text = resolved;
  header.provenance_json = provenance_json(options, threads, transport.size());
  header.seed = seed;
  header.islands = islands;
  header.population = n;
  header.scenarios = job.eval.scenarios.count;
  header.genes = genes;
  const auto scenario_count = static_cast<std::size_t>(job.eval.scenarios.count);
  const bool redrawn = job.eval.scenarios.mode == ScenarioMode::kRedrawn;

  const auto ui = static_cast<std::size_t>(islands);
  const auto un = static_cast<std::size_t>(n);
  std::vector<Population> pops(ui);
  std::vector<std::vector<EvalResult>> results(ui, std::vector<EvalResult>(un));
  std::vector<std::vector<EvalResult>> previous;
  // Each individual's per-scenario results (several scenarios only), as `results` and `previous`.
  std::vector<std::vector<std::vector<EvalResult>>> per_scenario(
      ui, std::vector<std::vector<EvalResult>>(un));
  std::vector<std::vector<std::vector<EvalResult>>> previous_per_scenario;
  double best_so_far = -std::numeric_limits<double>::infinity();
  int first = 0;
  std::optional<RunLog> log;
  if (resume_from > 0) {
    // Continue from the last complete generation, migrants included: the next populations are a
    // pure function of it and of the stream keys, so the resumed run is the same bits as an
    // uninterrupted one.
    GenerationRecord last;
    try {
      last = read_generation(summary.path, resume_from - 1);
      best_so_far = find_best(summary.path, std::nullopt, std::nullopt).fitness;
    } catch (const InputError& e) {
      refuse_damaged(summary.path, e.what());
    }
    // Every rank has read the old log before rank 0 rewrites it, and they agree on the outcome.
    transport.barrier();
    std::string failure;
    if (writer) {
      try {
        log.emplace(RunLog::resume(summary.path, header, resume_from));
      } catch (const InputError& e) {
        failure = e.what();
      }
    }
    if (transport.any(!failure.empty())) {
      refuse_damaged(summary.path, writer ? failure : "rank 0 cannot read the log");
    }
    previous.assign(ui, std::vector<EvalResult>(un));
    previous_per_scenario = per_scenario;
    for (int i = 0; i < islands; ++i) {
      auto& pop = pops[static_cast<std::size_t>(i)];
      pop = make_population(n, genes.size());
      pop.genomes = last.genomes.middleRows(static_cast<Eigen::Index>(i) * n, n);
      for (int p = 0; p < n; ++p) {
        const auto up = static_cast<std::size_t>(p);
        const auto row = static_cast<std::size_t>(i) * un + up;
        pop.fitness[p] = last.results[row].fitness;
        pop.origin[up] = static_cast<Origin>(last.origin[row]);
        pop.parents[up] = last.parents[row];
        previous[static_cast<std::size_t>(i)][up] = last.results[row];
        if (scenario_count > 1) {
          const auto first_cell =
              last.scenario_results.begin() + static_cast<std::ptrdiff_t>(row * scenario_count);
          previous_per_scenario[static_cast<std::size_t>(i)][up].assign(
              first_cell, first_cell + static_cast<std::ptrdiff_t>(scenario_count));
        }
      }
    }
    summary.generations = resume_from;
    if (last.best_fitness >= job.run.fitness_threshold || resume_from >= job.run.generations) {
      if (writer) log->set_status(RunStatus::kComplete);
      summary.status = RunStatus::kComplete;
      summary.best_fitness = best_so_far;
      return summary;
    }
    for (int i = 0; i < islands; ++i) {
      auto& pop = pops[static_cast<std::size_t>(i)];
      pop = breed(job.algorithm.kind, pop, genes, job.ga, seed, static_cast<std::uint64_t>(i),
                  static_cast<std::uint64_t>(resume_from));
    }
    first = static_cast<int>(resume_from);
    if (!options.quiet && writer) {
      std::fprintf(stderr, "evowalk: resuming %s after generation %lld (%lld complete)\n",
                   summary.path.c_str(), static_cast<long long>(resume_from - 1),
                   static_cast<long long>(resume_from));
    }
  } else {
    if (writer) log.emplace(RunLog::create(summary.path, header));
    for (int i = 0; i < islands; ++i) {
      pops[static_cast<std::size_t>(i)] =
          random_population(genes, n, seed, static_cast<std::uint64_t>(i));
    }
  }

  RunTimings& t = summary.timings;
  // Adds the seconds since `since` to `total` and returns now.
  auto lap = [](double& total, Clock::time_point since) {
    const auto now = Clock::now();
    total += seconds_between(since, now);
    return now;
  };
  summary.status = RunStatus::kComplete;
  // Every rank breeds every island (cheap, and the same bits everywhere) and evaluates every
  // R-th of the generation's evaluations, taken across all islands: the islands' different
  // costs are shared out instead of one rank waiting for the island of another. The evaluation
  // results are all that travels between ranks.
  const auto ranks = static_cast<std::size_t>(transport.size());

  std::vector<Scenario> scenarios;  // of the generation being evaluated
  try {
    for (int g = first; g < job.run.generations; ++g) {
      const auto generation_start = Clock::now();
      if (redrawn || g == first) scenarios = scenario_set(job.eval, seed, g);
      // Every island's individuals in one loop, one work unit per (individual, scenario). Elites
      // keep their results (their episodes would repeat bit for bit) unless asked, or unless the
      // scenarios are new.
      struct Unit {
        int island, individual, scenario;
      };
      std::vector<Unit> units;  // every evaluation of the generation, on every rank
      std::vector<std::pair<int, int>> evaluated_anywhere;  // the individuals they evaluate
      std::vector<Genome> genomes;                          // this rank's individuals' genomes
      genomes.reserve(ui * un);
      std::vector<WorkItem> batch;  // this rank's units
      for (int i = 0; i < islands; ++i) {
        const auto& pop = pops[static_cast<std::size_t>(i)];
        for (int p = 0; p < n; ++p) {
          const auto up = static_cast<std::size_t>(p);
          const auto ii = static_cast<std::size_t>(i);
          if (g > 0 && !job.ga.reevaluate_elites && !redrawn && pop.origin[up] == Origin::kElite) {
            const auto parent = static_cast<std::size_t>(pop.parents[up][0]);
            results[ii][up] = previous[ii][parent];
            if (scenario_count > 1) per_scenario[ii][up] = previous_per_scenario[ii][parent];
            continue;
          }
          evaluated_anywhere.emplace_back(i, p);
          bool mine = false;
          for (std::size_t k = 0; k < scenario_count; ++k) {
            if (units.size() % ranks == static_cast<std::size_t>(rank)) {
              if (!mine) genomes.push_back(pop.genome(p));
              mine = true;
              batch.push_back({&genomes.back(), &scenarios[k]});
            }
            units.push_back({i, p, static_cast<int>(k)});
          }
        }
      }
      const auto evaluation_start = Clock::now();
      const std::vector<EvalResult> evaluated = evaluate_batch(job.eval, batch, threads);
      const double evaluation_seconds = seconds_between(evaluation_start, Clock::now());
      t.evaluation += evaluation_seconds;
      std::vector<EvalResult> unit_results(units.size());
      for (std::size_t j = 0; j < evaluated.size(); ++j) {
        unit_results[static_cast<std::size_t>(rank) + j * ranks] = evaluated[j];
      }
      if (transport.size() > 1) {
        // The barrier separates waiting for the slowest rank (episodes of uneven cost) from the
        // cost of the gather itself.
        const auto wait_start = Clock::now();
        transport.barrier();
        const auto gather_start = lap(t.waiting, wait_start);
        t.gathered_bytes += share_results(transport, evaluated, unit_results);
        t.collectives += 3;  // the barrier, the counts, the results
        lap(t.gather, gather_start);
      }
      // An individual's units are consecutive, in scenario order.
      for (std::size_t u = 0; u < units.size(); u += scenario_count) {
        const auto ii = static_cast<std::size_t>(units[u].island);
        const auto up = static_cast<std::size_t>(units[u].individual);
        const std::span<const EvalResult> mine(unit_results.data() + u, scenario_count);
        results[ii][up] = aggregate_results(job.eval.scenarios, mine);
        if (scenario_count > 1) per_scenario[ii][up].assign(mine.begin(), mine.end());
      }
      for (int i = 0; i < islands; ++i) {
        for (int p = 0; p < n; ++p) {
          pops[static_cast<std::size_t>(i)].fitness[p] =
              results[static_cast<std::size_t>(i)][static_cast<std::size_t>(p)].fitness;
        }
      }

      for (const EvalResult& r : unit_results) t.steps += r.steps;

      GenerationRecord record;
      record.generation = g;
      // Migrants arrive after evaluation and before the log: they are part of this generation's
      // state, and the next generation is bred from it.
      if (is_migration_generation(job.islands, g)) {
        const auto migration_start = Clock::now();
        record.migrations = migrate(pops, &results, job.islands, job.ga.elitism, seed, g);
        if (scenario_count > 1) {
          // Emigrants are chosen from the islands as they were before anyone arrived.
          const auto before = per_scenario;
          for (const MigrationRecord& m : record.migrations) {
            per_scenario[static_cast<std::size_t>(m.target_island)]
                        [static_cast<std::size_t>(m.target_index)] =
                            before[static_cast<std::size_t>(m.source_island)]
                                  [static_cast<std::size_t>(m.source_index)];
          }
        }
        lap(t.migration, migration_start);
      }
      record.genomes.resize(static_cast<Eigen::Index>(islands) * n, genes.size());
      double best = -std::numeric_limits<double>::infinity();
      double total = 0;
      int invalid = 0;
      for (int i = 0; i < islands; ++i) {
        const auto& pop = pops[static_cast<std::size_t>(i)];
        record.genomes.middleRows(static_cast<Eigen::Index>(i) * n, n) = pop.genomes;
        double island_sum = 0;
        double island_best = -std::numeric_limits<double>::infinity();
        for (int p = 0; p < n; ++p) {
          const auto up = static_cast<std::size_t>(p);
          const EvalResult& r = results[static_cast<std::size_t>(i)][up];
          record.results.push_back(r);
          if (scenario_count > 1) {
            const auto& cells = per_scenario[static_cast<std::size_t>(i)][up];
            record.scenario_results.insert(record.scenario_results.end(), cells.begin(),
                                           cells.end());
          }
          record.origin.push_back(static_cast<std::int8_t>(pop.origin[up]));
          record.parents.push_back(pop.parents[up]);
          island_sum += r.fitness;
          island_best = std::max(island_best, r.fitness);
          invalid += r.valid ? 0 : 1;
        }
        record.island_best.push_back(island_best);
        record.island_mean.push_back(island_sum / n);
        best = std::max(best, island_best);
        total += island_sum;
      }
      const double mean = total / (static_cast<double>(islands) * n);
      record.best_fitness = best;
      if (scenario_count > 1) {
        for (const Scenario& scenario : scenarios) {
          record.scenario_seed.push_back(scenario.seed);
          record.scenario_friction.push_back(scenario.friction_scale);
          record.scenario_mass.push_back(scenario.mass_scale);
        }
      }
      // Each scenario of each individual is one episode: K scenarios cost K evaluations.
      record.evaluations = static_cast<std::int64_t>(units.size());
      record.evaluation_seconds = evaluation_seconds;
      record.wall_seconds = seconds_between(generation_start, Clock::now());
      if (writer) {
        const auto write_start = Clock::now();
        log->append(record);
        lap(t.write, write_start);
      }

      best_so_far = std::max(best_so_far, best);
      summary.evaluations += record.evaluations;
      summary.generations = g + 1;
      ++summary.generations_run;
      if (!options.quiet && writer) {
        const double elapsed = seconds_between(run_start, Clock::now());
        const double remaining = elapsed / (g + 1 - first) * (job.run.generations - g - 1);
        std::fprintf(
            stderr,
            "gen %d [%d/%d]  best %.4f  best so far %.4f  mean %.4f  invalid %d  "
            "%.1f evals/s  elapsed %s  remaining <= %s  rss %.0f MB%s\n",
            g, g + 1, job.run.generations, best, best_so_far, mean, invalid,
            static_cast<double>(batch.size()) / std::max(evaluation_seconds, 1e-9),
            clock_text(elapsed).c_str(), clock_text(remaining).c_str(), resident_mb(),
            record.migrations.empty() ? "" : cat("  migrated ", record.migrations.size()).c_str());
      }
      if (best >= job.run.fitness_threshold || g + 1 == job.run.generations) break;
      const auto stop_check_start = Clock::now();
      const bool stop = transport.any(stop_requested());
      lap(t.stop_check, stop_check_start);
      t.collectives += transport.size() > 1 ? 1 : 0;
      if (stop) {
        // SIGTERM or SIGUSR1: this generation is logged and flushed; stop so a batch system can
        // requeue the job, which then resumes here.
        summary.status = RunStatus::kStopped;
        break;
      }
      const auto breeding_start = Clock::now();
      previous = results;
      previous_per_scenario = per_scenario;
      for (int i = 0; i < islands; ++i) {
        auto& pop = pops[static_cast<std::size_t>(i)];
        pop = breed(job.algorithm.kind, pop, genes, job.ga, seed, static_cast<std::uint64_t>(i),
                    static_cast<std::uint64_t>(g) + 1);
      }
      lap(t.breeding, breeding_start);
    }
  } catch (...) {
    if (log) log->mark_failed();
    throw;
  }
  if (log) log->set_status(summary.status);

  summary.best_fitness = best_so_far;
  summary.wall_seconds = seconds_between(run_start, Clock::now());
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  summary.peak_rss_kb = usage.ru_maxrss;
  return summary;
}

}  // namespace evowalk
