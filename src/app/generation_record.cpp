#include "generation_record.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>

#include "island.hpp"

namespace evowalk {
namespace {

// What the log keeps of each genome of generation `record` (one code per row, GenomeKept), under
// `policy`: nothing to say for "all"; for "keys" every genome is regenerable but those its
// algorithm did not make (migrants, elites carried over) and the generation's best, which are
// stored; for "elites" each island's max(elitism, 1) fittest (elite_indices), its elites carried
// over and the generation's best are stored, every other genome is dropped.
std::vector<std::int8_t> genome_kept(GenomePolicy policy, const std::vector<Population>& islands,
                                     int elitism, const GenerationRecord& record) {
  if (policy == GenomePolicy::kAll) return {};
  const int n = islands[0].size();
  const auto code = [](GenomeKept kept) { return static_cast<std::int8_t>(kept); };
  std::vector<std::int8_t> kept(
      record.results.size(),
      code(policy == GenomePolicy::kKeys ? GenomeKept::kRegenerable : GenomeKept::kDropped));
  for (int i = 0; i < std::ssize(islands); ++i) {
    const Population& pop = islands[i];
    for (int p = 0; p < n; ++p) {
      const bool made_elsewhere =
          pop.origin[p] == Origin::kMigrant || pop.origin[p] == Origin::kElite;
      if (made_elsewhere) kept[static_cast<std::size_t>(i * n + p)] = code(GenomeKept::kStored);
    }
    if (policy == GenomePolicy::kElites) {
      Eigen::VectorXd fitness(n);
      for (int p = 0; p < n; ++p)
        fitness(p) = record.results[static_cast<std::size_t>(i * n + p)].fitness;
      for (int p : elite_indices(fitness, std::max(elitism, 1))) {
        kept[static_cast<std::size_t>(i * n + p)] = code(GenomeKept::kStored);
      }
    }
  }
  // The generation's best as find_best finds it: the first of the highest fitness, NaN never
  // (unless every fitness is NaN).
  std::size_t best = 0;
  for (std::size_t row = 1; row < record.results.size(); ++row) {
    const double f = record.results[row].fitness, b = record.results[best].fitness;
    if (f > b || (std::isnan(b) && !std::isnan(f))) best = row;
  }
  kept[best] = code(GenomeKept::kStored);
  return kept;
}

}  // namespace

Assembled assemble(std::int64_t g, const std::vector<Population>& islands,
                   const GenerationResults& results, const std::vector<Scenario>& scenarios,
                   std::vector<MigrationRecord> migrations, const EvaluationCost& cost,
                   GenomePolicy policy, int elitism) {
  Assembled a;
  GenerationRecord& record = a.record;
  record.generation = g;
  record.migrations = std::move(migrations);
  // Each scenario of each individual is one episode: K scenarios cost K evaluations.
  record.evaluations = cost.units;
  record.evaluation_seconds = cost.evaluation;
  const int n = islands[0].size();
  double best = -std::numeric_limits<double>::infinity();
  double total = 0;
  for (int i = 0; i < std::ssize(islands); ++i) {
    const Population& pop = islands[i];
    double island_sum = 0;
    double island_best = -std::numeric_limits<double>::infinity();
    for (int p = 0; p < n; ++p) {
      const EvalResult& r = results.results[i][p];
      record.results.push_back(r);
      if (scenarios.size() > 1) {
        const auto& cells = results.scenarios[i][p];
        record.scenario_results.insert(record.scenario_results.end(), cells.begin(), cells.end());
      }
      record.origin.push_back(static_cast<std::int8_t>(pop.origin[p]));
      record.parents.push_back(pop.parents[p]);
      island_sum += r.fitness;
      island_best = std::max(island_best, r.fitness);
      a.invalid += r.valid ? 0 : 1;
    }
    record.island_best.push_back(island_best);
    record.island_mean.push_back(island_sum / n);
    best = std::max(best, island_best);
    total += island_sum;
  }
  a.mean = total / (static_cast<double>(islands.size()) * n);
  record.best_fitness = best;
  if (scenarios.size() > 1) {
    for (const Scenario& scenario : scenarios) {
      record.scenario_seed.push_back(scenario.seed);
      record.scenario_friction.push_back(scenario.friction_scale);
      record.scenario_mass.push_back(scenario.mass_scale);
      if (scenario.damaged_leg >= 0) {
        record.scenario_damaged_leg.push_back(static_cast<std::int8_t>(scenario.damaged_leg));
      }
    }
  }
  record.genome_kept = genome_kept(policy, islands, elitism, record);
  return a;
}

std::vector<bool> rows_to_log(const GenerationRecord& record, GenomePolicy policy) {
  // Under "keys" the writer needs the stored genomes alone, and a generation of 2,000 genes is
  // hundreds of MB to copy to it; every other policy logs (latest/) every genome.
  if (policy != GenomePolicy::kKeys) return {};
  std::vector<bool> rows(record.genome_kept.size());
  for (std::size_t row = 0; row < rows.size(); ++row) {
    rows[row] = record.genome_kept[row] == static_cast<std::int8_t>(GenomeKept::kStored);
  }
  return rows;
}

void complete_record(GenerationRecord& record, const std::vector<Population>& islands,
                     std::vector<std::vector<double>> states, const std::vector<bool>& rows,
                     std::chrono::steady_clock::time_point generation_start) {
  record.algorithm_state = std::move(states);
  const int n = islands[0].size();
  if (!rows.empty()) {
    record.genomes.resize(std::count(rows.begin(), rows.end(), true), islands[0].genomes.cols());
    Eigen::Index k = 0;
    for (std::size_t row = 0; row < rows.size(); ++row) {
      if (rows[row]) record.genomes.row(k++) = islands[row / n].genomes.row(row % n);
    }
  } else {
    record.genomes.resize(std::ssize(islands) * n, islands[0].genomes.cols());
    for (int i = 0; i < std::ssize(islands); ++i) {
      record.genomes.middleRows(Eigen::Index{i} * n, n) = islands[i].genomes;
    }
  }
  record.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - generation_start).count();
}

}  // namespace evowalk
