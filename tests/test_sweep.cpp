// Sweeps: the grid and its names, bad definitions, and `evowalk run` of a sweep end to end (the
// layout, groups of ranks, skip and resume, a failing point, --only-point, `info`).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "error.hpp"
#include "job.hpp"
#include "sweep_points.hpp"
#include "test_jobs.hpp"
#include "test_logs.hpp"
#include "test_support.hpp"

namespace {

using evowalk::InputError;
using evowalk::Job;
using evowalk::parse_job;
using evowalk::read_run_info;
using evowalk::sweep_points;
using evowalk::SweepPoint;
using evowalk::testing::error_of;
using evowalk::testing::evowalk_command;
using evowalk::testing::expect_same_run;
using evowalk::testing::generations_in;
using evowalk::testing::kSweep;
using evowalk::testing::mpiexec;
using evowalk::testing::open_for_writing_and_die;
using evowalk::testing::Outcome;
using evowalk::testing::Process;
using evowalk::testing::read_all;
using evowalk::testing::run_evowalk;
using evowalk::testing::ScratchDir;
namespace fs = std::filesystem;

std::string sweep_error(const std::string& text, const std::vector<std::string>& overrides = {}) {
  return error_of([&] {
    const Job job = parse_job(text, "s.toml", overrides);
    sweep_points(job);
  });
}

TEST(SweepGrid, CartesianProductFirstAxisSlowestRepeatFastest) {
  const Job job = parse_job(R"([run]
name = "g"
seed = 40
[sweep]
ga.mutation_rate = [0.01, 0.2]
"islands.topology" = ["full", "none"]
ga.population = [10, 20, 30]
repeats = 2
)",
                            "s.toml");
  ASSERT_TRUE(job.sweep.enabled);
  ASSERT_EQ(job.sweep.axes.size(), 3u);
  EXPECT_EQ(job.sweep.axes[0].key, "ga.mutation_rate");
  EXPECT_EQ(job.sweep.axes[1].key, "islands.topology");
  EXPECT_EQ(job.sweep.axes[2].key, "ga.population");
  const std::vector<SweepPoint> points = sweep_points(job);
  ASSERT_EQ(points.size(), 24u);
  EXPECT_EQ(points[0].dir, "mutation_rate=0.01,topology=full,population=10,repeat=0");
  EXPECT_EQ(points[1].dir, "mutation_rate=0.01,topology=full,population=10,repeat=1");
  EXPECT_EQ(points[2].dir, "mutation_rate=0.01,topology=full,population=20,repeat=0");
  EXPECT_EQ(points[6].dir, "mutation_rate=0.01,topology=none,population=10,repeat=0");
  EXPECT_EQ(points[23].dir, "mutation_rate=0.2,topology=none,population=30,repeat=1");
  for (std::size_t k = 0; k < points.size(); ++k) {
    EXPECT_EQ(points[k].index, static_cast<int>(k));
    EXPECT_FALSE(points[k].job.sweep.enabled);
    EXPECT_EQ(points[k].job.run.seed, 40u + static_cast<unsigned>(points[k].repeat));
    EXPECT_EQ(points[k].job.run.name, "g");
  }
  EXPECT_EQ(points[23].job.config<evowalk::GaPlugin>().mutation_rate, 0.2);
  EXPECT_EQ(points[23].job.island.population, 30);
  EXPECT_EQ(points[23].job.islands.topology, evowalk::Topology::kNone);
  EXPECT_EQ(points[23].parameters[1],
            std::make_pair(std::string("islands.topology"), std::string("\"none\"")));
}

