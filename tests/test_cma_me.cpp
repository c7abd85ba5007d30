// CMA-ME and CMA-MAE as an island's algorithm: how each sample is judged against the archive,
// the thresholds CMA-MAE anneals, which emitters restart and from where, the state resumed bit
// for bit and refused when damaged, the ranked update of CMA-ES they rest on, and their tables.
#include "cma_me.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <numeric>
#include <string>
#include <vector>

#include "cmaes.hpp"
#include "error.hpp"
#include "job.hpp"
#include "random.hpp"
#include "registry.hpp"
#include "test_support.hpp"

namespace evowalk {
namespace {

using testing::bits;
using testing::error_of;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::vector<std::uint64_t> genome_bits(const Population& pop) {
  return bits(std::vector<double>(pop.genomes.data(), pop.genomes.data() + pop.genomes.size()));
}

// Three genes in [0, 1]; the first two span a 4 x 2 archive.
GeneSpec three_genes() {
  GeneSpec spec;
  spec.genes = {{"a", "1", 0, 1}, {"b", "1", 0, 1}, {"c", "1", 0, 1}};
  return spec;
}

class Emitters : public ::testing::Test {
 protected:
  static constexpr int kGenes = 3;
  static constexpr int kEmitters = 2;
  static constexpr int kBatch = 4;
  static constexpr int kCells = 8;
  static constexpr int kWidth = 3 + 2 + kGenes;
  // Per emitter: mean, sigma, p_sigma, p_c, the covariance's upper triangle, updates; restarts.
  static constexpr int kEmitterSize = 3 * kGenes + 2 + kGenes * (kGenes + 1) / 2 + 1;

  GeneSpec spec = three_genes();
  IslandSettings island = [] {
    IslandSettings c;
    c.population = kEmitters * kBatch;
    c.elitism = 0;
    return c;
  }();
  AlgorithmConfigs configs = [] {
    AlgorithmConfigs c;
    MapElitesConfig& archive = config_of<MapElitesPlugin>(c);
    archive.descriptors = {"a", "b"};
    archive.bins = {4, 2};
    archive.lower = {0, 0};
    archive.upper = {1, 1};
    archive.start = MapElitesStart::kCentre;
    config_of<CmaMePlugin>(c) = {kEmitters, 0.1};
    config_of<CmaMaePlugin>(c) = {kEmitters, 0.1, 0.25, -10};
    return c;
  }();

  std::unique_ptr<Algorithm> make(const char* kind) const {
    return make_algorithm(*parse_algorithm_kind(kind), {spec, {}, island, 5, 0}, configs);
  }

  // Generation g as the algorithm drew it, with the given fitness; every result valid.
  static Population evaluated(Population pop, const std::vector<double>& fitness) {
    for (int p = 0; p < pop.size(); ++p) pop.fitness[p] = fitness[static_cast<std::size_t>(p)];
    return pop;
  }

  static std::vector<Evaluation> valid() { return std::vector<Evaluation>(kEmitters * kBatch); }

  // The cell a genome falls in: a in 4 bins, b in 2.
  static int cell_of(const Population& pop, int p) {
    const int a = std::min(3, static_cast<int>(std::floor(pop.genomes(p, 0) * 4)));
    const int b = std::min(1, static_cast<int>(std::floor(pop.genomes(p, 1) * 2)));
    return a * 2 + b;
  }

