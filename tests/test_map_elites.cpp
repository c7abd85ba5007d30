// MAP-Elites as an island's algorithm: where an evaluated individual goes in the archive, which
// elite a cell keeps, what the next generation is made of, its state resumed bit for bit, and
// the [map_elites] table of a job.
#include "map_elites.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "error.hpp"
#include "job.hpp"
#include "problem.hpp"
#include "registry.hpp"
#include "test_support.hpp"

namespace evowalk {
namespace {

using testing::bits;
using testing::error_of;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Two genes in [0, 1], spanning a 4 x 2 archive by themselves, and a third in [-1, 1].
GeneSpec three_genes() {
  GeneSpec spec;
  spec.genes = {{"a", "1", 0, 1}, {"b", "1", 0, 1}, {"c", "1", -1, 1}};
  return spec;
}

class Archive : public ::testing::Test {
 protected:
  GeneSpec spec = three_genes();
  IslandSettings ga = [] {
    IslandSettings c;
    c.population = 5;
    c.elitism = 0;
    return c;
  }();
  MapElitesConfig config = [] {
    MapElitesConfig c;
    c.descriptors = {"a", "b"};
    c.bins = {4, 2};
    c.lower = {0, 0};
    c.upper = {1, 1};
    return c;
  }();
  static constexpr int kWidth = 3 + 2 + 3;  // fitness, generation, index, a, b, genome

  std::unique_ptr<Algorithm> make(int island = 0) const {
    AlgorithmConfigs configs;
    config_of<MapElitesPlugin>(configs) = config;
    return make_algorithm(algorithm_kind<MapElitesPlugin>(),
                          {spec, problem_of(TaskConfig{}).measures(), ga, 9, island}, configs);
  }

  // A population of the given genomes and fitness, every result valid.
  static Population population(const std::vector<Genome>& genomes,
                               const std::vector<double>& fitness) {
    Population pop = make_population(static_cast<int>(genomes.size()), 3);
    for (int p = 0; p < pop.size(); ++p) {
      pop.set_genome(p, genomes[static_cast<std::size_t>(p)]);
      pop.fitness[p] = fitness[static_cast<std::size_t>(p)];
    }
    return pop;
  }