TEST(SweepGrid, RepeatsAloneAndOverridesOfTheSweep) {
  const Job job = parse_job("[sweep]\nrepeats = 3\n", "s.toml");
  const auto points = sweep_points(job);
  ASSERT_EQ(points.size(), 3u);
  EXPECT_EQ(points[2].dir, "repeat=2");
  // --set reaches the sweep table as any other, and the points carry the other overrides.
  const Job set = parse_job("[sweep]\nga.population = [10]\n", "s.toml",
                            {"sweep.ga.population=[6, 8]", "ga.elitism=1", "sweep.repeats=2"});
  const auto p = sweep_points(set);
  ASSERT_EQ(p.size(), 4u);
  EXPECT_EQ(p[3].dir, "population=8,repeat=1");
  EXPECT_EQ(p[3].job.island.elitism, 1);
  // The island-level settings are swept under their newer spelling too, to the same points.
  const Job islands = parse_job("[sweep]\nislands.population = [6, 8]\n", "s.toml");
  const auto q = sweep_points(islands);
  ASSERT_EQ(q.size(), 2u);
  EXPECT_EQ(q[1].dir, "population=8,repeat=0");
  EXPECT_EQ(q[1].job.island.population, 8);
  EXPECT_EQ(resolved_toml(q[1].job), resolved_toml(parse_job("[ga]\npopulation = 8\n", "g")));
}

// Any key may be swept, also one whose table a job at its defaults leaves out of its log.
TEST(SweepGrid, KeysAtTheirDefaultsCanBeSwept) {
  const Job job = parse_job(
      "[sweep]\n\"algorithm.kind\" = [\"ga\", \"random_search\"]\n"
      "\"terrain.kind\" = [\"flat\", \"rough\"]\n",
      "s.toml");
  const auto p = sweep_points(job);
  ASSERT_EQ(p.size(), 4u);
  EXPECT_EQ(p[0].job.algorithm.kind, evowalk::algorithm_kind<evowalk::GaPlugin>());
  EXPECT_EQ(p[3].dir, "algorithm.kind=random_search,terrain.kind=rough,repeat=0");
  EXPECT_EQ(p[3].job.algorithm.kind, evowalk::algorithm_kind<evowalk::RandomSearchPlugin>());
  EXPECT_EQ(p[3].job.eval.terrain.kind, evowalk::TerrainKind::kRough);
}

TEST(SweepGrid, AxesSharingALastNameAreNamedInFull) {
  const Job job = parse_job(
      "[islands]\ncount = 2\n[sweep]\nga.tournament_size = [2, 3]\nislands.tournament_size = [2]\n",
      "s.toml");
  EXPECT_EQ(sweep_points(job)[0].dir, "ga.tournament_size=2,islands.tournament_size=2,repeat=0");
}

TEST(SweepGrid, BadDefinitionsAreRefusedNamingTheKeyOrPoint) {
  EXPECT_CONTAINS(sweep_error("[sweep]\nga.mutaton_rate = [0.1]\n"),
                  "s.toml:2:19: sweep.ga.mutaton_rate: not a key of the job; did you mean "
                  "'ga.mutation_rate'?");
  EXPECT_CONTAINS(sweep_error("[sweep]\nga.population = 10\n"),
                  "sweep.ga.population: expected a non-empty array");
  EXPECT_CONTAINS(sweep_error("[sweep]\nga.population = []\n"),
                  "sweep.ga.population: expected a non-empty array");
  EXPECT_CONTAINS(sweep_error("[sweep]\nga.population = [10, 20, 10]\n"),
                  "sweep.ga.population: the value 10 is listed twice");
  EXPECT_CONTAINS(sweep_error("[sweep]\nrun.seed = [1, 2]\n"),
                  "sweep.run.seed: vary the seed with sweep.repeats");
  EXPECT_CONTAINS(sweep_error("[sweep]\nrun.name = [\"a\", \"b\"]\n"),
                  "sweep.run.name: every point of a sweep shares");
  EXPECT_CONTAINS(sweep_error("[sweep]\nrepeats = 0\n"), "sweep.repeats: expected an integer");
  EXPECT_CONTAINS(sweep_error("sweep = 3\n"), "sweep: expected a table");
  EXPECT_CONTAINS(sweep_error("[sweep]\nga.population = [{a = 1}]\n"),
                  "sweep.ga.population: expected numbers, booleans, strings");
  // A value that is invalid for its key: the point and the key are named.
  const std::string invalid = sweep_error("[ga]\nelitism = 2\n[sweep]\nga.population = [10, 2]\n");
  EXPECT_CONTAINS(invalid, "s.toml: sweep point 1 (population=2,repeat=0) is invalid:");
  EXPECT_CONTAINS(invalid, "ga.population");
  EXPECT_CONTAINS(
      sweep_error("[sweep]\nga.mutation = [\"reset\", \"often\"]\n"),
      "sweep point 1 (mutation=often,repeat=0) is invalid: sweep: ga.mutation=\"often\"");
}

