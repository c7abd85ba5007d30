#include "ga.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <numbers>
#include <string>
#include <vector>

#include "controller.hpp"
#include "genome.hpp"
#include "random.hpp"
#include "registry.hpp"
#include "test_support.hpp"
#include "text.hpp"
#include "walker.hpp"

namespace evowalk {
namespace {

// The GA's settings with those of its island, as the tests set them.
struct GaSetup : IslandSettings, GaConfig {};

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// Upper 1e-4 quantiles of the chi-square distribution with 9 and 23 degrees of freedom.
constexpr double kChiSquare9 = 33.72;
constexpr double kChiSquare23 = 57.07;

// The seed controller's 14 genes: 10 real genes and the leg-order block at 10..13.
GeneSpec walker_spec() { return gene_spec(ControllerConfig{}, WalkerSpec{}); }

// Blocks at the start and in the middle, so nothing may assume the walker's layout.
GeneSpec mixed_spec() {
  GeneSpec spec;
  for (int i = 0; i < 3; ++i) spec.genes.push_back({cat("a", i), "", 0, 2});
  spec.genes.push_back({"x", "m", -1, 1});
  spec.genes.push_back({"y", "s", 0, 10});
  for (int i = 0; i < 5; ++i) spec.genes.push_back({cat("b", i), "", 0, 4});
  spec.genes.push_back({"z", "kg", 100, 101});
  spec.blocks.push_back({0, 3, "a"});
  spec.blocks.push_back({5, 5, "b"});
  return spec;
}

// Ten real genes on [-5.12, 5.12], the usual Rastrigin domain.
GeneSpec rastrigin_spec() {
  GeneSpec spec;
  for (int k = 0; k < 10; ++k) spec.genes.push_back({cat("x", k), "", -5.12, 5.12});
  return spec;
}

double rastrigin(const Genome& x) {
  double sum = 10.0 * static_cast<double>(x.size());
  for (double v : x) sum += v * v - 10.0 * std::cos(2.0 * std::numbers::pi * v);
  return sum;
}

using testing::bits;

bool same_bits(const Genome& a, const Genome& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t k = 0; k < a.size(); ++k) {
    if (bits(a[k]) != bits(b[k])) return false;
  }
  return true;
}

// True if two populations agree bit for bit in every array.
bool same_bits(const Population& a, const Population& b) {
  if (a.size() != b.size() || a.genomes.cols() != b.genomes.cols()) return false;
  for (int p = 0; p < a.size(); ++p) {
    const auto up = static_cast<std::size_t>(p);
    if (!same_bits(a.genome(p), b.genome(p)) || bits(a.fitness[p]) != bits(b.fitness[p]) ||
        a.origin[up] != b.origin[up] || a.parents[up] != b.parents[up]) {
      return false;
    }
  }
  return true;
}

Genome random_test_genome(const GeneSpec& spec, std::uint64_t seed, std::uint64_t i) {
  RandomStream stream(seed, 0, 0, i, Purpose::kTest);
  return random_genome(spec, stream);
}

// The genes of spec as units: a real gene alone, a permutation block as a whole.
struct Unit {
  int first;
  int size;
  bool block;
};

std::vector<Unit> units_of(const GeneSpec& spec) {
  std::vector<Unit> units;
  for (int k = 0; k < spec.size();) {
    const PermutationBlock* b = spec.block_of(k);
    units.push_back({k, b != nullptr ? b->size : 1, b != nullptr});
    k += units.back().size;
  }
  return units;
}

bool unit_equal(const Genome& a, const Genome& b, const Unit& u) {
  for (int k = u.first; k < u.first + u.size; ++k) {
    if (bits(a[static_cast<std::size_t>(k)]) != bits(b[static_cast<std::size_t>(k)])) return false;
  }
  return true;
}

// Probability that a uniform re-shuffle of an n-block changes it: 1 - 1/n!.
double reshuffle_changes(int n) {
  double factorial = 1;
  for (int i = 2; i <= n; ++i) factorial *= i;
  return 1.0 - 1.0 / factorial;
}

// Five standard errors of a proportion p estimated from n trials: a false alarm about once in
// 3.5 million checks, while the defects we look for shift proportions by many more.
double tolerance(double p, double n) { return 5.0 * std::sqrt(p * (1.0 - p) / n); }

using testing::chi_square;

// The seed's tournament, which never updated its running maximum: it returns the last draw that
// beat the first. Kept here only to show that the distribution test catches it.
int seed_tournament(const Eigen::VectorXd& fitness, int size, RandomStream& stream) {
  const auto n = static_cast<std::uint64_t>(fitness.size());
  const auto first = static_cast<int>(stream.below(n));
  int winner = first;
  for (int i = 1; i < size; ++i) {
    const auto c = static_cast<int>(stream.below(n));
    if (fitness[c] > fitness[first]) winner = c;
  }
  return winner;
}

// Fitness 0..9 in scrambled order; rank 1 (the best) is index 1.
Eigen::VectorXd scrambled_fitness() {
  Eigen::VectorXd f(10);
  f << 3, 9, 1, 5, 7, 0, 8, 2, 6, 4;
  return f;
}

TEST(Tournament, WinProbabilitiesMatchTheory) {
  const Eigen::VectorXd fitness = scrambled_fitness();
  const int n = static_cast<int>(fitness.size());
  constexpr int kDraws = 200'000;
  for (int k : {1, 2, 3, 7}) {
    SCOPED_TRACE("tournament size " + std::to_string(k));
    // P(rank r wins) = P(best of k draws has rank r) = ((n-r+1)^k - (n-r)^k) / n^k.
    std::vector<double> p(static_cast<std::size_t>(n));
    for (int r = 1; r <= n; ++r) {
      p[static_cast<std::size_t>(r - 1)] =
          (std::pow(n - r + 1, k) - std::pow(n - r, k)) / std::pow(n, k);
    }
    std::vector<double> counts(static_cast<std::size_t>(n), 0.0);
    std::vector<double> seed_counts(static_cast<std::size_t>(n), 0.0);
    RandomStream stream(1, 0, 0, static_cast<std::uint64_t>(k), Purpose::kTest);
    RandomStream seed_stream(2, 0, 0, static_cast<std::uint64_t>(k), Purpose::kTest);
    for (int i = 0; i < kDraws; ++i) {
      const int w = tournament_select(fitness, k, stream);
      ASSERT_GE(w, 0);
      ASSERT_LT(w, n);
      counts[static_cast<std::size_t>(n - 1 - static_cast<int>(fitness[w]))] += 1;
      const int s = seed_tournament(fitness, k, seed_stream);
      seed_counts[static_cast<std::size_t>(n - 1 - static_cast<int>(fitness[s]))] += 1;
    }
    for (std::size_t r = 0; r < p.size(); ++r) {
      EXPECT_NEAR(counts[r] / kDraws, p[r], tolerance(p[r], kDraws)) << "rank " << r + 1;
    }
    EXPECT_LT(chi_square(counts, p, kDraws), kChiSquare9);
    // The same test rejects the seed's tournament (which is only right for k <= 2).
    if (k >= 3) {
      EXPECT_GT(chi_square(seed_counts, p, kDraws), 100 * kChiSquare9);
    }
  }
}

TEST(Tournament, SizeOneIsUniform) {
  const Eigen::VectorXd fitness = scrambled_fitness();
  constexpr int kDraws = 200'000;
  std::vector<double> counts(10, 0.0);
  RandomStream stream(3, 0, 0, 0, Purpose::kTest);
  for (int i = 0; i < kDraws; ++i)
    counts[static_cast<std::size_t>(tournament_select(fitness, 1, stream))] += 1;
  EXPECT_LT(chi_square(counts, std::vector<double>(10, 0.1), kDraws), kChiSquare9);
}

TEST(Tournament, TiesGoToTheEarliestDrawnAndNaNLoses) {
  Eigen::VectorXd fitness(7);
  fitness << 2, kNaN, 5, kNaN, 5, 1, 5;
  constexpr int kSize = 4;
  RandomStream stream(4, 0, 0, 0, Purpose::kTest);
  int ties = 0;
  for (int i = 0; i < 5000; ++i) {
    // The tournament draws its candidates with below(n); replay them on a copy of the stream.
    RandomStream replay = stream;
    std::array<int, kSize> drawn{};
    for (int& d : drawn) d = static_cast<int>(replay.below(7));
    int expected = drawn[0];
    const auto key = [&](int j) { return std::isnan(fitness[j]) ? -kInf : fitness[j]; };
    for (int d : drawn) {
      if (key(d) > key(expected)) expected = d;
    }
    int best_drawn = 0;
    for (int d : drawn) best_drawn += fitness[d] == 5 ? 1 : 0;
    ties += best_drawn >= 2 ? 1 : 0;
    ASSERT_EQ(tournament_select(fitness, kSize, stream), expected) << "tournament " << i;
  }
  EXPECT_GT(ties, 1000);
}

TEST(Mutation, EmpiricalRateMatchesNominal) {
  const GeneSpec spec = walker_spec();
  ASSERT_EQ(spec.size(), 14);
  ASSERT_EQ(spec.blocks.size(), 1u);
  ASSERT_EQ(spec.blocks[0].first, 10);
  const std::vector<Unit> units = units_of(spec);
  ASSERT_EQ(units.size(), 11u);
  constexpr double kRate = 0.1;
  constexpr int kGenomes = 50'000;
  for (MutationKind kind : {MutationKind::kReset, MutationKind::kGaussian}) {
    SCOPED_TRACE(kind == MutationKind::kReset ? "reset" : "gaussian");
    GaSetup config;
    config.mutation = kind;
    std::vector<double> changed(units.size(), 0.0);
    double unchanged_genomes = 0;
    // Where a reset value fell within the range of gene 0, as a fraction of the range.
    double lowest = 1;
    double highest = 0;
    for (int i = 0; i < kGenomes; ++i) {
      const Genome before = random_test_genome(spec, 5, static_cast<std::uint64_t>(i));
      Genome after = before;
      RandomStream stream(6, 0, 0, static_cast<std::uint64_t>(i), Purpose::kTest);
      mutate(after, spec, config, kRate, stream);
      ASSERT_NO_THROW(validate_genome(after, spec, "mutated genome")) << "genome " << i;
      bool any = false;
      for (std::size_t u = 0; u < units.size(); ++u) {
        if (!unit_equal(before, after, units[u])) {
          changed[u] += 1;
          any = true;
        }
      }
      unchanged_genomes += any ? 0 : 1;
      if (after[0] != before[0]) {
        const Gene& g = spec.genes[0];
        lowest = std::min(lowest, (after[0] - g.lower) / (g.upper - g.lower));
        highest = std::max(highest, (after[0] - g.lower) / (g.upper - g.lower));
      }
    }
    const double block_rate = kRate * reshuffle_changes(4);
    for (std::size_t u = 0; u < units.size(); ++u) {
      const double expected = units[u].block ? block_rate : kRate;
      EXPECT_NEAR(changed[u] / kGenomes, expected, tolerance(expected, kGenomes))
          << "unit starting at gene " << units[u].first;
    }
    // Units mutate independently: a genome is untouched with the product of the probabilities.
    const double untouched = std::pow(1 - kRate, 10) * (1 - block_rate);
    EXPECT_NEAR(unchanged_genomes / kGenomes, untouched, tolerance(untouched, kGenomes));
    if (kind == MutationKind::kReset) {
      EXPECT_LT(lowest, 0.01);
      EXPECT_GT(highest, 0.99);
    }
  }
}

TEST(Mutation, RateZeroAndOne) {
  const GeneSpec spec = mixed_spec();
  GaSetup config;
  for (MutationKind kind : {MutationKind::kReset, MutationKind::kGaussian}) {
    config.mutation = kind;
    for (int i = 0; i < 200; ++i) {
      const Genome before = random_test_genome(spec, 7, static_cast<std::uint64_t>(i));
      Genome same = before;
      RandomStream s0(8, 0, 0, static_cast<std::uint64_t>(i), Purpose::kTest);
      mutate(same, spec, config, 0.0, s0);
      EXPECT_TRUE(same_bits(same, before));
      Genome all = before;
      RandomStream s1(9, 0, 0, static_cast<std::uint64_t>(i), Purpose::kTest);
      mutate(all, spec, config, 1.0, s1);
      ASSERT_NO_THROW(validate_genome(all, spec, "mutated genome"));
      for (const Unit& u : units_of(spec)) {
        if (!u.block) {
          EXPECT_NE(all[static_cast<std::size_t>(u.first)],
                    before[static_cast<std::size_t>(u.first)]);
        }
      }
    }
  }
}

TEST(Mutation, GaussianStepHasTheConfiguredSigma) {
  GeneSpec spec;
  spec.genes = {{"a", "", -1, 1}, {"b", "", 0, 10}, {"c", "", 100, 101}, {"d", "", -5.12, 5.12}};
  GaSetup config;
  config.mutation = MutationKind::kGaussian;
  config.mutation_sigma = 0.05;
  constexpr int kGenomes = 50'000;
  Genome middle;
  for (const Gene& g : spec.genes) middle.push_back((g.lower + g.upper) / 2);
  for (std::size_t k = 0; k < spec.genes.size(); ++k) {
    SCOPED_TRACE("gene " + spec.genes[k].name);
    const double scale = config.mutation_sigma * (spec.genes[k].upper - spec.genes[k].lower);
    double sum = 0;
    double sum2 = 0;
    double within_one = 0;
    for (int i = 0; i < kGenomes; ++i) {
      Genome g = middle;
      RandomStream stream(10, k, 0, static_cast<std::uint64_t>(i), Purpose::kTest);
      mutate(g, spec, config, 1.0, stream);
      // Ten sigmas from the bounds, so no step is reflected.
      const double z = (g[k] - middle[k]) / scale;
      sum += z;
      sum2 += z * z;
      within_one += std::abs(z) < 1 ? 1 : 0;
    }
    const double mean = sum / kGenomes;
    const double sd = std::sqrt(sum2 / kGenomes - mean * mean);
    EXPECT_NEAR(mean, 0.0, 5.0 / std::sqrt(kGenomes));
    EXPECT_NEAR(sd, 1.0, 5.0 / std::sqrt(2.0 * kGenomes));
    const double normal_within_one = std::erf(1 / std::sqrt(2.0));
    EXPECT_NEAR(within_one / kGenomes, normal_within_one, tolerance(normal_within_one, kGenomes));
  }
}

TEST(Mutation, GaussianReflectsAtTheBoundsAndStaysInRange) {
  GeneSpec spec;
  spec.genes = {{"low", "", 0, 1}, {"high", "", 0, 1}, {"wild", "", -2, 3}};
  GaSetup config;
  config.mutation = MutationKind::kGaussian;
  config.mutation_sigma = 0.1;
  constexpr int kGenomes = 50'000;
  double low_sum = 0;
  double high_sum = 0;
  double at_bound = 0;
  for (int i = 0; i < kGenomes; ++i) {
    // Genes at their bounds: half of all steps leave the range and must be reflected back.
    Genome g = {0.0, 1.0, 0.5};
    RandomStream stream(11, 0, 0, static_cast<std::uint64_t>(i), Purpose::kTest);
    mutate(g, spec, config, 1.0, stream);
    ASSERT_GE(g[0], 0.0);
    ASSERT_LE(g[0], 1.0);
    ASSERT_GE(g[1], 0.0);
    ASSERT_LE(g[1], 1.0);
    low_sum += g[0];
    high_sum += 1.0 - g[1];
    at_bound += (g[0] == 0.0 ? 1 : 0) + (g[1] == 1.0 ? 1 : 0);
  }
  // A reflected normal step is half-normal: mean sigma * sqrt(2/pi), standard deviation
  // sigma * sqrt(1 - 2/pi); clamping instead would pile half the steps on the bound.
  const double mean = 0.1 * std::sqrt(2 / std::numbers::pi);
  const double se = 0.1 * std::sqrt(1 - 2 / std::numbers::pi) / std::sqrt(kGenomes);
  EXPECT_NEAR(low_sum / kGenomes, mean, 5 * se);
  EXPECT_NEAR(high_sum / kGenomes, mean, 5 * se);
  EXPECT_LT(at_bound, 10);

  // Steps of three ranges are often outside even after reflection: clamped into the range.
  config.mutation_sigma = 3.0;
  int clamped = 0;
  for (int i = 0; i < kGenomes; ++i) {
    Genome g = {0.5, 0.5, 0.5};
    RandomStream stream(12, 0, 0, static_cast<std::uint64_t>(i), Purpose::kTest);
    mutate(g, spec, config, 1.0, stream);
    for (std::size_t k = 0; k < g.size(); ++k) {
      ASSERT_GE(g[k], spec.genes[k].lower);
      ASSERT_LE(g[k], spec.genes[k].upper);
      clamped += g[k] == spec.genes[k].lower || g[k] == spec.genes[k].upper ? 1 : 0;
    }
  }
  EXPECT_GT(clamped, kGenomes);
}

TEST(Mutation, ReshuffleIsUniformOverPermutations) {
  const GeneSpec spec = walker_spec();
  GaSetup config;
  constexpr int kGenomes = 48'000;
  std::map<std::array<int, 4>, double> counts;
  for (int i = 0; i < kGenomes; ++i) {
    Genome g = seed_default_genome();
    RandomStream stream(13, 0, 0, static_cast<std::uint64_t>(i), Purpose::kTest);
    mutate(g, spec, config, 1.0, stream);
    std::array<int, 4> order{};
    for (int j = 0; j < 4; ++j)
      order[static_cast<std::size_t>(j)] = static_cast<int>(g[static_cast<std::size_t>(10 + j)]);
    counts[order] += 1;
  }
  ASSERT_EQ(counts.size(), 24u);
  std::vector<double> observed;
  for (const auto& [order, count] : counts) observed.push_back(count);
  EXPECT_LT(chi_square(observed, std::vector<double>(24, 1.0 / 24), kGenomes), kChiSquare23);
}

TEST(Normal, MomentsOfTheStandardNormal) {
  RandomStream stream(14, 0, 0, 0, Purpose::kTest);
  constexpr int kDraws = 400'000;
  double sum = 0;
  double sum2 = 0;
  double sum4 = 0;
  for (int i = 0; i < kDraws; ++i) {
    const double z = stream.normal();
    ASSERT_TRUE(std::isfinite(z));
    sum += z;
    sum2 += z * z;
    sum4 += z * z * z * z;
  }
  // Standard errors: 1/sqrt(n) for the mean, sqrt(2/n) for E z^2, sqrt(96/n) for E z^4 = 3.
  EXPECT_NEAR(sum / kDraws, 0.0, 5 * std::sqrt(1.0 / kDraws));
  EXPECT_NEAR(sum2 / kDraws, 1.0, 5 * std::sqrt(2.0 / kDraws));
  EXPECT_NEAR(sum4 / kDraws, 3.0, 5 * std::sqrt(96.0 / kDraws));
}

TEST(Crossover, GenesComeFromEitherParentBlocksAsUnits) {
  const GeneSpec spec = walker_spec();
  Genome a = random_test_genome(spec, 15, 0);
  Genome b = random_test_genome(spec, 15, 1);
  // Blocks that differ at every position, so any mixture would show.
  for (int j = 0; j < 4; ++j) {
    a[static_cast<std::size_t>(10 + j)] = j;
    b[static_cast<std::size_t>(10 + j)] = (j + 1) % 4;
  }
  for (std::size_t k = 0; k < 10; ++k) ASSERT_NE(a[k], b[k]);
  const std::vector<Unit> units = units_of(spec);
  constexpr int kChildren = 20'000;
  std::vector<double> from_a(units.size(), 0.0);
  std::vector<double> same_as_next(units.size(), 0.0);
  for (int i = 0; i < kChildren; ++i) {
    RandomStream stream(16, 0, 0, static_cast<std::uint64_t>(i), Purpose::kTest);
    const Genome child = uniform_crossover(a, b, spec, stream);
    ASSERT_EQ(child.size(), a.size());
    std::vector<bool> is_a(units.size());
    for (std::size_t u = 0; u < units.size(); ++u) {
      const bool ua = unit_equal(child, a, units[u]);
      ASSERT_TRUE(ua || unit_equal(child, b, units[u])) << "child " << i << " unit " << u;
      is_a[u] = ua;
      from_a[u] += ua ? 1 : 0;
    }
    for (std::size_t u = 0; u + 1 < units.size(); ++u)
      same_as_next[u] += is_a[u] == is_a[u + 1] ? 1 : 0;
  }
  for (std::size_t u = 0; u < units.size(); ++u) {
    EXPECT_NEAR(from_a[u] / kChildren, 0.5, tolerance(0.5, kChildren)) << "unit " << u;
    // Independent choices: neighbours share a parent half the time (a broken loop would not).
    if (u + 1 < units.size()) {
      EXPECT_NEAR(same_as_next[u] / kChildren, 0.5, tolerance(0.5, kChildren)) << "unit " << u;
    }
  }
}

TEST(Crossover, BlocksAnywhereInTheGenome) {
  const GeneSpec spec = mixed_spec();
  for (int i = 0; i < 2000; ++i) {
    const Genome a = random_test_genome(spec, 17, static_cast<std::uint64_t>(2 * i));
    const Genome b = random_test_genome(spec, 17, static_cast<std::uint64_t>(2 * i + 1));
    RandomStream stream(18, 0, 0, static_cast<std::uint64_t>(i), Purpose::kTest);
    const Genome child = uniform_crossover(a, b, spec, stream);
    ASSERT_NO_THROW(validate_genome(child, spec, "child")) << "child " << i;
    for (const Unit& u : units_of(spec)) {
      ASSERT_TRUE(unit_equal(child, a, u) || unit_equal(child, b, u)) << "child " << i;
    }
  }
}

TEST(Population, RandomPopulationUsesTheInitialStreams) {
  const GeneSpec spec = walker_spec();
  const Population pop = random_population(spec, 12, 42, 3);
  ASSERT_EQ(pop.size(), 12);
  ASSERT_EQ(pop.genomes.cols(), 14);
  ASSERT_EQ(pop.fitness.size(), 12);
  ASSERT_EQ(pop.origin.size(), 12u);
  ASSERT_EQ(pop.parents.size(), 12u);
  for (int p = 0; p < pop.size(); ++p) {
    const auto up = static_cast<std::size_t>(p);
    RandomStream stream(42, 3, 0, up, Purpose::kInitial);
    EXPECT_TRUE(same_bits(pop.genome(p), random_genome(spec, stream)));
    EXPECT_TRUE(std::isnan(pop.fitness[p]));
    EXPECT_EQ(pop.origin[up], Origin::kRandom);
    EXPECT_EQ(pop.parents[up], (std::array<std::int64_t, 2>{-1, -1}));
  }
  EXPECT_FALSE(same_bits(random_population(spec, 12, 42, 4), pop));
}

TEST(Population, SetGenomeRoundTrips) {
  const GeneSpec spec = mixed_spec();
  Population pop = make_population(3, spec.size());
  const Genome g = random_test_genome(spec, 19, 0);
  pop.set_genome(1, g);
  EXPECT_TRUE(same_bits(pop.genome(1), g));
  EXPECT_EQ(pop.genomes(1, 3), g[3]);
  EXPECT_TRUE(same_bits(pop.genome(0), Genome(static_cast<std::size_t>(spec.size()), 0.0)));
}

TEST(GaChecks, InvalidArgumentsAbort) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  const GeneSpec spec = walker_spec();
  Genome g = seed_default_genome();
  RandomStream stream(30, 0, 0, 0, Purpose::kTest);
  EXPECT_DEATH(mutate(g, spec, GaConfig{}, 1.5, stream), "internal check failed");
  EXPECT_DEATH(tournament_select(Eigen::VectorXd(0), 3, stream), "internal check failed");
  GaSetup config;
  config.elitism = config.population + 1;
  const Population prev = random_population(spec, config.population, 30, 0);
  EXPECT_DEATH(next_generation(prev, spec, config, config, 30, 0, 1), "internal check failed");
  EXPECT_DEATH(next_generation(prev, spec, IslandSettings{}, GaConfig{}, 30, 0, 0),
               "internal check failed");
}

