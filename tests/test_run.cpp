// End-to-end tests of `evowalk run`, `check` and `evaluate --from`: the real binary, the real log.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <sched.h>
#include <signal.h>

#include <nlohmann/json.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "controllers.hpp"
#include "job.hpp"
#include "regenerate.hpp"
#include "registry.hpp"
#include "runlog.hpp"
#include "test_jobs.hpp"
#include "test_logs.hpp"
#include "test_support.hpp"

namespace {

using evowalk::testing::bits;
using evowalk::testing::evowalk_command;
using evowalk::testing::expect_generations_kept;
using evowalk::testing::expect_same_run;
using evowalk::testing::generations_in;
using evowalk::testing::generations_of;
using evowalk::testing::kIslandJob;
using evowalk::testing::Log;
using evowalk::testing::mpiexec;
using evowalk::testing::open_for_writing_and_die;
using evowalk::testing::Outcome;
using evowalk::testing::Process;
using evowalk::testing::read_all;
using evowalk::testing::resumed_line;
using evowalk::testing::run_evowalk;
using evowalk::testing::ScratchDir;
using evowalk::testing::signal_when;
using evowalk::testing::values;
using evowalk::testing::wait_until;

// Small and fast: 8 walkers, 4 generations, episodes of at most 6 s.
const std::string kTinyJob = R"([run]
name = "tiny"
seed = 3
generations = 4
fitness_threshold = 2.0

[ga]
population = 8
elitism = 2

[sim]
max_time = 6.0
)";

using evowalk::testing::contains;

TEST(Run, WritesTheLogOfEveryGeneration) {
  ScratchDir dir;
  const std::string job = dir.file("tiny.toml", kTinyJob);
  const Outcome o = run_evowalk("run " + job + " --out " + dir.path("out"));
  ASSERT_EQ(o.code, 0) << o.output;
  EXPECT_TRUE(contains(o.output, "gen 3 [4/4]")) << o.output;
  EXPECT_TRUE(contains(o.output, "log: " + dir.path("out") + "/tiny/run.h5")) << o.output;

  const auto log = read_all(dir.path("out/tiny/run.h5"));
  ASSERT_TRUE(log.count("population/genome"));
  EXPECT_EQ(log.at("population/genome").dims, (std::vector<hsize_t>{4, 1, 8, 14}));
  EXPECT_EQ(log.at("population/fitness").dims, (std::vector<hsize_t>{4, 1, 8}));
  EXPECT_EQ(log.at("population/parents").dims, (std::vector<hsize_t>{4, 1, 8, 2}));
  EXPECT_EQ(log.at("generation/island_best").dims, (std::vector<hsize_t>{4, 1}));
  for (const char* metric :
       {"distance", "speed", "sim_time", "steps", "termination", "leg_activity_front_left",
        "mean_height", "max_tilt", "energy", "cost_of_transport", "origin"}) {
    EXPECT_TRUE(log.count(std::string("population/") + metric)) << metric;
  }
  const auto& status = log.at("status").bytes;
  EXPECT_EQ(std::string(status.begin(), status.begin() + 8), "complete");

  // Generation 0 is random; afterwards the first two rows are elites, copied bit for bit from
  // the rows their parents index, and only the other six are evaluated.
  const auto origin = values<std::int8_t>(log.at("population/origin"));
  const auto parents = values<std::int64_t>(log.at("population/parents"));
  const auto genome = values<double>(log.at("population/genome"));
  const auto fitness = values<double>(log.at("population/fitness"));
  const auto evaluations = values<std::int64_t>(log.at("generation/evaluations"));
  EXPECT_EQ(evaluations, (std::vector<std::int64_t>{8, 6, 6, 6}));
  for (int p = 0; p < 8; ++p) EXPECT_EQ(origin[static_cast<std::size_t>(p)], 0);
  for (std::size_t g = 1; g < 4; ++g) {
    for (std::size_t p = 0; p < 8; ++p) {
      const std::size_t row = g * 8 + p;
      EXPECT_EQ(origin[row], p < 2 ? 1 : 2);
      if (p >= 2) continue;
      const auto parent = static_cast<std::size_t>(parents[2 * row]);
      EXPECT_EQ(parents[2 * row + 1], -1);
      EXPECT_EQ(
          std::memcmp(&genome[row * 14], &genome[((g - 1) * 8 + parent) * 14], 14 * sizeof(double)),
          0);
      EXPECT_EQ(std::memcmp(&fitness[row], &fitness[(g - 1) * 8 + parent], sizeof(double)), 0);
    }
  }
  // The best fitness per generation never falls: elitism keeps the best.
  const auto best = values<double>(log.at("generation/best_fitness"));
  for (std::size_t g = 1; g < best.size(); ++g) EXPECT_GE(best[g], best[g - 1]);
}

TEST(Run, SameJobGivesTheSameBitsWithOneOrTwoThreads) {
  ScratchDir dir;
  const std::string job = dir.file("tiny.toml", kTinyJob);
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("a"), "OMP_NUM_THREADS=1").code,
            0);
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("b"), "OMP_NUM_THREADS=2").code,
            0);
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("c"), "OMP_NUM_THREADS=2").code,
            0);
  const auto a = read_all(dir.path("a/tiny/run.h5"));
  expect_same_run(a, read_all(dir.path("b/tiny/run.h5")));
  expect_same_run(a, read_all(dir.path("c/tiny/run.h5")));
}

TEST(Run, EvaluateFromTheLogReproducesTheLoggedFitness) {
  ScratchDir dir;
  const std::string job = dir.file("tiny.toml", kTinyJob);
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("out")).code, 0);
  const std::string log = dir.path("out/tiny/run.h5");
  const Outcome best = run_evowalk("evaluate --from " + log + " --best");
  EXPECT_EQ(best.code, 0) << best.output;
  EXPECT_TRUE(contains(best.output, "reproduced bit for bit")) << best.output;
  const Outcome json = run_evowalk("evaluate --json --from " + log + " --generation 2 --index 5");
  EXPECT_EQ(json.code, 0) << json.output;
  EXPECT_TRUE(contains(json.output, "\"reproduced\":true")) << json.output;
  const Outcome island = run_evowalk("evaluate --from " + log + " --island 0 --best");
  EXPECT_EQ(island.code, 0) << island.output;

  const Outcome range = run_evowalk("evaluate --from " + log + " --generation 9 --index 0");
  EXPECT_EQ(range.code, 2);
  EXPECT_TRUE(contains(range.output, "generation")) << range.output;
  const Outcome both = run_evowalk("evaluate --from " + log + " --best --index 1");
  EXPECT_EQ(both.code, 2);
  const Outcome none = run_evowalk("evaluate --from " + dir.path("missing.h5") + " --best");
  EXPECT_EQ(none.code, 2);
  EXPECT_TRUE(contains(none.output, "missing.h5")) << none.output;
  const Outcome not_log = run_evowalk("evaluate --from " + job + " --best");
  EXPECT_EQ(not_log.code, 2);
  EXPECT_TRUE(contains(not_log.output, "tiny.toml")) << not_log.output;
}

TEST(Run, ACompleteRunIsNotRunAgainAndADifferentJobIsRefused) {
  ScratchDir dir;
  const std::string job = dir.file("tiny.toml", kTinyJob);
  const std::string out = " --quiet --out " + dir.path("out");
  ASSERT_EQ(run_evowalk("run " + job + out).code, 0);
  const auto before = read_all(dir.path("out/tiny/run.h5"));

  const Outcome again = run_evowalk("run " + job + out);
  EXPECT_EQ(again.code, 0);
  EXPECT_TRUE(contains(again.output, "is complete")) << again.output;

  const Outcome other = run_evowalk("run " + job + out + " --set ga.mutation_rate=0.2");
  EXPECT_EQ(other.code, 2);
  EXPECT_TRUE(contains(other.output, "different job")) << other.output;
  EXPECT_TRUE(contains(other.output, "ga.mutation_rate")) << other.output;
  // Nothing already written is lost.
  const auto after = read_all(dir.path("out/tiny/run.h5"));
  EXPECT_EQ(before.at("population/genome").bytes, after.at("population/genome").bytes);
}

TEST(Run, FitnessThresholdEndsTheRun) {
  ScratchDir dir;
  const std::string job = dir.file("tiny.toml", kTinyJob);
  const Outcome o =
      run_evowalk("run " + job + " --out " + dir.path("out") + " --set run.fitness_threshold=0.0");
  ASSERT_EQ(o.code, 0) << o.output;
  EXPECT_TRUE(contains(o.output, "threshold reached")) << o.output;
  const auto log = read_all(dir.path("out/tiny/run.h5"));
  EXPECT_EQ(log.at("population/fitness").dims[0], 1u);
}

TEST(Run, InfoSummarisesALogAndRefusesWhatIsNotOne) {
  ScratchDir dir;
  const std::string job = dir.file("tiny.toml", kTinyJob);
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("out")).code, 0);
  const Outcome info = run_evowalk("info " + dir.path("out/tiny/run.h5"));
  ASSERT_EQ(info.code, 0) << info.output;
  EXPECT_CONTAINS(info.output, "status:       complete");
  EXPECT_CONTAINS(info.output, "generations:  4");
  EXPECT_CONTAINS(info.output, "islands:      1 x 8 walkers, 14 genes, seed 3");
  const Outcome text = run_evowalk("info " + dir.file("x.h5", "not a log"));
  EXPECT_EQ(text.code, 2);
  EXPECT_CONTAINS(text.output, "x.h5");
  const Outcome none = run_evowalk("info " + dir.path("out"));  // a directory, but no sweep
  EXPECT_EQ(none.code, 2);
  EXPECT_CONTAINS(none.output, "not a sweep directory");
}

nlohmann::json read_json(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream text;
  text << in.rdbuf();
  return nlohmann::json::parse(text.str());
}

TEST(Run, SummaryAndInfoAsJsonAgreeWithTheLog) {
  ScratchDir dir;
  const std::string job = dir.file("tiny.toml", kTinyJob);
  const std::string log = dir.path("out/tiny/run.h5");
  const std::string file = dir.path("summary.json");
  const Outcome o =
      run_evowalk("run " + job + " --quiet --out " + dir.path("out") + " --summary-json " + file);
  ASSERT_EQ(o.code, 0) << o.output;
  const evowalk::RunInfo logged = evowalk::read_run_info(log);
  const nlohmann::json s = read_json(file);
  EXPECT_EQ(s["kind"], "run");
  EXPECT_EQ(s["path"], log);
  EXPECT_EQ(s["status"], "complete");
  EXPECT_EQ(s["already_complete"], false);
  EXPECT_EQ(s["generations"], 4);
  EXPECT_EQ(s["generations_run"], 4);
  EXPECT_EQ(s["evaluations"], 8 + 3 * 6);  // the elites' results are reused
  EXPECT_EQ(s["evaluations"], logged.evaluations);
  EXPECT_EQ(s["best_fitness"].get<double>(), logged.best_fitness);
  EXPECT_EQ(s["threshold_reached"], logged.best_fitness >= 2.0);
  EXPECT_GT(s["steps"].get<std::int64_t>(), 0);
  EXPECT_GT(s["peak_memory_mb"].get<double>(), 0);
  for (const char* part :
       {"evaluation", "waiting", "gather", "migration", "write", "writer", "breeding", "sharing",
        "sharing_wait", "sharing_transfer", "sharing_unpack", "stop_check"}) {
    ASSERT_TRUE(s["per_generation_ms"].contains(part)) << part;
    EXPECT_GE(s["per_generation_ms"][part].get<double>(), 0) << part;
  }
  EXPECT_GT(s["per_generation_ms"]["evaluation"].get<double>(), 0);
  EXPECT_GT(s["per_generation_ms"]["writer"].get<double>(), 0);
  EXPECT_EQ(s["writer_rank_from"], -1);  // one process evaluates everything
  EXPECT_EQ(s["shared_bytes"], 0);       // nothing crosses
  EXPECT_EQ(s["per_generation_ms"]["sharing_transfer"].get<double>(), 0);
  EXPECT_GE(s["write_final_ms"].get<double>(), 0);

  const Outcome info = run_evowalk("info --json " + log);
  ASSERT_EQ(info.code, 0) << info.output;
  const nlohmann::json i = nlohmann::json::parse(info.output);
  EXPECT_EQ(i["kind"], "run");
  EXPECT_EQ(i["status"], "complete");
  EXPECT_EQ(i["writer"], "");
  EXPECT_EQ(i["generations"], 4);
  EXPECT_EQ(i["evaluations"], s["evaluations"]);
  EXPECT_EQ(i["best_fitness"], s["best_fitness"]);
  EXPECT_EQ(i["islands"], 1);
  EXPECT_EQ(i["population"], 8);
  EXPECT_EQ(i["genes"], 14);
  EXPECT_EQ(i["scenarios"], 1);
  EXPECT_EQ(i["seed"], 3);

  // A complete run is not run again, and its summary says so.
  ASSERT_EQ(
      run_evowalk("run " + job + " --quiet --out " + dir.path("out") + " --summary-json " + file)
          .code,
      0);
  const nlohmann::json again = read_json(file);
  EXPECT_EQ(again["already_complete"], true);
  EXPECT_EQ(again["generations"], 4);
  EXPECT_EQ(again["generations_run"], 0);

  // A summary that could not be written is refused before anything runs.
  const Outcome bad = run_evowalk("run " + job + " --quiet --out " + dir.path("other") +
                                  " --summary-json " + dir.path("missing/summary.json"));
  EXPECT_EQ(bad.code, 2) << bad.output;
  EXPECT_CONTAINS(bad.output,
                  "--summary-json: directory '" + dir.path("missing") + "' does not exist");
  EXPECT_FALSE(std::filesystem::exists(dir.path("other")));
}

TEST(Run, QuietSilencesTheProgressLines) {
  ScratchDir dir;
  const std::string job = dir.file("tiny.toml", kTinyJob);
  const Outcome o = run_evowalk("run " + job + " --quiet --out " + dir.path("out"));
  ASSERT_EQ(o.code, 0) << o.output;
  EXPECT_FALSE(contains(o.output, "gen 0 [1/4]")) << o.output;
  EXPECT_TRUE(contains(o.output, "log:")) << o.output;
}