const std::vector<std::string> kPoints = {
    "mutation_rate=0.05,repeat=0", "mutation_rate=0.05,repeat=1", "mutation_rate=0.3,repeat=0",
    "mutation_rate=0.3,repeat=1"};

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(SweepRun, WritesTheJobTheManifestAndOneRunPerPoint) {
  ScratchDir dir;
  const std::string job = dir.file("sw.toml", kSweep);
  const Outcome o = run_evowalk("run " + job + " --out " + dir.path("out"));
  ASSERT_EQ(o.code, 0) << o.output;
  EXPECT_CONTAINS(o.output, "4 point(s) in all: 4 complete, 0 stopped, 0 failed");
  EXPECT_EQ(read_text(dir.path("out/sw/job.toml")), kSweep);
  const std::string manifest = read_text(dir.path("out/sw/manifest.json"));
  EXPECT_CONTAINS(manifest, "\"schema\": \"evowalk-sweep\"");
  for (const auto& point : kPoints) {
    EXPECT_TRUE(fs::exists(dir.path("out/sw/" + point + "/run.h5"))) << point;
    EXPECT_CONTAINS(manifest, "\"path\": \"" + point + "\"");
  }
  const nlohmann::json parsed = nlohmann::json::parse(manifest);
  ASSERT_EQ(parsed["points"].size(), 4u);
  const nlohmann::json& last = parsed["points"][3];
  EXPECT_EQ(last["path"], kPoints[3]);
  EXPECT_EQ(last["parameters"], nlohmann::json({{"ga.mutation_rate", 0.3}}));
  EXPECT_EQ(last["repeat"], 1);
  EXPECT_EQ(last["seed"], 6);
  EXPECT_EQ(last["status"], "complete");
  EXPECT_EQ(last["generations"], 3);
  EXPECT_EQ(last["evaluations"],
            read_run_info(dir.path("out/sw/" + kPoints[3] + "/run.h5")).evaluations);
  EXPECT_EQ(parsed["keys"], nlohmann::json({"ga.mutation_rate"}));
  const Outcome info = run_evowalk("info " + dir.path("out/sw"));
  ASSERT_EQ(info.code, 0) << info.output;
  EXPECT_CONTAINS(info.output, "sweep sw: 4 points");
  EXPECT_CONTAINS(info.output, "4 complete");
  EXPECT_CONTAINS(info.output, "3/3");
  // A point's log is that of the single run of its job: it does not depend on the sweep.
  const Outcome single =
      run_evowalk("run " + dir.file("one.toml", kSweep.substr(0, kSweep.find("[sweep]"))) +
                  " --quiet --set ga.mutation_rate=0.3 --set run.seed=6 --out " + dir.path("one"));
  ASSERT_EQ(single.code, 0) << single.output;
  expect_same_run(read_all(dir.path("one/sw/run.h5")),
                  read_all(dir.path("out/sw/mutation_rate=0.3,repeat=1/run.h5")));
  // Run again: everything is complete, nothing runs.
  const Outcome again = run_evowalk("run " + job + " --out " + dir.path("out"));
  ASSERT_EQ(again.code, 0) << again.output;
  EXPECT_CONTAINS(again.output, "complete already");
  EXPECT_CONTAINS(again.output, "4 complete");
}