  static double archive_fitness(const Algorithm& a, int cell, int fixed) {
    return a.state()[static_cast<std::size_t>(fixed + cell * kWidth)];
  }
};

TEST_F(Emitters, EachEmitterDrawsItsBatchAboutTheCentreAndTheLogNamesTheState) {
  const auto a = make("cma_me");
  const Population first = a->initial();
  ASSERT_EQ(first.size(), kEmitters * kBatch);
  for (int p = 0; p < first.size(); ++p) {
    EXPECT_EQ(first.origin[p], Origin::kOffspring);
    for (int k = 0; k < kGenes; ++k) EXPECT_LT(std::abs(first.genomes(p, k) - 0.5), 0.6);
  }
  EXPECT_EQ(a->state_size(), kEmitters * kEmitterSize + kCells * kWidth);
  EXPECT_EQ(a->archive(), (Algorithm::Archive{kCells, kWidth}));
  int total = 0;
  for (const Algorithm::StateField& f : a->state_layout()) total += f.count * f.repeat;
  EXPECT_EQ(total, a->state_size());
  // CMA-MAE adds a threshold per cell before the archive.
  const auto mae = make("cma_mae");
  EXPECT_EQ(mae->state_size(), kEmitters * kEmitterSize + kCells + kCells * kWidth);
  EXPECT_EQ(mae->state_layout()[7].name, "threshold");
  // The same keys draw the same samples.
  EXPECT_EQ(genome_bits(a->initial()), genome_bits(make("cma_me")->initial()));
}

TEST_F(Emitters, CmaMeKeepsTheFittestOfEachCellAndUpdatesEveryEmitterThatFilledOne) {
  const auto a = make("cma_me");
  const Population pop = a->initial();
  std::vector<double> fitness(kEmitters * kBatch);
  std::iota(fitness.begin(), fitness.end(), 1.0);
  a->tell(evaluated(pop, fitness), valid(), 0);
  const int fixed = kEmitters * kEmitterSize;
  // Each cell holds the fittest of the samples in it.
  std::vector<double> best(kCells, kNaN);
  for (int p = 0; p < pop.size(); ++p) {
    double& b = best[static_cast<std::size_t>(cell_of(pop, p))];
    if (std::isnan(b) || fitness[static_cast<std::size_t>(p)] > b) b = fitness[p];
  }
  for (int c = 0; c < kCells; ++c) {
    EXPECT_EQ(bits(archive_fitness(*a, c, fixed)), bits(best[static_cast<std::size_t>(c)]));
  }
  // Every sample found a new cell, so every emitter updated once and none restarted.
  const std::vector<double> state = a->state();
  for (int e = 0; e < kEmitters; ++e) {
    const std::size_t at = static_cast<std::size_t>(e * kEmitterSize);
    EXPECT_EQ(state[at + kEmitterSize - 2], 1) << "updates of emitter " << e;
    EXPECT_EQ(state[at + kEmitterSize - 1], 0) << "restarts of emitter " << e;
  }
}

TEST_F(Emitters, ACmaMeEmitterThatFillsNothingRestartsFromAnEliteWithSigma0) {
  const auto a = make("cma_me");
  const Population first = a->initial();
  std::vector<double> fitness(kEmitters * kBatch);
  std::iota(fitness.begin(), fitness.end(), 5.0);  // distinct: equal values would stop a search
  a->tell(evaluated(first, fitness), valid(), 0);
  // Generation 1, in the same cells, beats no elite: the archive takes none of any emitter's
  // samples.
  std::iota(fitness.begin(), fitness.end(), -10.0);
  a->tell(evaluated(first, fitness), valid(), 1);
  const std::vector<double> state = a->state();
  const int fixed = kEmitters * kEmitterSize;
  for (int e = 0; e < kEmitters; ++e) {
    const std::size_t at = static_cast<std::size_t>(e * kEmitterSize);
    EXPECT_EQ(state[at + kEmitterSize - 1], 1) << "restarts of emitter " << e;
    EXPECT_EQ(state[at + kEmitterSize - 2], 0) << "updates after the restart";
    EXPECT_EQ(state[at + kGenes], 0.1) << "sigma0";
    // Its mean is the genome of a filled cell's elite.
    bool found = false;
    for (int c = 0; c < kCells; ++c) {
      const std::size_t elite = static_cast<std::size_t>(fixed + c * kWidth);
      if (std::isnan(state[elite])) continue;
      bool same = true;
      for (int k = 0; k < kGenes; ++k) same = same && state[at + k] == state[elite + 5 + k];
      found = found || same;
    }
    EXPECT_TRUE(found) << "emitter " << e << "'s new mean is no elite's";
  }
}

TEST_F(Emitters, CmaMaeAnnealsEachThresholdTowardTheFitnessThatBeatIt) {
  const auto a = make("cma_mae");
  const Population pop = a->initial();
  std::vector<double> fitness(kEmitters * kBatch);
  for (int p = 0; p < pop.size(); ++p) fitness[static_cast<std::size_t>(p)] = 0.5 * p - 11;
  a->tell(evaluated(pop, fitness), valid(), 0);
  const int first_threshold = kEmitters * kEmitterSize;
  const std::vector<double> state = a->state();
  // k samples above threshold_min -10 in a cell move its threshold from -10 to
  // 0.75^k (-10) + (1 - 0.75^k) mean(their fitness); a cell none beat stays empty (NaN).
  for (int c = 0; c < kCells; ++c) {
    int k = 0;
    double sum = 0;
    for (int p = 0; p < pop.size(); ++p) {
      if (cell_of(pop, p) == c && fitness[static_cast<std::size_t>(p)] > -10) {
        ++k;
        sum += fitness[static_cast<std::size_t>(p)];
      }
    }
    const double expected =
        k == 0 ? kNaN : std::pow(0.75, k) * -10 + sum / k * (1 - std::pow(0.75, k));
    EXPECT_EQ(bits(state[static_cast<std::size_t>(first_threshold + c)]), bits(expected))
        << "cell " << c;
  }
  // The archive, unlike the thresholds, keeps the fittest sample, even one below threshold_min.
  const int fixed = first_threshold + kCells;
  EXPECT_EQ(archive_fitness(*a, cell_of(pop, 0), fixed) >= fitness[0], true);
}

TEST_F(Emitters, ResumeFromTheStateGivesTheSameGenerationsBitForBit) {
  for (const char* kind : {"cma_me", "cma_mae"}) {
    const auto a = make(kind);
    const auto b = make(kind);
    Population pop = a->initial();
    for (std::int64_t g = 0; g < 6; ++g) {
      std::vector<double> fitness(kEmitters * kBatch);
      for (int p = 0; p < pop.size(); ++p) {
        fitness[static_cast<std::size_t>(p)] = -std::pow(pop.genomes(p, 2) - 0.3, 2);
      }
      const Population told = evaluated(pop, fitness);
      a->tell(told, valid(), g);
      if (g == 3) b->restore(a->state(), g);
      if (g > 3) b->tell(told, valid(), g);
      pop = a->next(told, g + 1);
      if (g >= 3) {
        EXPECT_EQ(bits(b->state()), bits(a->state())) << kind << " generation " << g;
        EXPECT_EQ(genome_bits(b->next(told, g + 1)), genome_bits(pop)) << kind;
      }
    }
  }
}

TEST_F(Emitters, ADamagedStateIsRefusedAndLeavesTheAlgorithmAsItWas) {
  for (const char* kind : {"cma_me", "cma_mae"}) {
    const auto a = make(kind);
    a->tell(evaluated(a->initial(), std::vector<double>(8, -1.0)), valid(), 0);
    const std::vector<double> good = a->state();
    const auto refused = [&](std::size_t at, double value, const std::string& message) {
      std::vector<double> bad = good;
      bad[at] = value;
      const std::string error = error_of([&] { a->restore(bad, 0); });
      EXPECT_NE(error.find(message), std::string::npos) << kind << ": " << error;
      EXPECT_EQ(bits(a->state()), bits(good));
    };
    refused(0, 1.5, "emitter 0's mean leaves the unit box");
    refused(kEmitterSize - 1, 0.5, "emitter 0 has 0.5 restarts");
    refused(kEmitterSize - 2, 7, "emitter 0 has 7 updates");
    refused(kGenes, -1, "not a CMA-ES state");
    if (std::string(kind) == "cma_mae") {
      refused(kEmitters * kEmitterSize, -11, "below cma_mae.threshold_min -10");
    }
  }
}

TEST(CmaesRanked, HalfTheSamplesAsParentsIsTheUpdateBitForBit) {
  const int n = 5;
  CmaesConfig config;
  config.lambda = 8;
  Cmaes a(n, config, Eigen::VectorXd::Constant(n, 0.5));
  Cmaes b = a;
  std::vector<Eigen::VectorXd> x;
  std::vector<double> fitness;
  for (int k = 0; k < config.lambda; ++k) {
    x.push_back(a.sample(1, 0, 0, static_cast<std::uint64_t>(k)));
    fitness.push_back(-x.back().squaredNorm());
  }
  std::vector<int> order(config.lambda);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int i, int j) { return fitness[i] > fitness[j]; });
  const std::vector<bool> injected(config.lambda, false);
  a.update(x, fitness, injected);
  b.update_ranked(x, order, injected, config.lambda / 2);
  EXPECT_EQ(bits(a.state()), bits(b.state()));
  // One parent moves the mean onto it.
  Cmaes c(n, config, Eigen::VectorXd::Constant(n, 0.5));
  c.update_ranked(x, order, injected, 1);
  EXPECT_EQ(bits(std::vector<double>(c.mean().begin(), c.mean().end())),
            bits(std::vector<double>(x[order[0]].begin(), x[order[0]].end())));
  EXPECT_GE(c.condition(), 1.0);
  EXPECT_GT(c.largest_eigenvalue(), 0.0);
  // pyribs' rank-one rate c_1^2 changes C by (c_1^2 - c_1) p_c p_c^T, nothing else.
  CmaesConfig pyribs = config;
  pyribs.pyribs_rank_one = true;
  Cmaes d(n, pyribs, Eigen::VectorXd::Constant(n, 0.5));
  d.update(x, fitness, injected);
  const std::vector<double> standard_state = a.state(), pyribs_state = d.state();
  const std::size_t covariance = 3 * n + 1;  // after mean, sigma, p_sigma, p_c
  EXPECT_EQ(bits(std::vector<double>(standard_state.begin(), standard_state.begin() + covariance)),
            bits(std::vector<double>(pyribs_state.begin(), pyribs_state.begin() + covariance)));
  const double* p_c = standard_state.data() + 2 * n + 1;
  std::vector<double> ratios;
  std::size_t at = covariance;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i <= j; ++i, ++at) {
      ratios.push_back((pyribs_state[at] - standard_state[at]) / (p_c[i] * p_c[j]));
    }
  }
  for (double r : ratios) {
    EXPECT_LT(r, 0);
    EXPECT_NEAR(r, ratios[0], 1e-6 * std::abs(ratios[0]));
  }
}