TEST(Elites, IndicesBestFirstTiesByIndexNaNLast) {
  Eigen::VectorXd f(5);
  f << 1, 3, kNaN, 3, 2;
  EXPECT_EQ(elite_indices(f, 5), (std::vector<int>{1, 3, 4, 0, 2}));
  EXPECT_EQ(elite_indices(f, 2), (std::vector<int>{1, 3}));
  EXPECT_EQ(elite_indices(f, 0), std::vector<int>{});
  Eigen::VectorXd g(4);
  g << kNaN, kNaN, -kInf, -5;
  // NaN counts as -inf, so it ties with -inf and the lower index comes first.
  EXPECT_EQ(elite_indices(g, 4), (std::vector<int>{3, 0, 1, 2}));
}

// Fitness on a coarse grid, with ties and two unevaluated individuals.
void set_test_fitness(Population& pop, std::uint64_t seed) {
  RandomStream stream(seed, 0, 0, 0, Purpose::kTest);
  for (int p = 0; p < pop.size(); ++p) pop.fitness[p] = std::floor(stream.uniform() * 8) / 8;
  pop.fitness[3] = kNaN;
  pop.fitness[17] = kNaN;
}

TEST(NextGeneration, ElitesAreTheTopCopiedBitForBit) {
  const GeneSpec spec = walker_spec();
  GaSetup config;
  Population prev = random_population(spec, config.population, 20, 0);
  set_test_fitness(prev, 21);
  const Population next = next_generation(prev, spec, config, config, 20, 0, 1);
  ASSERT_EQ(next.size(), config.population);
  ASSERT_EQ(next.fitness.size(), config.population);

  // The top of prev by a plain stable sort: fitness descending, NaN last, ties by index.
  std::vector<int> order(static_cast<std::size_t>(prev.size()));
  for (int p = 0; p < prev.size(); ++p) order[static_cast<std::size_t>(p)] = p;
  std::stable_sort(order.begin(), order.end(), [&](int i, int j) {
    if (std::isnan(prev.fitness[j])) return !std::isnan(prev.fitness[i]);
    return prev.fitness[i] > prev.fitness[j];
  });
  // The test fitness has ties at the top, so the tie rule matters here.
  ASSERT_EQ(prev.fitness[order[0]], prev.fitness[order[1]]);

  for (int e = 0; e < config.elitism; ++e) {
    const auto ue = static_cast<std::size_t>(e);
    const int from = order[ue];
    EXPECT_TRUE(same_bits(next.genome(e), prev.genome(from))) << "elite " << e;
    EXPECT_EQ(bits(next.fitness[e]), bits(prev.fitness[from])) << "elite " << e;
    EXPECT_EQ(next.origin[ue], Origin::kElite);
    EXPECT_EQ(next.parents[ue], (std::array<std::int64_t, 2>{from, -1}));
  }
  for (int p = config.elitism; p < next.size(); ++p) {
    const auto up = static_cast<std::size_t>(p);
    EXPECT_TRUE(std::isnan(next.fitness[p]));
    EXPECT_EQ(next.origin[up], Origin::kOffspring);
    for (std::int64_t parent : next.parents[up]) {
      EXPECT_GE(parent, 0);
      EXPECT_LT(parent, prev.size());
    }
  }

  // The flag is for the evaluator; next_generation copies elite fitness either way.
  GaSetup again = config;
  again.reevaluate_elites = true;
  EXPECT_TRUE(same_bits(next_generation(prev, spec, again, again, 20, 0, 1), next));
}