// Six points of the same estimated cost: the first runs all 20 of its generations, the other
// five end after generation 0 (their thresholds are below any fitness).
const std::string kUnevenSweep = R"([run]
name = "uneven"
seed = 4
generations = 20

[ga]
population = 6
elitism = 1

[sim]
max_time = 3.0
progress_window = 0.0

[sweep]
run.fitness_threshold = [2.0, -1.0, -2.0, -3.0, -4.0, -5.0]
)";

// Groups take the next point when they finish one: on 2 ranks the group that took the long point
// runs it alone while the other runs the five short ones (handing them out in turn, as a static
// assignment of equal estimates does, would give the first group three of them).
TEST(SweepRun, AGroupTakesTheNextPointWhenItFinishesOne) {
  ScratchDir dir;
  const std::string job = dir.file("uneven.toml", kUnevenSweep);
  const Outcome o = run_evowalk("run " + job + " --out " + dir.path("out"),
                                "OMP_NUM_THREADS=1 " + mpiexec(2) + " --tag-output");
  ASSERT_EQ(o.code, 0) << o.output;
  EXPECT_CONTAINS(o.output, "6 point(s) in all: 6 complete");
  // "[1,R]<stderr>:evowalk: point K of 6 (...)": the rank that ran point K.
  std::map<int, int> rank_of;
  std::istringstream lines(o.output);
  for (std::string line; std::getline(lines, line);) {
    int rank = -1;
    int point = -1;
    if (std::sscanf(line.c_str(), "[1,%d]<stderr>:evowalk: point %d of", &rank, &point) == 2) {
      rank_of[point] = rank;
    }
  }
  ASSERT_EQ(rank_of.size(), 6u) << o.output;
  for (int k = 2; k < 6; ++k) EXPECT_EQ(rank_of[k], rank_of[1]) << "point " << k;
  EXPECT_NE(rank_of[0], rank_of[1]) << o.output;
  const nlohmann::json manifest =
      nlohmann::json::parse(read_text(dir.path("out/uneven/manifest.json")));
  EXPECT_EQ(manifest["points"][0]["generations"], 20);
  for (int k = 1; k < 6; ++k) EXPECT_EQ(manifest["points"][k]["generations"], 1);
}

TEST(SweepRun, SummaryAndInfoAsJsonListEveryPoint) {
  ScratchDir dir;
  const std::string job = dir.file("sw.toml", kSweep);
  const std::string file = dir.path("summary.json");
  const Outcome o =
      run_evowalk("run " + job + " --quiet --out " + dir.path("out") + " --summary-json " + file);
  ASSERT_EQ(o.code, 0) << o.output;
  const nlohmann::json s = nlohmann::json::parse(read_text(file));
  EXPECT_EQ(s["kind"], "sweep");
  EXPECT_EQ(s["path"], dir.path("out/sw"));
  EXPECT_EQ(s["points"], 4);
  EXPECT_EQ(s["complete"], 4);
  EXPECT_EQ(s["failed"], 0);
  EXPECT_EQ(s["left"], 0);
  EXPECT_EQ(s["ranks"], 1);
  EXPECT_EQ(s["ranks_per_run"], 1);
  EXPECT_GT(s["wall_seconds"].get<double>(), 0);
  EXPECT_GE(s["point_seconds"].get<double>(), 0);

  const Outcome info = run_evowalk("info --json " + dir.path("out/sw"));
  ASSERT_EQ(info.code, 0) << info.output;
  const nlohmann::json i = nlohmann::json::parse(info.output);
  EXPECT_EQ(i["kind"], "sweep");
  EXPECT_EQ(i["name"], "sw");
  EXPECT_EQ(i["totals"], nlohmann::json({{"complete", 4}}));
  ASSERT_EQ(i["points"].size(), kPoints.size());
  for (std::size_t k = 0; k < kPoints.size(); ++k) {
    const nlohmann::json& point = i["points"][k];
    const evowalk::RunInfo logged = read_run_info(dir.path("out/sw/" + kPoints[k] + "/run.h5"));
    EXPECT_EQ(point["index"], k);
    EXPECT_EQ(point["dir"], kPoints[k]);
    EXPECT_EQ(point["status"], "complete");
    EXPECT_EQ(point["generations"], 3);
    EXPECT_EQ(point["planned_generations"], 3);
    EXPECT_EQ(point["evaluations"], logged.evaluations);
    EXPECT_EQ(point["best_fitness"].get<double>(), logged.best_fitness);
    EXPECT_EQ(point["error"], "");
  }
}

