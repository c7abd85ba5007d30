// MAP-Elites as an island's algorithm: where an evaluated individual goes in the archive, which
// elite a cell keeps, what the next generation is made of, its state resumed bit for bit, and
// the [map_elites] table of a job.
#include "map_elites.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "cvt.hpp"
#include "error.hpp"
#include "job.hpp"
#include "problem.hpp"
#include "random.hpp"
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

// The k-d tree answers what a scan of every centre answers, ties to the lowest index included
// (on a lattice of centres, with repeated centres, every query point on a lattice too).
TEST(Cvt, TheNearestCentreIsTheOneAScanOfEveryCentreFinds) {
  for (int d = 1; d <= 4; ++d) {
    SCOPED_TRACE(d);
    RandomStream stream(3, 0, 0, static_cast<std::uint64_t>(d), Purpose::kTest);
    std::vector<double> centres;
    for (int c = 0; c < 300; ++c) {
      for (int k = 0; k < d; ++k) {
        // Half the centres on a coarse lattice, where ties are common; a few repeated.
        const double v = c % 2 == 0 ? std::floor(stream.uniform() * 4) / 4 : stream.uniform();
        centres.push_back(c % 37 == 36 ? centres[static_cast<std::size_t>(k)] : v);
      }
    }
    const NearestCentre nearest(centres, d);
    for (int q = 0; q < 2000; ++q) {
      std::vector<double> x(static_cast<std::size_t>(d));
      for (double& v : x) v = q % 2 == 0 ? std::floor(stream.uniform() * 9) / 8 : stream.uniform();
      int best = -1;
      double best_distance = std::numeric_limits<double>::infinity();
      for (int c = 0; c < 300; ++c) {
        double sum = 0;
        for (int k = 0; k < d; ++k) {
          const double gap =
              x[static_cast<std::size_t>(k)] - centres[static_cast<std::size_t>(c * d + k)];
          sum += gap * gap;
        }
        if (sum < best_distance) best = c, best_distance = sum;
      }
      ASSERT_EQ(nearest(x.data()), best) << q;
    }
  }
}

// The centres are a pure function of their keys, lie in the box, and after Lloyd's iterations
// cut it into cells of about equal volume: fresh uniform points fall about evenly in them, far
// more evenly than in the cells of the random points they started from.
TEST(Cvt, CentresAreAPureFunctionOfTheirKeysAndCutTheBoxEvenly) {
  const std::vector<double> lower = {0, -2}, upper = {1, 2};
  const auto centres = cvt_centres(50, lower, upper, 5000, 30, 7);
  EXPECT_EQ(bits(centres), bits(cvt_centres(50, lower, upper, 5000, 30, 7)));
  EXPECT_NE(bits(centres), bits(cvt_centres(50, lower, upper, 5000, 30, 8)));
  ASSERT_EQ(centres.size(), 100u);
  for (std::size_t c = 0; c < 50; ++c) {
    EXPECT_TRUE(centres[2 * c] > 0 && centres[2 * c] < 1);
    EXPECT_TRUE(centres[2 * c + 1] > -2 && centres[2 * c + 1] < 2);
  }
  // The spread of the cells' shares of 50,000 fresh points: largest over smallest.
  const auto spread = [&](const std::vector<double>& at) {
    const NearestCentre nearest(at, 2);
    std::vector<int> counts(50, 0);
    RandomStream stream(11, 0, 0, 0, Purpose::kTest);
    for (int s = 0; s < 50'000; ++s) {
      const double x[2] = {stream.uniform(0, 1), stream.uniform(-2, 2)};
      ++counts[static_cast<std::size_t>(nearest(x))];
    }
    const auto [least, most] = std::minmax_element(counts.begin(), counts.end());
    return static_cast<double>(*most) / std::max(*least, 1);
  };
  const double lloyd = spread(centres);
  const double random = spread(cvt_centres(50, lower, upper, 5000, 0, 7));
  EXPECT_LT(lloyd, 2.5);         // 2.24 here; cells on the box's edges differ most
  EXPECT_GT(random, 3 * lloyd);  // 7.9
}