TEST(NextGeneration, NoElitesAndAllElites) {
  const GeneSpec spec = walker_spec();
  GaSetup config;
  Population prev = random_population(spec, config.population, 22, 0);
  set_test_fitness(prev, 23);
  config.elitism = 0;
  const Population none = next_generation(prev, spec, config, config, 22, 0, 1);
  for (Origin o : none.origin) EXPECT_EQ(o, Origin::kOffspring);
  config.elitism = config.population;
  const Population all = next_generation(prev, spec, config, config, 22, 0, 1);
  const std::vector<int> order = elite_indices(prev.fitness, config.population);
  for (int p = 0; p < all.size(); ++p) {
    EXPECT_EQ(all.origin[static_cast<std::size_t>(p)], Origin::kElite);
    EXPECT_TRUE(same_bits(all.genome(p), prev.genome(order[static_cast<std::size_t>(p)])));
  }
}

// Random search keeps the elites as the GA does and draws every other individual afresh from the
// initial streams of its generation: no parents, nothing inherited, a new draw each generation.
TEST(RandomSearch, KeepsTheElitesAndDrawsTheRestFromItsGenerationsStreams) {
  const GeneSpec spec = mixed_spec();
  GaSetup config;
  Population prev = random_population(spec, config.population, 24, 2);
  set_test_fitness(prev, 25);
  const Population next = random_search_generation(prev, spec, config, 24, 2, 7);
  const Population ga = next_generation(prev, spec, config, config, 24, 2, 7);
  ASSERT_EQ(next.size(), config.population);
  for (int e = 0; e < config.elitism; ++e) {
    const auto ue = static_cast<std::size_t>(e);
    EXPECT_TRUE(same_bits(next.genome(e), ga.genome(e))) << "elite " << e;
    EXPECT_EQ(bits(next.fitness[e]), bits(ga.fitness[e])) << "elite " << e;
    EXPECT_EQ(next.origin[ue], Origin::kElite);
    EXPECT_EQ(next.parents[ue], ga.parents[ue]);
  }
  for (int p = config.elitism; p < next.size(); ++p) {
    const auto up = static_cast<std::size_t>(p);
    RandomStream stream(24, 2, 7, static_cast<std::uint64_t>(p), Purpose::kInitial);
    EXPECT_TRUE(same_bits(next.genome(p), random_genome(spec, stream))) << p;
    EXPECT_TRUE(std::isnan(next.fitness[p]));
    EXPECT_EQ(next.origin[up], Origin::kRandom);
    EXPECT_EQ(next.parents[up], (std::array<std::int64_t, 2>{-1, -1}));
    // Drawn anew: neither the same walker as in generation 0 nor the next generation's.
    EXPECT_FALSE(same_bits(next.genome(p), prev.genome(p))) << p;
    const Population later = random_search_generation(prev, spec, config, 24, 2, 8);
    EXPECT_FALSE(same_bits(next.genome(p), later.genome(p))) << p;
  }
  // Behind the algorithm seam, each is its island's algorithm, without state of its own.
  AlgorithmConfigs configs;
  config_of<GaPlugin>(configs) = config;
  const AlgorithmContext context{spec, {}, config, 24, 2};
  const auto search = make_algorithm(algorithm_kind<RandomSearchPlugin>(), context, configs);
  const auto genetic = make_algorithm(algorithm_kind<GaPlugin>(), context, configs);
  EXPECT_TRUE(same_bits(search->next(prev, 7), next));
  EXPECT_TRUE(same_bits(genetic->next(prev, 7), ga));
  EXPECT_TRUE(same_bits(search->initial(), random_population(spec, config.population, 24, 2)));
  EXPECT_TRUE(same_bits(genetic->initial(), random_population(spec, config.population, 24, 2)));
  EXPECT_EQ(search->state_size(), 0);
  EXPECT_TRUE(genetic->state().empty());
}