  static std::vector<double> cell(const std::vector<double>& state, int c) {
    return {state.begin() + c * kWidth, state.begin() + (c + 1) * kWidth};
  }
};

TEST_F(Archive, AnIndividualGoesToTheCellOfItsDescriptorsAndTheFittestStays) {
  const auto a = make();
  ASSERT_EQ(a->state_size(), 8 * kWidth);
  for (double v : a->state()) EXPECT_TRUE(std::isnan(v));  // empty
  // a = 0.3 -> bin 1 of 4, b = 0.7 -> bin 1 of 2: cell 1 * 2 + 1 = 3.
  Population pop = population({{0.3, 0.7, 0.5},
                               {0.3, 0.8, -0.5},   // cell 3 too, fitter: replaces the first
                               {0.31, 0.9, 0.25},  // cell 3, equal fitness: the elite stays
                               {1.0, -0.0, 0.0},   // a = upper goes to the last bin: cell 6
                               {0.0, 0.2, 1.0}},   // invalid: not in the archive
                              {1.0, 2.0, 2.0, -4.0, 100.0});
  std::vector<Evaluation> results(5);
  results[4].valid = false;
  a->tell(pop, results, 7);
  const std::vector<double> state = a->state();
  EXPECT_EQ(cell(state, 3), (std::vector<double>{2.0, 7, 1, 0.3, 0.8, 0.3, 0.8, -0.5}));
  EXPECT_EQ(cell(state, 6), (std::vector<double>{-4.0, 7, 3, 1.0, 0.0, 1.0, 0.0, 0.0}));
  int filled = 0;
  for (int c = 0; c < 8; ++c)
    filled += std::isnan(state[static_cast<std::size_t>(c * kWidth)]) ? 0 : 1;
  EXPECT_EQ(filled, 2);
  // A later generation's fitter individual in cell 6 replaces its elite; a NaN fitness never
  // enters.
  Population later = population({{0.9, 0.1, 0.75}, {0.1, 0.1, 0.0}}, {-1.0, kNaN});
  a->tell(later, std::vector<Evaluation>(2), 8);
  EXPECT_EQ(cell(a->state(), 6), (std::vector<double>{-1.0, 8, 0, 0.9, 0.1, 0.9, 0.1, 0.75}));
  EXPECT_TRUE(std::isnan(a->state()[0]));
}

TEST_F(Archive, OutOfRangeDescriptorsGoToTheEdgeCells) {
  config.lower = {0.25, 0.0};
  config.upper = {0.75, 0.5};
  const auto a = make();
  a->tell(population({{0.1, 0.9, 0}, {0.9, 0.1, 0}}, {1, 1}), std::vector<Evaluation>(2), 0);
  const std::vector<double> state = a->state();
  EXPECT_EQ(state[1 * kWidth], 1.0);      // a below its range: bin 0; b above: bin 1
  EXPECT_EQ(state[6 * kWidth], 1.0);      // a above: bin 3; b in bin 0
  EXPECT_EQ(state[1 * kWidth + 3], 0.1);  // the descriptor as measured, not clamped
}

TEST_F(Archive, GaitDescriptorsComeFromTheEpisodeMetrics) {
  config.descriptors = {"front_duty", "hind_duty"};
  const auto a = make();
  EvalResult episode;
  episode.duty_factor = {0.25, 0.25, 0.75, 1.0};  // front 0.25: bin 1 of 4; hind 0.875: 1
  const std::vector<Evaluation> results = {
      {true, problem_of(TaskConfig{}).measure_values(episode)}};
  a->tell(population({{0.5, 0.5, 0}}, {3}), results, 2);
  const std::vector<double> state = a->state();
  EXPECT_EQ(cell(state, 3), (std::vector<double>{3, 2, 0, 0.25, 0.875, 0.5, 0.5, 0}));
}

TEST_F(Archive, EachLegsDutyFactorIsADescriptor) {
  config.descriptors = {"front_right_duty", "hind_left_duty"};
  const auto a = make();
  EvalResult episode;
  // Front right 0.3: bin 1 of 4; hind left 0.6: bin 1 of 2; cell 1 x 2 + 1. The pairs' means
  // (0.6 and 0.35) would make it cell 4.
  episode.duty_factor = {0.9, 0.3, 0.6, 0.1};
  const std::vector<Evaluation> results = {
      {true, problem_of(TaskConfig{}).measure_values(episode)}};
  a->tell(population({{0.5, 0.5, 0}}, {3}), results, 2);
  const std::vector<double> state = a->state();
  EXPECT_EQ(cell(state, 3), (std::vector<double>{3, 2, 0, 0.3, 0.6, 0.5, 0.5, 0}));
}

TEST_F(Archive, TheNextGenerationVariesItsElitesAndIsRandomWhileTheArchiveIsEmpty) {
  const auto a = make();
  const Population first = a->initial();
  ASSERT_EQ(first.size(), 5);
  // Nothing valid yet: generation 1 is random, like generation 0 but not the same walkers.
  a->tell(first, std::vector<Evaluation>(5), 0);  // fitness NaN: nothing enters
  const Population random = a->next(first, 1);
  for (int p = 0; p < 5; ++p) {
    EXPECT_EQ(random.origin[static_cast<std::size_t>(p)], Origin::kRandom);
    EXPECT_NE(bits(random.genomes(p, 0)), bits(first.genomes(p, 0)));
  }
  // One elite: every child is a small variation of it, in the box.
  a->tell(population({{0.6, 0.6, 0.0}}, {1}), std::vector<Evaluation>(1), 1);
  const Population children = a->next(random, 2);
  for (int p = 0; p < 5; ++p) {
    EXPECT_EQ(children.origin[static_cast<std::size_t>(p)], Origin::kOffspring);
    EXPECT_EQ(children.parents[static_cast<std::size_t>(p)], (std::array<std::int64_t, 2>{-1, -1}));
    EXPECT_NO_THROW(validate_genome(children.genome(p), spec, "child"));
    EXPECT_NEAR(children.genomes(p, 0), 0.6, 0.3);
    EXPECT_NE(children.genomes(p, 0), 0.6);
  }
  // Its streams: the same island and generation give the same children, another island others.
  const auto b = make();
  b->restore(a->state(), 1);
  EXPECT_EQ(bits(b->next(random, 2).genomes(3, 1)), bits(children.genomes(3, 1)));
  const auto other = make(1);
  other->restore(a->state(), 1);
  EXPECT_NE(bits(other->next(random, 2).genomes(3, 1)), bits(children.genomes(3, 1)));
}

// Run on a smooth problem, an island restored from the state logged with generation 5 goes on
// with the bits of the uninterrupted one, and the archive fills.
TEST_F(Archive, ResumesFromItsLoggedStateBitForBitAndFills) {
  ga.population = 16;
  auto score = [](Population& pop) {
    for (int p = 0; p < pop.size(); ++p) pop.fitness[p] = -std::pow(pop.genomes(p, 2), 2);
  };
  const auto a = make();
  Population pop = a->initial();
  std::vector<double> logged;
  Population at_logged;
  for (int g = 1; g <= 12; ++g) {
    score(pop);
    a->tell(pop, std::vector<Evaluation>(16), g - 1);
    if (g == 6) {
      logged = a->state();
      at_logged = pop;
    }
    pop = a->next(pop, g);
  }
  const auto b = make();
  b->restore(logged, 5);
  Population again = b->next(at_logged, 6);
  for (int g = 7; g <= 12; ++g) {
    score(again);
    b->tell(again, std::vector<Evaluation>(16), g - 1);
    again = b->next(again, g);
  }
  for (int p = 0; p < 16; ++p) {
    for (int k = 0; k < 3; ++k) EXPECT_EQ(bits(again.genomes(p, k)), bits(pop.genomes(p, k)));
  }
  EXPECT_EQ(a->state(), b->state());
  int filled = 0;
  for (int c = 0; c < 8; ++c)
    filled += std::isnan(a->state()[static_cast<std::size_t>(c * kWidth)]) ? 0 : 1;
  EXPECT_EQ(filled, 8);
}

TEST(MapElitesJob, IsReadWithItsDefaultsAndResolved) {
  const Job walker = parse_job("[algorithm]\nkind = \"map_elites\"\n", "m.toml");
  EXPECT_EQ(walker.config<MapElitesPlugin>().descriptors,
            (std::vector<std::string>{"front_duty", "hind_duty"}));
  EXPECT_EQ(walker.config<MapElitesPlugin>().bins, (std::vector<int>{10, 10}));
  EXPECT_EQ(walker.config<MapElitesPlugin>().lower, (std::vector<double>{0, 0}));
  EXPECT_EQ(walker.config<MapElitesPlugin>().upper, (std::vector<double>{1, 1}));
  const std::string resolved = resolved_toml(walker);
  EXPECT_NE(resolved.find("[map_elites]\ndescriptors = [\"front_duty\", \"hind_duty\"]\nbins = "
                          "[10, 10]\nlower = [0.0, 0.0]\nupper = [1.0, 1.0]\n"),
            std::string::npos)
      << resolved;
  // The resolved job reads back as itself.
  EXPECT_EQ(resolved_toml(parse_job(resolved, "resolved.toml")), resolved);
  // A GA job does not mention it.
  EXPECT_EQ(resolved_toml(parse_job("", "ga.toml")).find("map_elites"), std::string::npos);

  // A function task's defaults are its first two genes, over their box.
  const Job f = parse_job(
      "[task]\nkind = \"rastrigin\"\ndimension = 3\n[algorithm]\nkind = \"map_elites\"\n"
      "[map_elites]\ndescriptors = [\"x2\"]\nbins = [50]\n",
      "f.toml");
  EXPECT_EQ(f.config<MapElitesPlugin>().descriptors, (std::vector<std::string>{"x2"}));
  EXPECT_EQ(f.config<MapElitesPlugin>().lower, (std::vector<double>{-5.12}));
  EXPECT_EQ(parse_job("[task]\nkind = \"sphere\"\ndimension = 1\n", "one.toml")
                .config<MapElitesPlugin>()
                .descriptors,
            (std::vector<std::string>{"x0"}));
}

TEST(MapElitesJob, BadTablesAreRefusedNamingTheKey) {
  const std::string head = "[algorithm]\nkind = \"map_elites\"\n[map_elites]\n";
  struct Case {
    std::string table, message;
  };
  const std::vector<Case> cases = {
      {"descriptors = [\"gallop\"]",
       "map_elites.descriptors[0]: expected a gait descriptor "
       "(front_duty, hind_duty, speed, height, tilt, front_left_duty, front_right_duty, "
       "hind_left_duty, hind_right_duty) or a gene name"},
      {"descriptors = []", "map_elites.descriptors: expected an array of 1 to 4"},
      {"descriptors = [\"speed\", \"tilt\", \"height\", \"front_duty\", \"hind_duty\"]",
       "map_elites.descriptors: expected an array of 1 to 4"},
      {"descriptors = [\"front_left_duty\", \"front_right_duty\", \"hind_left_duty\", "
       "\"hind_right_duty\"]\nbins = [10, 10, 11, 10]",
       "map_elites.bins[2]: expected an integer in [1, 10]"},
      {"descriptors = [\"speed\", \"speed\"]", "names \"speed\" twice"},
      {"bins = [10]", "map_elites.bins: expected an array of 2 (one per descriptor)"},
      {"bins = [10, 101]", "map_elites.bins[1]: expected an integer in [1, 100]"},
      {"bins = [10, 0]", "map_elites.bins[1]: expected an integer in [1, 100]"},
      {"lower = [0.5, 0.0]\nupper = [0.5, 1.0]", "descriptor front_duty: its range [0.5, 0.5]"},
      {"upper = [1.0, \"x\"]", "map_elites.upper[1]: expected a number"},
      {"iso_sigma = -0.1", "map_elites.iso_sigma: expected a number in [0, 1]"},
      {"bin = [3, 3]", "map_elites.bin: unknown key"},
  };
  for (const Case& c : cases) {
    EXPECT_NE(error_of([&] { parse_job(head + c.table + "\n", "bad.toml"); }).find(c.message),
              std::string::npos)
        << c.table << "\n"
        << error_of([&] { parse_job(head + c.table + "\n", "bad.toml"); });
  }
  // Gait descriptors need a walker; a function task has genes only.
  EXPECT_NE(error_of([] {
              parse_job("[task]\nkind = \"sphere\"\n[map_elites]\ndescriptors = [\"speed\"]\n",
                        "f.toml");
            }).find("expected a gene name (x0, x1, ...)"),
            std::string::npos);
}

}  // namespace
}  // namespace evowalk