// A sweep over the population at one budget of evaluations: every point spends it (within a
// generation of its own size), info shows what each spent of it, and raising the budget extends
// every point as if it had been asked for from the start.
TEST(SweepRun, EveryPointSpendsTheBudgetAndARaisedBudgetExtendsThemAll) {
  ScratchDir dir;
  const std::string job =
      dir.file("sw.toml", kSweep) +
      " --set sweep.ga.population=[4,9] --set sweep.repeats=1 --set run.generations=100";
  const std::string budget = " --set run.evaluations=40";
  ASSERT_EQ(run_evowalk("run " + job + budget + " --quiet --out " + dir.path("out")).code, 0);
  const Outcome info = run_evowalk("info --json " + dir.path("out/sw"));
  ASSERT_EQ(info.code, 0) << info.output;
  const nlohmann::json points = nlohmann::json::parse(info.output)["points"];
  ASSERT_EQ(points.size(), 4u);
  for (const nlohmann::json& point : points) {
    SCOPED_TRACE(point["dir"].get<std::string>());
    EXPECT_EQ(point["evaluation_budget"], 40);
    const evowalk::RunInfo logged =
        read_run_info(dir.path("out/sw/") + point["dir"].get<std::string>() + "/run.h5");
    EXPECT_GE(logged.evaluations, 40);
    EXPECT_LT(logged.evaluations - logged.generation_evaluations.back(), 40);
    EXPECT_EQ(point["evaluations"], logged.evaluations);
  }
  const Outcome table = run_evowalk("info " + dir.path("out/sw"));
  EXPECT_CONTAINS(table.output, "/40 ");
  const Outcome more =
      run_evowalk("run " + job + " --quiet --set run.evaluations=70 --out " + dir.path("out"));
  ASSERT_EQ(more.code, 0) << more.output;
  ASSERT_EQ(
      run_evowalk("run " + job + " --quiet --set run.evaluations=70 --out " + dir.path("ref")).code,
      0);
  for (const nlohmann::json& point : points) {
    const std::string log = "/sw/" + point["dir"].get<std::string>() + "/run.h5";
    expect_same_run(read_all(dir.path("ref") + log), read_all(dir.path("out") + log));
  }
}

// R = 1, 2, 3 ranks with 1 and 2 ranks per run: whichever group runs a point, its log is the same.
TEST(SweepRun, PointLogsDoNotDependOnRanksOrGroups) {
  ScratchDir dir;
  const std::string job = dir.file("sw.toml", kSweep);
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("serial")).code, 0);
  for (const auto& [ranks, per_run] :
       std::vector<std::pair<int, int>>{{1, 1}, {2, 1}, {2, 2}, {3, 1}, {3, 2}}) {
    std::string name = "r";
    name += std::to_string(ranks);
    name += "g";
    name += std::to_string(per_run);
    SCOPED_TRACE(name);
    std::string env = "OMP_NUM_THREADS=1 ";
    env += mpiexec(ranks);
    const Outcome o =
        run_evowalk("run " + job + " --quiet --set sweep.ranks_per_run=" + std::to_string(per_run) +
                        " --out " + dir.path(name),
                    env);
    ASSERT_EQ(o.code, 0) << o.output;
    for (const auto& point : kPoints) {
      SCOPED_TRACE(point);
      expect_same_run(read_all(dir.path("serial/sw/" + point + "/run.h5")),
                      read_all(dir.path(name + "/sw/" + point + "/run.h5")));
    }
  }
}

