#include "sweep.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <toml++/toml.h>
#include <nlohmann/json.hpp>

#include "check.hpp"
#include "error.hpp"
#include "json.hpp"
#include "lock.hpp"
#include "run.hpp"
#include "runlog.hpp"
#include "text.hpp"

namespace evowalk {
namespace {

namespace fs = std::filesystem;

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace

void write_atomically(const fs::path& path, const std::string& text) {
  char host[64] = {};
  gethostname(host, sizeof host - 1);
  const fs::path part = cat(path.string(), ".", host, ".", getpid(), ".part");
  std::FILE* out = std::fopen(part.c_str(), "wb");
  int error = out == nullptr ? errno : 0;
  if (out != nullptr) {
    if (std::fwrite(text.data(), 1, text.size(), out) != text.size()) error = errno;
    if (std::fclose(out) != 0 && error == 0) error = errno;
  }
  if (error != 0) {
    std::error_code ignored;
    fs::remove(part, ignored);
    throw std::runtime_error(cat(path.string(), ": cannot write (", std::strerror(error), ")"));
  }
  fs::rename(part, path);
}

namespace {

// The estimated cost of a point: the walkers it evaluates at most (walkers x generations, or its
// budget and one generation more) x the longest episode.
double estimated_cost(const Job& job) {
  const double walkers = static_cast<double>(job.islands.count) * job.island.population;
  double evaluated = walkers * job.run.generations;
  if (job.run.evaluations > 0) {
    const double budget = static_cast<double>(job.run.evaluations) / job.eval.scenarios.count;
    evaluated = std::min(evaluated, budget + walkers);
  }
  return evaluated * job.eval.sim.max_time;
}

// The points `todo`, longest first (the order groups take them in): a long point started last
// would leave the other groups idle while it ends.
std::vector<int> longest_first(const std::vector<SweepPoint>& points, std::vector<int> todo) {
  std::stable_sort(todo.begin(), todo.end(), [&](int a, int b) {
    return estimated_cost(points[a].job) > estimated_cost(points[b].job);
  });
  return todo;
}

std::string set_text(const Job& job) {
  std::string text;
  for (const auto& assignment : job.overrides) text += assignment + "\n";
  return text;
}

// Several processes (groups, job array tasks, separate launches) write a sweep's files: each
// does so holding this lock (flock on OUT/<name>/manifest.lock), so that the last writer of the
// manifest has seen every point that finished before it, and two launches check and write the
// sweep's job one after the other. Where the file system has no locks, best effort: the next
// rewrite corrects the manifest.
class ManifestLock {
 public:
  explicit ManifestLock(const fs::path& dir)
      : fd_(::open((dir / "manifest.lock").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644)) {
    if (fd_ >= 0) ::flock(fd_, LOCK_EX);
  }
  ~ManifestLock() {
    if (fd_ >= 0) ::close(fd_);  // releases the lock
  }
  ManifestLock(const ManifestLock&) = delete;
  ManifestLock& operator=(const ManifestLock&) = delete;