// The names of the entries of directory `path`, sorted.
std::vector<std::string> entries(const std::string& path) {
  std::vector<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(path)) {
    names.push_back(entry.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

TEST(Check, PrintsTheResolvedJobAndRunsNothing) {
  ScratchDir dir;
  const std::string job = dir.file("tiny.toml", kTinyJob);
  std::filesystem::create_directories(dir.path("cwd"));
  // Run from an empty directory, where the job's output (run.output = "out", relative to it)
  // would go, and with run.output set elsewhere too: neither may be created.
  const Outcome o = run_evowalk("check " + job + " --set ga.mutation_rate=0.25 --set run.name=x",
                                "cd " + dir.path("cwd") + " &&");
  ASSERT_EQ(o.code, 0) << o.output;
  EXPECT_TRUE(entries(dir.path("cwd")).empty());
  const Outcome elsewhere =
      run_evowalk("check " + job + " --set run.output=\\\"" + dir.path("elsewhere") + "\\\"");
  ASSERT_EQ(elsewhere.code, 0) << elsewhere.output;
  EXPECT_CONTAINS(elsewhere.output, dir.path("elsewhere"));
  // Also a sweep's check, which counts its points and writes no sweep directory.
  const std::string sweep =
      dir.file("sw.toml", kTinyJob + "\n[sweep]\nga.mutation_rate = [0.1, 0.2]\n");
  const Outcome points =
      run_evowalk("check " + sweep + " --set run.output=\\\"" + dir.path("elsewhere") + "\\\"",
                  "cd " + dir.path("cwd") + " &&");
  ASSERT_EQ(points.code, 0) << points.output;
  EXPECT_CONTAINS(points.output, "sweep points: 2");
  EXPECT_TRUE(entries(dir.path("cwd")).empty());
  EXPECT_EQ(entries(dir.path("")), (std::vector<std::string>{"cwd", "sw.toml", "tiny.toml"}));
  EXPECT_TRUE(contains(o.output, "sweep points: 1")) << o.output;
  EXPECT_TRUE(contains(o.output, "mutation_rate = 0.25")) << o.output;
  EXPECT_TRUE(contains(o.output, "name = \"x\"")) << o.output;
  EXPECT_TRUE(contains(o.output, "[walker]")) << o.output;
  EXPECT_TRUE(contains(o.output, "shoulder_spring = [10.0, 1000.0]")) << o.output;
  // Every key, those at their defaults too.
  for (const char* table : {"[algorithm]", "[terrain]", "[perturbation]", "[scenarios]"}) {
    EXPECT_TRUE(contains(o.output, table)) << table << o.output;
  }
}

TEST(Check, BadJobsAndOverridesExitTwoBeforeAnythingIsWritten) {
  ScratchDir dir;
  const std::string out = " --out " + dir.path("out");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"[ga]\npopulation = 10\nelitism = 10\n", "bad.toml:3:11: ga.elitism: must be smaller"},
      {"[ga]\ntournament_size = 40\n", "ga.tournament_size: must not exceed ga.population"},
      {"[ga]\nmutaton_rate = 0.1\n", "did you mean 'mutation_rate'"},
      {"[run]\ngenerations = 0\n", "run.generations: expected an integer in [1,"},
      {"[run]\nname = \"a/b\"\n", "run.name: must be a plain directory name"},
      {"[ga]\nmutation = \"creep\"\n", "expected one of 'reset', 'gaussian'"},
      {"[islands]\ncount = 2\ntopology = \"star\"\n", "islands.topology: expected one of"},
      {"[ga]\npopulation = 4\nelitism = 2\n[islands]\ncount = 4\ntopology = \"full\"\n",
       "islands.migrants: up to 3 immigrants per island"},
  };
  for (const auto& [text, message] : cases) {
    const std::string job = dir.file("bad.toml", text);
    for (const std::string& command : {"check " + job, "run " + job + out}) {
      const Outcome o = run_evowalk(command);
      EXPECT_EQ(o.code, 2) << command << text;
      EXPECT_TRUE(contains(o.output, message)) << o.output;
    }
  }
  const std::string good = dir.file("good.toml", kTinyJob);
  const Outcome set = run_evowalk("check " + good + " --set ga.mutation_rate=high");
  EXPECT_EQ(set.code, 2);
  EXPECT_TRUE(contains(set.output,
                       "--set ga.mutation_rate=high: ga.mutation_rate: expected a "
                       "number"))
      << set.output;
  const Outcome no_eq = run_evowalk("check " + good + " --set ga.mutation_rate");
  EXPECT_EQ(no_eq.code, 2);
  EXPECT_TRUE(contains(no_eq.output, "expected KEY=VALUE")) << no_eq.output;
  EXPECT_FALSE(std::filesystem::exists(dir.path("out")));
}

const std::string kResumeJob = R"([run]
name = "r"
seed = 5
generations = 12
fitness_threshold = 2.0

[ga]
population = 10
elitism = 2

[sim]
max_time = 4.0
)";

// When a kill -9 comes, counted in what the run has done, never in seconds: at once (the
// program still loading), once the log is open (created, or opened to resume it), or once one or
// two more generations are logged (the next one is being evaluated, or written: the writer thread
// runs beside the evaluations).
enum class Moment { kAtLaunch, kLogOpen, kOneMore, kTwoMore };

// Waits until `moment` of a run whose log at `log` held `before` generations at its launch;
// false if it does not come within two minutes, or the run ends first.
bool wait_for_moment(Moment moment, Process& run, const std::string& log, std::int64_t before) {
  const auto until = [&](auto done) {
    return wait_until(
               [&] {
                 run.drain();
                 return run.exited() || done();
               },
               120) &&
           !run.exited();
  };
  switch (moment) {
    case Moment::kAtLaunch:
      return true;
    case Moment::kLogOpen:
      if (before > 0) {
        return until([&] { return contains(run.output(), resumed_line(log, before)); });
      }
      return until(
          [&] { return std::filesystem::exists(log) || std::filesystem::exists(log + ".part"); });
    case Moment::kOneMore:
      return until([&] { return generations_in(log) >= before + 1; });
    case Moment::kTwoMore:
      return until([&] { return generations_in(log) >= before + 2; });
  }
  return false;
}

const char* moment_name(Moment moment) {
  switch (moment) {
    case Moment::kAtLaunch:
      return "at launch";
    case Moment::kLogOpen:
      return "once the log is open";
    case Moment::kOneMore:
      return "once one more generation is logged";
    case Moment::kTwoMore:
      return "once two more generations are logged";
  }
  return "?";
}

// The output of a run that went on from a log of `logged` generations: it says it resumed after
// them (and, from none, nothing of resuming).
void expect_went_on_from(const std::string& output, const std::string& log, std::int64_t logged) {
  if (logged > 0) {
    EXPECT_CONTAINS(output, resumed_line(log, logged));
  } else {
    EXPECT_FALSE(contains(output, "resuming")) << output;
  }
}

// What a killed or stopped run left: its log as it was left (read as a SWMR reader, since a killed
// writer leaves it marked open), the generations it holds, and the run's output.
struct InterruptedLog {
  std::int64_t generations;
  Log log;
  std::string output;  // of the run interrupted
};

// After the interruptions (`killed`, in order): the last run ends with the bits of an
// uninterrupted run (`reference`), every generation that an interrupted run had logged is still
// there unchanged, timings included (a run that computed them again would have other wall
// times), and the last run said where it resumed.
void expect_nothing_lost(const std::string& reference, const std::string& log,
                         const std::vector<InterruptedLog>& killed, const Outcome& last) {
  ASSERT_EQ(last.code, 0) << last.output;
  ASSERT_FALSE(killed.empty());
  EXPECT_CONTAINS(last.output, resumed_line(log, killed.back().generations));
  const Log final_log = read_all(log);
  expect_same_run(read_all(reference), final_log);
  for (const InterruptedLog& k : killed) {
    SCOPED_TRACE(std::to_string(k.generations) + " generations logged before an interruption");
    expect_generations_kept(k.log, k.generations, final_log);
  }
}

// kill -9 at a dozen moments of a run's life (creating the log, evaluating, writing), resuming
// each time: the finished log is the same bits as an uninterrupted run's, every generation logged
// before a kill is kept as it was (not run again), and every run resumes after the last of them.
TEST(Resume, KillNineAtAnyMomentLosesNothing) {
  ScratchDir dir;
  // Long enough that the twelve interrupted attempts cannot finish it between them (each logs
  // two more generations at most).
  const std::string job =
      dir.file("r.toml", kResumeJob + "\n[parallel]\nthreads = 1\n") + " --set run.generations=30";
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("ref")).code, 0);
  const std::string log = dir.path("k/r/run.h5");
  // exec: the kill goes to evowalk itself, not to a shell. Not --quiet: it says where it resumes.
  const std::string command = evowalk_command("run " + job + " --out " + dir.path("k"), "exec");
  using M = Moment;
  const std::vector<Moment> moments = {M::kAtLaunch, M::kLogOpen, M::kOneMore, M::kAtLaunch,
                                       M::kLogOpen,  M::kTwoMore, M::kOneMore, M::kAtLaunch,
                                       M::kOneMore,  M::kLogOpen, M::kTwoMore, M::kOneMore};
  std::vector<InterruptedLog> killed;
  std::int64_t logged = 0;
  for (const Moment moment : moments) {
    SCOPED_TRACE(std::string("killed ") + moment_name(moment) + " after " + std::to_string(logged) +
                 " generations");
    Process run({command});
    ASSERT_TRUE(wait_for_moment(moment, run, log, logged)) << run.output();
    run.signal(SIGKILL);
    const Outcome o = run.wait(60);
    ASSERT_EQ(o.code, -1) << "not ended by the kill: " << o.output;
    const bool went_on = moment == M::kOneMore || moment == M::kTwoMore;
    if (went_on) expect_went_on_from(o.output, log, logged);
    const std::int64_t now = generations_in(log);
    EXPECT_GE(now, logged) << "generations were lost";
    if (went_on) {
      EXPECT_GT(now, logged);
    }
    logged = now;
    if (logged > 0) {
      killed.push_back({logged, read_all(log, /*swmr=*/true), o.output});
      EXPECT_EQ(generations_of(killed.back().log), logged);
    }
  }
  ASSERT_LT(logged, 30);
  const Outcome last = run_evowalk("run " + job + " --out " + dir.path("k"));
  EXPECT_FALSE(std::filesystem::exists(dir.path("k/r/run.h5.part")));
  expect_nothing_lost(dir.path("ref/r/run.h5"), log, killed, last);
}

// A kill after the last generation's status "complete" but before the file was closed leaves a
// log that h5py's default reader (and HDF5's plain one) refuse: the next run closes it properly
// instead of calling it complete, and its contents stay those of the uninterrupted run.
TEST(Resume, ACompleteLogLeftOpenByAKilledWriterIsClosedByTheNextRun) {
  ScratchDir dir;
  const std::string job = dir.file("tiny.toml", kTinyJob);
  const std::string out = " --quiet --out " + dir.path("out");
  const std::string log = dir.path("out/tiny/run.h5");
  ASSERT_EQ(run_evowalk("run " + job + out).code, 0);
  const auto before = read_all(log);
  open_for_writing_and_die(log);
  ASSERT_LT(H5Fopen(log.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), 0);
  const evowalk::RunInfo info = evowalk::read_run_info(log);
  EXPECT_EQ(info.status, "complete");
  EXPECT_TRUE(info.left_open);

  const Outcome again = run_evowalk("run " + job + out);
  ASSERT_EQ(again.code, 0) << again.output;
  EXPECT_FALSE(evowalk::read_run_info(log).left_open);
  expect_same_run(before, read_all(log));
  // Closed now, it is complete for good.
  EXPECT_TRUE(contains(run_evowalk("run " + job + out).output, "is complete"));
}

// Starts `evowalk run ARGS` (with `env` before it: variables, or a launcher) and sends it `sig`
// once its log at `log` holds `at` generations. The run stops gracefully: it exits 0, says so,
// and leaves its log marked stopped with at least the generations it had logged when the signal
// came (whether it finishes the generation in progress or drops it). Returns the log as the stop
// left it.
InterruptedLog stop_once_logged(const std::string& args, const std::string& env,
                                const std::string& log, std::int64_t at, int sig = SIGTERM) {
  std::int64_t before_signal = 0;
  const Outcome stopped = signal_when(
      evowalk_command(args, "exec env " + env),
      [&] { return (before_signal = generations_in(log)) >= at; }, sig);
  EXPECT_EQ(stopped.code, 0) << stopped.output;
  EXPECT_CONTAINS(stopped.output, "stopped after");
  const evowalk::RunInfo info = evowalk::read_run_info(log);
  EXPECT_EQ(info.status, "stopped");
  EXPECT_GE(info.generations, before_signal);
  return {info.generations, read_all(log), stopped.output};
}

// SIGTERM stops a run gracefully: it is marked stopped with what it had logged, and exits 0;
// running the same command again resumes after those generations, keeps them as they were, and
// completes the run with the bits of an uninterrupted run.
TEST(Resume, SigtermStopsAResumableRun) {
  ScratchDir dir;
  const std::string job = dir.file("r.toml", kResumeJob);
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("ref")).code, 0);
  const std::string log = dir.path("s/r/run.h5");
  const InterruptedLog stopped =
      stop_once_logged("run " + job + " --out " + dir.path("s"), "", log, 2);
  EXPECT_LT(stopped.generations, 12);

  const Outcome resumed = run_evowalk("run " + job + " --out " + dir.path("s"));
  expect_nothing_lost(dir.path("ref/r/run.h5"), log, {stopped}, resumed);
}

// --restart on a stopped run, and on a complete one, starts over instead of resuming: a new run
// (other wall times, no "resuming") with the bits of the uninterrupted one.
TEST(Resume, RestartStartsOver) {
  ScratchDir dir;
  const std::string job = dir.file("r.toml", kResumeJob);
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("ref")).code, 0);
  const auto reference = read_all(dir.path("ref/r/run.h5"));
  const std::string log = dir.path("s/r/run.h5");
  // A run to start over: stopped after two generations or more.
  const InterruptedLog stopped =
      stop_once_logged("run " + job + " --out " + dir.path("s"), "", log, 2);
  ASSERT_TRUE(std::filesystem::exists(log));
  ASSERT_GE(stopped.generations, 2);
  const auto wall_seconds = [](const Log& l, std::int64_t generations) {
    const auto all = values<double>(l.at("generation/wall_seconds"));
    return std::vector<double>(all.begin(), all.begin() + generations);
  };
  for (const char* before : {"stopped", "complete"}) {
    SCOPED_TRACE(std::string("--restart of a ") + before + " run");
    const Log old = read_all(log);
    ASSERT_EQ(evowalk::read_run_info(log).status, before);
    const std::int64_t n = generations_of(old);
    const Outcome o = run_evowalk("run " + job + " --restart --out " + dir.path("s"));
    ASSERT_EQ(o.code, 0) << o.output;
    EXPECT_FALSE(contains(o.output, "resuming")) << o.output;
    EXPECT_FALSE(contains(o.output, "is complete")) << o.output;
    EXPECT_TRUE(contains(o.output, "gen 0 [1/12]")) << o.output;
    const Log fresh = read_all(log);
    expect_same_run(reference, fresh);
    // Every generation was run again, the first ones too: none kept its old wall time.
    const std::vector<double> old_times = wall_seconds(old, n), new_times = wall_seconds(fresh, n);
    for (std::int64_t g = 0; g < n; ++g) {
      const auto k = static_cast<std::size_t>(g);
      EXPECT_NE(evowalk::testing::bits(old_times[k]), evowalk::testing::bits(new_times[k]))
          << "generation " << g << " was kept, not run again";
    }
  }
}

