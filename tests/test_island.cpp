#include "island.hpp"

#include "episode.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "episode.hpp"
#include "ga.hpp"
#include "random.hpp"
#include "runlog.hpp"
#include "test_support.hpp"

namespace evowalk {
namespace {

using Edges = std::vector<std::pair<int, int>>;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr int kGenes = 3;

// Upper 1e-4 quantiles of the chi-square distribution with 7 and 9 degrees of freedom.
constexpr double kChiSquare7 = 29.88;
constexpr double kChiSquare9 = 33.72;

using testing::bits;

std::size_t at(int i) { return static_cast<std::size_t>(i); }

using testing::chi_square;

bool same_result(const EvalResult& a, const EvalResult& b) {
  if (a.valid != b.valid || a.termination != b.termination || a.steps != b.steps) return false;
  const std::vector<double> xa = {a.fitness,     a.distance,          a.speed,           a.sim_time,
                                  a.mean_height, a.min_height,        a.mean_tilt,       a.max_tilt,
                                  a.energy,      a.cost_of_transport, a.max_limit_excess};
  const std::vector<double> xb = {b.fitness,     b.distance,          b.speed,           b.sim_time,
                                  b.mean_height, b.min_height,        b.mean_tilt,       b.max_tilt,
                                  b.energy,      b.cost_of_transport, b.max_limit_excess};
  for (std::size_t k = 0; k < xa.size(); ++k) {
    if (bits(xa[k]) != bits(xb[k])) return false;
  }
  for (std::size_t k = 0; k < a.leg_activity.size(); ++k) {
    if (bits(a.leg_activity[k]) != bits(b.leg_activity[k])) return false;
  }
  return true;
}

bool same_row(const Population& a, int p, const Population& b, int q) {
  for (Eigen::Index k = 0; k < a.genomes.cols(); ++k) {
    if (bits(a.genomes(p, k)) != bits(b.genomes(q, k))) return false;
  }
  return true;
}

// True if individual p of a and q of b agree bit for bit in genome, fitness, origin, parents.
bool same_individual(const Population& a, int p, const Population& b, int q) {
  return same_row(a, p, b, q) && bits(a.fitness[p]) == bits(b.fitness[q]) &&
         a.origin[at(p)] == b.origin[at(q)] && a.parents[at(p)] == b.parents[at(q)];
}

// Islands with the given fitness; gene k of individual p of island i holds
// 1000 i + 10 p + k + 0.25, so every genome is unique and names its home island.
struct World {
  std::vector<Population> islands;
  std::vector<std::vector<EvalResult>> results;
};

World make_world(const std::vector<std::vector<double>>& fitness) {
  World w;
  for (std::size_t i = 0; i < fitness.size(); ++i) {
    const auto size = static_cast<int>(fitness[i].size());
    Population pop = make_population(size, kGenes);
    std::vector<EvalResult> results(at(size));
    for (int p = 0; p < size; ++p) {
      const auto di = static_cast<double>(i);
      for (int k = 0; k < kGenes; ++k) pop.genomes(p, k) = 1000.0 * di + 10.0 * p + k + 0.25;
      pop.fitness[p] = fitness[i][at(p)];
      pop.origin[at(p)] = p == 0 ? Origin::kElite : Origin::kOffspring;
      pop.parents[at(p)] = {p, p + 1};
      EvalResult& r = results[at(p)];
      r.fitness = fitness[i][at(p)];
      r.valid = p % 2 == 0;
      r.termination = Termination::kNoProgress;
      r.distance = 100.0 * di + p;
      r.speed = 0.5 + p;
      r.steps = 1000 * static_cast<std::int64_t>(i) + p;
      r.leg_activity = {di, 1.0 * p, 2.0, 3.0};
      r.energy = 7.0 * p + di;
    }
    w.islands.push_back(std::move(pop));
    w.results.push_back(std::move(results));
  }
  return w;
}

// n islands of `size` individuals with fitness drawn uniformly from the test stream `seed`.
World random_world(int n, int size, std::uint64_t seed) {
  std::vector<std::vector<double>> fitness(at(n));
  for (int i = 0; i < n; ++i) {
    RandomStream stream(seed, static_cast<std::uint64_t>(i), 0, 0, Purpose::kTest);
    for (int p = 0; p < size; ++p) fitness[at(i)].push_back(stream.uniform());
  }
  return make_world(fitness);
}

bool same_world(const World& a, const World& b) {
  if (a.islands.size() != b.islands.size()) return false;
  for (std::size_t i = 0; i < a.islands.size(); ++i) {
    const Population& pa = a.islands[i];
    const Population& pb = b.islands[i];
    if (pa.size() != pb.size()) return false;
    for (int p = 0; p < pa.size(); ++p) {
      if (!same_individual(pa, p, pb, p) || !same_result(a.results[i][at(p)], b.results[i][at(p)]))
        return false;
    }
  }
  return true;
}

bool same_records(const std::vector<MigrationRecord>& a, const std::vector<MigrationRecord>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t k = 0; k < a.size(); ++k) {
    if (a[k].generation != b[k].generation || a[k].source_island != b[k].source_island ||
        a[k].source_index != b[k].source_index || a[k].target_island != b[k].target_island ||
        a[k].target_index != b[k].target_index || bits(a[k].fitness) != bits(b[k].fitness))
      return false;
  }
  return true;
}

// (source_island, source_index, target_island, target_index) of every record.
std::vector<std::array<std::int64_t, 4>> moves_of(const std::vector<MigrationRecord>& records) {
  std::vector<std::array<std::int64_t, 4>> moves;
  for (const MigrationRecord& r : records)
    moves.push_back({r.source_island, r.source_index, r.target_island, r.target_index});
  return moves;
}

IslandConfig config_of(int count, Topology topology, int migrants,
                       MigrantSelect select = MigrantSelect::kBest,
                       MigrantReplace replace = MigrantReplace::kWorst) {
  IslandConfig c;
  c.count = count;
  c.topology = topology;
  c.interval = 10;
  c.migrants = migrants;
  c.select = select;
  c.replace = replace;
  return c;
}

std::vector<MigrationRecord> migrate_world(World& w, const IslandConfig& config, int protect,
                                           std::uint64_t seed, std::int64_t generation) {
  const std::vector<MigrationRecord> records =
      migrate(w.islands, config, protect, seed, generation);
  move_with_migrants<EvalResult>(records, w.results);
  return records;
}

// Every slot that received a migrant holds the record's source genome, fitness and result, and
// a genome from another island, with origin kMigrant and no parents; every other slot is
// unchanged bit for bit.
void expect_consistent(const World& before, const World& after,
                       const std::vector<MigrationRecord>& records) {
  std::set<std::pair<std::int64_t, std::int64_t>> filled;
  for (const MigrationRecord& r : records) {
    const auto s = at(static_cast<int>(r.source_island));
    const auto t = at(static_cast<int>(r.target_island));
    const auto si = static_cast<int>(r.source_index);
    const auto ti = static_cast<int>(r.target_index);
    EXPECT_NE(s, t);
    EXPECT_TRUE(filled.insert({r.target_island, r.target_index}).second) << "slot filled twice";
    const Population& src = before.islands[s];
    const Population& dst = after.islands[t];
    EXPECT_TRUE(same_row(dst, ti, src, si));
    EXPECT_EQ(bits(dst.fitness[ti]), bits(src.fitness[si]));
    EXPECT_EQ(bits(r.fitness), bits(src.fitness[si]));
    EXPECT_TRUE(same_result(after.results[t][at(ti)], before.results[s][at(si)]));
    EXPECT_EQ(dst.origin[at(ti)], Origin::kMigrant);
    EXPECT_EQ(dst.parents[at(ti)], (std::array<std::int64_t, 2>{-1, -1}));
    // The genome names its home island: never the island it arrived in.
    EXPECT_NE(static_cast<std::size_t>(std::floor(dst.genomes(ti, 0) / 1000)), t);
  }
  for (std::size_t t = 0; t < after.islands.size(); ++t) {
    for (int p = 0; p < after.islands[t].size(); ++p) {
      if (filled.count({static_cast<std::int64_t>(t), p}) != 0) continue;
      EXPECT_TRUE(same_individual(after.islands[t], p, before.islands[t], p))
          << "island " << t << " individual " << p;
      EXPECT_TRUE(same_result(after.results[t][at(p)], before.results[t][at(p)]));
    }
  }
}

// The names are the job file's spellings and parse back.
TEST(IslandNames, RoundTrip) {
  EXPECT_STREQ(topology_name(Topology::kOneWayRing), "one_way_ring");
  EXPECT_STREQ(topology_name(Topology::kTwoWayRing), "two_way_ring");
  EXPECT_STREQ(topology_name(Topology::kFull), "full");
  EXPECT_STREQ(topology_name(Topology::kRandom), "random");
  EXPECT_STREQ(topology_name(Topology::kNone), "none");
  EXPECT_STREQ(migrant_select_name(MigrantSelect::kBest), "best");
  EXPECT_STREQ(migrant_select_name(MigrantSelect::kRandom), "random");
  EXPECT_STREQ(migrant_select_name(MigrantSelect::kTournament), "tournament");
  EXPECT_STREQ(migrant_replace_name(MigrantReplace::kWorst), "worst");
  EXPECT_STREQ(migrant_replace_name(MigrantReplace::kRandom), "random");
  for (Topology t : {Topology::kOneWayRing, Topology::kTwoWayRing, Topology::kFull,
                     Topology::kRandom, Topology::kNone})
    EXPECT_EQ(parse_topology(topology_name(t)), t);
  for (MigrantSelect s : {MigrantSelect::kBest, MigrantSelect::kRandom, MigrantSelect::kTournament})
    EXPECT_EQ(parse_migrant_select(migrant_select_name(s)), s);
  for (MigrantReplace r : {MigrantReplace::kWorst, MigrantReplace::kRandom})
    EXPECT_EQ(parse_migrant_replace(migrant_replace_name(r)), r);
  EXPECT_EQ(parse_topology("ring"), std::nullopt);
  EXPECT_EQ(parse_migrant_select("Best"), std::nullopt);
  EXPECT_EQ(parse_migrant_replace(""), std::nullopt);
}

// Migrations happen at positive multiples of the interval, and only with islands to connect.
TEST(MigrationGeneration, MultiplesOfTheInterval) {
  IslandConfig c = config_of(4, Topology::kOneWayRing, 1);
  EXPECT_FALSE(is_migration_generation(c, 0));
  EXPECT_FALSE(is_migration_generation(c, 5));
  EXPECT_FALSE(is_migration_generation(c, 15));
  EXPECT_FALSE(is_migration_generation(c, -10));
  EXPECT_TRUE(is_migration_generation(c, 10));
  EXPECT_TRUE(is_migration_generation(c, 20));
  EXPECT_TRUE(is_migration_generation(c, 1'000'000'000'000));
  c.interval = 1;
  for (std::int64_t g = 1; g < 5; ++g) EXPECT_TRUE(is_migration_generation(c, g));
  EXPECT_FALSE(is_migration_generation(c, 0));
  c.interval = 3;
  EXPECT_TRUE(is_migration_generation(c, 9));
  EXPECT_FALSE(is_migration_generation(c, 10));
  c.topology = Topology::kNone;
  EXPECT_FALSE(is_migration_generation(c, 9));
  c.topology = Topology::kFull;
  c.count = 1;
  EXPECT_FALSE(is_migration_generation(c, 9));
  EXPECT_FALSE(is_migration_generation(IslandConfig{}, 10));
}

// One-way ring: i -> i + 1 mod n.
TEST(MigrationEdges, OneWayRing) {
  const auto edges = [](int n) {
    return migration_edges(config_of(n, Topology::kOneWayRing, 1), 7, 10);
  };
  EXPECT_EQ(edges(1), Edges{});
  EXPECT_EQ(edges(2), (Edges{{0, 1}, {1, 0}}));
  EXPECT_EQ(edges(3), (Edges{{0, 1}, {1, 2}, {2, 0}}));
  EXPECT_EQ(edges(5), (Edges{{0, 1}, {1, 2}, {2, 3}, {3, 4}, {4, 0}}));
}

// Two-way ring: i -> i + 1 and i -> i - 1, one edge per direction when n == 2.
TEST(MigrationEdges, TwoWayRing) {
  const auto edges = [](int n) {
    return migration_edges(config_of(n, Topology::kTwoWayRing, 1), 7, 10);
  };
  EXPECT_EQ(edges(1), Edges{});
  EXPECT_EQ(edges(2), (Edges{{0, 1}, {1, 0}}));
  EXPECT_EQ(edges(3), (Edges{{0, 1}, {0, 2}, {1, 0}, {1, 2}, {2, 0}, {2, 1}}));
  EXPECT_EQ(
      edges(5),
      (Edges{{0, 1}, {0, 4}, {1, 0}, {1, 2}, {2, 1}, {2, 3}, {3, 2}, {3, 4}, {4, 0}, {4, 3}}));
}

// Full: every ordered pair of distinct islands.
TEST(MigrationEdges, Full) {
  const auto edges = [](int n) { return migration_edges(config_of(n, Topology::kFull, 1), 7, 10); };
  EXPECT_EQ(edges(1), Edges{});
  EXPECT_EQ(edges(2), (Edges{{0, 1}, {1, 0}}));
  EXPECT_EQ(edges(3), (Edges{{0, 1}, {0, 2}, {1, 0}, {1, 2}, {2, 0}, {2, 1}}));
  EXPECT_EQ(edges(5), (Edges{{0, 1}, {0, 2}, {0, 3}, {0, 4}, {1, 0}, {1, 2}, {1, 3},
                             {1, 4}, {2, 0}, {2, 1}, {2, 3}, {2, 4}, {3, 0}, {3, 1},
                             {3, 2}, {3, 4}, {4, 0}, {4, 1}, {4, 2}, {4, 3}}));
}

// None: no edges at all.
TEST(MigrationEdges, None) {
  for (int n : {1, 2, 3, 5})
    EXPECT_EQ(migration_edges(config_of(n, Topology::kNone, 1), 7, 10), Edges{});
}

// Random with probability 0 is empty, with probability 1 (degree >= n - 1) is full.
TEST(MigrationEdges, RandomAtTheExtremes) {
  for (int n : {1, 2, 3, 5}) {
    IslandConfig c = config_of(n, Topology::kRandom, 1);
    c.random_degree = 0;
    EXPECT_EQ(migration_edges(c, 7, 10), Edges{}) << n;
    IslandConfig full = config_of(n, Topology::kFull, 1);
    for (double degree : {static_cast<double>(n - 1), 100.0}) {
      c.random_degree = degree;
      for (std::int64_t g = 10; g <= 50; g += 10)
        EXPECT_EQ(migration_edges(c, 7, g), migration_edges(full, 7, g)) << n;
    }
  }
}

// The fixed topologies do not depend on seed or generation.
TEST(MigrationEdges, FixedTopologiesIgnoreSeedAndGeneration) {
  for (Topology t : {Topology::kOneWayRing, Topology::kTwoWayRing, Topology::kFull}) {
    const IslandConfig c = config_of(5, t, 1);
    const Edges reference = migration_edges(c, 1, 10);
    for (std::uint64_t seed : {2u, 99u})
      for (std::int64_t g : {20, 30, 1000}) EXPECT_EQ(migration_edges(c, seed, g), reference);
  }
}

// The random graph is a function of (seed, generation): sorted, no self loops, redrawn each time.
TEST(RandomGraph, DeterministicPerSeedAndGenerationAndRedrawn) {
  IslandConfig c = config_of(5, Topology::kRandom, 1);
  c.random_degree = 2;
  std::set<Edges> distinct;
  for (std::int64_t g = 10; g <= 1000; g += 10) {
    const Edges e = migration_edges(c, 42, g);
    EXPECT_EQ(migration_edges(c, 42, g), e);
    EXPECT_TRUE(std::is_sorted(e.begin(), e.end()));
    EXPECT_EQ(std::adjacent_find(e.begin(), e.end()), e.end());
    for (const auto& [s, t] : e) {
      EXPECT_NE(s, t);
      EXPECT_GE(s, 0);
      EXPECT_LT(s, 5);
      EXPECT_GE(t, 0);
      EXPECT_LT(t, 5);
    }
    distinct.insert(e);
  }
  // 100 draws of a 20-pair graph with p = 1/2 repeat with probability about 100^2 / 2^21.
  EXPECT_GE(distinct.size(), 95u);
  int seed_differs = 0;
  for (std::int64_t g = 10; g <= 200; g += 10)
    seed_differs += migration_edges(c, 42, g) != migration_edges(c, 43, g) ? 1 : 0;
  EXPECT_GE(seed_differs, 18);
}

// Each ordered pair is an edge with probability random_degree / (n - 1), independently of the
// others; the mean out-degree is random_degree.
TEST(RandomGraph, EdgeProbabilityMatches) {
  constexpr int kGenerations = 4000;
  for (auto [n, degree] : {std::pair{9, 2.0}, std::pair{5, 3.0}, std::pair{2, 0.3}}) {
    SCOPED_TRACE(std::to_string(n) + " islands, degree " + std::to_string(degree));
    IslandConfig c = config_of(n, Topology::kRandom, 1);
    c.random_degree = degree;
    const double p = degree / (n - 1);
    std::map<std::pair<int, int>, double> counts;
    double total = 0;
    for (int k = 1; k <= kGenerations; ++k) {
      for (const auto& e : migration_edges(c, 5, 10 * k)) {
        counts[e] += 1;
        total += 1;
      }
    }
    const double pairs = n * (n - 1);
    const double all = pairs * kGenerations;
    EXPECT_NEAR(total / all, p, 5 * std::sqrt(p * (1 - p) / all));
    EXPECT_NEAR(total / (n * kGenerations), degree, 5 * std::sqrt(p * (1 - p) / all) * (n - 1));
    for (int s = 0; s < n; ++s) {
      for (int t = 0; t < n; ++t) {
        if (s == t) continue;
        const double frequency = counts[{s, t}] / kGenerations;
        EXPECT_NEAR(frequency, p, 5 * std::sqrt(p * (1 - p) / kGenerations)) << s << " -> " << t;
      }
    }
  }
}

// max_in_degree bounds the in-degree of every island in every drawn graph, and is attained.
TEST(MaxInDegree, BoundsAndIsAttained) {
  for (Topology t : {Topology::kOneWayRing, Topology::kTwoWayRing, Topology::kFull,
                     Topology::kRandom, Topology::kNone}) {
    for (int n : {1, 2, 3, 5}) {
      IslandConfig c = config_of(n, t, 1);
      c.random_degree = 3;
      int seen = 0;
      for (std::int64_t g = 10; g <= 2000; g += 10) {
        std::vector<int> in(at(n), 0);
        for (const auto& e : migration_edges(c, 3, g)) seen = std::max(seen, ++in[at(e.second)]);
      }
      EXPECT_EQ(seen, max_in_degree(c)) << topology_name(t) << " n = " << n;
    }
  }
  EXPECT_EQ(max_in_degree(config_of(5, Topology::kTwoWayRing, 1)), 2);
  EXPECT_EQ(max_in_degree(config_of(2, Topology::kTwoWayRing, 1)), 1);
  IslandConfig c = config_of(5, Topology::kRandom, 1);
  c.random_degree = 0;
  EXPECT_EQ(max_in_degree(c), 0);
}

// Best emigrants (elite order) fill the worst slots (NaN first, ties to the higher index), and
// what an island just received is not passed on in the same step.
TEST(Migrate, BestReplaceWorst) {
  World w = make_world({{0.5, 0.9, 0.1, 0.7, 0.3, 0.2},
                        {0.4, 0.4, 0.8, 0.0, 0.6, 0.0},
                        {kNaN, 0.2, 0.95, 0.3, 0.1, 0.5}});
  const World before = w;
  const auto records = migrate_world(w, config_of(3, Topology::kOneWayRing, 2), 1, 9, 20);
  // Island 1 receives 0.9, better than its own 0.8, yet sends its own 0.8 and 0.6 on to island 2.
  EXPECT_EQ(
      moves_of(records),
      (std::vector<std::array<std::int64_t, 4>>{
          {0, 1, 1, 5}, {0, 3, 1, 3}, {1, 2, 2, 0}, {1, 4, 2, 4}, {2, 2, 0, 2}, {2, 5, 0, 5}}));
  for (const MigrationRecord& r : records) EXPECT_EQ(r.generation, 20);
  EXPECT_EQ(records[0].fitness, 0.9);
  EXPECT_EQ(records[2].fitness, 0.8);
  EXPECT_EQ(records[4].fitness, 0.95);
  expect_consistent(before, w, records);
}

// Two islands (any topology) swap their best into each other's worst slot and keep their own.
TEST(Migrate, TwoIslandsSwapWithoutEcho) {
  for (Topology t : {Topology::kTwoWayRing, Topology::kFull, Topology::kOneWayRing}) {
    SCOPED_TRACE(topology_name(t));
    World w = make_world({{0.9, 0.1, 0.5}, {0.3, 0.2, 0.4}});
    const World before = w;
    const auto records = migrate_world(w, config_of(2, t, 1), 0, 1, 10);
    // Island 0's 0.9 beats everything on island 1, yet island 1 sends its own 0.4 back.
    EXPECT_EQ(moves_of(records),
              (std::vector<std::array<std::int64_t, 4>>{{0, 0, 1, 1}, {1, 2, 0, 1}}));
    EXPECT_EQ(w.islands[0].fitness[1], 0.4);
    EXPECT_EQ(w.islands[1].fitness[1], 0.9);
    EXPECT_TRUE(same_individual(w.islands[0], 0, before.islands[0], 0));
    expect_consistent(before, w, records);
  }
}

// Under every topology and policy, each move copies the pre-step source bit for bit, no island
// gets a genome of its own back, no slot is filled twice, and nothing else changes.
TEST(Migrate, NoIslandReceivesItsOwnEmigrants) {
  for (Topology t :
       {Topology::kOneWayRing, Topology::kTwoWayRing, Topology::kFull, Topology::kRandom}) {
    for (int n : {2, 3, 5}) {
      for (MigrantSelect s :
           {MigrantSelect::kBest, MigrantSelect::kRandom, MigrantSelect::kTournament}) {
        for (MigrantReplace r : {MigrantReplace::kWorst, MigrantReplace::kRandom}) {
          SCOPED_TRACE(std::string(topology_name(t)) + " n=" + std::to_string(n) + " " +
                       migrant_select_name(s) + " " + migrant_replace_name(r));
          IslandConfig c = config_of(n, t, 2, s, r);
          for (std::int64_t g = 10; g <= 50; g += 10) {
            World w = random_world(n, 12, static_cast<std::uint64_t>(g));
            const World before = w;
            const auto records = migrate_world(w, c, 2, 11, g);
            EXPECT_EQ(records.size(), 2 * migration_edges(c, 11, g).size());
            expect_consistent(before, w, records);
          }
        }
      }
    }
  }
}

// Genome, fitness and EvalResult arrive bit for bit, even -0, subnormals, infinities and NaN
// payloads; origin becomes kMigrant, parents {-1, -1}; without results the populations match.
TEST(Migrate, MigrantsAreBitForBitCopies) {
  World w = make_world({{0.1, 0.2, 0.3}, {0.4, 0.5, 0.6}});
  const double payload_nan = std::bit_cast<double>(std::uint64_t{0x7ff8'0000'dead'beef});
  w.islands[0].genomes(2, 0) = -0.0;
  w.islands[0].genomes(2, 1) = std::numeric_limits<double>::denorm_min();
  w.islands[0].genomes(2, 2) = payload_nan;
  w.islands[0].fitness[2] = 0.1 + 0.2;
  EvalResult& odd = w.results[0][2];
  odd.fitness = 0.1 + 0.2;
  odd.valid = false;
  odd.termination = Termination::kBlowUp;
  odd.cost_of_transport = std::numeric_limits<double>::infinity();
  odd.max_limit_excess = payload_nan;
  odd.leg_activity = {1.0 / 3, -0.0, 2e-310, 4};
  World bare = w;
  const World before = w;
  const IslandConfig c = config_of(2, Topology::kOneWayRing, 1);
  const auto records = migrate_world(w, c, 0, 3, 10);
  ASSERT_EQ(records.size(), 2u);
  EXPECT_EQ(records[0].source_index, 2);
  EXPECT_EQ(records[0].target_index, 0);
  EXPECT_EQ(bits(w.islands[1].genomes(0, 2)), bits(payload_nan));
  EXPECT_EQ(bits(w.islands[1].genomes(0, 0)), bits(-0.0));
  EXPECT_TRUE(same_result(w.results[1][0], odd));
  EXPECT_EQ(w.islands[1].origin[0], Origin::kMigrant);
  EXPECT_EQ(w.islands[1].parents[0], (std::array<std::int64_t, 2>{-1, -1}));
  expect_consistent(before, w, records);
  const auto bare_records = migrate(bare.islands, c, 0, 3, 10);
  EXPECT_TRUE(same_records(bare_records, records));
  bare.results = w.results;
  EXPECT_TRUE(same_world(bare, w));
}

// The `protect` fittest of each target keep their slots under every replace policy; with
// protect 0 even the best may be overwritten.
TEST(Migrate, ElitesOfTheTargetAreNeverReplaced) {
  for (MigrantReplace r : {MigrantReplace::kWorst, MigrantReplace::kRandom}) {
    const IslandConfig c = config_of(3, Topology::kFull, 2, MigrantSelect::kRandom, r);
    for (std::int64_t g = 10; g <= 2000; g += 10) {
      World w = random_world(3, 8, static_cast<std::uint64_t>(g));
      const World before = w;
      const auto records = migrate_world(w, c, 3, 5, g);
      ASSERT_EQ(records.size(), 12u);
      for (std::size_t t = 0; t < 3; ++t) {
        for (int e : elite_indices(before.islands[t].fitness, 3))
          ASSERT_TRUE(same_individual(w.islands[t], e, before.islands[t], e)) << g;
      }
    }
  }
  // With protect 0 the best may go; with protect 1 it stays.
  World w = make_world({{0.9, 0.8}, {0.7, 0.6}});
  const IslandConfig c = config_of(2, Topology::kOneWayRing, 2);
  World open = w;
  migrate_world(open, c, 0, 1, 10);
  EXPECT_EQ(open.islands[0].fitness[0], 0.6);
  EXPECT_EQ(open.islands[0].fitness[1], 0.7);
  IslandConfig one = c;
  one.migrants = 1;
  migrate_world(w, one, 1, 1, 10);
  EXPECT_EQ(w.islands[0].fitness[0], 0.9);
  EXPECT_EQ(w.islands[0].fitness[1], 0.7);
  EXPECT_EQ(w.islands[1].fitness[0], 0.7);
  EXPECT_EQ(w.islands[1].fitness[1], 0.9);
}

// Outside migration generations migrate changes nothing and records nothing.
TEST(Migrate, NoOpOutsideMigrationGenerations) {
  for (std::int64_t g : {0, 5, 15}) {
    World w = random_world(3, 5, 1);
    const World before = w;
    EXPECT_TRUE(migrate_world(w, config_of(3, Topology::kFull, 1), 1, 1, g).empty());
    EXPECT_TRUE(same_world(w, before));
  }
  World w = random_world(3, 5, 1);
  const World before = w;
  EXPECT_TRUE(migrate_world(w, config_of(3, Topology::kNone, 1), 1, 1, 10).empty());
  EXPECT_TRUE(same_world(w, before));
}

// Random policies: the same key gives the same bits; another seed or generation gives others.
TEST(Migrate, RandomPoliciesAreDeterministicPerKey) {
  IslandConfig c =
      config_of(4, Topology::kRandom, 2, MigrantSelect::kRandom, MigrantReplace::kRandom);
  const World start = random_world(4, 10, 8);
  std::set<std::vector<std::array<std::int64_t, 4>>> outcomes;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    World a = start;
    World b = start;
    const auto ra = migrate_world(a, c, 1, seed, 30);
    const auto rb = migrate_world(b, c, 1, seed, 30);
    EXPECT_TRUE(same_records(ra, rb));
    EXPECT_TRUE(same_world(a, b));
    outcomes.insert(moves_of(ra));
  }
  EXPECT_EQ(outcomes.size(), 10u);
  c.topology = Topology::kFull;
  World a = start;
  World b = start;
  EXPECT_NE(moves_of(migrate_world(a, c, 1, 1, 30)), moves_of(migrate_world(b, c, 1, 1, 40)));
}

// Random select draws every individual equally often and never the same one twice per edge.
TEST(Migrate, RandomSelectIsUniformAndDistinct) {
  constexpr int kDraws = 20'000;
  const World start = random_world(2, 10, 4);
  for (int m : {1, 3}) {
    const IslandConfig c =
        config_of(2, Topology::kOneWayRing, m, MigrantSelect::kRandom, MigrantReplace::kWorst);
    std::vector<double> counts(10, 0.0);
    for (int k = 1; k <= kDraws; ++k) {
      World w = start;
      std::set<std::int64_t> picked;
      for (const MigrationRecord& r : migrate_world(w, c, 0, 6, 10 * k)) {
        if (r.source_island != 0) continue;
        EXPECT_TRUE(picked.insert(r.source_index).second);
        counts[at(static_cast<int>(r.source_index))] += 1;
      }
      ASSERT_EQ(picked.size(), at(m));
    }
    EXPECT_LT(chi_square(counts, std::vector<double>(10, 0.1), kDraws * m), kChiSquare9) << m;
  }
}

// Random replace picks each unprotected slot equally often and never a protected one.
TEST(Migrate, RandomReplaceIsUniformOverUnprotectedSlots) {
  constexpr int kDraws = 20'000;
  const World start = random_world(2, 10, 4);
  const IslandConfig c =
      config_of(2, Topology::kOneWayRing, 1, MigrantSelect::kBest, MigrantReplace::kRandom);
  const std::vector<int> elites = elite_indices(start.islands[1].fitness, 2);
  std::vector<double> counts(10, 0.0);
  for (int k = 1; k <= kDraws; ++k) {
    World w = start;
    for (const MigrationRecord& r : migrate_world(w, c, 2, 6, 10 * k)) {
      if (r.target_island == 1) counts[at(static_cast<int>(r.target_index))] += 1;
    }
  }
  std::vector<double> free_counts;
  for (int p = 0; p < 10; ++p) {
    if (std::find(elites.begin(), elites.end(), p) != elites.end()) {
      EXPECT_EQ(counts[at(p)], 0) << p;
    } else {
      free_counts.push_back(counts[at(p)]);
    }
  }
  ASSERT_EQ(free_counts.size(), 8u);
  EXPECT_LT(chi_square(free_counts, std::vector<double>(8, 1.0 / 8), kDraws), kChiSquare7);
}

// Tournament select follows the tournament law of rank (so it prefers the fit), and its winners
// on one edge are distinct, even when every individual must go.
TEST(Migrate, TournamentSelectPrefersTheFit) {
  constexpr int kDraws = 20'000;
  constexpr int n = 10;
  World start = make_world({{3, 9, 1, 5, 7, 0, 8, 2, 6, 4}, std::vector<double>(n, 0.0)});
  IslandConfig c = config_of(2, Topology::kOneWayRing, 1, MigrantSelect::kTournament);
  c.tournament_size = 3;
  std::vector<double> counts(n, 0.0);
  for (int k = 1; k <= kDraws; ++k) {
    World w = start;
    const auto records = migrate_world(w, c, 0, 2, 10 * k);
    ASSERT_EQ(records[0].source_island, 0);
    counts[at(n - 1 - static_cast<int>(records[0].fitness))] += 1;
  }
  // P(rank r wins) = ((n - r + 1)^3 - (n - r)^3) / n^3.
  std::vector<double> p;
  for (int r = 1; r <= n; ++r) p.push_back((std::pow(n - r + 1, 3) - std::pow(n - r, 3)) / 1000);
  EXPECT_LT(chi_square(counts, p, kDraws), kChiSquare9);
  EXPECT_GT(counts[0], 5 * counts[n - 1]);

  c.migrants = n;
  World w = start;
  std::set<std::int64_t> sent;
  for (const MigrationRecord& r : migrate_world(w, c, 0, 2, 10)) {
    if (r.source_island == 0) sent.insert(r.source_index);
  }
  EXPECT_EQ(sent.size(), at(n));
}

// Where an island is stored does not matter: rotating a one-way ring in memory rotates the
// result, bit for bit (a sequential, in-place migration would forward migrants from wherever
// the ring is cut).
TEST(Migrate, IndependentOfWhereTheRingStarts) {
  const std::vector<std::vector<double>> fitness = {
      {0.99, 0.1, 0.2, 0.3}, {0.8, 0.15, 0.25, 0.05}, {0.7, 0.5, 0.6, 0.0}, {0.4, 0.35, 0.9, 0.45}};
  constexpr int n = 4;
  const IslandConfig c = config_of(n, Topology::kOneWayRing, 2);
  World reference = make_world(fitness);
  const World before = reference;
  migrate_world(reference, c, 1, 3, 10);
  for (int shift = 1; shift < n; ++shift) {
    World rotated;
    for (int j = 0; j < n; ++j) {
      rotated.islands.push_back(before.islands[at((j + shift) % n)]);
      rotated.results.push_back(before.results[at((j + shift) % n)]);
    }
    migrate_world(rotated, c, 1, 3, 10);
    for (int j = 0; j < n; ++j) {
      const Population& got = rotated.islands[at(j)];
      const Population& want = reference.islands[at((j + shift) % n)];
      for (int p = 0; p < got.size(); ++p)
        EXPECT_TRUE(same_individual(got, p, want, p)) << "shift " << shift << " island " << j;
    }
  }
}

// Applying one step to two copies gives identical bits and records, random topology included.
TEST(Migrate, CopiesGiveIdenticalBits) {
  IslandConfig c =
      config_of(6, Topology::kRandom, 1, MigrantSelect::kTournament, MigrantReplace::kRandom);
  c.random_degree = 2.5;
  for (std::int64_t g = 10; g <= 100; g += 10) {
    World a = random_world(6, 9, 2);
    World b = a;
    EXPECT_TRUE(same_records(migrate_world(a, c, 2, 77, g), migrate_world(b, c, 2, 77, g)));
    EXPECT_TRUE(same_world(a, b));
  }
}

// More immigrants than unprotected slots, too few emigrants, or a wrong island count abort.
TEST(Migrate, InvalidArgumentsAbort) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  const World start = random_world(3, 4, 1);
  World w = start;
  // Full topology with 3 islands: in-degree 2, so 2 migrants need 4 free slots; 4 - 1 < 4.
  EXPECT_DEATH(migrate_world(w, config_of(3, Topology::kFull, 2), 1, 1, 10),
               "internal check failed");
  EXPECT_DEATH(migrate_world(w, config_of(3, Topology::kOneWayRing, 5), 0, 1, 10),
               "internal check failed");
  EXPECT_DEATH(migrate_world(w, config_of(4, Topology::kOneWayRing, 1), 0, 1, 10),
               "internal check failed");
  EXPECT_DEATH(migrate_world(w, config_of(3, Topology::kOneWayRing, 1), 5, 1, 10),
               "internal check failed");
  IslandConfig bad = config_of(3, Topology::kOneWayRing, 1);
  bad.interval = 0;
  EXPECT_DEATH(is_migration_generation(bad, 10), "internal check failed");
  // Exactly at capacity is fine: 2 migrants x in-degree 2 = 4 - 0.
  const auto records = migrate_world(w, config_of(3, Topology::kFull, 2), 0, 1, 10);
  EXPECT_EQ(records.size(), 12u);
}

}  // namespace
}  // namespace evowalk