TEST(NextGeneration, OffspringComeFromTheirRecordedParents) {
  const GeneSpec spec = walker_spec();
  GaSetup config;
  config.mutation_rate = 0;
  config.boost = 0;
  Population prev = random_population(spec, config.population, 24, 0);
  set_test_fitness(prev, 25);
  for (CrossoverKind kind : {CrossoverKind::kUniform, CrossoverKind::kNone}) {
    SCOPED_TRACE(kind == CrossoverKind::kUniform ? "uniform" : "none");
    config.crossover = kind;
    const Population next = next_generation(prev, spec, config, config, 24, 0, 1);
    for (int p = config.elitism; p < next.size(); ++p) {
      const auto [a, b] = next.parents[static_cast<std::size_t>(p)];
      const Genome child = next.genome(p);
      if (kind == CrossoverKind::kNone) {
        EXPECT_EQ(b, -1);
        EXPECT_TRUE(same_bits(child, prev.genome(static_cast<int>(a))));
        continue;
      }
      ASSERT_GE(b, 0);
      for (const Unit& u : units_of(spec)) {
        EXPECT_TRUE(unit_equal(child, prev.genome(static_cast<int>(a)), u) ||
                    unit_equal(child, prev.genome(static_cast<int>(b)), u));
      }
    }
  }
}