// A complete run extended with more generations continues from its log, and ends with the bits
// of a run that asked for them from the start (the log's job included).
TEST(Extend, MoreGenerationsContinueACompleteRunAsIfAskedForFromTheStart) {
  ScratchDir dir;
  const std::string job = dir.file("r.toml", kResumeJob) + " --set run.generations=4";
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("x")).code, 0);
  const Outcome more =
      run_evowalk("run " + job + " --set run.generations=7 --out " + dir.path("x"));
  ASSERT_EQ(more.code, 0) << more.output;
  EXPECT_CONTAINS(more.output,
                  "resuming " + dir.path("x/r/run.h5") + " after generation 3 (4 complete)");
  EXPECT_CONTAINS(more.output, "gen 4 [5/7]");
  EXPECT_CONTAINS(more.output, "complete after 7 generations (0 to 6; 4 from the log, 3 run now)");
  EXPECT_CONTAINS(more.output, "evaluations now (");
  ASSERT_EQ(
      run_evowalk("run " + job + " --quiet --set run.generations=7 --out " + dir.path("ref")).code,
      0);
  expect_same_run(read_all(dir.path("ref/r/run.h5")), read_all(dir.path("x/r/run.h5")));
}

// A run that ended at its fitness threshold continues under a higher one.
TEST(Extend, AHigherThresholdContinuesARunThatReachedItsOwn) {
  ScratchDir dir;
  const std::string job = dir.file("r.toml", kResumeJob) + " --set run.generations=5";
  const Outcome reached =
      run_evowalk("run " + job + " --quiet --set run.fitness_threshold=0.0 --out " + dir.path("x"));
  ASSERT_EQ(reached.code, 0) << reached.output;
  EXPECT_CONTAINS(reached.output, "1 generation (0)");
  const Outcome more = run_evowalk("run " + job + " --quiet --out " + dir.path("x"));
  ASSERT_EQ(more.code, 0) << more.output;
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("ref")).code, 0);
  expect_same_run(read_all(dir.path("ref/r/run.h5")), read_all(dir.path("x/r/run.h5")));
}

// What cannot be the beginning of the new job's run is refused, saying why, and left alone.
TEST(Extend, ALogLongerThanTheNewRunIsRefusedAndLeftAlone) {
  ScratchDir dir;
  const std::string job = dir.file("r.toml", kResumeJob) + " --set run.generations=4";
  const std::string out = " --quiet --out " + dir.path("x");
  ASSERT_EQ(run_evowalk("run " + job + out).code, 0);
  const auto before = read_all(dir.path("x/r/run.h5"));
  const Outcome fewer = run_evowalk("run " + job + out + " --set run.generations=2");
  EXPECT_EQ(fewer.code, 2);
  EXPECT_CONTAINS(fewer.output,
                  "cannot extend the run to this job: the log holds 4 generations, "
                  "more than run.generations = 2");
  const Outcome lower = run_evowalk("run " + job + out + " --set run.fitness_threshold=0.0");
  EXPECT_EQ(lower.code, 2);
  EXPECT_CONTAINS(lower.output,
                  "generation 0 of the log already reaches run.fitness_threshold = 0, so this "
                  "job's run ends there");
  EXPECT_CONTAINS(lower.output, "--restart to replace the log");
  const Outcome other = run_evowalk("run " + job + out + " --set ga.elitism=3");
  EXPECT_EQ(other.code, 2);
  EXPECT_CONTAINS(other.output,
                  "keys that differ: ga.elitism); only run.generations, run.fitness_threshold "
                  "and run.evaluations may change, to extend a run");
  expect_same_run(before, read_all(dir.path("x/r/run.h5")));
  // --restart replaces it with a run of the new job; a thread count is no change of job.
  ASSERT_EQ(run_evowalk("run " + job + out + " --set ga.elitism=3 --restart").code, 0);
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --set ga.elitism=3 --out " + dir.path("ref")).code,
            0);
  expect_same_run(read_all(dir.path("ref/r/run.h5")), read_all(dir.path("x/r/run.h5")));
  const Outcome threads =
      run_evowalk("run " + job + out + " --set ga.elitism=3 --set parallel.threads=2");
  EXPECT_EQ(threads.code, 0) << threads.output;
  EXPECT_CONTAINS(threads.output, "is complete");
}

// Runs `job` on 3 ranks of 2 threads into dir/b; its log (`name`/run.h5) must be the bits of
// `reference`.
void expect_same_bits_on_three_ranks(const Log& reference, const std::string& job,
                                     const ScratchDir& dir, const std::string& name) {
  const Outcome mpi = run_evowalk("run " + job + " --quiet --out " + dir.path("b"),
                                  "OMP_NUM_THREADS=2 " + mpiexec(3));
  ASSERT_EQ(mpi.code, 0) << mpi.output;
  expect_same_run(reference, read_all(dir.path("b/" + name + "/run.h5")));
}

// Runs `job` on 3 ranks of 2 threads into dir/b, and on 2 threads stopped by SIGTERM once
// `stop_at` generations are logged then resumed into dir/c; both logs (`name`/run.h5) must be
// the bits of `reference`. The stop must really have come before the end (the log is marked
// stopped, with at least `stop_at` generations), the resumed run must say it resumed after them,
// and they must be in the final log as the stop left them, timings included: a resume that ran
// everything again, or a stop that was no stop, fails. Leave a few generations after `stop_at`:
// rank 0 may be evaluating a generation or two beyond those logged.
void expect_same_bits_on_ranks_and_after_a_stop(const Log& reference, const std::string& job,
                                                const ScratchDir& dir, const std::string& name,
                                                std::int64_t stop_at) {
  ASSERT_NO_FATAL_FAILURE(expect_same_bits_on_three_ranks(reference, job, dir, name));
  const std::string log = dir.path("c/" + name + "/run.h5");
  const InterruptedLog stopped = stop_once_logged("run " + job + " --quiet --out " + dir.path("c"),
                                                  "OMP_NUM_THREADS=2", log, stop_at);
  const Outcome resumed =
      run_evowalk("run " + job + " --out " + dir.path("c"), "OMP_NUM_THREADS=2");
  ASSERT_EQ(resumed.code, 0) << resumed.output;
  EXPECT_CONTAINS(resumed.output, resumed_line(log, stopped.generations));
  const Log final_log = read_all(log);
  expect_same_run(reference, final_log);
  expect_generations_kept(stopped.log, stopped.generations, final_log);
}

// Islands: every generation logs every island; migrations at the interval are recorded, and a
// migrant is a bit-for-bit copy of its source with origin "migrant".
TEST(Islands, MigrantsAreLoggedCopiesOfTheirSource) {
  ScratchDir dir;
  const std::string job = dir.file("isl.toml", kIslandJob);
  const Outcome o = run_evowalk("run " + job + " --out " + dir.path("out"));
  ASSERT_EQ(o.code, 0) << o.output;
  const auto log = read_all(dir.path("out/isl/run.h5"));
  EXPECT_EQ(log.at("population/genome").dims, (std::vector<hsize_t>{7, 3, 6, 14}));
  EXPECT_EQ(log.at("generation/island_best").dims, (std::vector<hsize_t>{7, 3}));
  const auto gen = values<std::int64_t>(log.at("migration/generation"));
  const auto src_i = values<std::int64_t>(log.at("migration/source_island"));
  const auto src_p = values<std::int64_t>(log.at("migration/source_index"));
  const auto dst_i = values<std::int64_t>(log.at("migration/target_island"));
  const auto dst_p = values<std::int64_t>(log.at("migration/target_index"));
  const auto fit = values<double>(log.at("migration/fitness"));
  // Generations 2, 4 and 6; two edges out of each of the 3 islands; one migrant per edge.
  ASSERT_EQ(gen.size(), 18u);
  const auto genome = values<double>(log.at("population/genome"));
  const auto fitness = values<double>(log.at("population/fitness"));
  const auto origin = values<std::int8_t>(log.at("population/origin"));
  auto row = [](std::int64_t g, std::int64_t i, std::int64_t p) {
    return static_cast<std::size_t>((g * 3 + i) * 6 + p);
  };
  for (std::size_t m = 0; m < gen.size(); ++m) {
    EXPECT_EQ(gen[m] % 2, 0);
    EXPECT_NE(src_i[m], dst_i[m]);
    const std::size_t target = row(gen[m], dst_i[m], dst_p[m]);
    EXPECT_EQ(origin[target], 3);
    EXPECT_EQ(std::memcmp(&fitness[target], &fit[m], sizeof(double)), 0);
    bool source_replaced = false;
    for (std::size_t k = 0; k < gen.size(); ++k) {
      source_replaced |= gen[k] == gen[m] && dst_i[k] == src_i[m] && dst_p[k] == src_p[m];
    }
    if (source_replaced) continue;
    const std::size_t source = row(gen[m], src_i[m], src_p[m]);
    EXPECT_EQ(std::memcmp(&genome[target * 14], &genome[source * 14], 14 * sizeof(double)), 0);
  }
}

// Islands, run on 3 ranks of 2 threads, and stopped by SIGTERM then resumed with another thread
// count: the same bits.
TEST(Islands, ResumedAndThreadedRunsGiveTheSameBits) {
  ScratchDir dir;
  const std::string job = dir.file("isl.toml", kIslandJob);
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("a"), "OMP_NUM_THREADS=1").code,
            0);
  expect_same_bits_on_ranks_and_after_a_stop(read_all(dir.path("a/isl/run.h5")), job, dir, "isl",
                                             3);
}

// Four islands on 1, 2, 3 and 4 ranks, with 1 and 2 threads each: the same bits as one process.
TEST(Mpi, TheLogDoesNotDependOnRanksOrThreads) {
  ScratchDir dir;
  const std::string job =
      dir.file("isl.toml", kIslandJob) + " --set islands.count=4 --set run.generations=5";
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("serial")).code, 0);
  const auto serial = read_all(dir.path("serial/isl/run.h5"));
  for (int ranks = 1; ranks <= 4; ++ranks) {
    for (int threads : {1, 2}) {
      std::string name = "r";
      name += std::to_string(ranks);
      name += "t";
      name += std::to_string(threads);
      SCOPED_TRACE(name);
      const std::string out = dir.path(name);
      std::string env = "OMP_NUM_THREADS=";
      env += std::to_string(threads);
      env += " ";
      env += mpiexec(ranks);
      const Outcome o = run_evowalk("run " + job + " --quiet --out " + out, env);
      ASSERT_EQ(o.code, 0) << o.output;
      expect_same_run(serial, read_all(out + "/isl/run.h5"));
    }
  }
}

// Evaluations are dealt out one by one, so a job may have more ranks than islands: the seed's
// one-island job on 3 ranks gives the bits of one process.
TEST(Mpi, MoreRanksThanIslandsGiveTheSameBits) {
  ScratchDir dir;
  const std::string job = dir.file("tiny.toml", kTinyJob);  // one island of 8
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("serial")).code, 0);
  const Outcome o = run_evowalk("run " + job + " --quiet --out " + dir.path("m"),
                                "OMP_NUM_THREADS=1 " + mpiexec(3));
  ASSERT_EQ(o.code, 0) << o.output;
  expect_same_run(read_all(dir.path("serial/tiny/run.h5")), read_all(dir.path("m/tiny/run.h5")));
}

// The CPUs this process may run on.
int cpus() {
  cpu_set_t set;
  CPU_ZERO(&set);
  sched_getaffinity(0, sizeof set, &set);
  return CPU_COUNT(&set);
}

// Without parallel.threads or OMP_NUM_THREADS, each rank takes its share of the node's cores,
// not all of them; OMP_NUM_THREADS, where set, is taken as it is.
TEST(Mpi, EachRankTakesItsShareOfTheCoresByDefault) {
  ScratchDir dir;
  const std::string job = dir.file("isl.toml", kIslandJob) + " --set run.generations=1";
  auto threads_of = [&](const std::string& name, const std::string& env) {
    const Outcome o = run_evowalk("run " + job + " --quiet --out " + dir.path(name), env);
    EXPECT_EQ(o.code, 0) << o.output;
    const auto log = read_all(dir.path(name + "/isl/run.h5"));
    return log.count("provenance") != 0 ? log.at("provenance").text : std::string();
  };
  const std::string share = std::to_string(std::max(1, cpus() / 2));
  EXPECT_CONTAINS(threads_of("two", "env -u OMP_NUM_THREADS " + mpiexec(2)),
                  "\"ranks\":2,\"threads\":" + share + ",");
  EXPECT_CONTAINS(threads_of("set", "OMP_NUM_THREADS=2 " + mpiexec(2)),
                  "\"ranks\":2,\"threads\":2,");
  EXPECT_CONTAINS(threads_of("one", "env -u OMP_NUM_THREADS"),
                  "\"ranks\":1,\"threads\":" + std::to_string(cpus()) + ",");
}

// SIGUSR1 to mpirun reaches every rank: they stop together, and the run, resumed on another
// number of ranks, keeps what it had logged and ends with the bits of an uninterrupted run.
TEST(Mpi, SigusrOneThroughMpirunStopsEveryRankResumably) {
  ScratchDir dir;
  const std::string job =
      dir.file("isl.toml", kIslandJob) + " --set islands.count=4 --set run.generations=40";
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("serial")).code, 0);
  const std::string log = dir.path("m/isl/run.h5");
  const InterruptedLog stopped = stop_once_logged(
      "run " + job + " --out " + dir.path("m"), "OMP_NUM_THREADS=1 " + mpiexec(2), log, 3, SIGUSR1);
  EXPECT_LT(stopped.generations, 40);
  const Outcome resumed = run_evowalk("run " + job + " --out " + dir.path("m"), mpiexec(4));
  expect_nothing_lost(dir.path("serial/isl/run.h5"), log, {stopped}, resumed);
}