// Generations logged by all the points of the sweep in `sweep_dir` together.
std::int64_t generations_logged(const std::string& sweep_dir) {
  std::int64_t sum = 0;
  for (const auto& point : kPoints) sum += generations_in(sweep_dir + "/" + point + "/run.h5");
  return sum;
}

// What a complete point's log file is: its inode, its modification time and its bytes. A point
// skipped as complete leaves all three as they were.
struct FileState {
  ino_t inode = 0;
  std::int64_t mtime_ns = 0;
  std::string bytes;
  bool operator==(const FileState&) const = default;
};

FileState file_state(const std::string& path) {
  struct stat st {};
  EXPECT_EQ(::stat(path.c_str(), &st), 0) << path;
  std::ifstream in(path, std::ios::binary);
  return {st.st_ino, std::int64_t{st.st_mtim.tv_sec} * 1000000000 + st.st_mtim.tv_nsec,
          std::string(std::istreambuf_iterator<char>(in), {})};
}

// The points whose logs are complete (and closed), with their files as they are now.
std::map<std::string, FileState> complete_points(const std::string& sweep_dir) {
  std::map<std::string, FileState> complete;
  for (const auto& point : kPoints) {
    const std::string log = sweep_dir + "/" + point + "/run.h5";
    if (!fs::exists(log)) continue;
    const evowalk::RunInfo info = read_run_info(log);
    if (info.status == "complete" && !info.left_open) complete[point] = file_state(log);
  }
  return complete;
}

// A sweep killed (kill -9) at several moments and run again each time ends as an uninterrupted
// one: its partial points resume, and the points complete before a launch are skipped, their
// logs left untouched. The kills come after so many generations logged, whatever the speed of
// the machine: four 8-generation points, 6 more generations logged before each kill, so that
// points are complete, partial and not yet begun when the next launch comes.
TEST(SweepRun, AKilledSweepResumesItsPartialPointsAndSkipsCompleteOnes) {
  ScratchDir dir;
  const std::string job = dir.file("sw.toml", kSweep) + " --set run.generations=8";
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("ref")).code, 0);
  const std::string sweep = dir.path("k/sw");
  // exec: the kill goes to evowalk itself. Not --quiet: it says which points it skips.
  const std::string command =
      evowalk_command("run " + job + " --out " + dir.path("k"), "exec env OMP_NUM_THREADS=1");
  std::int64_t logged = 0;
  std::map<std::string, FileState> complete;
  for (int kill = 0; kill < 4; ++kill) {
    SCOPED_TRACE("kill " + std::to_string(kill) + " after " + std::to_string(logged) +
                 " generations");
    Process run({command});
    ASSERT_TRUE(evowalk::testing::wait_until(
        [&] {
          run.drain();
          return run.exited() || generations_logged(sweep) >= logged + 6;
        },
        180))
        << run.output();
    ASSERT_FALSE(run.exited()) << "ended before the kill: " << run.output();
    run.signal(SIGKILL);
    const Outcome o = run.wait(60);
    ASSERT_EQ(o.code, -1) << "not ended by the kill: " << o.output;
    if (!complete.empty()) {
      EXPECT_CONTAINS(o.output,
                      std::to_string(complete.size()) + " point(s) complete already, skipped");
    }
    // The points complete before this launch were not written again.
    const std::map<std::string, FileState> now = complete_points(sweep);
    for (const auto& [point, state] : complete) {
      ASSERT_TRUE(now.count(point)) << point << " is no longer complete";
      EXPECT_TRUE(now.at(point) == state) << point << " was written again";
    }
    complete = now;
    const std::int64_t total = generations_logged(sweep);
    EXPECT_GE(total, logged + 6);
    logged = total;
  }
  ASSERT_GE(complete.size(), 2u);
  ASSERT_LT(complete.size(), kPoints.size());
  const Outcome info = run_evowalk("info " + sweep);
  EXPECT_EQ(info.code, 0) << info.output;
  const Outcome last = run_evowalk("run " + job + " --out " + dir.path("k"));
  ASSERT_EQ(last.code, 0) << last.output;
  EXPECT_CONTAINS(last.output,
                  std::to_string(complete.size()) + " point(s) complete already, skipped");
  for (const auto& [point, state] : complete) {
    EXPECT_TRUE(file_state(sweep + "/" + point + "/run.h5") == state)
        << point << " was written again";
  }
  for (const auto& point : kPoints) {
    SCOPED_TRACE(point);
    expect_same_run(read_all(dir.path("ref/sw/" + point + "/run.h5")),
                    read_all(sweep + "/" + point + "/run.h5"));
  }
}