TEST(NextGeneration, LegOrderStaysAPermutationOverManyGenerations) {
  for (const GeneSpec& spec : {walker_spec(), mixed_spec()}) {
    for (CrossoverKind crossover : {CrossoverKind::kUniform, CrossoverKind::kNone}) {
      for (MutationKind mutation : {MutationKind::kReset, MutationKind::kGaussian}) {
        GaSetup config;
        config.crossover = crossover;
        config.mutation = mutation;
        config.mutation_rate = 0.3;
        Population pop = random_population(spec, config.population, 26, 0);
        for (int g = 0; g < 100; ++g) {
          // Fitness rewards the first gene of every block, so selection acts on the blocks.
          for (int p = 0; p < pop.size(); ++p) {
            const Genome genome = pop.genome(p);
            ASSERT_NO_THROW(validate_genome(genome, spec, "individual"))
                << "generation " << g << " individual " << p;
            if (std::isnan(pop.fitness[p])) {
              double f = 0;
              for (const auto& block : spec.blocks)
                f += genome[static_cast<std::size_t>(block.first)];
              pop.fitness[p] = f;
            }
          }
          pop =
              next_generation(pop, spec, config, config, 26, 0, static_cast<std::uint64_t>(g) + 1);
          ASSERT_EQ(pop.size(), config.population);
        }
      }
    }
  }
}