// kill -9 of one rank at a dozen moments of a run on 2 ranks (rank 0 writes the log, rank 1
// only evaluates): each time mpirun ends the job with an error, the log stays readable, and the
// run resumed each time keeps every generation logged before a kill, resumes after them, and
// ends with the bits of an uninterrupted run on one process.
TEST(Mpi, KillNineOfAnyRankAtAnyMomentLosesNothing) {
  ScratchDir dir;
  const std::string job =
      dir.file("isl.toml", kIslandJob) + " --set islands.count=4 --set run.generations=30";
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("serial")).code, 0);
  const std::string log = dir.path("m/isl/run.h5");
  // exec: the session's leader is mpirun. Not --quiet: rank 0 says where it resumes.
  const std::string command = evowalk_command("run " + job + " --out " + dir.path("m"),
                                              "exec env OMP_NUM_THREADS=1 " + mpiexec(2));
  using M = Moment;
  const std::vector<Moment> moments = {M::kAtLaunch, M::kLogOpen, M::kOneMore,  M::kTwoMore,
                                       M::kOneMore,  M::kLogOpen, M::kAtLaunch, M::kOneMore,
                                       M::kTwoMore,  M::kLogOpen, M::kOneMore,  M::kAtLaunch};
  std::vector<InterruptedLog> killed;
  std::int64_t logged = 0;
  for (std::size_t k = 0; k < moments.size(); ++k) {
    const int rank = static_cast<int>(k % 2);
    SCOPED_TRACE("rank " + std::to_string(rank) + " killed " + moment_name(moments[k]) + " after " +
                 std::to_string(logged) + " generations");
    Process run({command});
    ASSERT_TRUE(wait_for_moment(moments[k], run, log, logged)) << run.output();
    // At launch: as soon as the rank's process exists, still loading.
    pid_t pid = -1;
    ASSERT_TRUE(wait_until(
        [&] {
          run.drain();
          return (pid = evowalk::testing::rank_pid(run.pid(), rank)) > 0;
        },
        120))
        << run.output();
    kill(pid, SIGKILL);
    const Outcome o = run.wait(120);
    EXPECT_NE(o.code, 0) << o.output;
    EXPECT_NE(o.code, evowalk::testing::kTimedOut) << "mpirun hung after a rank died";
    // mpirun names the signal of a rank that had started MPI (it says only that a rank failed of
    // one killed while still loading).
    if (moments[k] != M::kAtLaunch) {
      EXPECT_CONTAINS(o.output, "signal 9");
    }
    const bool went_on = moments[k] == M::kOneMore || moments[k] == M::kTwoMore;
    if (went_on) expect_went_on_from(o.output, log, logged);
    const std::int64_t now = generations_in(log);
    EXPECT_GE(now, logged) << "generations were lost";
    if (went_on) {
      EXPECT_GT(now, logged);
    }
    logged = now;
    if (std::filesystem::exists(log)) {
      // The log opens, with the writer gone, at its last complete generation (maybe none yet),
      // and `info` tells that no process writes it any more.
      const Outcome info = run_evowalk("info " + log);
      EXPECT_EQ(info.code, 0) << info.output;
      EXPECT_CONTAINS(info.output, "status:       interrupted (logged as running");
    }
    if (logged > 0) killed.push_back({logged, read_all(log, /*swmr=*/true), o.output});
  }
  ASSERT_LT(logged, 30);
  const Outcome last = run_evowalk("run " + job + " --out " + dir.path("m"), mpiexec(2));
  expect_nothing_lost(dir.path("serial/isl/run.h5"), log, killed, last);
}

// A rank that dies takes the whole job down at once (no rank waits forever in a collective): the
// run below would take about a minute, mpirun must be gone long before.
TEST(Mpi, ARankThatDiesEndsTheJobAndTheRunResumes) {
  ScratchDir dir;
  const std::string job = dir.file("isl.toml", kIslandJob) +
                          " --set islands.count=2 --set run.generations=400 --set ga.population=8";
  const std::string log = dir.path("m/isl/run.h5");
  // exec: the signal goes to evowalk itself, not to a shell.
  evowalk::testing::Process run({evowalk::testing::evowalk_command(
      "run " + job + " --quiet --out " + dir.path("m"), "OMP_NUM_THREADS=1 " + mpiexec(2))});
  // Rank 1 dies once a generation is logged (the replay below needs one).
  ASSERT_TRUE(evowalk::testing::wait_until(
      [&] { return evowalk::testing::generations_in(log) >= 1; }, 120));
  const pid_t rank1 = evowalk::testing::rank_pid(run.pid(), 1);
  ASSERT_GT(rank1, 0);
  kill(rank1, SIGKILL);
  // The deadline catches a hang: mpirun must end the job once a rank is gone.
  const Outcome o = run.wait(60);
  EXPECT_NE(o.code, 0) << o.output;
  EXPECT_NE(o.code, evowalk::testing::kTimedOut) << "mpirun hung after a rank died";
  EXPECT_TRUE(contains(o.output, "signal 9")) << o.output;
  const Outcome replay = run_evowalk("evaluate --from " + log + " --best");
  EXPECT_EQ(replay.code, 0) << replay.output;
  // The log of the killed run says it was running (it never got to mark itself otherwise), and
  // `info` sees that its writer is gone.
  const Outcome info = run_evowalk("info " + log);
  EXPECT_EQ(info.code, 0) << info.output;
  EXPECT_CONTAINS(info.output, "status:       interrupted (logged as running");
  EXPECT_CONTAINS(info.output, "islands:      2 x 8 walkers, 14 genes, seed 11");
  const Outcome json = run_evowalk("info --json " + log);
  ASSERT_EQ(json.code, 0) << json.output;
  EXPECT_EQ(nlohmann::json::parse(json.output)["status"], "interrupted") << json.output;
  // It resumes after the generations logged before the rank died (and is stopped once it has
  // logged one more: the whole run would take a minute).
  const std::int64_t logged = generations_in(log);
  ASSERT_GE(logged, 1);
  const InterruptedLog stopped = stop_once_logged("run " + job + " --out " + dir.path("m"),
                                                  "OMP_NUM_THREADS=1", log, logged + 1);
  EXPECT_CONTAINS(stopped.output, resumed_line(log, logged));
  EXPECT_GT(stopped.generations, logged);
}

}  // namespace

// Three scenarios on rough ground with pushes and randomized friction, two islands.
const std::string kScenarioJob = R"([run]
name = "sc"
seed = 5
generations = 4
fitness_threshold = 1e9

[ga]
population = 6
elitism = 1

[islands]
count = 2
interval = 2
migrants = 1

[sim]
max_time = 2.0

[fitness]
kind = "distance"

[terrain]
kind = "rough"
amplitude = 0.08
length = 10.0
width = 4.0
start = 0.5

[perturbation]
push_impulse = 3.0
push_interval = 0.5
friction = [0.6, 1.4]

[scenarios]
count = 3
)";

// Every scenario of every individual is logged; the individual's fitness is their mean; the log
// is the same bits on 1 or 3 ranks, with 1 or 2 threads, resumed or not.
TEST(Scenarios, EveryScenarioIsLoggedAndTheLogDoesNotDependOnRanksThreadsOrResumes) {
  ScratchDir dir;
  const std::string job = dir.file("sc.toml", kScenarioJob);
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("a"), "OMP_NUM_THREADS=1").code,
            0);
  const auto a = read_all(dir.path("a/sc/run.h5"));
  ASSERT_TRUE(a.count("scenario/fitness"));
  EXPECT_EQ(a.at("scenario/fitness").dims, (std::vector<hsize_t>{4, 2, 6, 3}));
  EXPECT_EQ(a.at("scenario/friction_scale").dims, (std::vector<hsize_t>{4, 3}));
  const auto fitness = values<double>(a.at("population/fitness"));
  const auto per_scenario = values<double>(a.at("scenario/fitness"));
  for (std::size_t row = 0; row < fitness.size(); ++row) {
    const double mean =
        (per_scenario[3 * row] + per_scenario[3 * row + 1] + per_scenario[3 * row + 2]) / 3;
    EXPECT_EQ(fitness[row], mean) << row;
  }
  // Three episodes per individual evaluated: elites keep theirs in a fixed set.
  const auto evaluations = values<std::int64_t>(a.at("generation/evaluations"));
  EXPECT_EQ(evaluations[0], 2 * 6 * 3);
  EXPECT_EQ(evaluations[1], 2 * 5 * 3);

  // Of 4 generations: stopped after the first or later.
  expect_same_bits_on_ranks_and_after_a_stop(a, job, dir, "sc", 1);
}

// evaluate --from replays every scenario of a logged individual, or one, bit for bit.
// A damaged walker's run: the damage is in the logged job, so the log does not depend on the
// ranks and its walkers replay damaged, bit for bit, and are drawn damaged.
TEST(Damage, ARunOfADamagedWalkerReplaysAndIsTheSameOnRanks) {
  ScratchDir dir;
  const std::string job = dir.file("tiny.toml", kTinyJob +
                                                    "[damage]\nkind = \"short\"\n"
                                                    "leg = \"hind_left\"\nfraction = 0.5\n") +
                          " --set run.generations=2";
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("a"), "OMP_NUM_THREADS=1").code,
            0);
  const std::string log = dir.path("a/tiny/run.h5");
  const auto a = read_all(log);
  EXPECT_TRUE(contains(evowalk::read_run_info(log).job_text, "[damage]\nkind = \"short\""));
  ASSERT_NO_FATAL_FAILURE(expect_same_bits_on_three_ranks(a, job, dir, "tiny"));
  const Outcome best =
      run_evowalk("evaluate --from " + log + " --best --trajectory " + dir.path("t.h5"));
  ASSERT_EQ(best.code, 0) << best.output;
  EXPECT_CONTAINS(best.output, "reproduced bit for bit");
  // The hind left lower segment (body 6) is drawn at half its length: half extents 0.1 m.
  const auto t = read_all(dir.path("t.h5"));
  const auto body = values<std::int64_t>(t.at("shapes/body"));
  const auto size = values<double>(t.at("shapes/size"));
  for (std::size_t k = 0; k < body.size(); ++k) {
    if (body[k] == 6) {
      EXPECT_DOUBLE_EQ(size[3 * k + 1], 0.1);
    } else if (body[k] == 8) {
      EXPECT_DOUBLE_EQ(size[3 * k + 1], 0.2);
    }
  }
  // The same run of a whole walker is another.
  ASSERT_EQ(run_evowalk("run " + dir.file("whole.toml", kTinyJob) +
                        " --set run.generations=2 --quiet --out " + dir.path("w"))
                .code,
            0);
  EXPECT_NE(read_all(dir.path("w/tiny/run.h5")).at("population/fitness").bytes,
            a.at("population/fitness").bytes);
}

TEST(Scenarios, EvaluateFromReplaysEachScenarioBitForBit) {
  ScratchDir dir;
  const std::string job = dir.file("sc.toml", kScenarioJob);
  ASSERT_EQ(
      run_evowalk("run " + job + " --quiet --set run.generations=2 --out " + dir.path("a")).code,
      0);
  const std::string log = dir.path("a/sc/run.h5");
  const Outcome all = run_evowalk("evaluate --from " + log + " --best");
  ASSERT_EQ(all.code, 0) << all.output;
  for (const char* line : {"scenario 0 ", "scenario 1 ", "scenario 2 "}) {
    EXPECT_TRUE(contains(all.output, line)) << all.output;
  }
  EXPECT_FALSE(contains(all.output, "NOT reproduced")) << all.output;
  EXPECT_TRUE(contains(all.output, "reproduced bit for bit")) << all.output;
  const Outcome one = run_evowalk("evaluate --from " + log +
                                  " --generation 1 --index 4 "
                                  "--scenario 2 --trajectory " +
                                  dir.path("t.h5"));
  ASSERT_EQ(one.code, 0) << one.output;
  EXPECT_TRUE(contains(one.output, "reproduced bit for bit")) << one.output;
  const auto trajectory = read_all(dir.path("t.h5"));
  ASSERT_TRUE(trajectory.count("terrain/heights"));
  EXPECT_EQ(trajectory.at("terrain/heights").dims.size(), 2u);
  EXPECT_EQ(trajectory.at("pushes/step").dims, std::vector<hsize_t>{3});  // at 0.5, 1, 1.5 s
  const Outcome bad = run_evowalk("evaluate --from " + log + " --best --scenario 3");
  EXPECT_EQ(bad.code, 2);
  EXPECT_TRUE(contains(bad.output, "--scenario: 3 is out of range")) << bad.output;
}

// Held-out scenarios: the best walker on a set keyed by another seed, the same bits on 1 and 2
// threads, never compared with the log; the seed the run trained on is refused.
TEST(Scenarios, EvaluateFromScoresTheBestOnHeldOutScenarios) {
  ScratchDir dir;
  const std::string job = dir.file("sc.toml", kScenarioJob);
  ASSERT_EQ(
      run_evowalk("run " + job + " --quiet --set run.generations=2 --out " + dir.path("a")).code,
      0);
  const std::string held_out = "evaluate --from " + dir.path("a/sc/run.h5") +
                               " --best --json --scenarios 4 --scenario-seed ";
  const Outcome one = run_evowalk(held_out + "99", "OMP_NUM_THREADS=1");
  ASSERT_EQ(one.code, 0) << one.output;
  const Outcome two = run_evowalk(held_out + "99", "OMP_NUM_THREADS=2");
  EXPECT_EQ(one.output, two.output);
  const auto json = nlohmann::json::parse(one.output);
  EXPECT_EQ(json["held_out"]["scenarios"], 4);
  EXPECT_EQ(json["held_out"]["scenario_seed"], 99);
  ASSERT_EQ(json["scenarios"].size(), 4u);
  EXPECT_FALSE(json.contains("logged_fitness"));
  EXPECT_FALSE(json["scenarios"][0].contains("logged_fitness"));
  // Another seed, other ground: other fitness.
  const auto other = nlohmann::json::parse(run_evowalk(held_out + "100").output);
  EXPECT_NE(other["fitness"], json["fitness"]);
  const Outcome trained = run_evowalk(held_out + "5");
  EXPECT_EQ(trained.code, 2);
  EXPECT_TRUE(contains(trained.output, "--scenario-seed: 5 keys the job's own scenarios"))
      << trained.output;
  const Outcome alone =
      run_evowalk("evaluate --from " + dir.path("a/sc/run.h5") + " --best --scenarios 4");
  EXPECT_EQ(alone.code, 2);
  EXPECT_TRUE(contains(alone.output, "--scenarios and --scenario-seed go together"))
      << alone.output;
}

// A redrawn set is new every generation (logged), and elites are evaluated again in it.
TEST(Scenarios, ARedrawnSetChangesEveryGenerationAndElitesAreEvaluatedAgain) {
  ScratchDir dir;
  const std::string job = dir.file("sc.toml", kScenarioJob);
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --set scenarios.mode=\\\"redrawn\\\" --out " +
                        dir.path("a"))
                .code,
            0);
  const auto log = read_all(dir.path("a/sc/run.h5"));
  const auto seeds = values<std::uint64_t>(log.at("scenario/seed"));
  ASSERT_EQ(seeds.size(), 12u);
  EXPECT_NE(seeds[0], seeds[3]);
  EXPECT_NE(seeds[3], seeds[6]);
  for (std::int64_t e : values<std::int64_t>(log.at("generation/evaluations"))) {
    EXPECT_EQ(e, 2 * 6 * 3);
  }
}