 private:
  int fd_;
};

// Rewrites manifest.json from every point's directory; the caller holds the ManifestLock.
void write_manifest_locked(const fs::path& dir, const Job& job,
                           const std::vector<SweepPoint>& points) {
  std::vector<PointState> states;
  for (const auto& point : points) states.push_back(point_state((dir / point.dir).string()));
  write_atomically(dir / "manifest.json", manifest_json(job, points, states));
}

void write_manifest(const fs::path& dir, const Job& job, const std::vector<SweepPoint>& points) {
  const ManifestLock lock(dir);
  write_manifest_locked(dir, job, points);
}

// Rewrites the manifest, or warns that it cannot (the disk is full): the manifest is a summary
// of the points' directories, and the next rewrite brings it up to date.
void write_manifest_if_possible(const fs::path& dir, const Job& job,
                                const std::vector<SweepPoint>& points) {
  try {
    write_manifest(dir, job, points);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "evowalk: warning: %s\n", e.what());
  }
}

// The sweep stored in `dir` (job.toml with the overrides of set.txt).
Job stored_sweep_job(const fs::path& dir) {
  std::vector<std::string> overrides;
  std::istringstream set(read_text(dir / "set.txt"));
  for (std::string line; std::getline(set, line);) {
    if (!line.empty()) overrides.push_back(line);
  }
  Job job = load_job((dir / "job.toml").string(), overrides);
  if (!job.sweep.enabled)
    throw InputError(cat((dir / "job.toml").string(), ": has no [sweep] table"));
  return job;
}

// How a sweep job differs from the one stored in its directory: in the keys of the job the
// points share (compare_jobs) and in the sweep's definition (its axes and repeats, as
// "sweep.<key>" and "sweep.repeats"; ranks_per_run only says how the points are run).
JobDifference compare_sweeps(const Job& stored, const Job& job) {
  JobDifference d = compare_jobs(stored, job);
  std::map<std::string, std::vector<std::string>> a, b;
  for (const auto& axis : stored.sweep.axes) a[axis.key] = axis.values;
  for (const auto& axis : job.sweep.axes) b[axis.key] = axis.values;
  std::vector<std::string> order_a, order_b;
  for (const auto& axis : stored.sweep.axes) order_a.push_back(axis.key);
  for (const auto& axis : job.sweep.axes) order_b.push_back(axis.key);
  std::set<std::string> keys;
  for (const auto& [key, values] : a) {
    if (b.count(key) == 0 || b[key] != values) keys.insert(key);
  }
  for (const auto& [key, values] : b) {
    if (a.count(key) == 0) keys.insert(key);
  }
  for (const auto& key : keys) d.other.push_back(cat("sweep.", key));
  // The same axes in another order number the points differently.
  if (keys.empty() && order_a != order_b) d.other.push_back("sweep (the order of its keys)");
  if (stored.sweep.repeats != job.sweep.repeats) d.other.push_back("sweep.repeats");
  return d;
}

// Makes OUT/<name>/ hold this sweep: writes its job on the first launch; on a later one, checks
// that the job is the stored one, or one that only extends its runs (then stored in its place),
// and refuses any other naming the keys that differ. Then rewrites the manifest.
void claim_sweep_dir(const fs::path& dir, const Job& job, const std::vector<SweepPoint>& points) {
  std::error_code failure;
  fs::create_directories(dir, failure);
  if (failure) {
    throw InputError(cat(dir.string(), ": cannot create the sweep directory (", failure.message(),
                         "); choose a writable directory with --out or run.output"));
  }
  const ManifestLock lock(dir);
  bool write_job = !fs::exists(dir / "job.toml");
  if (!write_job) {
    const Job stored = stored_sweep_job(dir);
    const JobDifference diff = compare_sweeps(stored, job);
    if (!diff.other.empty()) {
      std::vector<std::string> keys = diff.other;
      keys.insert(keys.end(), diff.extent.begin(), diff.extent.end());
      throw InputError(cat(
          dir.string(), ": holds a sweep of a different job (keys that differ: ", key_list(keys),
          "); only run.generations, run.fitness_threshold and run.evaluations may "
          "change, to extend its runs; choose another run.name or --out (--restart does "
          "not replace a sweep: remove its directory to start it anew)"));
    }
    write_job = stored.text != job.text || stored.overrides != job.overrides;
  }
  if (write_job) {
    write_atomically(dir / "job.toml", job.text);
    write_atomically(dir / "set.txt", set_text(job));
  }
  write_manifest_locked(dir, job, points);
}

// Whether the point's directory holds its run, complete: its log complete, of this very job (a
// sweep whose runs were extended has complete logs that are only the beginning of theirs).
bool point_done(const fs::path& dir, const SweepPoint& point) {
  const PointState state = point_state((dir / point.dir).string());
  if (state.status != "complete") return false;
  try {
    return compare_jobs(state.job_text, point.job).extent.empty();
  } catch (const InputError&) {
    return false;  // a job it cannot read: the point's run refuses the log, naming it
  }
}

// `values` as rank 0 has them, on every rank.
std::vector<int> from_rank_zero(Transport& world, const std::vector<int>& values) {
  std::vector<unsigned char> local;
  // memcpy of nothing still wants valid pointers, which empty vectors need not have.
  if (world.rank() == 0 && !values.empty()) {
    local.resize(values.size() * sizeof(int));
    std::memcpy(local.data(), values.data(), local.size());
  }
  const std::vector<unsigned char> all = world.allgather(local);
  std::vector<int> out(all.size() / sizeof(int));
  if (!out.empty()) std::memcpy(out.data(), all.data(), out.size() * sizeof(int));
  return out;
}

// Records a point's failure in its error.txt, as well as the disk allows: the failure itself
// (say, no space left) may keep even this from being written, and must not be hidden by it.
void note_failure(const fs::path& point_dir, const std::string& error) {
  try {
    fs::create_directories(point_dir);
    write_atomically(point_dir / "error.txt", cat(error, "\n"));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "evowalk: warning: %s\n", e.what());
  }
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// A swept value, given as TOML text (a number, a boolean, a string or an array of numbers), as
// JSON.
nlohmann::ordered_json json_of_toml(const std::string& text) {
  const toml::table table = toml::parse("v = " + text);
  nlohmann::ordered_json out;
  auto value = [](const toml::node& node) -> nlohmann::ordered_json {
    if (const auto i = node.value_exact<std::int64_t>()) return *i;
    if (const auto d = node.value_exact<double>()) return *d;
    if (const auto b = node.value_exact<bool>()) return *b;
    if (const auto str = node.value_exact<std::string>()) return *str;
    EVOWALK_CHECK(false);  // sweep_value_text writes nothing else
    return {};
  };
  const toml::node& node = *table.get("v");
  if (const toml::array* array = node.as_array()) {
    out = nlohmann::ordered_json::array();
    for (const toml::node& element : *array) out.push_back(value(element));
    return out;
  }
  return value(node);
}

}  // namespace

PointState point_state(const std::string& dir) {
  PointState state;
  const fs::path error = fs::path(dir) / "error.txt";
  const fs::path log = fs::path(dir) / "run.h5";
  if (fs::exists(error)) {
    state.status = "failed";
    state.error = read_text(error);
    while (!state.error.empty() && state.error.back() == '\n') state.error.pop_back();
  }
  if (!fs::exists(log)) return state;
  try {
    const RunInfo info = read_run_info(log.string());
    if (state.error.empty()) state.status = info.status;
    // A log left "running" by a writer that was killed, or that failed and could not mark it
    // (a full disk) but recorded why in its lock file: nobody holds its lock.
    if (state.status == "running" && !lock_holder(dir)) {
      const std::optional<std::string> failure = recorded_failure(dir);
      state.status = failure ? "failed" : "interrupted";
      if (failure && state.error.empty()) state.error = *failure;
    }
    // Likewise one killed after it wrote "complete" but before it closed the log.
    if (state.status == "complete" && info.left_open && !lock_holder(dir)) {
      state.status = "interrupted";
    }
    state.generations = info.generations;
    if (!std::isnan(info.best_fitness)) state.best_fitness = info.best_fitness;
    state.evaluations = info.evaluations;
    state.wall_seconds = info.wall_seconds;
    state.job_text = info.job_text;
  } catch (const std::exception& e) {
    state.status = "failed";
    if (state.error.empty()) state.error = e.what();
  }
  return state;
}

std::string manifest_json(const Job& job, const std::vector<SweepPoint>& points,
                          const std::vector<PointState>& states) {
  nlohmann::ordered_json keys = nlohmann::ordered_json::array();
  for (const auto& axis : job.sweep.axes) keys.push_back(axis.key);
  nlohmann::ordered_json manifest = {
      {"schema", "evowalk-sweep"},    {"schema_version", 1},
      {"name", job.run.name},         {"keys", keys},
      {"repeats", job.sweep.repeats}, {"ranks_per_run", job.sweep.ranks_per_run},
      {"overrides", job.overrides},   {"points", nlohmann::ordered_json::array()}};
  for (std::size_t k = 0; k < points.size(); ++k) {
    const SweepPoint& p = points[k];
    const PointState& s = states[k];
    nlohmann::ordered_json parameters = nlohmann::ordered_json::object();
    for (const auto& [key, value] : p.parameters) parameters[key] = json_of_toml(value);
    manifest["points"].push_back(
        {{"index", p.index},
         {"path", p.dir},
         {"parameters", parameters},
         {"repeat", p.repeat},
         {"seed", p.job.run.seed},
         {"status", s.status},
         {"generations", s.generations},
         {"best_fitness", s.best_fitness ? json_number(*s.best_fitness) : nlohmann::ordered_json()},
         {"evaluations", s.evaluations},
         {"wall_seconds", json_number(s.wall_seconds)},
         {"error", s.error}});
  }
  // Bytes that are not UTF-8 (an error message quoting a damaged file) become U+FFFD.
  return manifest.dump(1, ' ', false, nlohmann::ordered_json::error_handler_t::replace) + "\n";
}

StoredSweep read_sweep_dir(const std::string& dir) {
  const fs::path job_file = fs::path(dir) / "job.toml";
  if (!fs::exists(job_file)) {
    throw InputError(cat(dir,
                         ": not a sweep directory (no job.toml; a sweep's directory is "
                         "OUT/<sweep name>)"));
  }
  StoredSweep stored{stored_sweep_job(dir), {}, {}};
  stored.points = sweep_points(stored.job);
  for (const auto& point : stored.points) {
    stored.states.push_back(point_state((fs::path(dir) / point.dir).string()));
  }
  return stored;
}

SweepSummary run_sweep(const Job& job, const SweepOptions& options, Transport& world) {
  const auto start = std::chrono::steady_clock::now();
  // Every point is read and checked before anything runs or is written.
  const std::vector<SweepPoint> points = sweep_points(job);
  const int n = static_cast<int>(points.size());
  if (options.only_point && (*options.only_point < 0 || *options.only_point >= n)) {
    throw InputError(cat("--only-point ", *options.only_point, ": the sweep has ", n,
                         " points, numbered 0 to ", n - 1));
  }
  const int group_size = options.only_point ? world.size() : job.sweep.ranks_per_run;
  SweepSummary summary;
  const fs::path dir = fs::path(options.out.empty() ? job.run.output : options.out) / job.run.name;
  summary.dir = dir.string();
  std::string refusal;
  // The points still to run, as rank 0 reads them from disk: a relaunch shares out only what is
  // left, instead of the whole grid's assignment with holes in it. Read once, on rank 0, and
  // shared: another launch may finish a point while the ranks of this one would read it.
  std::vector<int> todo;
  if (world.rank() == 0) {
    try {
      claim_sweep_dir(dir, job, points);
      for (const auto& point : points) {
        if (options.restart || !point_done(dir, point)) todo.push_back(point.index);
      }
    } catch (const InputError& e) {
      refusal = e.what();
    }
  }
  // Every rank refuses with rank 0, before any point runs.
  if (world.any(!refusal.empty())) {
    throw InputError(world.rank() == 0 ? refusal : "the sweep was refused (see rank 0)");
  }
  todo = from_rank_zero(world, todo);

  const int color = world.rank() / group_size;
  const std::unique_ptr<Transport> group = world.split(color);
  const bool leader = group->rank() == 0;
  const int skipped = options.only_point ? 0 : n - static_cast<int>(todo.size());
  if (world.rank() == 0 && skipped > 0 && !options.quiet) {
    std::fprintf(stderr, "evowalk: %d point(s) complete already, skipped\n", skipped);
  }
  // Groups take the points one at a time, each its next from a count on world rank 0, so a group
  // whose points end early takes more of them. (With --only-point every rank runs that one.)
  const std::vector<int> order =
      options.only_point ? std::vector<int>{*options.only_point} : longest_first(points, todo);
  std::unique_ptr<SharedCounter> queue =
      options.only_point ? std::make_unique<LocalCounter>() : world.counter();
  summary.shared_queue = queue != nullptr;
  if (queue == nullptr) {
    // Without a count the ranks can share, each group takes every groups-th point in turn.
    const int groups = (world.size() + group_size - 1) / group_size;
    queue = std::make_unique<StridedCounter>(color, groups);
    if (world.rank() == 0) {
      std::fprintf(stderr,
                   "evowalk: warning: MPI offers no one-sided communication among these ranks, so "
                   "the %d groups take the sweep's points in turn (every %d-th), not each the next "
                   "free one, and may end at different times. With Open MPI across nodes over "
                   "TCP, `mpirun --mca osc pt2pt,sm,rdma` turns on the one-sided component "
                   "Debian leaves off.\n",
                   groups, groups);
    }
  }

  int complete = 0;
  int stopped = 0;
  int failed = 0;
  int elsewhere = 0;
  double point_seconds = 0;
  int takes = 0;  // of a point from the queue, each took take_seconds / takes on average
  double take_seconds = 0, take_max_seconds = 0;
  for (;;) {
    // A stop that arrived between points leaves the remaining ones for the requeue.
    if (group->any(stop_requested())) break;
    std::vector<int> taken;
    if (leader) {
      const auto asked = std::chrono::steady_clock::now();
      taken.push_back(static_cast<int>(queue->next()));
      const double waited = seconds_since(asked);
      ++takes;
      take_seconds += waited;
      take_max_seconds = std::max(take_max_seconds, waited);
    }
    taken = from_rank_zero(*group, taken);
    if (taken[0] >= std::ssize(order)) break;
    const SweepPoint& point = points[order[taken[0]]];
    const fs::path point_dir = dir / point.dir;
    if (leader) fs::remove(point_dir / "error.txt");
    RunOptions run;
    run.run_dir = point_dir.string();
    run.restart = options.restart;
    run.quiet = true;  // one line per point instead of one per generation
    run.command_line = options.command_line;
    run.progress = [&queue] { queue->progress(); };
    std::string outcome;
    const auto point_start = std::chrono::steady_clock::now();
    try {
      const RunSummary s = run_job(point.job, run, *group);
      const RunStatus status = s.already_complete ? RunStatus::kComplete : s.status;
      complete += status == RunStatus::kComplete ? 1 : 0;
      stopped += status == RunStatus::kStopped ? 1 : 0;
      char figures[96];
      std::snprintf(figures, sizeof figures, ", %lld generations, best %.4f, %.1f s",
                    static_cast<long long>(s.generations), s.best_fitness, s.wall_seconds);
      outcome = cat(s.already_complete ? "complete already" : run_status_name(status), figures);
    } catch (const RunBusy& e) {
      // Another launch sharing this sweep runs the point: it is theirs.
      ++elsewhere;
      outcome = cat("skipped: run by another launch (", e.holder(), ")");
    } catch (const InputError& e) {
      // Bad input is seen by every rank of the group alike (the checks before a run starts): the
      // point is marked failed and the group goes on with its next point.
      ++failed;
      outcome = cat("failed: ", e.what());
      if (leader) note_failure(point_dir, e.what());
    } catch (const std::exception& e) {
      // Any other failure (a write of the log: a full disk) may be this rank's alone, while the
      // others of its group wait in a collective of the point: the launch ends (main aborts).
      if (group->size() > 1) throw;
      ++failed;
      outcome = cat("failed: ", e.what());
      note_failure(point_dir, e.what());
    }
    if (leader) {
      // As well as the disk allows: a point that failed for want of space must still be told.
      write_manifest_if_possible(dir, job, points);
      point_seconds += seconds_since(point_start);
      // A failure is said even with --quiet.
      if (!options.quiet || outcome.rfind("failed", 0) == 0) {
        std::fprintf(stderr, "evowalk: point %d of %d (%s): %s\n", point.index, n,
                     point.dir.c_str(), outcome.c_str());
      }
    }
    if (stopped > 0) break;  // a stop was asked for: leave the remaining points for the requeue
  }

  queue->close();

  // Every group's counts, for the summary and the exit code.
  const double counts[8] = {leader ? static_cast<double>(complete) : 0,
                            leader ? static_cast<double>(stopped) : 0,
                            leader ? static_cast<double>(failed) : 0,
                            leader ? point_seconds : 0,
                            leader ? static_cast<double>(elsewhere) : 0,
                            static_cast<double>(takes),
                            take_seconds,
                            take_max_seconds};
  std::vector<unsigned char> local(sizeof counts);
  std::memcpy(local.data(), counts, sizeof counts);
  const std::vector<unsigned char> all = world.allgather(local);
  for (std::size_t r = 0; r < all.size() / sizeof counts; ++r) {
    double c[8];
    std::memcpy(c, all.data() + r * sizeof counts, sizeof counts);
    summary.complete += static_cast<int>(c[0]);
    summary.stopped += static_cast<int>(c[1]);
    summary.failed += static_cast<int>(c[2]);
    summary.point_seconds += c[3];
    summary.elsewhere += static_cast<int>(c[4]);
    summary.queue_takes += static_cast<int>(c[5]);
    summary.queue_seconds += c[6];
    summary.queue_max_seconds = std::max(summary.queue_max_seconds, c[7]);
  }
  summary.complete += skipped;
  summary.points = options.only_point ? 1 : n;
  if (world.rank() == 0) write_manifest_if_possible(dir, job, points);
  summary.wall_seconds = seconds_since(start);
  return summary;
}

}  // namespace evowalk