TEST(CmaMeJob, TheTablesAreReadResolvedAndTheBatchesChecked) {
  const Job job = parse_job(
      "[algorithm]\nkind = \"cma_mae\"\n[ga]\npopulation = 30\n[cma_mae]\nemitters = 5\n"
      "threshold_min = -3\n",
      "mae.toml");
  EXPECT_EQ(job.config<CmaMaePlugin>().emitters, 5);
  EXPECT_EQ(job.config<CmaMaePlugin>().threshold_min, -3);
  const std::string resolved = resolved_toml(job);
  // The archive's table is written where an island builds on it.
  EXPECT_NE(resolved.find("[map_elites]"), std::string::npos) << resolved;
  EXPECT_NE(resolved.find("[cma_mae]\nemitters = 5\n"), std::string::npos) << resolved;
  EXPECT_EQ(resolved.find("[cma_me]"), std::string::npos);
  EXPECT_EQ(resolved_toml(parse_job(resolved, "resolved.toml")), resolved);
  struct Case {
    std::string job, message;
  };
  const std::vector<Case> cases = {
      {"[algorithm]\nkind = \"cma_me\"\n[ga]\npopulation = 20\n",
       "algorithm kind \"cma_me\" splits it into cma_me.emitters = 15 equal batches of at least 2 "
       "samples, so it must be a multiple of 15 from 30, got 20"},
      {"[algorithm]\nkind = \"cma_mae\"\n[ga]\npopulation = 6\n[cma_mae]\nemitters = 6\n",
       "multiple of 6 from 12, got 6"},
      {"[cma_me]\nemitters = 0\n", "cma_me.emitters: expected an integer in [1, 1000]"},
      {"[cma_mae]\nlearning_rate = 1.5\n", "cma_mae.learning_rate: expected a number in [0, 1]"},
      {"[log]\ngenomes = \"keys\"\nstate = \"latest\"\n", "log.state: \"latest\" keeps only"},
      {"[log]\nstate = \"some\"\n", "log.state"},
  };
  for (const Case& c : cases) {
    const std::string error = error_of([&] { parse_job(c.job, "bad.toml"); });
    EXPECT_NE(error.find(c.message), std::string::npos) << c.job << "\n" << error;
  }
}

}  // namespace
}  // namespace evowalk