// Random search logs like the GA: the same layout, generation 0 the GA's own, every other walker
// drawn afresh (origin "random", no parents) but the elites and the migrants; the same bits on 1
// or 3 ranks, with 1 or 2 threads, resumed or not; every logged walker replays.
TEST(RandomSearch, LogsLikeTheGaAndDoesNotDependOnRanksThreadsOrResumes) {
  ScratchDir dir;
  const std::string job =
      dir.file("isl.toml", kIslandJob) + " --set algorithm.kind=\\\"random_search\\\"";
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("a"), "OMP_NUM_THREADS=1").code,
            0);
  const auto a = read_all(dir.path("a/isl/run.h5"));
  ASSERT_EQ(run_evowalk("run " + dir.path("isl.toml") + " --quiet --out " + dir.path("ga")).code,
            0);
  const auto ga = read_all(dir.path("ga/isl/run.h5"));
  EXPECT_EQ(a.at("population/genome").dims, ga.at("population/genome").dims);
  const auto genomes = values<double>(a.at("population/genome"));
  const auto ga_genomes = values<double>(ga.at("population/genome"));
  const std::size_t first_generation = 3 * 6 * 14;  // islands x population x genes
  EXPECT_EQ(std::memcmp(genomes.data(), ga_genomes.data(), first_generation * sizeof(double)), 0);
  EXPECT_NE(std::memcmp(genomes.data(), ga_genomes.data(), genomes.size() * sizeof(double)), 0);

  const auto origin = values<std::int8_t>(a.at("population/origin"));
  const auto parents = values<std::int64_t>(a.at("population/parents"));
  int drawn = 0;
  for (std::size_t row = 3 * 6; row < origin.size(); ++row) {
    const bool elite = row % 6 == 0;
    if (elite) {
      EXPECT_EQ(origin[row], 1) << row;  // elite
    } else if (origin[row] != 3) {       // not a migrant
      EXPECT_EQ(origin[row], 0) << row;  // random
      EXPECT_EQ(parents[2 * row], -1) << row;
      EXPECT_EQ(parents[2 * row + 1], -1) << row;
      ++drawn;
    }
  }
  // 6 generations x 3 islands x 5, less 2 immigrants per island at generations 2, 4 and 6.
  EXPECT_EQ(drawn, 6 * 3 * 5 - 3 * 3 * 2);

  // Of 7 generations: stopped after the third or later.
  expect_same_bits_on_ranks_and_after_a_stop(a, job, dir, "isl", 3);

  const Outcome replay = run_evowalk("evaluate --from " + dir.path("a/isl/run.h5") +
                                     " --generation 5 --island 1 --index 4");
  ASSERT_EQ(replay.code, 0) << replay.output;
  EXPECT_TRUE(contains(replay.output, "reproduced bit for bit")) << replay.output;
}

namespace {

// CMA-ES on the 10-D sphere, a function task: no physics, to f <= 1e-8.
const std::string kSphereJob = R"([run]
name = "sphere"
seed = 3
generations = 400
fitness_threshold = -1e-8

[task]
kind = "sphere"
dimension = 10

[algorithm]
kind = "cmaes"

[ga]
population = 10
elitism = 0
)";

// Three islands running three algorithms on the walker, exchanging migrants every 2 generations.
const std::string kMixedJob = R"([run]
name = "mixed"
seed = 5
generations = 6
fitness_threshold = 1e9

[algorithm]
islands = ["cmaes", "ga", "random_search"]

[ga]
population = 6
elitism = 1

[islands]
count = 3
interval = 2
migrants = 1

[sim]
max_time = 1.5
)";

std::int64_t schema_version(const std::string& log) {
  const auto attributes = evowalk::testing::read_attributes(log);
  std::int64_t version = 0;
  const auto& bytes = attributes.at(".@schema_version");
  EXPECT_EQ(bytes.size(), sizeof version);
  std::memcpy(&version, bytes.data(), sizeof version);
  return version;
}

// [damage] leg = "drawn": each scenario's damage strikes a leg of its own, which the log keeps
// in scenario/damaged_leg; the log is the same bits on any ranks and after a stop, and a scenario
// of a logged walker replays bit for bit, drawn with the shortened leg it drew.
TEST(Damage, ALegDrawnPerScenarioIsLoggedTheSameOnRanksAndReplays) {
  ScratchDir dir;
  const std::string job =
      dir.file("sc.toml", kScenarioJob +
                              "mode = \"redrawn\"\n\n[damage]\nkind = \"short\"\nleg = "
                              "\"drawn\"\nfraction = 0.5\n");
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("a"), "OMP_NUM_THREADS=1").code,
            0);
  const std::string log = dir.path("a/sc/run.h5");
  const auto a = read_all(log);
  EXPECT_EQ(schema_version(log), 6);
  ASSERT_EQ(a.at("scenario/damaged_leg").dims, (std::vector<hsize_t>{4, 3}));
  const auto legs = values<std::int8_t>(a.at("scenario/damaged_leg"));
  std::set<int> drawn;
  for (std::int8_t leg : legs) {
    EXPECT_TRUE(leg >= 0 && leg < 4);
    drawn.insert(leg);
  }
  EXPECT_GE(drawn.size(), 2u);  // of 12 draws
  expect_same_bits_on_ranks_and_after_a_stop(a, job, dir, "sc", 1);
  const Outcome one =
      run_evowalk("evaluate --from " + log +
                  " --generation 2 --index 4 --scenario 1 --trajectory " + dir.path("t.h5"));
  ASSERT_EQ(one.code, 0) << one.output;
  EXPECT_CONTAINS(one.output, "reproduced bit for bit");
  // The drawn leg's lower segment (body 2 + 2 leg) is half its length, half extent 0.1 m.
  const int leg = legs[2 * 3 + 1];
  const auto t = read_all(dir.path("t.h5"));
  const auto body = values<std::int64_t>(t.at("shapes/body"));
  const auto size = values<double>(t.at("shapes/size"));
  int shortened = 0;
  for (std::size_t k = 0; k < body.size(); ++k) {
    if (body[k] >= 2 && body[k] % 2 == 0 && body[k] <= 8) {
      const bool struck = body[k] == 2 + 2 * leg;
      EXPECT_DOUBLE_EQ(size[3 * k + 1], struck ? 0.1 : 0.2) << body[k];
      shortened += struck ? 1 : 0;
    }
  }
  EXPECT_EQ(shortened, 1);
  // Without a scenario set the draw is refused, naming the key.
  const Outcome refused = run_evowalk("check " + job + " --set scenarios.count=1");
  EXPECT_EQ(refused.code, 2);
  EXPECT_CONTAINS(refused.output, "damage.leg: \"drawn\" draws the leg of each scenario");
}

// CMA-ES reaches the threshold on a function task; its state is logged every generation (schema
// 3), and the log is the same bits on 1 or 3 ranks, with 1 or 2 threads, resumed or not, which
// only holds if the logged state restores the search exactly.
TEST(Cmaes, ReachesTheThresholdOnAFunctionTaskWithTheSameBitsOnRanksAndResumes) {
  ScratchDir dir;
  const std::string job = dir.file("sphere.toml", kSphereJob);
  const Outcome o =
      run_evowalk("run " + job + " --quiet --out " + dir.path("a"), "OMP_NUM_THREADS=1");
  ASSERT_EQ(o.code, 0) << o.output;
  EXPECT_TRUE(contains(o.output, "threshold reached")) << o.output;
  const std::string log = dir.path("a/sphere/run.h5");
  EXPECT_EQ(schema_version(log), 3);
  const auto a = read_all(log);
  const auto best = values<double>(a.at("generation/best_fitness"));
  ASSERT_GT(best.size(), 20u);
  ASSERT_LT(best.size(), 400u);
  EXPECT_GE(best.back(), -1e-8);
  EXPECT_EQ(a.at("algorithm/state").dims, (std::vector<hsize_t>{best.size(), 1, 3 * 10 + 2 + 55}));
  EXPECT_EQ(a.at("algorithm/name").text, "cmaes\n");
  for (std::int64_t steps : values<std::int64_t>(a.at("population/steps"))) EXPECT_EQ(steps, 0);
  // Row g is the state after generation g's update (the last value counts them); sigma, after
  // the mean, shrinks as the search closes in.
  const auto state = values<double>(a.at("algorithm/state"));
  const std::size_t width = 87;
  EXPECT_EQ(state[width - 1], 1);
  EXPECT_EQ(state[(best.size() - 1) * width + width - 1], static_cast<double>(best.size()));
  EXPECT_GT(state[10], 0.1);
  EXPECT_LT(state[(best.size() - 1) * width + 10], 0.01);

  expect_same_bits_on_ranks_and_after_a_stop(a, job, dir, "sphere", 20);
}

// Rank 0 can leave the evaluations to the other ranks and only write the log
// (parallel.writer_rank): "always" from the start; "auto" once its writing costs more than its
// share would cost the others, which the sphere's evaluations of microseconds make certain once
// a generation is written. Either way, and when a run goes on with another choice on another
// number of ranks, the log has the bits of one process.
// Each island is told and bred by its owner rank alone, which sends the genomes it bred to the
// ranks that evaluate them, migrants to the owners of their targets, and states and the genomes
// the log keeps to rank 0: 5 islands on 2 and 3 ranks (some owning two, rank 0 evaluating
// nothing), every island sending a migrant to every other each generation, give the bits of
// one process, for the GA logging every genome and for OpenAI-ES logging keys.
TEST(Mpi, IslandsBredOnTheirOwnersGiveTheSameBits) {
  ScratchDir dir;
  const std::string sphere = dir.file("sphere.toml", kSphereJob) +
                             " --set run.generations=6 --set islands.count=5"
                             " --set islands.topology=\\\"full\\\" --set islands.interval=1"
                             " --set islands.migrants=1 --set ga.elitism=2"
                             " --set parallel.writer_rank=\\\"always\\\"";
  const std::vector<std::string> variants = {
      " --set algorithm.kind=\\\"ga\\\"",
      " --set algorithm.kind=\\\"openai_es\\\" --set log.genomes=\\\"keys\\\""};
  for (std::size_t v = 0; v < variants.size(); ++v) {
    SCOPED_TRACE(variants[v]);
    const std::string job = sphere + variants[v];
    std::string serial_out = dir.path("serial");
    serial_out += std::to_string(v);
    const Outcome one = run_evowalk("run " + job + " --quiet --out " + serial_out);
    ASSERT_EQ(one.code, 0) << one.output;
    const auto serial = read_all(serial_out + "/sphere/run.h5");
    for (int ranks : {2, 3}) {
      std::string to = serial_out;
      to += "on";
      to += std::to_string(ranks);
      const Outcome o =
          run_evowalk("run " + job + " --quiet --out " + to, "OMP_NUM_THREADS=1 " + mpiexec(ranks));
      ASSERT_EQ(o.code, 0) << o.output;
      expect_same_run(serial, read_all(to + "/sphere/run.h5"));
    }
  }
}

TEST(Mpi, AWriterRankGivesTheSameBits) {
  ScratchDir dir;
  auto run = [&](const std::string& job, const std::string& out, int ranks) {
    const std::string summary = out + ".json";
    const Outcome o =
        run_evowalk("run " + job + " --quiet --out " + out + " --summary-json " + summary,
                    "OMP_NUM_THREADS=1 " + mpiexec(ranks));
    EXPECT_EQ(o.code, 0) << o.output;
    return read_json(summary);
  };
  const std::string walkers =
      dir.file("isl.toml", kIslandJob) + " --set islands.count=4 --set run.generations=5";
  const std::string always = walkers + " --set parallel.writer_rank=always";
  // The log keeps the job as given: one process (which always evaluates) is told the same.
  EXPECT_EQ(run(always, dir.path("serial_always"), 1)["rank0_evaluations"], 4 * 6 + 4 * 4 * 5);
  const auto serial_always = read_all(dir.path("serial_always/isl/run.h5"));
  for (int ranks : {2, 3}) {
    const std::string out = dir.path("always" + std::to_string(ranks));
    const nlohmann::json s = run(always, out, ranks);
    EXPECT_EQ(s["writer_rank_from"], 0);
    EXPECT_EQ(s["rank0_evaluations"], 0);
    // Rank 0 takes in the genomes the others bred, which it logs; its wait and the transfer
    // are parts of the sharing.
    EXPECT_GE(s["shared_bytes"].get<std::int64_t>(), 4 * 4 * 5 * 14 * 8);
    const nlohmann::json& ms = s["per_generation_ms"];
    EXPECT_LE(ms["sharing_wait"].get<double>() + ms["sharing_transfer"].get<double>() +
                  ms["sharing_unpack"].get<double>(),
              ms["sharing"].get<double>());
    expect_same_run(serial_always, read_all(out + "/isl/run.h5"));
  }
  // Three generations with a writer rank on 3 ranks, the other two without one on 2.
  const std::string never = walkers + " --set parallel.writer_rank=never";
  run(never, dir.path("serial_never"), 1);
  const std::string out = dir.path("mixed");
  EXPECT_EQ(run(always + " --set run.generations=3", out, 3)["writer_rank_from"], 0);
  EXPECT_EQ(run(never, out, 2)["writer_rank_from"], -1);
  expect_same_run(read_all(dir.path("serial_never/isl/run.h5")), read_all(out + "/isl/run.h5"));

  const std::string sphere = dir.file("sphere.toml", kSphereJob) + " --set run.generations=40";
  ASSERT_EQ(run_evowalk("run " + sphere + " --quiet --out " + dir.path("sphere_serial")).code, 0);
  const nlohmann::json s = run(sphere, dir.path("sphere_auto"), 3);
  EXPECT_GE(s["writer_rank_from"].get<int>(), 1);
  EXPECT_LT(s["writer_rank_from"].get<int>(), 40);
  expect_same_run(read_all(dir.path("sphere_serial/sphere/run.h5")),
                  read_all(dir.path("sphere_auto/sphere/run.h5")));
}

// IPOP-CMA-ES on the 4-D Rastrigin function: two islands of 8 exchanging a migrant every 10
// generations, up to 3 restarts each.
const std::string kIpopJob = R"([run]
name = "ipop"
seed = 2
generations = 400
fitness_threshold = 1e9

[task]
kind = "rastrigin"
dimension = 4

[algorithm]
kind = "cmaes"

[cmaes]
restarts = 3

[ga]
population = 8
elitism = 0

[islands]
count = 2
interval = 10
migrants = 1
)";

// Each island's search stalls on a local minimum and restarts with a doubled lambda, an update
// then spanning several generations whose genotypes (immigrants among them) wait in the logged
// state: the log is the same bits on 3 ranks of 2 threads and after a stop and resume, which
// only holds if that state restores the unfinished updates exactly.
TEST(Cmaes, IpopRestartsWithTheSameBitsOnRanksAndResumes) {
  ScratchDir dir;
  const std::string job = dir.file("ipop.toml", kIpopJob);
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("a"), "OMP_NUM_THREADS=1").code,
            0);
  const auto a = read_all(dir.path("a/ipop/run.h5"));
  const std::size_t base = 3 * 4 + 2 + 10, width = base + 4 + 7 * 8 * (4 + 2);
  EXPECT_EQ(values<std::int64_t>(a.at("algorithm/state_size")),
            (std::vector<std::int64_t>{static_cast<std::int64_t>(width),
                                       static_cast<std::int64_t>(width)}));
  const auto state = values<double>(a.at("algorithm/state"));
  for (std::size_t island = 0; island < 2; ++island) {
    double last_restart = 0;
    for (std::size_t g = 0; g < 400; ++g) {
      const double* row = &state[(g * 2 + island) * width];
      const double restart = row[base], pending = row[base + 1];
      EXPECT_GE(restart, last_restart);
      EXPECT_EQ(std::fmod(pending, 8), 0);
      EXPECT_LT(pending, 8 * std::exp2(restart));
      last_restart = restart;
    }
    EXPECT_GE(last_restart, 1) << "island " << island;
  }
  // Stopped after the first restarts (near generation 245), with updates unfinished.
  expect_same_bits_on_ranks_and_after_a_stop(a, job, dir, "ipop", 280);
}

