// The algorithm seam: the registry, CMA-ES as an island's algorithm (random keys for the leg
// order, immigrants injected, its state resumed bit for bit), and the function tasks.
#include "problem.hpp"
#include "registry.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "cmaes.hpp"
#include "controller.hpp"
#include "episode.hpp"
#include "error.hpp"
#include "functions.hpp"
#include "job.hpp"
#include "openai_es.hpp"
#include "pgpe.hpp"
#include "test_support.hpp"
#include "walker.hpp"

namespace evowalk {
namespace {

using testing::bits;

// The seed controller's genes: real genes and the leg-order permutation block.
GeneSpec walker_spec() { return gene_spec(ControllerConfig{}, WalkerSpec{}); }

bool same_bits(const Population& a, const Population& b) {
  if (a.size() != b.size() || a.genomes.cols() != b.genomes.cols()) return false;
  for (int p = 0; p < a.size(); ++p) {
    for (Eigen::Index k = 0; k < a.genomes.cols(); ++k) {
      if (bits(a.genomes(p, k)) != bits(b.genomes(p, k))) return false;
    }
  }
  return a.origin == b.origin && a.parents == b.parents;
}

// A fitness for tests without physics: minus the squared distance of the real genes, scaled to
// the unit box, from the box's centre.
void score(Population& pop, const GeneSpec& spec) {
  for (int p = 0; p < pop.size(); ++p) {
    double sum = 0;
    for (int k = 0; k < spec.size(); ++k) {
      if (spec.block_of(k) != nullptr) continue;
      const Gene& g = spec.genes[static_cast<std::size_t>(k)];
      const double u = (pop.genomes(p, k) - g.lower) / (g.upper - g.lower) - 0.5;
      sum += u * u;
    }
    pop.fitness[p] = -sum;
  }
}

TEST(Registry, NamesEveryAlgorithmAndParsesThemBack) {
  const std::vector<std::string_view> names = algorithm_kind_names();
  EXPECT_EQ(names, (std::vector<std::string_view>{"ga", "random_search", "cmaes", "map_elites",
                                                  "one_plus_lambda", "openai_es", "pgpe", "cma_me",
                                                  "cma_mae"}));
  for (std::string_view name : names) {
    const auto kind = parse_algorithm_kind(name);
    ASSERT_TRUE(kind) << name;
    EXPECT_EQ(algorithm_kind_name(*kind), name);
  }
  EXPECT_FALSE(parse_algorithm_kind("cma"));
}

TEST(RandomKeys, AnyGenotypeDecodesToAValidGenomeAndAGenomeEncodesToItself) {
  const GeneSpec spec = walker_spec();
  ASSERT_FALSE(spec.blocks.empty());
  for (std::uint64_t seed = 0; seed < 50; ++seed) {
    RandomStream stream(seed, 0, 0, 0, Purpose::kTest);
    Eigen::VectorXd y(spec.size());
    for (Eigen::Index k = 0; k < y.size(); ++k) y(k) = 0.5 + stream.normal();  // often outside
    repair_into_unit_box(y);
    const Genome genome = decode_genotype(y, spec);
    EXPECT_NO_THROW(validate_genome(genome, spec, "decoded"));
    // Encoding goes back to a genotype inside the unit box that decodes to the same genome: the
    // permutation exactly, the real genes to within rounding.
    const Eigen::VectorXd back = encode_genome(genome, spec);
    EXPECT_TRUE((back.array() >= 0).all() && (back.array() <= 1).all());
    const Genome again = decode_genotype(back, spec);
    for (std::size_t k = 0; k < genome.size(); ++k) {
      if (spec.block_of(static_cast<int>(k)) != nullptr) {
        EXPECT_EQ(again[k], genome[k]) << k;
      } else {
        EXPECT_NEAR(again[k], genome[k], 1e-12 * (1 + std::fabs(genome[k]))) << k;
      }
    }
  }
  // Keys decode in increasing order: the block holds the gene indices sorted by key.
  const PermutationBlock& block = spec.blocks[0];
  Eigen::VectorXd y = Eigen::VectorXd::Constant(spec.size(), 0.5);
  const double keys[] = {0.9, 0.1, 0.5, 0.3};
  ASSERT_EQ(block.size, 4);
  for (int j = 0; j < 4; ++j) y(block.first + j) = keys[j];
  const Genome g = decode_genotype(y, spec);
  const auto first = static_cast<std::size_t>(block.first);
  EXPECT_EQ((std::vector<double>(g.begin() + static_cast<std::ptrdiff_t>(first),
                                 g.begin() + static_cast<std::ptrdiff_t>(first) + 4)),
            (std::vector<double>{1, 3, 2, 0}));
}

// Evaluations of the individuals of `pop` (what CMA-ES and the GA ignore: they read the fitness).
std::vector<Evaluation> no_results(const Population& pop) {
  return std::vector<Evaluation>(static_cast<std::size_t>(pop.size()));
}

// Tells `a` evaluated generation g - 1 and asks it for generation g.
Population advance(Algorithm& a, const Population& evaluated, std::int64_t g) {
  a.tell(evaluated, no_results(evaluated), g - 1);
  return a.next(evaluated, g);
}

class CmaesIsland : public ::testing::Test {
 protected:
  GeneSpec spec = walker_spec();
  IslandSettings ga = [] {
    IslandSettings c;
    c.population = 12;
    c.elitism = 0;
    return c;
  }();
  CmaesConfig cmaes;
  std::unique_ptr<Algorithm> make(int island = 1) const {
    AlgorithmConfigs configs;
    config_of<CmaesPlugin>(configs) = cmaes;
    return make_algorithm(algorithm_kind<CmaesPlugin>(), {spec, {}, ga, 7, island}, configs);
  }
};

TEST_F(CmaesIsland, SamplesAreItsStreamsDecodedAndDependOnTheIsland) {
  const auto a = make();
  const Population first = a->initial();
  ASSERT_EQ(first.size(), 12);
  EXPECT_EQ(a->state_size(), static_cast<int>(Cmaes::state_size(spec.size(), {12, 0.3, false})));
  EXPECT_EQ(static_cast<int>(a->state().size()), a->state_size());
  for (int p = 0; p < first.size(); ++p) {
    EXPECT_NO_THROW(validate_genome(first.genome(p), spec, "sample"));
    EXPECT_EQ(first.origin[static_cast<std::size_t>(p)], Origin::kOffspring);
    EXPECT_EQ(first.parents[static_cast<std::size_t>(p)], (std::array<std::int64_t, 2>{-1, -1}));
  }
  EXPECT_TRUE(same_bits(make()->initial(), first));
  EXPECT_FALSE(same_bits(make(2)->initial(), first));
}

TEST_F(CmaesIsland, ImprovesOnASmoothProblem) {
  const auto a = make();
  Population pop = a->initial();
  score(pop, spec);
  const double start = pop.fitness.maxCoeff();
  for (int g = 1; g <= 60; ++g) {
    pop = advance(*a, pop, g);
    score(pop, spec);
  }
  // The real genes converge on the centre (the permutation's keys are free to go anywhere).
  EXPECT_GT(pop.fitness.maxCoeff(), start);
  EXPECT_GT(pop.fitness.maxCoeff(), -1e-3);
}

TEST_F(CmaesIsland, ResumesFromItsLoggedStateBitForBit) {
  const auto a = make();
  Population pop = a->initial();
  std::vector<double> logged;
  Population at_logged;
  for (int g = 1; g <= 8; ++g) {
    score(pop, spec);
    a->tell(pop, no_results(pop), g - 1);
    if (g == 5) {
      logged = a->state();
      at_logged = pop;
    }
    pop = a->next(pop, g);
  }
  // A fresh island restored from the state logged with generation 4 continues the same.
  const auto b = make();
  b->restore(logged, 4);
  Population again = b->next(at_logged, 5);
  for (int g = 6; g <= 8; ++g) {
    score(again, spec);
    again = advance(*b, again, g);
  }
  EXPECT_TRUE(same_bits(again, pop));
  EXPECT_EQ(a->state(), b->state());
}

TEST_F(CmaesIsland, AnImmigrantIsInjectedAndCannotBlowTheDistributionUp) {
  const auto a = make();
  const auto b = make();
  Population pop = a->initial();
  b->initial();
  score(pop, spec);
  // The same generation with an immigrant in slot 3: the best fitness, far from the mean.
  Population with = pop;
  Genome far = with.genome(3);
  for (int k = 0; k < spec.size(); ++k) {
    if (spec.block_of(k) == nullptr)
      far[static_cast<std::size_t>(k)] = spec.genes[static_cast<std::size_t>(k)].upper;
  }
  with.set_genome(3, far);
  with.origin[3] = Origin::kMigrant;
  with.fitness[3] = 10;
  const Population next_a = advance(*a, pop, 1);
  const Population next_b = advance(*b, with, 1);
  EXPECT_FALSE(same_bits(next_a, next_b));
  const std::vector<double> state = b->state();
  for (double v : state) EXPECT_TRUE(std::isfinite(v));
  // sigma follows the mean in the state; the clipped step keeps it within a factor of the start.
  const double sigma = state[static_cast<std::size_t>(spec.size())];
  EXPECT_LT(sigma, 3 * cmaes.sigma0);
}

// IPOP: a CMA-ES island with cmaes.restarts = 2 on a flat fitness (every walker scores 0), so
// that the search stalls on schedule: its first update sets its best, and after stall_limit more
// without a rise it restarts with twice the lambda, which two generations of 12 then make up.
class IpopIsland : public CmaesIsland {
 protected:
  IpopIsland() { cmaes.restarts = 2; }
  std::size_t base() const { return Cmaes::state_size(spec.size(), {12, 0.3, false}); }
  int limit(int lambda) const {
    return 10 + static_cast<int>(std::ceil(30.0 * spec.size() / lambda));
  }
  static void flat(Population& pop) { pop.fitness.setZero(); }
  // Bitwise equality (the unused slots are NaN).
  static bool same_state(const std::vector<double>& a, const std::vector<double>& b) {
    return std::equal(a.begin(), a.end(), b.begin(), b.end(),
                      [](double x, double y) { return bits(x) == bits(y); });
  }
};

TEST_F(IpopIsland, AStalledSearchRestartsWithTwiceTheLambdaOverTwiceTheGenerations) {
  const auto a = make();
  // The state: the search's, then restart, pending genotypes, best, stall count, and the slots
  // of an unfinished update of up to 4 x 12 genotypes.
  const auto width = static_cast<std::size_t>(spec.size()) + 2;
  EXPECT_EQ(static_cast<std::size_t>(a->state_size()), base() + 4 + 3 * 12 * width);
  Population pop = a->initial();
  std::vector<std::vector<double>> states;
  const int first = limit(12);  // the generation whose update restarts the search
  const int second = first + 2 * (1 + limit(24));  // and the one that restarts it again
  for (int g = 1; g <= second + 9; ++g) {
    flat(pop);
    a->tell(pop, no_results(pop), g - 1);
    states.push_back(a->state());
    ASSERT_EQ(static_cast<int>(states.back().size()), a->state_size());
    pop = a->next(pop, g);
  }
  const auto restart = [&](int g) { return states[static_cast<std::size_t>(g)][base()]; };
  const auto pending = [&](int g) { return states[static_cast<std::size_t>(g)][base() + 1]; };
  const auto updates = [&](int g) { return states[static_cast<std::size_t>(g)][base() - 1]; };
  const auto sigma = [&](int g) {
    return states[static_cast<std::size_t>(g)][static_cast<std::size_t>(spec.size())];
  };
  for (int g = 0; g < first; ++g) {
    EXPECT_EQ(restart(g), 0) << g;
    EXPECT_EQ(updates(g), g + 1) << g;  // one update per generation
  }
  EXPECT_EQ(restart(first), 1);
  EXPECT_EQ(updates(first), 0);  // a new search, mean drawn afresh, at sigma0
  EXPECT_EQ(sigma(first), cmaes.sigma0);
  EXPECT_NE(states[static_cast<std::size_t>(first)][0],
            states[static_cast<std::size_t>(first - 1)][0]);
  for (int g = first + 1; g < second; ++g) {
    EXPECT_EQ(restart(g), 1) << g;
    // An update of 24 every other generation; in between, the first 12 wait in the state and
    // the search itself stays as it was.
    EXPECT_EQ(updates(g), (g - first) / 2) << g;
    EXPECT_EQ(pending(g), (g - first) % 2 == 1 ? 12 : 0) << g;
    if ((g - first) % 2 == 1) {
      const auto& now = states[static_cast<std::size_t>(g)];
      const auto& before = states[static_cast<std::size_t>(g - 1)];
      EXPECT_TRUE(std::equal(now.begin(), now.begin() + static_cast<std::ptrdiff_t>(base()),
                             before.begin()))
          << g;
    }
  }
  EXPECT_EQ(restart(second), 2);
  // The last restart allowed: the search of 48 runs on, an update every 4 generations, with no
  // third restart however long it stalls.
  for (int g = second + 1; g <= second + 8; ++g) {
    EXPECT_EQ(restart(g), 2) << g;
    EXPECT_EQ(pending(g), 12 * ((g - second) % 4)) << g;
  }
}

TEST_F(IpopIsland, ResumesInTheMiddleOfAnUpdateBitForBit) {
  const auto a = make();
  Population pop = a->initial();
  const int at = limit(12) + 3;  // restart 1, half of an update of 24 waiting
  std::vector<double> logged;
  Population at_logged;
  for (int g = 1; g <= at + 2 * (1 + limit(24)) + 6; ++g) {
    flat(pop);
    a->tell(pop, no_results(pop), g - 1);
    if (g - 1 == at) {
      logged = a->state();
      at_logged = pop;
      ASSERT_EQ(logged[base()], 1);
      ASSERT_EQ(logged[base() + 1], 12);
    }
    pop = a->next(pop, g);
  }
  EXPECT_EQ(a->state()[base()], 2);  // the run went on past the second restart
  const auto b = make();
  b->restore(logged, at);
  EXPECT_TRUE(same_state(b->state(), logged));
  Population again = b->next(at_logged, at + 1);
  for (int g = at + 2; g <= at + 2 * (1 + limit(24)) + 6; ++g) {
    flat(again);
    again = advance(*b, again, g);
  }
  EXPECT_TRUE(same_bits(again, pop));
  EXPECT_TRUE(same_state(a->state(), b->state()));
  // A damaged state is refused, naming what is wrong.
  std::vector<double> damaged = logged;
  damaged[base()] = 3;
  EXPECT_NE(testing::error_of([&] { make()->restore(damaged, at); }).find("its restart is 3"),
            std::string::npos);
  damaged = logged;
  damaged[base() + 1] = 5;
  EXPECT_NE(testing::error_of([&] {
              make()->restore(damaged, at);
            }).find("5 genotypes of an unfinished update of 24"),
            std::string::npos);
}

TEST_F(IpopIsland, WithoutRestartsTheStateIsPlainCmaEs) {
  cmaes.restarts = 0;
  EXPECT_EQ(static_cast<std::size_t>(make()->state_size()), base());
}

TEST(FunctionTask, GenesAreTheBoxAndFitnessIsMinusTheValue) {
  const Job job = parse_job("[task]\nkind = \"rosenbrock\"\ndimension = 5\n", "f.toml");
  ASSERT_TRUE(job.eval.task.function);
  EXPECT_EQ(job.eval.genes.size(), 5);
  EXPECT_EQ(job.eval.genes.genes[4].name, "x4");
  EXPECT_EQ(job.eval.genes.genes[0].lower, -5);
  EXPECT_EQ(job.eval.genes.genes[0].upper, 10);
  EXPECT_TRUE(job.eval.genes.blocks.empty());
  const EvalResult optimum = evaluate(job.eval, Genome(5, 1.0));
  EXPECT_EQ(optimum.fitness, 0.0);
  EXPECT_EQ(optimum.steps, 0);
  const Genome x = {0, 0, 0, 0, 0};
  EXPECT_EQ(evaluate(job.eval, x).fitness, -function_value(FunctionKind::kRosenbrock, x));
  EXPECT_EQ(parse_job(resolved_toml(job), "resolved").eval.genes.size(), 5);
  EXPECT_NE(resolved_toml(job).find("[task]\nkind = \"rosenbrock\"\ndimension = 5\n"),
            std::string::npos);
  // A walker job resolves as it did before tasks existed.
  EXPECT_EQ(resolved_toml(parse_job("", "w.toml")).find("[task]"), std::string::npos);
}

TEST(FunctionTask, BadTasksAreRefusedByName) {
  using testing::error_of;
  EXPECT_NE(error_of([] {
              parse_job("[task]\nkind = \"sphere\"\ndimension = 0\n", "f.toml");
            }).find("task.dimension: expected an integer in [1, 100000], got 0"),
            std::string::npos);
  EXPECT_NE(error_of([] {
              parse_job("[task]\nkind = \"rosenbrock\"\ndimension = 1\n", "f.toml");
            }).find("task.dimension: expected an integer in [2, 100000]"),
            std::string::npos);
  EXPECT_NE(error_of([] {
              parse_job("[task]\nkind = \"sphre\"\n", "f.toml");
            }).find("task.kind: expected one of 'walker', 'sphere'"),
            std::string::npos);
  EXPECT_NE(error_of([] {
              parse_job("[task]\nkind = \"sphere\"\n[scenarios]\ncount = 2\n", "f.toml");
            }).find("scenarios.count: a function task (task.kind = \"sphere\") has no physics"),
            std::string::npos);
}

TEST(PerIslandAlgorithms, AreReadCheckedAndResolved) {
  const Job job = parse_job(
      "[islands]\ncount = 3\n[algorithm]\nislands = [\"cmaes\", \"ga\", \"random_search\"]\n",
      "i.toml");
  EXPECT_EQ(job.algorithm.of_island(0), algorithm_kind<CmaesPlugin>());
  EXPECT_EQ(job.algorithm.of_island(2), algorithm_kind<RandomSearchPlugin>());
  EXPECT_TRUE(job.algorithm.uses(algorithm_kind<CmaesPlugin>()));
  const std::string resolved = resolved_toml(job);
  EXPECT_NE(resolved.find("islands = [\"cmaes\", \"ga\", \"random_search\"]"), std::string::npos);
  EXPECT_NE(resolved.find("[cmaes]\nsigma0 = 0.3\nseparable = false"), std::string::npos);
  EXPECT_EQ(parse_job(resolved, "r").algorithm.islands, job.algorithm.islands);
  using testing::error_of;
  EXPECT_NE(error_of([] {
              parse_job("[islands]\ncount = 3\n[algorithm]\nislands = [\"cmaes\", \"ga\"]\n",
                        "i.toml");
            }).find("algorithm.islands: expected an array of 3 names, got an array of 2"),
            std::string::npos);
  EXPECT_NE(error_of([] {
              parse_job("[islands]\ncount = 2\n[algorithm]\nislands = [\"cmaes\", \"de\"]\n",
                        "i.toml");
            }).find("algorithm.islands[1]: expected one of 'ga', 'random_search', 'cmaes'"),
            std::string::npos);
  EXPECT_NE(error_of([] {
              parse_job("[cmaes]\nsigma0 = 0\n", "c.toml");
            }).find("cmaes.sigma0: expected a number in"),
            std::string::npos);
}

// The (1+lambda)-ES on the walker's genes and the score above: the parent only ever gets
// fitter, the 1/5th rule shrinks sigma as the search closes in, and the search gets there.
TEST(OnePlusLambda, ClimbsWithTheFifthSuccessRuleAndResumesFromItsState) {
  const GeneSpec spec = walker_spec();
  IslandSettings island;
  island.population = 8;
  const AlgorithmConfigs configs;
  const auto make = [&] {
    return make_algorithm(algorithm_kind<OnePlusLambdaPlugin>(), {spec, {}, island, 5, 0}, configs);
  };
  const auto a = make();
  Population pop = a->initial();
  score(pop, spec);
  const double first = pop.fitness.maxCoeff();
  double parent = -1e300;
  std::vector<double> sigma;
  for (std::int64_t g = 1; g <= 300; ++g) {
    a->tell(pop, std::vector<Evaluation>(static_cast<std::size_t>(pop.size())), g - 1);
    const std::vector<double> state = a->state();
    ASSERT_EQ(std::ssize(state), a->state_size());
    EXPECT_GE(state[static_cast<std::size_t>(spec.size())], parent) << "generation " << g;
    parent = state[static_cast<std::size_t>(spec.size())];
    sigma.push_back(state.back());
    if (g == 150) {
      // A fresh island restored from the state continues with the same bits.
      const auto b = make();
      b->restore(state, g - 1);
      EXPECT_TRUE(same_bits(b->next(pop, g), a->next(pop, g)));
    }
    pop = a->next(pop, g);
    EXPECT_EQ(pop.origin[0], Origin::kElite);
    EXPECT_EQ(bits(pop.fitness[0]), bits(parent));
    score(pop, spec);
    pop.fitness[0] = parent;  // an elite keeps its fitness
  }
  EXPECT_GT(parent, first / 100);  // -sum of squares: a hundred times closer than the best start
  EXPECT_LT(sigma.back(), sigma.front() / 10);
  // A state that no (1+lambda)-ES has is refused, and nothing changes.
  std::vector<double> damaged = a->state();
  damaged.back() = -1;
  EXPECT_THROW(a->restore(damaged, 300), InputError);
  damaged = a->state();
  damaged[0] = 1.5;
  EXPECT_THROW(a->restore(damaged, 300), InputError);
}

// The two evolution strategies of mirrored pairs (openai_es.hpp, pgpe.hpp), each on a problem
// without physics: the sphere in 30 dimensions, fitness -f.
template <typename P>
class MirroredEs : public ::testing::Test {
 protected:
  GeneSpec spec = function_gene_spec(TaskConfig{FunctionKind::kSphere, 30});
  IslandSettings island = [] {
    IslandSettings c;
    c.population = 20;
    c.elitism = 0;
    return c;
  }();
  typename P::Config config;
  std::unique_ptr<Algorithm> make(int at = 0) const {
    AlgorithmConfigs configs;
    config_of<P>(configs) = config;
    return make_algorithm(algorithm_kind<P>(), {spec, {}, island, 11, at}, configs);
  }
  static void score(Population& pop) {
    for (int p = 0; p < pop.size(); ++p) {
      pop.fitness[p] = -function_value(FunctionKind::kSphere, pop.genome(p));
    }
  }
  // The sphere at the mean of a state (its first n values, in the unit box).
  double sphere_at_mean(const std::vector<double>& state) const {
    const Eigen::Map<const Eigen::VectorXd> mean(state.data(), spec.size());
    return function_value(FunctionKind::kSphere, decode_genotype(mean, spec));
  }
};
using MirroredKinds = ::testing::Types<OpenAiEsPlugin, PgpePlugin>;
TYPED_TEST_SUITE(MirroredEs, MirroredKinds);

// The two members of each pair are exact negatives of each other around the mean, and two
// islands draw different pairs.
TYPED_TEST(MirroredEs, PairsAreMirroredAroundTheMean) {
  if constexpr (std::is_same_v<TypeParam, PgpePlugin>) {
    this->config.sigma0 = 0.02;  // few coordinates clamped into the box
  }
  const auto a = this->make();
  const Population first = a->initial();
  ASSERT_EQ(first.size(), 20);
  const std::vector<double> state = a->state();
  ASSERT_EQ(std::ssize(state), a->state_size());
  const Eigen::Map<const Eigen::VectorXd> mean(state.data(), this->spec.size());
  int inside = 0;
  for (int p = 0; p < first.size(); p += 2) {
    const Eigen::VectorXd plus = encode_genome(first.genome(p), this->spec);
    const Eigen::VectorXd minus = encode_genome(first.genome(p + 1), this->spec);
    EXPECT_GT((plus - mean).norm(), 0.05) << p;
    EXPECT_EQ(first.origin[p], Origin::kOffspring);
    for (int k = 0; k < this->spec.size(); ++k) {
      // A coordinate clamped into the box has lost its mirror image.
      if (plus(k) <= 0 || plus(k) >= 1 || minus(k) <= 0 || minus(k) >= 1) continue;
      EXPECT_NEAR(plus(k) - mean(k), mean(k) - minus(k), 1e-12) << p << ", gene " << k;
      ++inside;
    }
  }
  EXPECT_GT(inside, 10 * 30 / 2);
  EXPECT_FALSE(same_bits(first, this->make(1)->initial()));
}

// start = "centre": the mean starts at the box's centre, on every island and seed alike.
TYPED_TEST(MirroredEs, ACentreStartBeginsAtTheMiddleOfEveryRange) {
  this->config.start = EsStart::kCentre;
  const std::vector<double> state = this->make()->state();
  for (int k = 0; k < this->spec.size(); ++k) EXPECT_EQ(state[k], 0.5) << k;
  EXPECT_EQ(this->make(1)->state(), state);
  this->config.start = EsStart::kRandom;
  EXPECT_NE(this->make()->state()[0], 0.5);
}

// Climbs the sphere from a random mean: the function at the mean falls a hundredfold.
TYPED_TEST(MirroredEs, ClimbsTheSphere) {
  if constexpr (std::is_same_v<TypeParam, OpenAiEsPlugin>) {
    // Weight decay pulls the mean to the box's centre, the sphere's optimum: off, to test the
    // gradient alone.
    this->config.weight_decay = 0;
  }
  const auto a = this->make();
  Population pop = a->initial();
  const double start = this->sphere_at_mean(a->state());
  for (std::int64_t g = 1; g <= 300; ++g) {
    this->score(pop);
    pop = advance(*a, pop, g);
  }
  const double end = this->sphere_at_mean(a->state());
  EXPECT_LT(end, start / 100) << "from " << start;
}

// A fresh island restored from the state after generation g draws the same generation g + 1 and
// reaches the same state from it, bit for bit; generations with immigrants (one far away and
// fitter than all, in a slot of a pair) and NaN fitness keep the state valid.
TYPED_TEST(MirroredEs, ResumesFromItsStateWithMigrantsAndNanFitness) {
  const auto a = this->make();
  Population pop = a->initial();
  for (std::int64_t g = 1; g <= 12; ++g) {
    this->score(pop);
    if (g % 3 == 0) {
      pop.set_genome(5, Genome(30, -5.0));  // a corner of the box
      pop.fitness[5] = 1.0;
      pop.origin[5] = Origin::kMigrant;
      pop.fitness[8] = std::numeric_limits<double>::quiet_NaN();
    }
    a->tell(pop, no_results(pop), g - 1);
    const std::vector<double> state = a->state();
    ASSERT_TRUE(std::all_of(state.begin(), state.end(), [](double v) { return std::isfinite(v); }))
        << "generation " << g - 1;
    const auto b = this->make();
    ASSERT_NO_THROW(b->restore(state, g - 1)) << "generation " << g - 1;
    Population next = a->next(pop, g);
    EXPECT_TRUE(same_bits(b->next(pop, g), next)) << "generation " << g;
    this->score(next);
    const auto c = this->make();
    c->restore(state, g - 1);
    c->tell(next, no_results(next), g);
    const auto d = this->make();
    d->restore(state, g - 1);
    d->tell(next, no_results(next), g);
    EXPECT_EQ(c->state(), d->state());
    pop = std::move(next);
  }
}

// Centred ranks: an invalid evaluation ranks last, like a NaN fitness, whatever fitness it
// reports; ties share their mean rank.
TEST(CentredRanks, InvalidAndNanRankLastAndTiesShare) {
  Population pop = make_population(4, 1);
  pop.fitness << 3, 1, 2, 1;
  std::vector<Evaluation> evaluations(4);
  const auto near = [](const Eigen::VectorXd& a, const Eigen::Vector4d& b) {
    return (a - b).cwiseAbs().maxCoeff() < 1e-15;
  };
  EXPECT_TRUE(near(centred_ranks(pop, evaluations), {0.5, -1.0 / 3, 1.0 / 6, -1.0 / 3}));
  evaluations[0].valid = false;
  EXPECT_TRUE(near(centred_ranks(pop, evaluations), {-0.5, 0, 0.5, 0}));
  pop.fitness[2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(near(centred_ranks(pop, evaluations), {-1.0 / 3, 1.0 / 3, -1.0 / 3, 1.0 / 3}));
}

// Mirrored pairs need an even population: an odd one is refused naming the key.
TYPED_TEST(MirroredEs, RefusesAnOddPopulation) {
  this->island.population = 7;
  const std::string error = testing::error_of([&] { this->make(); });
  EXPECT_NE(error.find("ga.population"), std::string::npos) << error;
  EXPECT_NE(error.find("even population, got 7"), std::string::npos) << error;
}

// A state no run can have is refused, and the island keeps its own.
TYPED_TEST(MirroredEs, RefusesADamagedState) {
  const auto a = this->make();
  Population pop = a->initial();
  for (std::int64_t g = 1; g <= 3; ++g) {
    this->score(pop);
    pop = advance(*a, pop, g);
  }
  const std::vector<double> good = a->state();
  const std::size_t n = 30;
  std::vector<std::pair<std::size_t, double>> damage = {
      {0, 1.5},                                           // mean outside the box
      {n + 1, std::numeric_limits<double>::quiet_NaN()},  // sigma, or Adam's m
      {good.size() - 1, 7},                               // the step count
  };
  if constexpr (std::is_same_v<TypeParam, PgpePlugin>) {
    damage.push_back({n, -0.1});       // a negative sigma
    damage.push_back({2 * n, 100.0});  // a velocity beyond max_speed
  } else {
    damage.push_back({n, 0.5});           // not the job's sigma
    damage.push_back({2 * n + 1, -1.0});  // a negative second moment
  }
  for (const auto& [at, value] : damage) {
    std::vector<double> bad = good;
    bad[at] = value;
    EXPECT_THROW(a->restore(bad, 2), InputError) << at;
    EXPECT_EQ(a->state(), good) << at;
  }
  EXPECT_NO_THROW(a->restore(good, 2));
  EXPECT_THROW(a->restore(good, 5), InputError);
}

// PGPE learns its standard deviations: they shrink as the sphere's mean closes in.
TEST(Pgpe, SigmaShrinksOnTheSphere) {
  const GeneSpec spec = function_gene_spec(TaskConfig{FunctionKind::kSphere, 30});
  IslandSettings island;
  island.population = 20;
  const AlgorithmConfigs configs;
  const auto a = make_algorithm(algorithm_kind<PgpePlugin>(), {spec, {}, island, 3, 0}, configs);
  Population pop = a->initial();
  for (std::int64_t g = 1; g <= 300; ++g) {
    for (int p = 0; p < pop.size(); ++p) {
      pop.fitness[p] = -function_value(FunctionKind::kSphere, pop.genome(p));
    }
    pop = advance(*a, pop, g);
  }
  const std::vector<double> state = a->state();
  const double largest = *std::max_element(state.begin() + 30, state.begin() + 60);
  EXPECT_LT(largest, 0.1 / 3);
}

}  // namespace
}  // namespace evowalk