// Fraction of units that differ between each offspring and its first parent (crossover none).
double changed_fraction(const Population& prev, const Population& next, const GeneSpec& spec) {
  const std::vector<Unit> units = units_of(spec);
  double changed = 0;
  double total = 0;
  for (int p = 0; p < next.size(); ++p) {
    const Genome parent =
        prev.genome(static_cast<int>(next.parents[static_cast<std::size_t>(p)][0]));
    const Genome child = next.genome(p);
    for (const Unit& u : units) {
      changed += unit_equal(parent, child, u) ? 0 : 1;
      total += 1;
    }
  }
  return changed / total;
}

TEST(Boost, SwitchesOnBelowThresholdOnly) {
  GaSetup config;
  EXPECT_EQ(effective_mutation_rate(config, 0.0), config.mutation_rate + config.boost);
  EXPECT_EQ(effective_mutation_rate(config, 0.0799), config.mutation_rate + config.boost);
  EXPECT_EQ(effective_mutation_rate(config, -kInf), config.mutation_rate + config.boost);
  EXPECT_EQ(effective_mutation_rate(config, kNaN), config.mutation_rate + config.boost);
  EXPECT_EQ(effective_mutation_rate(config, 0.08), config.mutation_rate);
  EXPECT_EQ(effective_mutation_rate(config, 0.5), config.mutation_rate);
  config.mutation_rate = 0.95;
  EXPECT_EQ(effective_mutation_rate(config, 0.0), 1.0);
}