// Islands of different algorithms exchange migrants: a CMA-ES island takes immigrants as
// injected solutions and sends its samples out; the log records every island's algorithm, is
// the same bits on any ranks and after a resume, and every logged walker replays.
TEST(Cmaes, MixedIslandsExchangeMigrantsAndEveryLoggedIndividualReplays) {
  ScratchDir dir;
  const std::string job = dir.file("mixed.toml", kMixedJob);
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("a"), "OMP_NUM_THREADS=1").code,
            0);
  const std::string log = dir.path("a/mixed/run.h5");
  const auto a = read_all(log);
  EXPECT_EQ(a.at("algorithm/name").text, "cmaes\nga\nrandom_search\n");
  EXPECT_EQ(values<std::int64_t>(a.at("algorithm/state_size")),
            (std::vector<std::int64_t>{3 * 14 + 2 + 105, 0, 0}));
  const auto origin = values<std::int8_t>(a.at("population/origin"));
  const auto parents = values<std::int64_t>(a.at("population/parents"));
  int immigrants = 0;
  for (std::size_t g = 0; g < 6; ++g) {
    for (std::size_t p = 0; p < 6; ++p) {
      const std::size_t row = g * 18 + p;  // island 0, the CMA-ES
      if (origin[row] == 3) {
        ++immigrants;
        continue;
      }
      EXPECT_EQ(origin[row], 2) << row;  // a sample: offspring of the distribution
      EXPECT_EQ(parents[2 * row], -1) << row;
    }
  }
  EXPECT_EQ(immigrants, 2);  // at generations 2 and 4, from island 2
  const auto source = values<std::int64_t>(a.at("migration/source_island"));
  EXPECT_NE(std::find(source.begin(), source.end(), 0), source.end());  // CMA-ES emigrants

  expect_same_bits_on_ranks_and_after_a_stop(a, job, dir, "mixed", 2);

  for (const char* which :
       {"--generation 5 --island 0 --index 2", "--generation 4 --island 0 --index 0",
        "--generation 5 --island 2 --index 3"}) {
    const Outcome replay = run_evowalk("evaluate --from " + log + " " + which);
    ASSERT_EQ(replay.code, 0) << replay.output;
    EXPECT_TRUE(contains(replay.output, "reproduced bit for bit")) << which << replay.output;
  }
}

// Two MAP-Elites islands on Rastrigin, spanned by x0 and x1, exchanging migrants.
const std::string kMapElitesJob = R"([run]
name = "qd"
seed = 4
generations = 30
fitness_threshold = 1e9

[task]
kind = "rastrigin"
dimension = 4

[algorithm]
kind = "map_elites"

[map_elites]
bins = [8, 8]

[ga]
population = 12

[islands]
count = 2
interval = 5
migrants = 2
)";

// Checks every filled cell of every island's archive in every generation of `log` (whose
// islands all run MAP-Elites, D descriptors that are the first D genes over [lower, upper]): the
// elite is the logged individual it names, lies in its cell, and no individual of that
// generation in the cell is fitter. Returns the filled cells of each island's last archive.
std::vector<int> check_archives(const std::map<std::string, evowalk::testing::Dataset>& a, int bins,
                                double lower, double upper) {
  const auto archives = evowalk::testing::archive_states(a);
  const auto& dims = archives.dims;
  const auto& state = archives.values;
  const auto genome = values<double>(a.at("population/genome"));
  const auto fitness = values<double>(a.at("population/fitness"));
  const auto gdims = a.at("population/genome").dims;  // generation, island, individual, gene
  const std::size_t islands = gdims[1], n = gdims[2], genes = gdims[3];
  const std::size_t width = 3 + 2 + genes, cells = static_cast<std::size_t>(bins * bins);
  EXPECT_EQ(dims[2], cells * width);
  std::vector<int> filled(islands, 0);
  for (std::size_t g = 0; g < dims[0]; ++g) {
    for (std::size_t i = 0; i < islands; ++i) {
      int count = 0;
      for (std::size_t c = 0; c < cells; ++c) {
        const double* cell = &state[(g * islands + i) * dims[2] + c * width];
        if (std::isnan(cell[0])) continue;
        ++count;
        const auto from = static_cast<std::size_t>(cell[1]);
        const auto index = static_cast<std::size_t>(cell[2]);
        EXPECT_LE(from, g);
        const std::size_t row = (from * islands + i) * n + index;
        EXPECT_EQ(cell[0], fitness[row]);
        for (std::size_t k = 0; k < genes; ++k) EXPECT_EQ(cell[5 + k], genome[row * genes + k]);
        for (std::size_t k = 0; k < 2; ++k) EXPECT_EQ(cell[3 + k], cell[5 + k]);
        auto bin = [&](double x) {
          return std::clamp(static_cast<int>(std::floor((x - lower) / (upper - lower) * bins)), 0,
                            bins - 1);
        };
        EXPECT_EQ(static_cast<std::size_t>(bin(cell[3]) * bins + bin(cell[4])), c);
        for (std::size_t p = 0; p < n; ++p) {
          const std::size_t r = (g * islands + i) * n + p;
          if (static_cast<std::size_t>(bin(genome[r * genes]) * bins +
                                       bin(genome[r * genes + 1])) == c) {
            EXPECT_GE(cell[0], fitness[r]) << g << " " << i << " " << c;
          }
        }
      }
      if (g > 0) {
        EXPECT_GE(count, filled[i]);  // an archive only grows
      }
      filled[i] = count;
    }
  }
  return filled;
}

// MAP-Elites logs its archive every generation (the elites are logged individuals, in the cells
// of their descriptors), fills most of it, and the log is the same bits on any ranks and threads
// and after a stop and resume, which only holds if the logged archive restores the search.
TEST(MapElites, FillsAnArchiveOfLoggedIndividualsWithTheSameBitsOnRanksAndResumes) {
  ScratchDir dir;
  const std::string job = dir.file("qd.toml", kMapElitesJob);
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("a"), "OMP_NUM_THREADS=1").code,
            0);
  const std::string log = dir.path("a/qd/run.h5");
  EXPECT_EQ(schema_version(log), 6);
  const auto a = read_all(log);
  EXPECT_EQ(a.at("algorithm/name").text, "map_elites\nmap_elites\n");
  EXPECT_FALSE(a.count("algorithm/state"));  // the archive is all of MAP-Elites' state
  const std::vector<int> filled = check_archives(a, 8, -5.12, 5.12);
  for (int f : filled) EXPECT_GE(f, 32);  // of 64 cells
  EXPECT_FALSE(values<std::int64_t>(a.at("migration/generation")).empty());

  expect_same_bits_on_ranks_and_after_a_stop(a, job, dir, "qd", 12);
}

// CVT-MAP-Elites (map_elites.cells): the log holds the centres, each the same on every island,
// and every elite of every generation is in the cell of the centre nearest to its descriptors
// (ties to the lower index); the log grows by insertions, not cells x generations; and it is the
// same bits on any ranks and threads and after a stop and resume.
TEST(MapElites, ACvtArchiveFillsTheCellsOfTheNearestCentresWithTheSameBitsOnRanksAndResumes) {
  ScratchDir dir;
  std::string text = kMapElitesJob;
  text.replace(text.find("bins = [8, 8]\n"), 14,
               "bins = [8, 8]\ncells = 200\ncvt_samples = 4000\n");
  const std::string job = dir.file("cvt.toml", text);
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("a"), "OMP_NUM_THREADS=1").code,
            0);
  const auto a = read_all(dir.path("a/qd/run.h5"));
  const auto centres = values<double>(a.at("archive/centre"));
  ASSERT_EQ(a.at("archive/centre").dims, (std::vector<hsize_t>{2, 200, 2}));
  EXPECT_TRUE(std::equal(centres.begin(), centres.begin() + 400, centres.begin() + 400));
  const auto archives = evowalk::testing::archive_states(a);
  const std::size_t width = 3 + 2 + 4;
  ASSERT_EQ(archives.dims[2], 200 * width);
  const auto nearest = [&](const double* x) {
    std::size_t best = 0;
    double best_distance = std::numeric_limits<double>::infinity();
    for (std::size_t c = 0; c < 200; ++c) {
      double sum = 0;
      for (std::size_t k = 0; k < 2; ++k)
        sum += (x[k] - centres[2 * c + k]) * (x[k] - centres[2 * c + k]);
      if (sum < best_distance) best = c, best_distance = sum;
    }
    return best;
  };
  std::size_t filled = 0;
  for (std::size_t g = 0; g < archives.dims[0]; ++g) {
    for (std::size_t i = 0; i < 2; ++i) {
      for (std::size_t c = 0; c < 200; ++c) {
        const double* cell = &archives.values[(g * 2 + i) * archives.dims[2] + c * width];
        if (std::isnan(cell[0])) continue;
        EXPECT_EQ(nearest(cell + 3), c) << g << " " << i;
        if (g + 1 == archives.dims[0]) ++filled;
      }
    }
  }
  EXPECT_GE(filled, 100u);  // of 400
  // One row per insertion: fewer than the individuals evaluated, far fewer than cells x
  // generations.
  EXPECT_LT(a.at("archive/cell").dims[0], 30u * 2 * 12);
  expect_same_bits_on_ranks_and_after_a_stop(a, job, dir, "qd", 12);
}

// On the walker, a MAP-Elites island spanned by the duty factors of the front and hind legs next
// to a GA island: its archive's elites replay bit for bit from the log.
TEST(MapElites, ArchiveElitesOfTheWalkerReplayFromTheLog) {
  ScratchDir dir;
  const std::string job = dir.file("w.toml", R"([run]
name = "w"
seed = 2
generations = 4
fitness_threshold = 1e9

[algorithm]
islands = ["map_elites", "ga"]

[map_elites]
bins = [4, 4]

[ga]
population = 6
elitism = 1

[islands]
count = 2
interval = 2
migrants = 1

[sim]
max_time = 1.5
)");
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("a")).code, 0);
  const std::string log = dir.path("a/w/run.h5");
  const auto a = read_all(log);
  const auto archives = evowalk::testing::archive_states(a);
  const auto& dims = archives.dims;
  const auto& state = archives.values;
  const std::size_t width = 3 + 2 + a.at("population/genome").dims[3];
  ASSERT_EQ(dims[2], 16 * width);
  const auto front = values<double>(a.at("population/duty_factor_front_left"));
  const auto front_right = values<double>(a.at("population/duty_factor_front_right"));
  int replayed = 0;
  const double* last = &state[(dims[0] - 1) * 2 * dims[2]];  // island 0 of the last generation
  for (std::size_t c = 0; c < 16; ++c) {
    const double* cell = last + c * width;
    if (std::isnan(cell[0])) continue;
    const auto g = static_cast<std::size_t>(cell[1]), p = static_cast<std::size_t>(cell[2]);
    const std::size_t row = g * 12 + p;  // 2 islands x 6, island 0
    EXPECT_EQ(cell[3], (front[row] + front_right[row]) / 2);
    const Outcome replay =
        run_evowalk("evaluate --from " + log + " --generation " + std::to_string(g) +
                    " --island 0 --index " + std::to_string(p));
    ASSERT_EQ(replay.code, 0) << replay.output;
    EXPECT_TRUE(contains(replay.output, "reproduced bit for bit")) << replay.output;
    if (++replayed == 3) break;
  }
  EXPECT_GE(replayed, 2);
}

// Writes `value` over element `at` of the row of generation g, island 0 of algorithm/state.
void damage_state(const std::string& log, hsize_t g, hsize_t at, double value) {
  const hid_t file = H5Fopen(log.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  const hid_t dset = H5Dopen2(file, "algorithm/state", H5P_DEFAULT);
  const hid_t space = H5Dget_space(dset);
  const hsize_t start[3] = {g, 0, at}, count[3] = {1, 1, 1};
  H5Sselect_hyperslab(space, H5S_SELECT_SET, start, nullptr, count, nullptr);
  const hid_t memory = H5Screate_simple(3, count, nullptr);
  EXPECT_GE(H5Dwrite(dset, H5T_NATIVE_DOUBLE, memory, space, H5P_DEFAULT, &value), 0);
  H5Sclose(memory);
  H5Sclose(space);
  H5Dclose(dset);
  H5Fclose(file);
}

// A logged algorithm state that no algorithm could have written (a damaged log) is refused when
// the run would resume from it, naming the island and generation, and the log is left as it is.
TEST(DamagedState, IsRefusedNamingTheIslandAndGenerationAndTheLogIsKept) {
  ScratchDir dir;
  const std::string qd = dir.file("qd.toml", kMapElitesJob) + " --set run.generations=3";
  const std::string sphere = dir.file("sphere.toml", kSphereJob) + " --set run.generations=3";
  struct Case {
    std::string job, name;
    hsize_t at;
    double value;
    std::string where, problem;
  };
  for (const Case& c :
       {Case{qd, "qd", 2, 0.5, "the archive (archive/)", "not a MAP-Elites archive: cell "},
        Case{sphere, "sphere", 10, -1.0, "algorithm/state", "not a CMA-ES state: its step size"}}) {
    SCOPED_TRACE(c.name);
    const std::string out = " --quiet --out " + dir.path("out");
    ASSERT_EQ(run_evowalk("run " + c.job + out).code, 0);
    const std::string log = dir.path("out/" + c.name + "/run.h5");
    if (c.name == "qd") {
      // The elite's index in the last change of island 0's archive.
      const auto island = values<std::int64_t>(read_all(log).at("archive/island"));
      const auto last = std::find(island.rbegin(), island.rend(), 0);
      ASSERT_NE(last, island.rend());
      evowalk::testing::change_archive_row(
          log, static_cast<hsize_t>(island.rend() - last - 1),
          [&](std::vector<double>& cell) { cell[c.at] = c.value; });
    } else {
      damage_state(log, 2, c.at, c.value);
    }
    const auto before = read_all(log);
    const Outcome o = run_evowalk("run " + c.job + out + " --set run.generations=5");
    EXPECT_EQ(o.code, 2) << o.output;
    EXPECT_TRUE(contains(o.output, c.where + " of island 0 in generation 2")) << o.output;
    EXPECT_TRUE(contains(o.output, c.problem)) << o.output;
    EXPECT_TRUE(contains(o.output, "cannot be resumed and is left as it is")) << o.output;
    expect_same_run(before, read_all(log));
  }
}

// A budget of evaluations (run.evaluations) on the walker: 2 islands of 6, migrants every 2
// generations, episodes of at most 1.5 s. 75 lies inside a generation for every algorithm.
const std::string kBudgetJob = R"([run]
name = "budget"
seed = 4
evaluations = 75
fitness_threshold = 1e9

[ga]
population = 6
elitism = 1

[islands]
count = 2
interval = 2
migrants = 1

[sim]
max_time = 1.5
)";

// The evaluations of each generation of `log`, checked against the budget's rule: the log ends
// with the first generation whose evaluations bring the sum to `budget` or past it.
std::vector<std::int64_t> expect_budget_spent(const Log& log, std::int64_t budget) {
  const auto evaluations = values<std::int64_t>(log.at("generation/evaluations"));
  EXPECT_FALSE(evaluations.empty());
  std::int64_t before_last = 0;
  for (std::size_t g = 0; g + 1 < evaluations.size(); ++g) before_last += evaluations[g];
  EXPECT_LT(before_last, budget) << "a generation before the last spent the budget";
  EXPECT_GE(before_last + evaluations.back(), budget) << "the budget is not spent";
  return evaluations;
}

