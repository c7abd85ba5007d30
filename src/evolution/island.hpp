#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>
#include <utility>
#include <vector>

#include "names.hpp"
#include "population.hpp"

// The island model without transport: which islands exchange migrants when, who leaves, whose
// slot they take, and which rank owns which island. Pure and deterministic: every random choice
// comes from a RandomStream keyed by (seed, island, generation, individual, kMigration).
namespace evowalk {

// One migrant: who left which island for which slot of which island.
struct MigrationRecord {
  std::int64_t generation;
  std::int64_t source_island, source_index;
  std::int64_t target_island, target_index;
  double fitness;
};

// Who sends migrants to whom at a migration.
enum class Topology { kOneWayRing, kTwoWayRing, kFull, kRandom, kNone };
// Which individuals of the source island emigrate.
enum class MigrantSelect { kBest, kRandom, kTournament };
// Which individuals of the target island the immigrants overwrite.
enum class MigrantReplace { kWorst, kRandom };

// The `[islands]` table (filled by the job reader; the defaults are a single island).
struct IslandConfig {
  int count = 1;
  Topology topology = Topology::kOneWayRing;
  int interval = 10;  // generations between migrations
  int migrants = 1;   // per edge
  MigrantSelect select = MigrantSelect::kBest;
  MigrantReplace replace = MigrantReplace::kWorst;
  int tournament_size = 3;  // for MigrantSelect::kTournament
  // kRandom: expected out-degree per island; each ordered pair (s, t), s != t, is an edge with
  // probability random_degree / (count - 1), capped at 1.
  double random_degree = 2;
};

inline constexpr std::array<Named<Topology>, 5> kTopologyNames = {{
    {Topology::kOneWayRing, "one_way_ring"},
    {Topology::kTwoWayRing, "two_way_ring"},
    {Topology::kFull, "full"},
    {Topology::kRandom, "random"},
    {Topology::kNone, "none"},
}};
inline constexpr std::array<Named<MigrantSelect>, 3> kMigrantSelectNames = {{
    {MigrantSelect::kBest, "best"},
    {MigrantSelect::kRandom, "random"},
    {MigrantSelect::kTournament, "tournament"},
}};
inline constexpr std::array<Named<MigrantReplace>, 2> kMigrantReplaceNames = {{
    {MigrantReplace::kWorst, "worst"},
    {MigrantReplace::kRandom, "random"},
}};

// "one_way_ring", "two_way_ring", "full", "random" or "none".
const char* topology_name(Topology topology);
// "best", "random" or "tournament".
const char* migrant_select_name(MigrantSelect select);
// "worst" or "random".
const char* migrant_replace_name(MigrantReplace replace);

// The topology called `name` (as topology_name spells it), or nullopt.
std::optional<Topology> parse_topology(std::string_view name);
// The select policy called `name` (as migrant_select_name spells it), or nullopt.
std::optional<MigrantSelect> parse_migrant_select(std::string_view name);
// The replace policy called `name` (as migrant_replace_name spells it), or nullopt.
std::optional<MigrantReplace> parse_migrant_replace(std::string_view name);

// Aborts unless the configuration is internally consistent (the job-file reader checks input):
// count >= 1, interval >= 1, migrants >= 0, tournament_size >= 1, random_degree finite and >= 0.
void check_island_config(const IslandConfig& config);

// True if migrants move at `generation`: generation > 0, count > 1, topology not kNone and
// generation a multiple of interval.
bool is_migration_generation(const IslandConfig& config, std::int64_t generation);

// The directed edges (source, target) of the migration at `generation`, sorted and unique,
// never source == target; kRandom draws each ordered pair in sorted order from the stream
// (seed, 0, generation, 0, kMigration), so its graph depends only on (seed, generation).
std::vector<std::pair<int, int>> migration_edges(const IslandConfig& config, std::uint64_t seed,
                                                 std::int64_t generation);

// The largest in-degree any island can have in any migration (kRandom: count - 1 unless its edge
// probability is 0), so a job with migrants * max_in_degree <= population - elitism never fails
// migrate's capacity check.
int max_in_degree(const IslandConfig& config);

// One synchronous migration step on all islands at once (a no-op returning nothing unless
// is_migration_generation): every choice reads the state before the step, so no island gets its
// own emigrants back and migrants never travel two hops; returns the moves in the order applied.
//
// For each edge (s, t) in sorted order, `migrants` distinct individuals of s are chosen from
// stream (seed, s, generation, t, kMigration): kBest in elite_indices order; kRandom a uniform
// sample without replacement; kTournament repeated tournament_select among those not yet chosen.
// They take slots of t chosen from stream (seed, t, generation, s + count, kMigration) among the
// slots that are neither one of t's `protect` fittest (elite_indices before the step) nor already
// filled in this step: kWorst lowest fitness first, NaN lowest, ties to the higher index (the
// reverse of elite_indices order); kRandom a uniform sample without replacement. The k-th chosen
// emigrant fills the k-th chosen slot. Emigrants are copies (the source keeps them): genome and
// fitness bit for bit (move_with_migrants carries what else travels with them), origin kMigrant,
// parents {-1, -1}. Aborts (EVOWALK_CHECK) unless every island has
// population - protect >= migrants * its in-degree and every source has >= migrants individuals.
std::vector<MigrationRecord> migrate(std::vector<Population>& islands, const IslandConfig& config,
                                     int protect, std::uint64_t seed, std::int64_t generation);

// Carries `data` (per island, per individual: an evaluation's result, say) along the moves of
// one migration step, as migrate carries genomes: each migrant's slot gets its source's entry as
// it was before the step.
template <typename T>
void move_with_migrants(std::span<const MigrationRecord> records,
                        std::vector<std::vector<T>>& data) {
  std::vector<T> carried;
  carried.reserve(records.size());
  for (const MigrationRecord& r : records) carried.push_back(data[r.source_island][r.source_index]);
  for (std::size_t k = 0; k < records.size(); ++k) {
    data[records[k].target_island][records[k].target_index] = std::move(carried[k]);
  }
}

}  // namespace evowalk