// A point killed after its log said "complete" but before the file was closed is not complete:
// `info` calls it interrupted and the next launch closes its log, which h5py could not open.
TEST(SweepRun, APointLogLeftOpenByAKilledWriterIsClosedByTheNextLaunch) {
  ScratchDir dir;
  const std::string job = dir.file("sw.toml", kSweep);
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("out")).code, 0);
  const std::string log = dir.path("out/sw/" + kPoints[2] + "/run.h5");
  const auto before = read_all(log);
  open_for_writing_and_die(log);
  const Outcome info = run_evowalk("info " + dir.path("out/sw"));
  EXPECT_EQ(info.code, 0) << info.output;
  EXPECT_CONTAINS(info.output, "3 complete");
  EXPECT_CONTAINS(info.output, "1 interrupted");
  const Outcome again = run_evowalk("run " + job + " --out " + dir.path("out"));
  ASSERT_EQ(again.code, 0) << again.output;
  EXPECT_CONTAINS(again.output, "3 point(s) complete already");
  expect_same_run(before, read_all(log));
}

TEST(SweepRun, AFailingPointIsMarkedFailedAndTheOthersGoOn) {
  ScratchDir dir;
  const std::string job = dir.file("sw.toml", kSweep);
  fs::create_directories(dir.path("out/sw/" + kPoints[1]));
  dir.file("out/sw/" + kPoints[1] + "/run.h5", "not a log");
  const Outcome o = run_evowalk("run " + job + " --out " + dir.path("out"));
  EXPECT_EQ(o.code, 1) << o.output;
  EXPECT_CONTAINS(o.output, "3 complete, 0 stopped, 1 failed");
  EXPECT_CONTAINS(o.output, "(mutation_rate=0.05,repeat=1): failed:");
  const std::string manifest = read_text(dir.path("out/sw/manifest.json"));
  EXPECT_CONTAINS(manifest, "\"status\": \"failed\"");
  EXPECT_CONTAINS(manifest, "not an HDF5 file");
  const Outcome info = run_evowalk("info " + dir.path("out/sw"));
  EXPECT_CONTAINS(info.output, "3 complete, 1 failed");
  EXPECT_CONTAINS(info.output, "not an HDF5 file");
  EXPECT_EQ(read_text(dir.path("out/sw/" + kPoints[1] + "/run.h5")), "not a log");  // kept
}