// The budget job `job` killed with SIGKILL once 3 generations are logged resumes to the bits of
// its reference run `a`.
void expect_resume_after_a_kill(const Log& a, const std::string& job, const ScratchDir& dir) {
  const std::string killed_log = dir.path("k/budget/run.h5");
  const Outcome killed = evowalk::testing::signal_when(
      evowalk_command("run " + job + " --quiet --out " + dir.path("k"),
                      "exec env OMP_NUM_THREADS=2"),
      [&] { return generations_in(killed_log) >= 3; }, SIGKILL);
  EXPECT_EQ(killed.code, -1) << "not ended by the kill: " << killed.output;
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("k")).code, 0);
  expect_same_run(a, read_all(killed_log));
}

// The best of `log` (the reference run `a` of the budget job `job`) replays bit for bit, and the
// job resumes after a kill to the same bits.
void expect_replay_and_resume_after_a_kill(const Log& a, const std::string& log,
                                           const std::string& job, const ScratchDir& dir) {
  const Outcome replay = run_evowalk("evaluate --from " + log + " --best");
  ASSERT_EQ(replay.code, 0) << replay.output;
  EXPECT_CONTAINS(replay.output, "reproduced bit for bit");
  expect_resume_after_a_kill(a, job, dir);
}

class EveryAlgorithm : public ::testing::TestWithParam<std::string_view> {};

// What `algorithm` needs of the budget job besides its kind: the CMA-ME family splits the
// population of 6 into emitters of 2.
std::string settings_for(std::string_view algorithm) {
  if (algorithm == "cma_me" || algorithm == "cma_mae") {
    return " --set " + std::string(algorithm) + ".emitters=3";
  }
  return "";
}

// The contract every registered algorithm keeps, run with a budget: it stops with the generation
// that spends the budget, says so in the log, info and the summary, and keeps every guarantee:
// the same bits on 3 ranks of 2 threads, after a stop and resume, after kill -9 and resume, and
// when a run with a smaller budget is extended to this one; its best replays; and, if it has a
// state, a damaged one is refused with exit 2, the log kept.
TEST_P(EveryAlgorithm, SpendsItsBudgetWithTheSameBitsOnRanksResumesAndExtensions) {
  ScratchDir dir;
  const std::string job = dir.file("budget.toml", kBudgetJob) + " --set algorithm.kind=\\\"" +
                          std::string(GetParam()) + "\\\"" + settings_for(GetParam());
  const std::string summary = dir.path("summary.json");
  const Outcome o =
      run_evowalk("run " + job + " --quiet --out " + dir.path("a") + " --summary-json " + summary,
                  "OMP_NUM_THREADS=1");
  ASSERT_EQ(o.code, 0) << o.output;
  const std::string log = dir.path("a/budget/run.h5");
  const auto a = read_all(log);
  const auto evaluations = expect_budget_spent(a, 75);
  std::int64_t spent = 0;
  for (std::int64_t e : evaluations) spent += e;
  EXPECT_CONTAINS(o.output, std::to_string(spent) + " evaluations of a budget of 75");
  EXPECT_EQ(schema_version(log), a.count("archive/changes") ? 6 : 4);
  const auto attributes = evowalk::testing::read_attributes(log);
  std::int64_t budget = 0;
  std::memcpy(&budget, attributes.at(".@evaluation_budget").data(), sizeof budget);
  EXPECT_EQ(budget, 75);
  EXPECT_TRUE(attributes.count(".@budget_rule"));

  const auto json = nlohmann::json::parse(std::ifstream(summary));
  EXPECT_EQ(json["evaluation_budget"], 75);
  EXPECT_EQ(json["evaluations_spent"], spent);
  EXPECT_EQ(json["ended_by"], "evaluations");
  const Outcome info = run_evowalk("info --json " + log);
  ASSERT_EQ(info.code, 0) << info.output;
  const auto info_json = nlohmann::json::parse(info.output);
  EXPECT_EQ(info_json["evaluation_budget"], 75);
  EXPECT_EQ(info_json["evaluations"], spent);
  EXPECT_EQ(info_json["ended_by"], "evaluations");

  expect_same_bits_on_ranks_and_after_a_stop(a, job, dir, "budget", 3);

  const std::string out = " --quiet --out " + dir.path("x");
  ASSERT_EQ(run_evowalk("run " + job + out + " --set run.evaluations=30").code, 0);
  expect_budget_spent(read_all(dir.path("x/budget/run.h5")), 30);
  const Outcome extended = run_evowalk("run " + job + out);
  ASSERT_EQ(extended.code, 0) << extended.output;
  expect_same_run(a, read_all(dir.path("x/budget/run.h5")));

  ASSERT_NO_FATAL_FAILURE(expect_replay_and_resume_after_a_kill(a, log, job, dir));

  // An algorithm with state refuses a damaged one when the run is extended, and keeps the log.
  if (a.count("algorithm/state") == 0) return;
  const std::size_t last = evaluations.size() - 1;
  damage_state(log, last, 0, 0.123);
  const auto damaged = read_all(log);
  const Outcome refused =
      run_evowalk("run " + job + " --quiet --out " + dir.path("a") + " --set run.evaluations=100");
  EXPECT_EQ(refused.code, 2) << refused.output;
  EXPECT_CONTAINS(refused.output,
                  "algorithm/state of island 0 in generation " + std::to_string(last));
  EXPECT_CONTAINS(refused.output, "cannot be resumed and is left as it is");
  expect_same_run(damaged, read_all(log));
}

INSTANTIATE_TEST_SUITE_P(Budget, EveryAlgorithm,
                         ::testing::ValuesIn(evowalk::algorithm_kind_names()),
                         [](const ::testing::TestParamInfo<std::string_view>& param) {
                           return std::string(param.param);
                         });

// `[log] state = "latest"` keeps the three latest generations' algorithm states (latest/state,
// row g % 3) in place of every generation's (algorithm/state), and changes nothing else: the
// same bits as the job that logs every state, on 3 ranks, after a stop, after kill -9 and
// resume, and in replay; schema 7 and the state_policy attribute say so.
TEST(StatePolicy, LatestKeepsTheLastStatesAndTheRunTheSameBits) {
  ScratchDir dir;
  const std::string every = dir.file("budget.toml", kBudgetJob) +
                            " --set algorithm.kind=\\\"cma_mae\\\"" + settings_for("cma_mae");
  const std::string job = every + " --set log.state=\\\"latest\\\"";
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("a"), "OMP_NUM_THREADS=1").code,
            0);
  ASSERT_EQ(run_evowalk("run " + every + " --quiet --out " + dir.path("w")).code, 0);
  const std::string log = dir.path("a/budget/run.h5");
  const auto a = read_all(log);
  const auto whole = read_all(dir.path("w/budget/run.h5"));
  EXPECT_EQ(schema_version(log), 7);
  EXPECT_EQ(evowalk::testing::read_attributes(log).count(".@state_policy"), 1u);
  EXPECT_FALSE(a.count("algorithm/state"));
  ASSERT_TRUE(a.count("latest/state") && whole.count("algorithm/state"));
  EXPECT_EQ(bits(values<double>(a.at("population/fitness"))),
            bits(values<double>(whole.at("population/fitness"))));
  EXPECT_EQ(bits(values<double>(a.at("archive/value"))),
            bits(values<double>(whole.at("archive/value"))));
  // Row g % 3 holds generation g's state, for the last three generations.
  const auto held = values<std::int64_t>(a.at("latest/state_generation"));
  const auto latest = values<double>(a.at("latest/state"));
  const auto all = values<double>(whole.at("algorithm/state"));
  const std::size_t generations = a.at("generation/best_fitness").dims[0];
  const std::size_t width = latest.size() / 3;
  ASSERT_EQ(all.size(), generations * width);
  for (std::size_t g = generations - 3; g < generations; ++g) {
    EXPECT_EQ(held[g % 3], static_cast<std::int64_t>(g));
    EXPECT_EQ(bits(std::vector<double>(latest.begin() + (g % 3) * width,
                                       latest.begin() + (g % 3 + 1) * width)),
              bits(std::vector<double>(all.begin() + g * width, all.begin() + (g + 1) * width)))
        << "generation " << g;
  }
  expect_same_bits_on_ranks_and_after_a_stop(a, job, dir, "budget", 3);
  expect_replay_and_resume_after_a_kill(a, log, job, dir);
}

// A function task's measures (the linear-projection sphere's) are not logged: a resume makes
// them again from the genomes, so MAP-Elites and CMA-ME over them continue with the same bits.
TEST(FunctionTasks, TheLinearProjectionSphereResumesWithTheSameBits) {
  ScratchDir dir;
  for (const char* kind : {"map_elites", "cma_me"}) {
    const std::string job =
        dir.file(std::string(kind) + ".toml",
                 "[run]\nname = \"lp\"\ngenerations = 8\nfitness_threshold = 1e9\n[task]\n"
                 "kind = \"lp_sphere\"\ndimension = 10\n[algorithm]\nkind = \"" +
                     std::string(kind) +
                     "\"\n[map_elites]\ndescriptors = [\"m0\", \"m1\"]\nbins = [10, 10]\n"
                     "lower = [-30, -30]\nupper = [30, 30]\n[cma_me]\nemitters = 4\n[ga]\n"
                     "population = 16\n");
    const std::string out = " --quiet --out " + dir.path(kind);
    ASSERT_EQ(run_evowalk("run " + job + out + "/a").code, 0);
    ASSERT_EQ(run_evowalk("run " + job + out + "/b --set run.generations=5").code, 0);
    const Outcome extended = run_evowalk("run " + job + out + "/b");
    ASSERT_EQ(extended.code, 0) << kind << ": " << extended.output;
    expect_same_run(read_all(dir.path(std::string(kind) + "/a/lp/run.h5")),
                    read_all(dir.path(std::string(kind) + "/b/lp/run.h5")));
  }
}

class EveryController : public ::testing::TestWithParam<std::string_view> {};

// The guarantees hold for every controller, closed-loop ones (reading contacts, forces, gravity,
// height) included: the same bits on 3 ranks of 2 threads and after a stop and resume, after
// kill -9 and resume, and the best replays bit for bit; on rough ground with pushes, so that every
// sensor has something to read, and with sensor noise and delay.
TEST_P(EveryController, KeepsTheSameBitsOnRanksAfterAKillAndInReplay) {
  ScratchDir dir;
  const std::string job = dir.file("budget.toml", kBudgetJob +
                                                      "\n[terrain]\nkind = \"rough\"\n"
                                                      "amplitude = 0.08\nlength = 10.0\n"
                                                      "width = 4.0\n[perturbation]\n"
                                                      "push_impulse = 2.0\npush_interval = 0.5\n"
                                                      "sensor_noise_joint_angles = 1.0\n"
                                                      "sensor_noise_foot_forces = 2.0\n"
                                                      "sensor_noise_gravity = 0.02\n"
                                                      "sensor_delay = 2\n") +
                          " --set controller.kind=\\\"" + std::string(GetParam()) + "\\\"" +
                          (GetParam() == "mlp" ? " --set controller.hidden=[8]" : "");
  const Outcome o =
      run_evowalk("run " + job + " --quiet --out " + dir.path("a"), "OMP_NUM_THREADS=1");
  ASSERT_EQ(o.code, 0) << o.output;
  const std::string log = dir.path("a/budget/run.h5");
  const auto a = read_all(log);
  expect_same_bits_on_ranks_and_after_a_stop(a, job, dir, "budget", 3);
  expect_replay_and_resume_after_a_kill(a, log, job, dir);
}

INSTANTIATE_TEST_SUITE_P(Controllers, EveryController, ::testing::ValuesIn([] {
                           std::vector<std::string_view> names;
                           for (const auto& c : evowalk::kControllers) names.push_back(c.name);
                           return names;
                         }()),
                         [](const ::testing::TestParamInfo<std::string_view>& param) {
                           return std::string(param.param);
                         });

// evowalk's own ground contacts ([terrain] collision = "vertices") keep the guarantees: the log
// records the choice, and its bits hold on 3 ranks of 2 threads, after a stop, after kill -9 and
// in replay, on rough ground with pushes; Bullet's triangles give other bits.
TEST(GroundContacts, VerticesKeepTheSameBitsOnRanksAfterAKillAndInReplay) {
  ScratchDir dir;
  const std::string ground =
      "\n[perturbation]\npush_impulse = 2.0\npush_interval = 0.5\n"
      "[terrain]\nkind = \"rough\"\namplitude = 0.1\nlength = 10.0\nwidth = 4.0\n";
  const std::string job =
      dir.file("budget.toml", kBudgetJob + ground + "collision = \"vertices\"\n");
  const Outcome o =
      run_evowalk("run " + job + " --quiet --out " + dir.path("a"), "OMP_NUM_THREADS=1");
  ASSERT_EQ(o.code, 0) << o.output;
  const std::string log = dir.path("a/budget/run.h5");
  EXPECT_NE(evowalk::read_run_info(log).job_text.find("collision = \"vertices\""),
            std::string::npos);
  const auto a = read_all(log);
  expect_same_bits_on_ranks_and_after_a_stop(a, job, dir, "budget", 3);
  expect_replay_and_resume_after_a_kill(a, log, job, dir);
  const std::string triangles = dir.file("triangles.toml", kBudgetJob + ground);
  ASSERT_EQ(run_evowalk("run " + triangles + " --quiet --out " + dir.path("t")).code, 0);
  EXPECT_NE(read_all(dir.path("t/budget/run.h5")).at("population/fitness").bytes,
            a.at("population/fitness").bytes);
}

// Bullet's solver settings ([sim] solver, sor, warm_starting, row_order) keep the guarantees: the
// log records them, and a randomized row order's bits hold on 3 ranks of 2 threads, after a stop,
// after kill -9 and in replay; the NNCG solver's replay too; the defaults give other bits.
TEST(SolverSettings, TheLogRecordsThemAndTheirBitsHoldOnRanksAfterAKillAndInReplay) {
  ScratchDir dir;
  const std::string solver =
      "solver = \"sequential_impulse\"\nsor = 1.3\nwarm_starting = 0.95\n"
      "row_order = \"randomized\"\n";
  const std::string job = dir.file("budget.toml", kBudgetJob + solver);
  const Outcome o =
      run_evowalk("run " + job + " --quiet --out " + dir.path("a"), "OMP_NUM_THREADS=1");
  ASSERT_EQ(o.code, 0) << o.output;
  const std::string log = dir.path("a/budget/run.h5");
  EXPECT_CONTAINS(evowalk::read_run_info(log).job_text, solver);
  const auto a = read_all(log);
  expect_same_bits_on_ranks_and_after_a_stop(a, job, dir, "budget", 3);
  expect_replay_and_resume_after_a_kill(a, log, job, dir);

  const std::string nncg = dir.file("nncg.toml", kBudgetJob + "solver = \"nncg\"\n");
  ASSERT_EQ(run_evowalk("run " + nncg + " --quiet --out " + dir.path("n")).code, 0);
  const std::string nncg_log = dir.path("n/budget/run.h5");
  EXPECT_CONTAINS(evowalk::read_run_info(nncg_log).job_text, "solver = \"nncg\"\n");
  const Outcome replay = run_evowalk("evaluate --from " + nncg_log + " --best");
  ASSERT_EQ(replay.code, 0) << replay.output;
  EXPECT_CONTAINS(replay.output, "reproduced bit for bit");

  const std::string plain = dir.file("plain.toml", kBudgetJob);
  ASSERT_EQ(run_evowalk("run " + plain + " --quiet --out " + dir.path("p")).code, 0);
  const auto defaults = read_all(dir.path("p/budget/run.h5"));
  EXPECT_NE(defaults.at("population/fitness").bytes, a.at("population/fitness").bytes);
  EXPECT_NE(defaults.at("population/fitness").bytes,
            read_all(nncg_log).at("population/fitness").bytes);
}

