#include "memory.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "error.hpp"
#include "job.hpp"
#include "test_support.hpp"
#include "text.hpp"

namespace evowalk {
namespace {

namespace fs = std::filesystem;
using testing::error_of;
using testing::Outcome;
using testing::run_evowalk;
using testing::ScratchDir;

const std::string kJobs = std::string(EVOWALK_SOURCE_DIR) + "/jobs/";
const std::string kSphere = kJobs + "cmaes_sphere.toml";
const std::string kMapElites = kJobs + "map_elites.toml";
constexpr double kGiB = 1024.0 * 1024 * 1024;

// The job `path` with `overrides`, as check and run read it.
Job job_with(const std::string& path, const std::vector<std::string>& overrides) {
  return load_job(path, overrides);
}

// The bytes of the term called `name` (0 if the estimate has none).
double term(const MemoryEstimate& estimate, const std::string& name) {
  for (const MemoryTerm& t : estimate.terms) {
    if (t.name == name) return t.bytes;
  }
  return 0;
}

const std::string kCovariance = "algorithm states (CMA-ES covariance and its decomposition)";
const std::string kSeparable = "algorithm states (separable CMA-ES)";
const std::string kArchives = "MAP-Elites archives";
const std::string kScenarios = "scenario results";
const std::string kPopulations = "populations and results";

MemoryEstimate sphere(int genes, bool separable, int islands = 1) {
  return estimate_memory(job_with(kSphere, {cat("task.dimension=", genes),
                                            cat("cmaes.separable=", separable ? "true" : "false"),
                                            cat("islands.count=", islands)}),
                         1, 1);
}

// The memory limit's variable, unset for the test and restored after it.
class MemoryLimitVariable : public ::testing::Test {
 protected:
  void SetUp() override {
    if (const char* set = std::getenv(kMemoryLimitVariable)) saved_ = set;
    unsetenv(kMemoryLimitVariable);
  }
  void TearDown() override {
    if (saved_.empty()) {
      unsetenv(kMemoryLimitVariable);
    } else {
      setenv(kMemoryLimitVariable, saved_.c_str(), 1);
    }
  }
  std::string saved_;
};

TEST(MemoryEstimate, FullCovarianceGrowsAsTheSquareOfTheGenes) {
  const double small = term(sphere(1000, false), kCovariance);
  const double large = term(sphere(2000, false), kCovariance);
  ASSERT_GT(small, 0);
  EXPECT_NEAR(large / small, 4.0, 0.05);
  // C, B, C^{-1/2}, the decomposition's copy and the logged triangle's copies: 7 n x n of
  // doubles for one island, each more island 6 more.
  EXPECT_NEAR(small / (1000.0 * 1000 * 8), 7.0, 0.5);
  const double islands = term(sphere(1000, false, 4), kCovariance);
  EXPECT_NEAR((islands - small) / (3 * 1000.0 * 1000 * 8), 6.0, 0.5);
  EXPECT_EQ(sphere(2000, false).largest().name, kCovariance);
}

TEST(MemoryEstimate, SeparableCmaesGrowsLinearlyInTheGenes) {
  const double small = term(sphere(10000, true), kSeparable);
  const double large = term(sphere(20000, true), kSeparable);
  ASSERT_GT(small, 0);
  EXPECT_NEAR(large / small, 2.0, 0.05);
  EXPECT_EQ(term(sphere(10000, true), kCovariance), 0);
  // The issue's 100,000 genes: hundreds of GiB as a full covariance, a few MiB separable.
  EXPECT_GT(sphere(100000, false).total(), 400 * kGiB);
  EXPECT_LT(term(sphere(100000, true), kSeparable), 0.1 * kGiB);
}

TEST(MemoryEstimate, ArchivesGrowWithCellsAndIslands) {
  const auto archives = [](const std::string& bins, int islands) {
    return term(estimate_memory(job_with(kMapElites, {"map_elites.bins=" + bins,
                                                      cat("islands.count=", islands)}),
                                1, 1),
                kArchives);
  };
  const double small = archives("[10, 10]", 10);
  ASSERT_GT(small, 0);
  EXPECT_NEAR(archives("[100, 100]", 10) / small, 100, 2);
  EXPECT_NEAR(archives("[100, 100]", 1000) / archives("[100, 100]", 10), 100, 2);
  // The issue's 100 x 100 cells on 1,000 islands: 2.2 GiB of archives per generation (30
  // doubles a cell), which the run holds some 7 times.
  const MemoryEstimate issue = estimate_memory(
      job_with(kMapElites, {"map_elites.bins=[100, 100]", "islands.count=1000"}), 1, 1);
  EXPECT_EQ(issue.largest().name, kArchives);
  EXPECT_NEAR(term(issue, kArchives) / (1000 * 10000 * 30 * 8.0), 7, 0.5);
}

TEST(MemoryEstimate, ScenarioResultsGrowWithScenariosTimesWalkers) {
  const auto scenarios = [](int count, int islands) {
    return term(estimate_memory(job_with(kJobs + "quickstart.toml",
                                         {cat("scenarios.count=", count),
                                          cat("islands.count=", islands), "ga.population=10"}),
                                1, 1),
                kScenarios);
  };
  const double small = scenarios(10, 10);
  ASSERT_GT(small, 0);
  EXPECT_NEAR(scenarios(100, 10) / small, 10, 0.2);
  EXPECT_NEAR(scenarios(100, 100) / scenarios(100, 10), 10, 0.2);
  EXPECT_EQ(scenarios(1, 10), 0);
  // The issue's 10,000 scenarios of 1,000 walkers: 1.9 GiB of results per generation.
  const MemoryEstimate issue =
      estimate_memory(job_with(kJobs + "quickstart.toml",
                               {"scenarios.count=10000", "islands.count=100", "ga.population=10"}),
                      1, 1);
  EXPECT_EQ(issue.largest().name, kScenarios);
  EXPECT_GT(issue.total(), 6 * 1.8 * kGiB);
}

TEST(MemoryEstimate, PopulationsGrowWithWalkersAndGenes) {
  const auto populations = [](int islands, int genes) {
    return term(estimate_memory(job_with(kSphere, {"algorithm.kind=\"ga\"", "ga.elitism=2",
                                                   cat("islands.count=", islands),
                                                   cat("task.dimension=", genes)}),
                                1, 1),
                kPopulations);
  };
  EXPECT_NEAR(populations(1000, 10) / populations(100, 10), 10, 0.2);
  EXPECT_NEAR(populations(100, 10000) / populations(100, 5000), 2, 0.05);
}

TEST(MemoryEstimate, TotalIsTheSumAndTheLargestTermIsNamedWithItsRemedy) {
  const MemoryEstimate e = sphere(5000, false);
  double sum = 0;
  for (const MemoryTerm& t : e.terms) sum += t.bytes;
  EXPECT_EQ(e.total(), sum);
  EXPECT_EQ(e.largest().name, kCovariance);
  EXPECT_NE(e.largest().remedy.find("cmaes.separable = true"), std::string::npos);
  // A tiny job is mostly the program itself.
  EXPECT_EQ(sphere(10, false).largest().name, "the program and its libraries");
}

TEST(MemoryEstimate, RefusalNamesEstimateLimitLargestTermAndRemedy) {
  const MemoryEstimate e = sphere(5000, false);
  const MemoryLimit limit{1e9, "a test's limit"};
  const std::string message = error_of([&] { check_memory(e, limit, "job.toml"); });
  EXPECT_CONTAINS(message, "job.toml: needs an estimated ");
  EXPECT_CONTAINS(message, "more than the limit of 953.7 MiB (a test's limit)");
  EXPECT_CONTAINS(message, "the largest part is " + kCovariance);
  EXPECT_CONTAINS(message, "set cmaes.separable = true");
  EXPECT_NO_THROW(check_memory(e, {e.total(), "exactly"}, "job.toml"));
}

TEST(MemoryEstimate, BytesAreFormattedInBinaryUnits) {
  EXPECT_EQ(format_bytes(512), "512 bytes");
  EXPECT_EQ(format_bytes(1536), "1.5 KiB");
  EXPECT_EQ(format_bytes(24 * 1024 * 1024), "24.0 MiB");
  EXPECT_EQ(format_bytes(1.25 * kGiB), "1.2 GiB");
  EXPECT_EQ(format_bytes(3 * 1024 * kGiB), "3.0 TiB");
}

TEST_F(MemoryLimitVariable, LimitIsAShareOfThisMachineAtMostTheCap) {
  const MemoryLimit one = memory_limit(1);
  const MemoryLimit four = memory_limit(4);
  EXPECT_GT(one.bytes, 0);
  EXPECT_LE(one.bytes, kMemoryCapBytes);
  EXPECT_LE(four.bytes, one.bytes);
  if (one.bytes < kMemoryCapBytes) {
    EXPECT_NEAR(four.bytes, one.bytes / 4, 1);
    EXPECT_CONTAINS(one.source, "80% of ");
    EXPECT_CONTAINS(four.source, "shared by 4 ranks on this node");
  }
}

TEST_F(MemoryLimitVariable, VariableReplacesTheLimitAndIsChecked) {
  setenv(kMemoryLimitVariable, "1e6", 1);
  const MemoryLimit set = memory_limit(8);
  EXPECT_EQ(set.bytes, 1e6);
  EXPECT_EQ(set.source, "EVOWALK_MEMORY_LIMIT_BYTES=1e6");
  for (const char* bad : {"", "lots", "-5", "0", "1e6x", "inf"}) {
    setenv(kMemoryLimitVariable, bad, 1);
    EXPECT_CONTAINS(error_of([] { memory_limit(1); }),
                    "EVOWALK_MEMORY_LIMIT_BYTES: expected a positive number of bytes");
  }
}

TEST(MemoryEstimate, SweepTakesItsLargestPoint) {
  ScratchDir dir;
  const std::string job = dir.file("sweep.toml", R"([task]
kind = "sphere"
dimension = 10
[algorithm]
kind = "cmaes"
[ga]
elitism = 0
[sweep]
"task.dimension" = [10, 3000, 100]
)");
  const SweepMemory m = estimate_sweep_memory(load_job(job), 1, 1);
  EXPECT_EQ(m.point, 1);
  EXPECT_EQ(m.dir, "dimension=3000,repeat=0");
  EXPECT_EQ(m.estimate.largest().name, kCovariance);
}

// End to end, through the binary. The refused jobs need far more than any machine has, or the
// limit is set by the variable, so that they are refused alike everywhere.

TEST(MemoryCheck, FullCovarianceOfTheIssueIsRefusedNamingTheWayOut) {
  const Outcome o = run_evowalk("check " + kSphere + " --set task.dimension=100000");
  EXPECT_EQ(o.code, 2) << o.output;
  EXPECT_CONTAINS(o.output, "needs an estimated ");
  EXPECT_CONTAINS(o.output, "the largest part is " + kCovariance);
  EXPECT_CONTAINS(o.output, "cmaes.separable = true");
  EXPECT_EQ(o.output.find("valid; sweep points"), std::string::npos) << o.output;
  const Outcome separable =
      run_evowalk("check " + kSphere + " --set task.dimension=100000 --set cmaes.separable=true");
  EXPECT_EQ(separable.code, 0) << separable.output;
  EXPECT_CONTAINS(separable.output, "# memory per rank: ");
}

TEST(MemoryCheck, ArchivesOfTheIssueAreRefusedNamingTheArchive) {
  // 2.2 GiB of archives a generation: refused under a limit of 8 GB, as on a 10 GB machine.
  const std::string issue = "check " + kMapElites + " --set map_elites.bins=[100,100] ";
  const Outcome o =
      run_evowalk(issue + "--set islands.count=1000", "EVOWALK_MEMORY_LIMIT_BYTES=8e9");
  EXPECT_EQ(o.code, 2) << o.output;
  EXPECT_CONTAINS(o.output, "(EVOWALK_MEMORY_LIMIT_BYTES=8e9)");
  EXPECT_CONTAINS(o.output, "the largest part is MAP-Elites archives");
  EXPECT_CONTAINS(o.output, "fewer map_elites.bins cells (10000 now) or fewer islands");
  EXPECT_EQ(run_evowalk(issue + "--set islands.count=10", "EVOWALK_MEMORY_LIMIT_BYTES=8e9").code,
            0);
  // 40,000 islands: 600 GiB, above the cap wherever it runs.
  const Outcome capped = run_evowalk(issue + "--set islands.count=40000");
  EXPECT_EQ(capped.code, 2) << capped.output;
  EXPECT_CONTAINS(capped.output, "MAP-Elites archives");
}

TEST(MemoryCheck, CheckPrintsTheEstimateAndCountPointsStaysANumber) {
  const Outcome o = run_evowalk("check " + kSphere);
  EXPECT_EQ(o.code, 0) << o.output;
  EXPECT_CONTAINS(o.output, "# memory per rank: ");
  EXPECT_CONTAINS(o.output, " estimated (largest: ");
  EXPECT_CONTAINS(o.output, "# memory terms: populations and results ");
  // The comment lines come before the resolved job, which starts at [run].
  EXPECT_LT(o.output.find("# memory per rank"), o.output.find("[run]"));
  EXPECT_EQ(run_evowalk("check " + kSphere + " --count-points").output, "1\n");
  const Outcome sweep = run_evowalk("check " + kJobs + "tiny_sweep.toml");
  EXPECT_EQ(sweep.code, 0) << sweep.output;
  EXPECT_CONTAINS(sweep.output, ", the most of any point; limit ");
  EXPECT_EQ(run_evowalk("check " + kJobs + "tiny_sweep.toml --count-points").output, "8\n");
}

TEST(MemoryCheck, RunOfARefusedJobCreatesNothing) {
  ScratchDir dir;
  const std::string out = dir.path("out");
  const Outcome o = run_evowalk("run " + kSphere + " --set task.dimension=100000 --out " + out);
  EXPECT_EQ(o.code, 2) << o.output;
  EXPECT_CONTAINS(o.output, "cmaes.separable = true");
  EXPECT_FALSE(fs::exists(out));
  // A sweep, refused for its largest point.
  const std::string sweep = dir.file("sweep.toml", R"([run]
name = "big"
[task]
kind = "sphere"
[algorithm]
kind = "cmaes"
[ga]
elitism = 0
[sweep]
"task.dimension" = [10, 100000]
)");
  const Outcome s = run_evowalk("run " + sweep + " --out " + out);
  EXPECT_EQ(s.code, 2) << s.output;
  EXPECT_CONTAINS(s.output, "sweep point 1 (dimension=100000,repeat=0)");
  EXPECT_FALSE(fs::exists(out));
  // The limit of the variable refuses what fits any machine.
  const Outcome small =
      run_evowalk("run " + kSphere + " --out " + out, "EVOWALK_MEMORY_LIMIT_BYTES=1000000");
  EXPECT_EQ(small.code, 2) << small.output;
  EXPECT_CONTAINS(small.output, "the program and its libraries");
  EXPECT_FALSE(fs::exists(out));
}

TEST(MemoryCheck, InfoJsonHoldsTheEstimateOfTheLoggedJob) {
  ScratchDir dir;
  const std::string out = dir.path("out");
  const Outcome ran = run_evowalk("run " + kSphere +
                                  " --quiet --set run.generations=2 --set task.dimension=1000 "
                                  "--set parallel.threads=1 --out " +
                                  out);
  ASSERT_EQ(ran.code, 0) << ran.output;
  const Outcome info = run_evowalk("info --json " + out + "/cmaes_sphere/run.h5 2>/dev/null");
  ASSERT_EQ(info.code, 0) << info.output;
  const auto json = nlohmann::json::parse(info.output);
  EXPECT_EQ(json["kind"], "run");  // the keys before it are unchanged
  EXPECT_EQ(json["genes"], 1000);
  const auto& memory = json["memory_estimate"];
  ASSERT_TRUE(memory.is_object()) << info.output;
  EXPECT_EQ(memory["largest"], kCovariance);
  EXPECT_EQ(memory["threads"], 1);
  EXPECT_EQ(memory["ranks"], 1);
  const Job job = job_with(kSphere, {"task.dimension=1000"});
  const MemoryEstimate expected = estimate_memory(job, 1, 1);
  EXPECT_NEAR(memory["bytes"].get<double>(), expected.total(), 1);
  EXPECT_NEAR(memory["terms"][kCovariance].get<double>(), term(expected, kCovariance), 1);
}

TEST(MemoryCheck, InfoJsonOfASweepHoldsItsLargestPoint) {
  ScratchDir dir;
  const std::string job = dir.file("sweep.toml", R"([run]
name = "s"
generations = 2
[task]
kind = "sphere"
[algorithm]
kind = "cmaes"
[ga]
elitism = 0
[sweep]
"task.dimension" = [300, 10]
)");
  const Outcome ran = run_evowalk("run " + job + " --quiet --out " + dir.path("out"));
  ASSERT_EQ(ran.code, 0) << ran.output;
  const Outcome info = run_evowalk("info --json " + dir.path("out/s") + " 2>/dev/null");
  ASSERT_EQ(info.code, 0) << info.output;
  const auto json = nlohmann::json::parse(info.output);
  EXPECT_EQ(json["kind"], "sweep");
  const auto& memory = json["memory_estimate"];
  ASSERT_TRUE(memory.is_object()) << info.output;
  EXPECT_EQ(memory["point"], 0);
  EXPECT_EQ(memory["dir"], "dimension=300,repeat=0");
  EXPECT_GT(memory["terms"][kCovariance].get<double>(), 7 * 300 * 300 * 8);
}

}  // namespace
}  // namespace evowalk