TEST(Boost, NextGenerationMutatesAtTheBoostedRate) {
  const GeneSpec spec = walker_spec();
  GaSetup config;
  config.population = 3000;
  config.elitism = 0;
  config.crossover = CrossoverKind::kNone;
  Population prev = random_population(spec, config.population, 27, 0);
  // Per unit: ten real genes at the rate, the block changed by a re-shuffle w.p. 23/24.
  const auto expected = [&](double rate) { return rate * (10 + reshuffle_changes(4)) / 11; };
  const double n = 11.0 * config.population;
  for (double best : {0.07, 0.08}) {
    prev.fitness.setConstant(best);
    const double rate = best < 0.08 ? 0.15 : 0.05;
    const double f =
        changed_fraction(prev, next_generation(prev, spec, config, config, 27, 0, 1), spec);
    EXPECT_NEAR(f, expected(rate), tolerance(expected(rate), n)) << "best " << best;
  }
}

TEST(NextGeneration, Deterministic) {
  const GeneSpec spec = walker_spec();
  GaSetup config;
  Population prev = random_population(spec, config.population, 28, 0);
  set_test_fitness(prev, 29);
  const Population first = next_generation(prev, spec, config, config, 28, 0, 5);
  EXPECT_TRUE(same_bits(first, next_generation(prev, spec, config, config, 28, 0, 5)));

  // Another generation, island or seed: other streams, other offspring (elites stay).
  const auto differing_offspring = [&](const Population& other) {
    int count = 0;
    for (int p = config.elitism; p < config.population; ++p) {
      count += same_bits(first.genome(p), other.genome(p)) ? 0 : 1;
    }
    return count;
  };
  const int offspring = config.population - config.elitism;
  EXPECT_GT(differing_offspring(next_generation(prev, spec, config, config, 28, 0, 6)),
            offspring / 2);
  EXPECT_GT(differing_offspring(next_generation(prev, spec, config, config, 28, 1, 5)),
            offspring / 2);
  EXPECT_GT(differing_offspring(next_generation(prev, spec, config, config, 29, 0, 5)),
            offspring / 2);

  // Offspring p depends on its own streams only: a larger population repeats the first rows.
  GaSetup larger = config;
  larger.population = 2 * config.population;
  const Population big = next_generation(prev, spec, larger, larger, 28, 0, 5);
  for (int p = 0; p < config.population; ++p) {
    const auto up = static_cast<std::size_t>(p);
    EXPECT_TRUE(same_bits(big.genome(p), first.genome(p))) << "individual " << p;
    EXPECT_EQ(big.parents[up], first.parents[up]);
  }
}