TEST(SweepRun, OnlyPointRunsOnePointAndChecksItsIndex) {
  ScratchDir dir;
  const std::string job = dir.file("sw.toml", kSweep);
  const Outcome o = run_evowalk("run " + job + " --only-point 2 --out " + dir.path("out"));
  ASSERT_EQ(o.code, 0) << o.output;
  EXPECT_CONTAINS(o.output, "1 point(s) run: 1 complete");
  EXPECT_TRUE(fs::exists(dir.path("out/sw/" + kPoints[2] + "/run.h5")));
  EXPECT_FALSE(fs::exists(dir.path("out/sw/" + kPoints[0])));
  EXPECT_CONTAINS(run_evowalk("info " + dir.path("out/sw")).output, "1 complete, 3 pending");
  const Outcome bad = run_evowalk("run " + job + " --only-point 4 --out " + dir.path("out"));
  EXPECT_EQ(bad.code, 2);
  EXPECT_CONTAINS(bad.output, "--only-point 4: the sweep has 4 points, numbered 0 to 3");
  const Outcome single = run_evowalk("run " + dir.file("one.toml", "[run]\nname = \"one\"\n") +
                                     " --only-point 0 --out " + dir.path("out"));
  EXPECT_EQ(single.code, 2);
  EXPECT_CONTAINS(single.output, "has no [sweep] table");
  EXPECT_EQ(run_evowalk("check " + job + " --count-points").output, "4\n");
}

// Groups larger than a point's island count are fine: evaluations are dealt out one by one.
TEST(SweepRun, MoreRanksPerRunThanIslandsGiveTheSameBits) {
  ScratchDir dir;
  const std::string job = dir.file("sw.toml", kSweep);
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("ref")).code, 0);
  const Outcome o =
      run_evowalk("run " + job + " --quiet --set sweep.ranks_per_run=3 --out " + dir.path("out"),
                  "OMP_NUM_THREADS=1 " + mpiexec(3));
  ASSERT_EQ(o.code, 0) << o.output;
  for (const auto& point : kPoints) {
    expect_same_run(read_all(dir.path("ref/sw/" + point + "/run.h5")),
                    read_all(dir.path("out/sw/" + point + "/run.h5")));
  }
}

// SIGTERM stops a sweep gracefully within the point in progress: that point is marked stopped
// with what it had logged, the launch exits 0, and the next launch resumes it (keeping its logged
// generations as they were) and runs the rest, with the bits of an uninterrupted sweep.
TEST(SweepRun, SigtermStopsTheSweepResumably) {
  ScratchDir dir;
  const std::string job = dir.file("sw.toml", kSweep) + " --set run.generations=12";
  ASSERT_EQ(run_evowalk("run " + job + " --quiet --out " + dir.path("ref")).code, 0);
  const std::string sweep = dir.path("s/sw");
  // Three generations into the first point: far from its end (12), so the stop falls within it.
  std::int64_t at_signal = 0;
  const Outcome stopped = evowalk::testing::signal_when(
      evowalk_command("run " + job + " --out " + dir.path("s"), "exec env OMP_NUM_THREADS=1"),
      [&] { return (at_signal = generations_logged(sweep)) >= 3; }, SIGTERM);
  EXPECT_EQ(stopped.code, 0) << stopped.output;
  EXPECT_CONTAINS(stopped.output, "1 stopped");
  EXPECT_CONTAINS(run_evowalk("info " + sweep).output, "stopped");
  std::map<std::string, std::pair<std::int64_t, evowalk::testing::Log>> partial;
  for (const auto& point : kPoints) {
    const std::string log = sweep + "/" + point + "/run.h5";
    if (!fs::exists(log)) continue;
    const evowalk::RunInfo info = read_run_info(log);
    if (info.status == "stopped") partial[point] = {info.generations, read_all(log)};
  }
  ASSERT_EQ(partial.size(), 1u) << stopped.output;
  EXPECT_GE(generations_logged(sweep), at_signal);
  const Outcome resumed = run_evowalk("run " + job + " --out " + dir.path("s"));
  ASSERT_EQ(resumed.code, 0) << resumed.output;
  for (const auto& point : kPoints) {
    SCOPED_TRACE(point);
    const auto final_log = read_all(sweep + "/" + point + "/run.h5");
    expect_same_run(read_all(dir.path("ref/sw/" + point + "/run.h5")), final_log);
    if (partial.count(point)) {
      evowalk::testing::expect_generations_kept(partial.at(point).second, partial.at(point).first,
                                                final_log);
    }
  }
}

}  // namespace