// A CVT archive: an individual goes to the cell of the nearest centre, which cell_centres()
// gives as the log stores them; a grid's centres are its bins'.
TEST_F(Archive, ACvtArchivePutsAnIndividualInTheCellOfTheNearestCentre) {
  EXPECT_EQ(make()->cell_centres()[0], 0.125);  // bin (0, 0) of 4 x 2 over [0, 1]^2
  EXPECT_EQ(make()->cell_centres()[1], 0.25);
  EXPECT_EQ(make()->cell_centres()[3 * 2 + 1], 0.75);  // cell 3: bins (1, 1)
  config.cells = 20;
  config.cvt_samples = 2000;
  const auto a = make();
  ASSERT_EQ(a->archive(), (Algorithm::Archive{20, kWidth}));
  const std::vector<double> centres = a->cell_centres();
  ASSERT_EQ(centres.size(), 40u);
  EXPECT_EQ(bits(centres), bits(cvt_centres(20, config.lower, config.upper, 2000, 20, 9)));
  EXPECT_EQ(bits(centres), bits(make(1)->cell_centres()));  // every island's cells are the same
  Population pop = population({{0.3, 0.7, 0.5}, {0.9, 0.05, 0.0}}, {1.0, 2.0});
  a->tell(pop, std::vector<Evaluation>(2), 0);
  const std::vector<double> state = a->state();
  const NearestCentre nearest(centres, 2);
  for (int p = 0; p < 2; ++p) {
    const double x[2] = {pop.genome(p)[0], pop.genome(p)[1]};
    EXPECT_EQ(cell(state, nearest(x))[0], pop.fitness[p]);
  }
}

TEST_F(Archive, StartingAtTheCentreDrawsGenerationZeroAndAnEmptyArchivesBatchesAboutIt) {
  config.start = MapElitesStart::kCentre;
  config.iso_sigma = 0.01;
  const auto a = make(2);
  const Population first = a->initial();
  for (int p = 0; p < first.size(); ++p) {
    RandomStream stream(9, 2, 0, static_cast<std::uint64_t>(p), Purpose::kInitial);
    const Genome g = first.genome(p);
    for (std::size_t k = 0; k < g.size(); ++k) {
      const Gene& gene = spec.genes[k];
      const double unit = 0.5 + 0.01 * stream.normal();
      EXPECT_EQ(bits(g[k]), bits(gene.lower + unit * (gene.upper - gene.lower))) << p << " " << k;
    }
  }
  // Nothing valid told: the next batch is again about the centre, from its own streams.
  std::vector<Evaluation> invalid(5);
  for (Evaluation& e : invalid) e.valid = false;
  a->tell(first, invalid, 0);
  const Population next = a->next(first, 1);
  for (int p = 0; p < next.size(); ++p) {
    EXPECT_NEAR(next.genome(p)[0], 0.5, 0.06);  // 6 sd of 0.01 of a box of 1
    EXPECT_NEAR(next.genome(p)[1], 0.5, 0.06);
    EXPECT_NEAR(next.genome(p)[2], 0.0, 0.12);
  }
}

TEST(MapElitesJob, TheLinearProjectionSphereGivesItsMeasuresAsDescriptors) {
  const Job job = parse_job(
      "[task]\nkind = \"lp_sphere\"\ndimension = 100\n[algorithm]\nkind = \"map_elites\"\n"
      "[map_elites]\ndescriptors = [\"m0\", \"m1\"]\nbins = [100, 100]\nstart = \"centre\"\n",
      "lp.toml");
  const MapElitesConfig& c = job.config<MapElitesPlugin>();
  EXPECT_EQ(c.lower, (std::vector<double>{-256, -256}));
  EXPECT_EQ(c.upper, (std::vector<double>{256, 256}));
  EXPECT_EQ(c.start, MapElitesStart::kCentre);
  EXPECT_NE(resolved_toml(job).find("start = \"centre\""), std::string::npos);
  // The default start leaves the resolved job as it was before the key.
  EXPECT_EQ(
      resolved_toml(parse_job("[algorithm]\nkind = \"map_elites\"\n", "m.toml")).find("start ="),
      std::string::npos);
  EXPECT_NE(error_of([] {
              parse_job("[algorithm]\nkind = \"map_elites\"\n[map_elites]\nstart = \"edge\"\n",
                        "bad.toml");
            }).find("map_elites.start"),
            std::string::npos);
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
      {"cells = -1", "map_elites.cells: expected an integer in [0, 1000000]"},
      {"cells = 2000\ncvt_samples = 1000",
       "map_elites.cvt_samples: is 1000, but a CVT of 2000 cells (map_elites.cells) is made from "
       "at least as many points"},
      {"cvt_iterations = 1001", "map_elites.cvt_iterations: expected an integer in [0, 1000]"},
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