TEST(NextGeneration, OffspringReplayFromTheirOwnStreams) {
  const GeneSpec spec = walker_spec();
  GaSetup config;
  Population prev = random_population(spec, config.population, 31, 2);
  set_test_fitness(prev, 32);
  constexpr std::uint64_t kGeneration = 9;
  const Population next = next_generation(prev, spec, config, config, 31, 2, kGeneration);
  double best = -kInf;
  for (int p = 0; p < prev.size(); ++p) {
    if (!std::isnan(prev.fitness[p])) best = std::max(best, prev.fitness[p]);
  }
  const double rate = effective_mutation_rate(config, best);
  for (int p = config.elitism; p < config.population; ++p) {
    const auto up = static_cast<std::uint64_t>(p);
    RandomStream selection(31, 2, kGeneration, up, Purpose::kSelection);
    const int a = tournament_select(prev.fitness, config.tournament_size, selection);
    const int b = tournament_select(prev.fitness, config.tournament_size, selection);
    RandomStream crossover(31, 2, kGeneration, up, Purpose::kCrossover);
    Genome child = uniform_crossover(prev.genome(a), prev.genome(b), spec, crossover);
    RandomStream mutation(31, 2, kGeneration, up, Purpose::kMutation);
    mutate(child, spec, config, rate, mutation);
    EXPECT_TRUE(same_bits(next.genome(p), child)) << "individual " << p;
    EXPECT_EQ(next.parents[static_cast<std::size_t>(p)], (std::array<std::int64_t, 2>{a, b}));
  }
}

// The GA minimises 10-D Rastrigin (global minimum 0 at the origin, a local minimum near every
// integer point) with population 100, elitism 2, tournaments of 3, uniform crossover and
// gaussian mutation (rate 0.05, sigma 0.05 of the range) in 400 generations. Over 1000 seeds the
// worst best was 0.0084; a best below 0.05 needs every coordinate in the global basin.
TEST(NextGeneration, SolvesRastrigin) {
  const GeneSpec spec = rastrigin_spec();
  GaSetup config;
  config.population = 100;
  config.elitism = 2;
  config.tournament_size = 3;
  config.crossover = CrossoverKind::kUniform;
  config.mutation = MutationKind::kGaussian;
  config.mutation_rate = 0.05;
  config.mutation_sigma = 0.05;
  // The boost threshold is on the walker's fitness scale; -rastrigin is always below it.
  config.boost = 0;
  constexpr int kGenerations = 400;
  constexpr double kTolerance = 0.05;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    Population pop = random_population(spec, config.population, seed, 0);
    double initial_best = kInf;
    double best = kInf;
    for (int g = 0; g < kGenerations; ++g) {
      for (int p = 0; p < pop.size(); ++p) {
        if (std::isnan(pop.fitness[p])) pop.fitness[p] = -rastrigin(pop.genome(p));
      }
      const double generation_best = -pop.fitness.maxCoeff();
      // Elitism: the best never gets worse.
      ASSERT_LE(generation_best, best) << "seed " << seed << " generation " << g;
      best = generation_best;
      if (g == 0) initial_best = best;
      if (g + 1 < kGenerations) {
        pop =
            next_generation(pop, spec, config, config, seed, 0, static_cast<std::uint64_t>(g) + 1);
      }
    }
    EXPECT_GT(initial_best, 20.0) << "seed " << seed;
    EXPECT_LT(best, kTolerance) << "seed " << seed;
  }
}

}  // namespace
}  // namespace evowalk