// A genome policy ([log] genomes) with an algorithm it suits.
struct PolicyCase {
  std::string algorithm, policy;
  std::string damaged_mean = "";  // how a state whose mean left the box is refused ("keys")
};

class GenomePolicies : public ::testing::TestWithParam<PolicyCase> {};

// The individuals whose genome `log` stores (population/genome_kept), as (generation, row).
std::vector<std::pair<std::int64_t, Eigen::Index>> rows_kept_as(const std::string& log,
                                                                evowalk::GenomeKept kept) {
  std::vector<std::pair<std::int64_t, Eigen::Index>> rows;
  const std::int64_t n = evowalk::read_run_info(log).generations;
  for (std::int64_t g = 0; g < n; ++g) {
    const evowalk::GenerationRecord r = evowalk::read_generation(log, g);
    for (std::size_t row = 0; row < r.genome_kept.size(); ++row) {
      if (r.genome_kept[row] == static_cast<std::int8_t>(kept)) {
        rows.emplace_back(g, static_cast<Eigen::Index>(row));
      }
    }
  }
  return rows;
}

std::string where_of(std::int64_t g, Eigen::Index row, int population) {
  return " --generation " + std::to_string(g) + " --island " + std::to_string(row / population) +
         " --index " + std::to_string(row % population);
}

bool same_bits(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

// Under "keys" and "elites" the log keeps every fitness and metric of the same job logged whole
// ("all"), its genomes where it stores them, and under "keys" every other genome made again;
// the same bits on 3 ranks, after a stop, after kill -9 and an extension; the best and every
// stored genome replay bit for bit, a dropped one is refused with exit 2, and a damaged state
// that genomes are made again from is refused.
TEST_P(GenomePolicies, KeepEveryFitnessAndReplayWithTheSameBitsOnRanksAndResumes) {
  const PolicyCase& c = GetParam();
  ScratchDir dir;
  const std::string base =
      dir.file("budget.toml", kBudgetJob) + " --set algorithm.kind=\\\"" + c.algorithm + "\\\"";
  const std::string job = base + " --set log.genomes=\\\"" + c.policy + "\\\"";
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("a"), "OMP_NUM_THREADS=1").code,
            0);
  ASSERT_EQ(run_evowalk("run " + base + " --quiet --out " + dir.path("w")).code, 0);
  const std::string log = dir.path("a/budget/run.h5"), whole_log = dir.path("w/budget/run.h5");
  const auto a = read_all(log);
  const auto whole = read_all(whole_log);
  EXPECT_EQ(schema_version(log), 5);
  EXPECT_FALSE(a.count("population/genome"));
  EXPECT_TRUE(a.count("kept/genome") && a.count("population/genome_kept"));
  EXPECT_EQ(a.count("latest/genome"), c.policy == "elites" ? 1u : 0u);
  // info names the policy; a log that keeps every genome says nothing of it in text.
  EXPECT_CONTAINS(run_evowalk("info " + log).output, "genomes:      log.genomes = \"" + c.policy);
  EXPECT_EQ(nlohmann::json::parse(run_evowalk("info --json " + log).output)["genome_policy"],
            c.policy);
  EXPECT_FALSE(contains(run_evowalk("info " + whole_log).output, "genomes:"));
  EXPECT_EQ(nlohmann::json::parse(run_evowalk("info --json " + whole_log).output)["genome_policy"],
            "all");
  // Everything but the genomes is the whole log's.
  for (const auto& [name, data] : whole) {
    if (name == "population/genome" || name == "job" ||
        evowalk::testing::is_timing_or_provenance(name)) {
      continue;
    }
    ASSERT_TRUE(a.count(name)) << name;
    EXPECT_EQ(a.at(name).bytes, data.bytes) << name;
  }
  const evowalk::Job parsed = evowalk::parse_job(evowalk::read_run_info(log).job_text, "log");
  const int population = parsed.island.population;
  std::size_t stored = 0, regenerated = 0;
  const std::int64_t generations = evowalk::read_run_info(log).generations;
  for (std::int64_t g = 0; g < generations; ++g) {
    evowalk::GenerationRecord r = evowalk::read_generation(log, g);
    evowalk::regenerate_genomes(parsed, log, r);
    const evowalk::GenerationRecord w = evowalk::read_generation(whole_log, g);
    for (std::size_t row = 0; row < r.genome_kept.size(); ++row) {
      const auto kept = static_cast<evowalk::GenomeKept>(r.genome_kept[row]);
      const auto genome = r.genomes.row(static_cast<Eigen::Index>(row));
      const auto expected = w.genomes.row(static_cast<Eigen::Index>(row));
      // latest/ holds the two latest generations whole, dropped genomes too.
      if (kept == evowalk::GenomeKept::kDropped && g + 2 < generations) {
        EXPECT_TRUE(genome.array().isNaN().all()) << g << " " << row;
        continue;
      }
      stored += kept == evowalk::GenomeKept::kStored ? 1 : 0;
      regenerated += kept == evowalk::GenomeKept::kRegenerable ? 1 : 0;
      for (Eigen::Index k = 0; k < genome.size(); ++k) {
        EXPECT_TRUE(same_bits(genome(k), expected(k))) << g << " " << row << " gene " << k;
      }
    }
  }
  EXPECT_GT(stored, 0u);
  EXPECT_EQ(regenerated > 0, c.policy == "keys");

  expect_same_bits_on_ranks_and_after_a_stop(a, job, dir, "budget", 3);
  const std::string out = " --quiet --out " + dir.path("x");
  ASSERT_EQ(run_evowalk("run " + job + out + " --set run.evaluations=30").code, 0);
  ASSERT_EQ(run_evowalk("run " + job + out).code, 0);
  expect_same_run(a, read_all(dir.path("x/budget/run.h5")));
  ASSERT_NO_FATAL_FAILURE(expect_resume_after_a_kill(a, job, dir));

  // The best, and the stored (elites, migrants, each generation's best) and regenerated
  // genomes replay; a few of each.
  const Outcome best = run_evowalk("evaluate --from " + log + " --best");
  ASSERT_EQ(best.code, 0) << best.output;
  EXPECT_CONTAINS(best.output, "reproduced bit for bit");
  for (auto kept : {evowalk::GenomeKept::kStored, evowalk::GenomeKept::kRegenerable}) {
    const auto rows = rows_kept_as(log, kept);
    for (std::size_t k = 0; k < rows.size() && k < 4; ++k) {
      const auto [g, row] = rows[rows.size() - 1 - k];
      const Outcome replay = run_evowalk("evaluate --from " + log + where_of(g, row, population));
      ASSERT_EQ(replay.code, 0) << replay.output;
      EXPECT_CONTAINS(replay.output, "reproduced bit for bit");
    }
  }
  const auto dropped = rows_kept_as(log, evowalk::GenomeKept::kDropped);
  EXPECT_EQ(dropped.empty(), c.policy == "keys");
  if (!dropped.empty()) {
    const auto [g, row] = dropped.front();
    const Outcome refused = run_evowalk("evaluate --from " + log + where_of(g, row, population));
    EXPECT_EQ(refused.code, 2) << refused.output;
    EXPECT_CONTAINS(refused.output, "was not kept");
  }
  if (c.policy != "keys") return;
  // A mean out of the box in the state generation 2 is made from: refused by evaluate --from
  // and by a resume, which leaves the log as it is.
  damage_state(log, 1, 0, -1.0);
  const auto regenerable = rows_kept_as(log, evowalk::GenomeKept::kRegenerable);
  const auto in_two = std::find_if(regenerable.begin(), regenerable.end(),
                                   [](const auto& r) { return r.first == 2; });
  ASSERT_NE(in_two, regenerable.end());
  const Outcome replay =
      run_evowalk("evaluate --from " + log + where_of(2, in_two->second, population));
  EXPECT_EQ(replay.code, 2) << replay.output;
  EXPECT_CONTAINS(replay.output, "algorithm/state of island " +
                                     std::to_string(in_two->second / population) +
                                     " in generation 1");
  EXPECT_CONTAINS(replay.output, c.damaged_mean);
}

INSTANTIATE_TEST_SUITE_P(
    Log, GenomePolicies,
    ::testing::Values(PolicyCase{"openai_es", "keys", "mean is not in the unit box"},
                      PolicyCase{"pgpe", "keys", "mean is not in the unit box"},
                      PolicyCase{"cmaes", "keys", "its mean leaves the unit box"},
                      PolicyCase{"ga", "elites"}, PolicyCase{"openai_es", "elites"}),
    [](const ::testing::TestParamInfo<PolicyCase>& param) {
      return param.param.algorithm + "_" + param.param.policy;
    });

// "keys" with an algorithm that cannot make its genomes again is refused, naming the key.
TEST(GenomePolicy, KeysWithAnAlgorithmThatCannotRegenerateIsRefused) {
  ScratchDir dir;
  const Outcome o = run_evowalk("check " + dir.file("budget.toml", kBudgetJob) +
                                " --set log.genomes=\\\"keys\\\"");
  EXPECT_EQ(o.code, 2) << o.output;
  EXPECT_CONTAINS(o.output, "log.genomes");
  EXPECT_CONTAINS(o.output, "island 0's algorithm \"ga\" cannot");
}

// IPOP-CMA-ES's growing populations spend the budget like any other: it ends in the middle of a
// doubled lambda's update, whose pending genotypes the logged state holds, and a run extended
// from a smaller budget, or run on 3 ranks, has the same bits.
TEST(Budget, IpopEndsInsideARestartAndExtendsWithTheSameBits) {
  ScratchDir dir;
  const std::string job = dir.file("ipop.toml", kIpopJob) + " --set run.evaluations=4500";
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("a"), "OMP_NUM_THREADS=1").code,
            0);
  const auto a = read_all(dir.path("a/ipop/run.h5"));
  const auto evaluations = expect_budget_spent(a, 4500);
  EXPECT_EQ(evaluations.size(), 282u);  // 16 per generation: 4512 after generation 281
  // Both islands have restarted, and an update is under way at the end.
  const std::size_t base = 3 * 4 + 2 + 10, width = base + 4 + 7 * 8 * (4 + 2);
  const auto state = values<double>(a.at("algorithm/state"));
  double pending = 0;
  for (std::size_t island = 0; island < 2; ++island) {
    const double* row = &state[((evaluations.size() - 1) * 2 + island) * width];
    EXPECT_GE(row[base], 1) << "island " << island << " has not restarted";
    pending += row[base + 1];
  }
  EXPECT_GT(pending, 0);
  ASSERT_NO_FATAL_FAILURE(expect_same_bits_on_three_ranks(a, job, dir, "ipop"));
  const std::string out = " --quiet --out " + dir.path("x");
  ASSERT_EQ(run_evowalk("run " + job + out + " --set run.evaluations=4000").code, 0);
  ASSERT_EQ(run_evowalk("run " + job + out).code, 0);
  expect_same_run(a, read_all(dir.path("x/ipop/run.h5")));
}

// `check` says how a budget ends a run and warns where run.generations ends it first; a bad
// budget is refused naming the key; `info` shows the budget and what ended the run; a lower
// budget that a generation before the log's last already spent is refused, the log kept.
TEST(Budget, CheckInfoAndRefusalsSayWhatTheBudgetDoes) {
  ScratchDir dir;
  const std::string job = dir.file("budget.toml", kBudgetJob);
  const Outcome check = run_evowalk("check " + job);
  ASSERT_EQ(check.code, 0) << check.output;
  EXPECT_CONTAINS(check.output, "# budget: run.evaluations = 75; the run ends with the generation");
  EXPECT_CONTAINS(check.output, "generations = 10000000\n");
  EXPECT_CONTAINS(check.output, "evaluations = 75\n");
  EXPECT_FALSE(contains(check.output, "warning")) << check.output;
  const Outcome bound = run_evowalk("check " + job + " --set run.generations=3");
  ASSERT_EQ(bound.code, 0) << bound.output;
  EXPECT_CONTAINS(bound.output,
                  "# warning: run.generations = 3 ends the run before its budget is spent (at "
                  "most 36 evaluations)");
  for (const char* bad : {"-1", "1.5", "\\\"many\\\""}) {
    const Outcome refused = run_evowalk("check " + job + " --set run.evaluations=" + bad);
    EXPECT_EQ(refused.code, 2) << bad;
    EXPECT_CONTAINS(refused.output, "run.evaluations: expected an integer in [0, ");
  }
  const Outcome none = run_evowalk("check " + job + " --set run.evaluations=0");
  ASSERT_EQ(none.code, 0) << none.output;
  EXPECT_FALSE(contains(none.output, "# budget")) << none.output;
  EXPECT_CONTAINS(none.output, "generations = 300\n");

  const std::string out = " --quiet --out " + dir.path("x");
  ASSERT_EQ(run_evowalk("run " + job + out).code, 0);
  const std::string log = dir.path("x/budget/run.h5");
  const Outcome info = run_evowalk("info " + log);
  ASSERT_EQ(info.code, 0) << info.output;
  EXPECT_CONTAINS(info.output,
                  " of a budget of 75 (spent; its last generation is evaluated whole)");
  EXPECT_CONTAINS(info.output, "ended by:     run.evaluations");
  const auto before = read_all(log);
  const Outcome lower = run_evowalk("run " + job + out + " --set run.evaluations=20");
  EXPECT_EQ(lower.code, 2);
  EXPECT_CONTAINS(lower.output,
                  "cannot extend the run to this job: generation 1 of the log "
                  "already brings the evaluations to 22, past run.evaluations = 20");
  expect_same_run(before, read_all(log));
  // A run without a budget extended by one: the budget then decides.
  const std::string plain = " --quiet --out " + dir.path("p");
  ASSERT_EQ(
      run_evowalk("run " + job + plain + " --set run.evaluations=0 --set run.generations=3").code,
      0);
  const Outcome budgeted = run_evowalk("run " + job + " --out " + dir.path("p"));
  ASSERT_EQ(budgeted.code, 0) << budgeted.output;
  EXPECT_CONTAINS(budgeted.output, "resuming");
  expect_same_run(before, read_all(dir.path("p/budget/run.h5")));
}

}  // namespace
