#include "run.hpp"

#include <omp.h>
#include <sys/resource.h>
#include <unistd.h>

#include <fmt/format.h>
#include <toml++/toml.h>
#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>

#include "bits.hpp"
#include "error.hpp"
#include "evaluator.hpp"
#include "generation_record.hpp"
#include "island.hpp"
#include "lock.hpp"
#include "owners.hpp"
#include "problem.hpp"
#include "provenance.hpp"
#include "recorder.hpp"
#include "regenerate.hpp"
#include "registry.hpp"
#include "resume_checks.hpp"
#include "text.hpp"

namespace evowalk {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double seconds_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// The run's directory with its lock, held by rank 0. The directories rank 0 made for it are
// removed again when the run ends, if they are empty (the run failed before it had a log): a run
// refused for want of space leaves nothing behind.
struct RunDirectory {
  std::optional<DirectoryLock> lock;
  std::vector<fs::path> made;  // outermost first
  RunDirectory() = default;
  RunDirectory(const RunDirectory&) = delete;
  RunDirectory& operator=(const RunDirectory&) = delete;
  ~RunDirectory() {
    lock.reset();
    for (auto d = made.rbegin(); d != made.rend(); ++d) {
      std::error_code ignored;
      fs::remove(*d, ignored);  // only if empty
    }
  }
};

// Rank 0 makes the run's directory and takes its lock; the ranks agree on the outcome before
// anything else, so that all of them refuse together (a lock held elsewhere: RunBusy; a full
// disk: std::runtime_error, exit 1; any other reason: InputError, exit 2).
void take_run_directory(const fs::path& dir, const RunOptions& options, Transport& transport,
                        RunDirectory& taken) {
  LockHolder holder;
  bool busy = false;
  std::string error, no_space;
  if (transport.rank() == 0) {
    try {
      std::error_code failure;
      for (fs::path p = fs::absolute(dir, failure);
           !failure && !p.empty() && !fs::exists(p, failure); p = p.parent_path()) {
        taken.made.insert(taken.made.begin(), p);
        if (p == p.parent_path()) break;
      }
      fs::create_directories(dir, failure);
      if (failure == std::errc::no_space_on_device) {
        throw std::runtime_error(cat(dir.string(), ": cannot create the run directory (",
                                     failure.message(), "); free some space"));
      }
      if (failure) {
        throw InputError(
            cat(dir.string(), ": cannot create the run directory (", failure.message(), ")"));
      }
      taken.lock = DirectoryLock::try_acquire(dir.string(), &holder);
      busy = !taken.lock;
    } catch (const InputError& e) {
      const std::string where = !options.run_dir.empty() ? std::string("the sweep's --out")
                                : !options.out.empty()   ? cat("--out ", options.out)
                                                         : std::string("run.output");
      error = cat(e.what(), "; choose a writable directory (", where, ")");
    } catch (const std::runtime_error& e) {
      no_space = e.what();
    }
  }
  constexpr unsigned kBusy = 1, kBadInput = 2, kNoSpace = 4;
  const unsigned outcome = transport.any_bits(
      (busy ? kBusy : 0U) | (error.empty() ? 0U : kBadInput) | (no_space.empty() ? 0U : kNoSpace));
  if ((outcome & kBusy) != 0) {
    const std::string who = transport.rank() == 0 ? holder.text() : std::string("see rank 0");
    throw RunBusy(cat(dir.string(), ": another evowalk is writing this run: ", who,
                      "; wait for it to end, or stop it with SIGTERM or SIGUSR1 (it stops within "
                      "seconds)"),
                  who);
  }
  if ((outcome & kBadInput) != 0) {
    throw InputError(transport.rank() == 0 ? error : "rank 0 cannot use the run directory");
  }
  if ((outcome & kNoSpace) != 0) {
    throw std::runtime_error(transport.rank() == 0 ? no_space
                                                   : "rank 0's disk has no space for the run");
  }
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

// Where in a log the run a job asks for ends: the generation, the limit it reaches there
// (reached_limit) and the evaluations spent by then.
struct RunEnd {
  std::int64_t generation;
  std::string limit;
  std::int64_t spent;
};

// The first generation of `log` with which the run `run` asks for ends, if any.
std::optional<RunEnd> run_end_in(const RunInfo& log, const RunConfig& run) {
  std::int64_t spent = 0;
  for (std::int64_t g = 0; g < std::ssize(log.generation_best); ++g) {
    spent += log.generation_evaluations[g];
    const char* limit = reached_limit(run, log.generation_best[g], spent, g + 1);
    if (*limit != '\0') return RunEnd{g, limit, spent};
  }
  return std::nullopt;
}

// Compares the job with the log already at `path` (if any): the same run is resumed (or is
// complete already); one that differs only in how far it goes (run.generations,
// run.fitness_threshold, run.evaluations) continues the log if the log is the beginning of that
// run, bit for bit as if it had been asked for from the start; any other difference is refused,
// unless `restart`.
Start decide_start(const Job& job, const std::string& path, bool restart) {
  Start start;
  if (!fs::exists(path) || restart) return start;
  JobDifference diff;
  try {
    start.info = read_run_info(path);
    diff = compare_jobs(start.info.job_text, job);  // a job it cannot read is damage too
  } catch (const InputError& e) {
    refuse_damaged(path, e.what());
  }
  const RunInfo& log = start.info;
  if (!diff.other.empty()) {
    throw InputError(
        cat(path, ": holds a run of a different job (keys that differ: ", key_list(diff.other),
            diff.extent.empty() ? "" : cat(", ", key_list(diff.extent)),
            "); only run.generations, run.fitness_threshold and run.evaluations may change, to "
            "extend a run; choose another run.name or --out, or --restart to replace the log with "
            "a new run"));
  }
  const bool extended = !diff.extent.empty();
  // A writer killed after it wrote "complete" but before it closed the file left the log marked
  // open (h5py's default reader refuses it): the run is resumed after its last generation, which
  // rewrites the log and closes it.
  if (!extended && log.status == "complete" && !log.left_open) {
    start.already_complete = true;
    return start;
  }
  if (extended) {
    // The log must be the beginning of the run this job asks for: no generation before its last
    // may end that run, and the log may not be longer than the new generations.
    const std::optional<RunEnd> end = run_end_in(log, job.run);
    std::string conflict;
    if (log.generations > job.run.generations) {
      conflict = cat("the log holds ", log.generations,
                     " generations, more than run.generations = ", job.run.generations);
    } else if (end && end->generation + 1 < log.generations) {
      // A generation before the log's last: its threshold or its budget, not its generations.
      conflict = end->limit == "fitness_threshold"
                     ? cat("generation ", end->generation,
                           " of the log already reaches run.fitness_threshold = ",
                           job.run.fitness_threshold, ", so this job's run ends there")
                     : cat("generation ", end->generation,
                           " of the log already brings the evaluations to ", end->spent,
                           ", past run.evaluations = ", job.run.evaluations,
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

using Algorithms = std::vector<std::unique_ptr<Algorithm>>;

fs::path run_directory(const Job& job, const RunOptions& options) {
  if (!options.run_dir.empty()) return options.run_dir;
  return fs::path(options.out.empty() ? job.run.output : options.out) / job.run.name;
}

Algorithms make_algorithms(const Job& job) {
  Algorithms algorithms;
  for (int i = 0; i < job.islands.count; ++i) {
    const AlgorithmContext context{job.eval.genes, problem_of(job.eval.task).measures(), job.island,
                                   job.run.seed, i};
    algorithms.push_back(make_algorithm(job.algorithm.of_island(i), context, job.configs));
  }
  return algorithms;
}

// What the search is told of each walker of one island (Algorithm::tell).
std::vector<Evaluation> evaluations(const std::vector<EvalResult>& results, const Job& job) {
  const Problem& problem = problem_of(job.eval.task);
  std::vector<Evaluation> out;
  out.reserve(results.size());
  for (const EvalResult& r : results) {
    out.push_back({r.valid, problem.measure_values(r)});
  }
  return out;
}

RunHeader make_header(const Job& job, const std::string& resolved, const RunOptions& options,
                      int threads, int ranks, const std::vector<std::string>& hosts,
                      const Algorithms& algorithms) {
  RunHeader header;
  header.job_text = resolved;
  header.provenance_json = provenance_json(options.command_line, threads, ranks, hosts);
  header.seed = job.run.seed;
  header.islands = job.islands.count;
  header.population = job.island.population;
  header.scenarios = job.eval.scenarios.count;
  header.genes = job.eval.genes;
  header.evaluation_budget = job.run.evaluations;
  header.genome_policy = job.log.genomes;
  header.state_policy = job.log.state;
  header.drawn_damage = job.eval.damage.drawn();
  for (int i = 0; i < job.islands.count; ++i) {
    header.algorithms.emplace_back(algorithm_kind_name(job.algorithm.of_island(i)));
    header.state_sizes.push_back(algorithms[i]->state_size());
    header.state_layouts.push_back(algorithms[i]->state_layout());
    header.archives.push_back(algorithms[i]->archive());
    header.cell_centres.push_back(algorithms[i]->cell_centres());
  }
  return header;
}

// Where the loop starts: the generation to evaluate first and what it needs of the one before.
struct RunState {
  std::vector<Population> islands;  // generation `first`, not evaluated yet
  GenerationResults previous;       // of generation first - 1 (its elites' results)
  double best_so_far = -std::numeric_limits<double>::infinity();
  int first = 0;
  std::optional<RunLog> log;  // rank 0's
  bool complete = false;      // the resumed log already holds the whole run
};

// Generation `generation` of the islands this rank owns, from the evaluated one before it.
void breed(std::vector<Population>& islands, Algorithms& algorithms, std::int64_t generation,
           const Transport& transport) {
  for (std::size_t i = 0; i < islands.size(); ++i) {
    if (!owns_island(transport, i)) continue;
    islands[i] = algorithms[i]->next(islands[i], generation);
  }
}

// A new run: its log, and generation 0 of the islands this rank owns (of the others, as many
// individuals, whose origins share_origins brings).
RunState begin_run(const Job& job, const RunHeader& header, const std::string& path,
                   const Transport& transport, Algorithms& algorithms) {
  RunState state;
  if (transport.rank() == 0) state.log.emplace(RunLog::create(path, header));
  for (std::size_t i = 0; i < algorithms.size(); ++i) {
    state.islands.push_back(
        owns_island(transport, i)
            ? algorithms[i]->initial()
            : make_population(job.island.population, static_cast<int>(job.eval.genes.size())));
  }
  return state;
}

// Generation `g` of every island as logged, with each individual's results.
void islands_of(const Job& job, const GenerationRecord& record, std::vector<Population>& islands,
                GenerationResults& results) {
  const int n = job.island.population;
  const int k_count = job.eval.scenarios.count;
  const Problem& problem = problem_of(job.eval.task);
  islands.clear();
  results.results.assign(job.islands.count, {});
  results.scenarios.assign(job.islands.count, {});
  for (int i = 0; i < job.islands.count; ++i) {
    Population pop = make_population(n, job.eval.genes.size());
    pop.genomes = record.genomes.middleRows(Eigen::Index{i} * n, n);
    for (int p = 0; p < n; ++p) {
      const std::ptrdiff_t row = std::ptrdiff_t{i} * n + p;
      pop.fitness[p] = record.results[row].fitness;
      pop.origin[p] = static_cast<Origin>(record.origin[row]);
      pop.parents[p] = record.parents[row];
      results.results[i].push_back(record.results[row]);
      problem.restore_unlogged(pop.genome(p), results.results[i].back());
      if (k_count > 1) {
        const auto cells = record.scenario_results.begin() + row * k_count;
        results.scenarios[i].emplace_back(cells, cells + k_count);
      }
    }
    islands.push_back(std::move(pop));
  }
}

// Restores every island's algorithm from the state logged with generation `g` (the last of the
// log), and checks that state is what the island's state before it (logged with g - 1, or a new
// island's for g = 0) becomes when told generation g as logged: a damage restore() cannot see
// (a flipped bit of an evolution path, of a fitness in an archive) breaks that. Throws
// InputError naming the island.
void restore_algorithms(const Job& job, const std::string& path, std::int64_t g,
                        const GenerationRecord& last, const std::vector<Population>& islands,
                        const GenerationResults& results, Algorithms& algorithms) {
  std::optional<GenerationRecord> before;
  Algorithms replay = make_algorithms(job);
  for (std::size_t i = 0; i < algorithms.size(); ++i) {
    const Algorithm::Archive shape = algorithms[i]->archive();
    const bool archive = shape.cells > 0;
    const bool fixed = algorithms[i]->state_size() > shape.cells * shape.cell_size;
    const char* what = !archive ? "algorithm/state"
                       : fixed  ? "the archive (archive/) and algorithm/state"
                                : "the archive (archive/)";
    const auto where = [&](std::int64_t generation) {
      return cat(path, ": ", what, " of island ", i, " in generation ", generation, ": ");
    };
    try {
      algorithms[i]->restore(last.algorithm_state[i], g);
      if (archive) {
        check_archive_elites(path, g, static_cast<int>(i), last.algorithm_state[i], *algorithms[i]);
      }
    } catch (const InputError& e) {
      throw InputError(cat(where(g), e.what()));
    }
    if (algorithms[i]->state_size() == 0) continue;
    if (g > 0) {
      if (!before) before = read_generation(path, g - 1);
      try {
        replay[i]->restore(before->algorithm_state[i], g - 1);
      } catch (const InputError& e) {
        throw InputError(cat(where(g - 1), e.what()));
      }
    }
    try {
      replay[i]->tell(islands[i], evaluations(results.results[i], job), g);
    } catch (const InputError& e) {
      throw InputError(cat(where(g - 1), e.what()));
    }
    if (!same_bits(replay[i]->state(), last.algorithm_state[i])) {
      const std::string from = g > 0 ? cat("generation ", g - 1, "'s state") : "a new island";
      throw InputError(cat(where(g), "not the state that ", from, " takes from generation ", g,
                           "'s walkers as logged"));
    }
  }
}

// Continues from the log's last complete generation, migrants and algorithm states included:
// the next populations are a pure function of it and of the stream keys, so the resumed run is
// the same bits as an uninterrupted one.
RunState resume_run(const Job& job, const RunHeader& header, const std::string& path,
                    std::int64_t resume_from, std::int64_t spent, Transport& transport,
                    Algorithms& algorithms) {
  RunState state;
  GenerationRecord last;
  try {
    last = read_generation(path, resume_from - 1);
    regenerate_genomes(job, path, last);
    require_whole(path, last);
    require_states(path, resume_from - 1);
    state.best_so_far = find_best(path, std::nullopt, std::nullopt).fitness;
    islands_of(job, last, state.islands, state.previous);
    restore_algorithms(job, path, resume_from - 1, last, state.islands, state.previous, algorithms);
  } catch (const InputError& e) {
    refuse_damaged(path, e.what());
  }
  // Every rank has read the old log before rank 0 rewrites it, and they agree on the outcome.
  transport.barrier();
  std::string failure;
  if (transport.rank() == 0) {
    try {
      state.log.emplace(RunLog::resume(path, header, resume_from));
    } catch (const InputError& e) {
      failure = e.what();
    }
  }
  if (transport.any(!failure.empty())) {
    refuse_damaged(path, transport.rank() == 0 ? failure : "rank 0 cannot read the log");
  }
  state.complete = *reached_limit(job.run, last.best_fitness, spent, resume_from) != '\0';
  if (!state.complete) breed(state.islands, algorithms, resume_from, transport);
  state.first = static_cast<int>(resume_from);
  return state;
}

// The migration into generation g, after its evaluation: migrants take their results along, each
// scenario's too. Emigrants are chosen from the islands as they were before anyone arrived.
std::vector<MigrationRecord> migrate_generation(std::vector<Population>& islands,
                                                GenerationResults& results, const Job& job,
                                                std::int64_t g) {
  if (!is_migration_generation(job.islands, g)) return {};
  std::vector<MigrationRecord> moves =
      migrate(islands, job.islands, job.island.elitism, job.run.seed, g);
  move_with_migrants(moves, results.results);
  if (job.eval.scenarios.count > 1) move_with_migrants(moves, results.scenarios);
  return moves;
}

// The summary of a run the log holds complete already: nothing runs.
RunSummary already_complete(RunSummary summary, const RunInfo& log) {
  summary.status = RunStatus::kComplete;
  summary.already_complete = true;
  summary.generations = log.generations;
  summary.best_fitness = log.best_fitness;
  summary.evaluations = log.evaluations;
  return summary;
}

RunSummary finish_summary(RunSummary summary, double best_so_far, Clock::time_point run_start) {
  summary.best_fitness = best_so_far;
  summary.wall_seconds = seconds_between(run_start, Clock::now());
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  summary.peak_rss_kb = usage.ru_maxrss;
  return summary;
}

using Recorders = std::vector<std::unique_ptr<Recorder>>;

// Rank 0's: the log (also returned as `log`), and unless quiet the progress lines.
Recorders make_recorders(RunState& state, const RunOptions& options, const Transport& transport,
                         const std::string& path, LogRecorder*& log) {
  Recorders recorders;
  log = nullptr;
  if (transport.rank() != 0) return recorders;
  auto log_recorder = std::make_unique<LogRecorder>(std::move(*state.log));
  log = log_recorder.get();
  recorders.push_back(std::move(log_recorder));
  if (state.complete || options.quiet) return recorders;
  if (state.first > 0) {
    std::fprintf(stderr, "evowalk: resuming %s after generation %d (%d complete)\n", path.c_str(),
                 state.first - 1, state.first);
  }
  recorders.push_back(std::make_unique<ProgressRecorder>());
  return recorders;
}

void add_cost(RunTimings& t, const EvaluationCost& cost) {
  t.evaluation += cost.evaluation;
  t.waiting += cost.waiting;
  t.gather += cost.gather;
  t.steps += cost.steps;
  t.evaluated += cost.mine;
  t.gathered_bytes += cost.gathered_bytes;
  t.collectives += cost.collectives;
}

// The bits of the collective that ends each generation: its or over the ranks.
constexpr unsigned kStopBit = 1;    // a rank was asked to stop
constexpr unsigned kWriterBit = 2;  // rank 0 leaves the evaluations to the others from now on

// Whether rank 0 (writing `log`) should stop evaluating, under parallel.writer_rank = "auto":
// its writer thread shares its cores, so keeping its share costs it about the write time over
// its threads each generation, while leaving it costs each other rank its evaluation time over
// their number.
bool writing_outweighs_evaluating(const LogRecorder& log, const EvaluationCost& cost, int threads,
                                  int ranks) {
  return log.mean_write_seconds() / threads > cost.evaluation / (ranks - 1);
}

// A run that fails with its log written: the log is marked failed where it still can be, and
// the failure is recorded in the lock file too, which a full disk cannot keep from being told
// (`info` reads it).
void fail_run(Recorders& recorders, RunDirectory& taken, const char* what) {
  for (auto& recorder : recorders) recorder->fail();
  if (taken.lock) taken.lock->record_failure(what);
}

// Adds the seconds since `since` to `total` and returns now.
Clock::time_point lap(double& total, Clock::time_point since) {
  const auto now = Clock::now();
  total += seconds_between(since, now);
  return now;
}

}  // namespace

RunSummary run_job(const Job& job, const RunOptions& options, Transport& transport) {
  const auto run_start = Clock::now();
  const std::string resolved = resolved_toml(job);
  const fs::path dir = run_directory(job, options);
  RunSummary summary;
  summary.path = (dir / "run.h5").string();
  // Held by rank 0 until the run returns: nobody else may read the log to resume it meanwhile.
  RunDirectory taken;
  take_run_directory(dir, options, transport, taken);
  const Start start = decide_start(job, summary.path, options.restart);
  if (start.already_complete) return already_complete(summary, start.info);
  const int threads = job.parallel.threads > 0 ? job.parallel.threads : default_threads(transport);
  Algorithms algorithms = make_algorithms(job);
  const RunHeader header = make_header(job, resolved, options, threads, transport.size(),
                                       hosts_of(transport), algorithms);
  RunState state = start.resume_from > 0
                       ? resume_run(job, header, summary.path, start.resume_from,
                                    start.info.evaluations, transport, algorithms)
                       : begin_run(job, header, summary.path, transport, algorithms);
  if (start.resume_from > 0) {
    summary.generations = start.resume_from;
    summary.evaluations_before = start.info.evaluations;
  }
  LogRecorder* log = nullptr;
  Recorders recorders = make_recorders(state, options, transport, summary.path, log);
  Evaluator evaluator(job.eval, job.island.reevaluate_elites, threads, transport);
  IslandExchange exchange(transport);
  // A stop on any rank gives up the generation being evaluated on every rank within
  // milliseconds, however long it is: it is not logged, and a resume evaluates it again.
  const std::unique_ptr<StopNotice> notice = transport.stop_notice();
  evaluator.set_stop(stop_requested, notice.get());
  evaluator.set_progress(options.progress);
  const bool several = transport.size() > 1;
  if (several && job.parallel.writer_rank == WriterRank::kAlways) {
    evaluator.set_rank0_evaluates(false);
    summary.writer_rank_from = state.first;
  }
  RunTimings& t = summary.timings;
  summary.status = RunStatus::kComplete;
  std::vector<Scenario> scenarios;  // of the generation being evaluated
  try {
    for (int g = state.first; !state.complete && g < job.run.generations; ++g) {
      const auto generation_start = Clock::now();
      if (g == state.first || job.eval.scenarios.mode == ScenarioMode::kRedrawn) {
        scenarios = scenario_set(job.eval, job.run.seed, g);
      }
      // The owners bred this generation: every rank learns its origins, and gets the genomes
      // it is dealt.
      const auto sharing_start = Clock::now();
      exchange.share_origins(state.islands);
      exchange.share_genomes(state.islands,
                             evaluator.deal(g, state.islands, std::ssize(scenarios)));
      lap(t.sharing, sharing_start);
      EvaluationCost cost;
      GenerationResults results =
          evaluator.evaluate(g, state.islands, state.previous, scenarios, cost);
      add_cost(t, cost);
      if (results.given_up) {
        summary.status = RunStatus::kStopped;
        summary.given_up_generation = g;
        break;
      }
      // Migrants arrive after evaluation and before the log: they are part of this generation's
      // state, and the next generation is made from it.
      const auto migration_start = Clock::now();
      const bool migrating = is_migration_generation(job.islands, g);
      if (migrating) exchange.keep_owned(state.islands);
      auto migrations = migrate_generation(state.islands, results, job, g);
      const auto migrants_start = lap(t.migration, migration_start);
      if (migrating) exchange.share_migrants(state.islands, migrations);
      lap(t.sharing, migrants_start);
      const auto tell_start = Clock::now();
      for (std::size_t i = 0; i < algorithms.size(); ++i) {
        if (!owns_island(transport, i)) continue;
        algorithms[i]->tell(state.islands[i], evaluations(results.results[i], job), g);
      }
      lap(t.breeding, tell_start);
      Assembled a = assemble(g, state.islands, results, scenarios, std::move(migrations), cost,
                             job.log.genomes, job.island.elitism);
      const auto gather_start = Clock::now();
      const std::vector<bool> logged_rows = rows_to_log(a.record, job.log.genomes);
      std::vector<std::vector<double>> states =
          exchange.gather_for_log(state.islands, algorithms, logged_rows);
      lap(t.sharing, gather_start);
      if (transport.rank() == 0) {
        complete_record(a.record, state.islands, std::move(states), logged_rows, generation_start);
      }
      state.best_so_far = std::max(state.best_so_far, a.record.best_fitness);
      summary.evaluations += a.record.evaluations;
      const std::int64_t spent = summary.evaluations_before + summary.evaluations;
      const GenerationReport report{a.record,
                                    cost,
                                    state.best_so_far,
                                    a.mean,
                                    a.invalid,
                                    job.run.generations,
                                    state.first,
                                    seconds_between(run_start, Clock::now()),
                                    job.run.evaluations,
                                    spent,
                                    summary.evaluations_before};
      const auto write_start = Clock::now();
      for (auto& recorder : recorders) recorder->generation(report);
      lap(t.write, write_start);
      summary.generations = g + 1;
      ++summary.generations_run;
      if (*reached_limit(job.run, a.record.best_fitness, spent, g + 1) != '\0') break;
      const auto stop_check_start = Clock::now();
      const bool leave = several && log != nullptr && evaluator.rank0_evaluates() &&
                         job.parallel.writer_rank == WriterRank::kAuto &&
                         writing_outweighs_evaluating(*log, cost, threads, transport.size());
      const unsigned agreed =
          transport.any_bits((stop_requested() ? kStopBit : 0U) | (leave ? kWriterBit : 0U));
      const bool stop = (agreed & kStopBit) != 0;
      if ((agreed & kWriterBit) != 0) {
        evaluator.set_rank0_evaluates(false);
        summary.writer_rank_from = g + 1;
      }
      lap(t.stop_check, stop_check_start);
      t.collectives += transport.size() > 1 ? 1 : 0;
      if (stop) {
        // SIGTERM or SIGUSR1: this generation is complete (the writer flushes it before the run
        // is marked stopped); stop so a batch system can requeue the job, which resumes here.
        summary.status = RunStatus::kStopped;
        break;
      }
      const auto breeding_start = Clock::now();
      state.previous = std::move(results);
      breed(state.islands, algorithms, g + 1, transport);
      lap(t.breeding, breeding_start);
    }
  } catch (const std::exception& e) {
    fail_run(recorders, taken, e.what());
    throw;
  }
  const auto finish_start = Clock::now();
  try {
    // The writer may still hold the last generations: a failure to write them shows here.
    for (auto& recorder : recorders) recorder->finish(summary.status);
  } catch (const std::exception& e) {
    fail_run(recorders, taken, e.what());
    throw;
  }
  lap(t.write_final, finish_start);
  const ExchangeCost& shared = exchange.cost();
  t.sharing_wait = shared.wait;
  t.sharing_transfer = shared.transfer;
  t.sharing_unpack = shared.unpack;
  t.shared_bytes = shared.bytes_in;
  t.shared_bytes_out = shared.bytes_out;
  t.collectives += shared.collectives;
  notice->close();
  if (log != nullptr) t.writer = log->writer_seconds();
  return finish_summary(summary, state.best_so_far, run_start);
}

}  // namespace evowalk
