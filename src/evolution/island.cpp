#include "island.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numeric>

#include "check.hpp"
#include "ga.hpp"
#include "genome.hpp"
#include "random.hpp"

namespace evowalk {
namespace {

constexpr double kMinusInf = -std::numeric_limits<double>::infinity();

// The value a fitness is ranked by, as in elite_indices: NaN (not evaluated) ranks lowest.
double rank_key(double fitness) { return std::isnan(fitness) ? kMinusInf : fitness; }

// Probability that an ordered pair is an edge of the random graph.
double random_edge_probability(const IslandConfig& config) {
  if (config.count < 2) return 0;
  return std::min(1.0, config.random_degree / (config.count - 1));
}

// Moves a uniform sample of m of `items` without replacement to its front, in draw order
// (a partial Fisher-Yates shuffle), and drops the rest.
void sample_front(std::vector<int>& items, int m, RandomStream& stream) {
  EVOWALK_CHECK(m >= 0 && m <= std::ssize(items));
  for (int k = 0; k < m; ++k) {
    const auto j = k + stream.below(std::ssize(items) - k);
    std::swap(items[k], items[j]);
  }
  items.resize(m);
}

// The emigrants of `source` for one edge, in the order they fill their slots.
std::vector<int> choose_emigrants(const Population& source, const IslandConfig& config,
                                  RandomStream& stream) {
  const int m = config.migrants;
  if (config.select == MigrantSelect::kBest) return elite_indices(source.fitness, m);
  std::vector<int> remaining(source.size());
  std::iota(remaining.begin(), remaining.end(), 0);
  if (config.select == MigrantSelect::kRandom) {
    sample_front(remaining, m, stream);
    return remaining;
  }
  // Each tournament runs among those not yet chosen, so winners are distinct without redraws.
  std::vector<int> chosen;
  for (int k = 0; k < m; ++k) {
    Eigen::VectorXd fitness(std::ssize(remaining));
    for (Eigen::Index i = 0; i < fitness.size(); ++i) fitness[i] = source.fitness[remaining[i]];
    const int w = tournament_select(fitness, config.tournament_size, stream);
    chosen.push_back(remaining[w]);
    remaining.erase(remaining.begin() + w);
  }
  return chosen;
}

// The slots of `target` that m immigrants overwrite, among those not `taken`.
std::vector<int> choose_slots(const Population& target, const std::vector<bool>& taken, int m,
                              MigrantReplace replace, RandomStream& stream) {
  std::vector<int> free;
  for (int p = 0; p < target.size(); ++p) {
    if (!taken[p]) free.push_back(p);
  }
  EVOWALK_CHECK(m <= std::ssize(free));
  if (replace == MigrantReplace::kRandom) {
    sample_front(free, m, stream);
    return free;
  }
  // The reverse of elite_indices order, so the worst slot is the one an elite ranking puts last.
  const auto worse = [&](int i, int j) {
    const double fi = rank_key(target.fitness[i]);
    const double fj = rank_key(target.fitness[j]);
    return fi < fj || (fi == fj && i > j);
  };
  std::partial_sort(free.begin(), free.begin() + m, free.end(), worse);
  free.resize(m);
  return free;
}

// One planned move, its payload read before anything is written.
struct Move {
  MigrationRecord record;
  Genome genome;
};

}  // namespace

const char* topology_name(Topology topology) { return name_of(kTopologyNames, topology); }

const char* migrant_select_name(MigrantSelect select) {
  return name_of(kMigrantSelectNames, select);
}

const char* migrant_replace_name(MigrantReplace replace) {
  return name_of(kMigrantReplaceNames, replace);
}

std::optional<Topology> parse_topology(std::string_view name) {
  return parse_name(kTopologyNames, name);
}

std::optional<MigrantSelect> parse_migrant_select(std::string_view name) {
  return parse_name(kMigrantSelectNames, name);
}

std::optional<MigrantReplace> parse_migrant_replace(std::string_view name) {
  return parse_name(kMigrantReplaceNames, name);
}

void check_island_config(const IslandConfig& config) {
  EVOWALK_CHECK(config.count >= 1);
  EVOWALK_CHECK(config.interval >= 1);
  EVOWALK_CHECK(config.migrants >= 0);
  EVOWALK_CHECK(config.tournament_size >= 1);
  EVOWALK_CHECK(std::isfinite(config.random_degree) && config.random_degree >= 0);
}

bool is_migration_generation(const IslandConfig& config, std::int64_t generation) {
  check_island_config(config);
  return generation > 0 && config.count > 1 && config.topology != Topology::kNone &&
         generation % config.interval == 0;
}

std::vector<std::pair<int, int>> migration_edges(const IslandConfig& config, std::uint64_t seed,
                                                 std::int64_t generation) {
  check_island_config(config);
  const int n = config.count;
  std::vector<std::pair<int, int>> edges;
  if (n < 2) return edges;
  switch (config.topology) {
    case Topology::kOneWayRing:
      for (int i = 0; i < n; ++i) edges.emplace_back(i, (i + 1) % n);
      break;
    case Topology::kTwoWayRing:
      for (int i = 0; i < n; ++i) {
        edges.emplace_back(i, (i + 1) % n);
        edges.emplace_back(i, (i + n - 1) % n);
      }
      break;
    case Topology::kFull:
      for (int s = 0; s < n; ++s) {
        for (int t = 0; t < n; ++t) {
          if (s != t) edges.emplace_back(s, t);
        }
      }
      break;
    case Topology::kRandom: {
      const double p = random_edge_probability(config);
      RandomStream stream(seed, 0, generation, 0, Purpose::kMigration);
      // One draw per pair whatever p is, so pair k always uses the k-th number of the stream.
      for (int s = 0; s < n; ++s) {
        for (int t = 0; t < n; ++t) {
          if (s != t && stream.uniform() < p) edges.emplace_back(s, t);
        }
      }
      break;
    }
    case Topology::kNone:
      break;
  }
  // Two-way ring with n == 2: i + 1 and i - 1 are the same island.
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  return edges;
}

int max_in_degree(const IslandConfig& config) {
  check_island_config(config);
  const int n = config.count;
  if (n < 2) return 0;
  switch (config.topology) {
    case Topology::kOneWayRing:
      return 1;
    case Topology::kTwoWayRing:
      return n == 2 ? 1 : 2;
    case Topology::kFull:
      return n - 1;
    case Topology::kRandom:
      return random_edge_probability(config) > 0 ? n - 1 : 0;
    case Topology::kNone:
      return 0;
  }
  return n - 1;
}

std::vector<MigrationRecord> migrate(std::vector<Population>& islands, const IslandConfig& config,
                                     int protect, std::uint64_t seed, std::int64_t generation) {
  check_island_config(config);
  EVOWALK_CHECK(std::ssize(islands) == config.count);
  EVOWALK_CHECK(protect >= 0);
  const Eigen::Index genes = islands.front().genomes.cols();
  for (const Population& pop : islands) {
    EVOWALK_CHECK(pop.genomes.cols() == genes);
    EVOWALK_CHECK(pop.fitness.size() == pop.size());
    EVOWALK_CHECK(std::ssize(pop.origin) == pop.size() && std::ssize(pop.parents) == pop.size());
    EVOWALK_CHECK(protect <= pop.size());
  }
  if (!is_migration_generation(config, generation)) return {};

  const std::vector<std::pair<int, int>> edges = migration_edges(config, seed, generation);
  // Capacity: every immigrant needs its own slot outside the protected elites.
  std::vector<int> in_degree(config.count, 0);
  for (const auto& [s, t] : edges) {
    EVOWALK_CHECK(config.migrants <= islands[s].size());
    ++in_degree[t];
  }
  for (int t = 0; t < config.count; ++t) {
    EVOWALK_CHECK(std::int64_t{config.migrants} * in_degree[t] <= islands[t].size() - protect);
  }

  // A slot is taken if it holds one of the island's elites or has received an immigrant.
  std::vector<std::vector<bool>> taken(islands.size());
  for (std::size_t t = 0; t < islands.size(); ++t) {
    taken[t].assign(islands[t].size(), false);
    for (int e : elite_indices(islands[t].fitness, protect)) taken[t][e] = true;
  }

  // Plan every move from the state before the step; nothing is written until all are planned.
  std::vector<Move> moves;
  for (const auto& [s, t] : edges) {
    const Population& source = islands[s];
    RandomStream select_stream(seed, s, generation, t, Purpose::kMigration);
    RandomStream replace_stream(seed, t, generation, s + config.count, Purpose::kMigration);
    const std::vector<int> emigrants = choose_emigrants(source, config, select_stream);
    const std::vector<int> slots =
        choose_slots(islands[t], taken[t], config.migrants, config.replace, replace_stream);
    for (std::size_t k = 0; k < emigrants.size(); ++k) {
      const int from = emigrants[k];
      const int to = slots[k];
      taken[t][to] = true;
      moves.push_back({{generation, s, from, t, to, source.fitness[from]}, source.genome(from)});
    }
  }

  std::vector<MigrationRecord> records;
  records.reserve(moves.size());
  for (const Move& move : moves) {
    const std::int64_t t = move.record.target_island;
    const std::int64_t to = move.record.target_index;
    Population& target = islands[t];
    target.set_genome(to, move.genome);
    target.fitness[to] = move.record.fitness;
    target.origin[to] = Origin::kMigrant;
    target.parents[to] = {-1, -1};
    records.push_back(move.record);
  }
  return records;
}

}  // namespace evowalk
