#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

#include "fields.hpp"
#include "genome.hpp"
#include "names.hpp"

// What every search method shares: an island's population and the island-level settings that
// size it.
namespace evowalk {

// How an individual came into its generation; stored as one byte per individual in the log.
enum class Origin : std::int8_t { kRandom = 0, kElite = 1, kOffspring = 2, kMigrant = 3 };
// In value order: the log lists them by value (population/origin's names).
inline constexpr std::array<Named<Origin>, 4> kOriginNames = {{
    {Origin::kRandom, "random"},
    {Origin::kElite, "elite"},
    {Origin::kOffspring, "offspring"},
    {Origin::kMigrant, "migrant"},
}};
static_assert(in_value_order(kOriginNames));
const char* origin_name(Origin origin);

// One island's population as parallel arrays (rows = individuals), which map one-to-one onto
// HDF5 datasets and MPI buffers.
struct Population {
  using GenomeMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  GenomeMatrix genomes;     // size x genes
  Eigen::VectorXd fitness;  // NaN = not evaluated yet
  std::vector<Origin> origin;
  // Indices into the previous generation (of the same island); -1 = none.
  std::vector<std::array<std::int64_t, 2>> parents;

  // Number of individuals.
  int size() const { return static_cast<int>(genomes.rows()); }
  // The genome of individual p as a plain value.
  Genome genome(Eigen::Index p) const;
  // Overwrites the genome of individual p; the genome must have one value per column.
  void set_genome(Eigen::Index p, const Genome& genome);
};

// A population of `size` zero genomes of `genes` genes, fitness NaN, origin kRandom, no parents.
Population make_population(int size, int genes);

// Generation 0: individual p drawn by random_genome from stream (seed, island, 0, p, kInitial),
// origin kRandom, no parents, fitness NaN.
Population random_population(const GeneSpec& spec, int size, std::uint64_t seed,
                             std::uint64_t island);

// Indices of the `count` fittest individuals, best first, ties by lower index, NaN as -inf.
std::vector<int> elite_indices(const Eigen::VectorXd& fitness, int count);

// The most walkers a generation may have (islands.count x the population of each).
inline constexpr int kMaxWalkers = 1'000'000;

// The settings of each island that every search method reads: job files give them in
// `[islands]`, or under `[ga]` as they were first spelled; the resolved job writes them in
// `[ga]`, as every log has since the first.
struct IslandSettings {
  int population = 30;  // walkers per island and generation
  int elitism = 5;      // the fittest kept unchanged (and never replaced by immigrants)
  // Evaluate elites again instead of reusing their results: the evaluator's business, since an
  // algorithm copies an elite's fitness either way.
  bool reevaluate_elites = false;
  bool operator==(const IslandSettings&) const = default;
};

// Its keys (fields.hpp).
void fields(const IslandSettings&, auto&& visit) {
  visit("population", &IslandSettings::population, 2, kMaxWalkers);
  visit("elitism", &IslandSettings::elitism, 0, 10'000'000);
  visit("reevaluate_elites", &IslandSettings::reevaluate_elites);
}

}  // namespace evowalk
