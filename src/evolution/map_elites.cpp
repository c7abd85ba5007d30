#include "map_elites.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>

#include "algorithm.hpp"
#include "check.hpp"
#include "cmaes.hpp"
#include "elite_archive.hpp"
#include "error.hpp"
#include "random.hpp"
#include "text.hpp"

namespace evowalk {
namespace {

// One island's archive (EliteArchive) and the variation of its elites.
class MapElites final : public Algorithm {
 public:
  MapElites(const AlgorithmContext& c, const MapElitesConfig& config)
      : genes_(c.genes),
        config_(config),
        population_(c.island_settings.population),
        seed_(c.seed),
        island_(c.island),
        archive_(c, config) {}

  Population initial() override {
    if (config_.start == MapElitesStart::kRandom) {
      return random_population(genes_, population_, seed_, island_);
    }
    Population pop = make_population(population_, genes_.size());
    for (int p = 0; p < population_; ++p) {
      RandomStream stream(seed_, island_, 0, p, Purpose::kInitial);
      pop.set_genome(p, about_centre(stream));
    }
    return pop;
  }

  // Each individual with a valid result goes to the cell of its descriptors if that is empty or
  // holds a lower fitness (equal fitness keeps the elite already there), in index order.
  void tell(const Population& evaluated, std::span<const Evaluation> results,
            std::int64_t generation) override {
    EVOWALK_CHECK(std::ssize(results) == evaluated.size());
    std::vector<double> d(archive_.descriptor_count());
    for (int p = 0; p < evaluated.size(); ++p) {
      const double fitness = evaluated.fitness[p];
      if (!std::isfinite(fitness)) continue;
      const Genome genome = evaluated.genome(p);
      if (!archive_.descriptors(genome, results[p], d)) continue;
      archive_.offer(archive_.cell_of(d.data()), fitness, generation, p, d, genome);
    }
  }

  // Individual p: a variation of two elites drawn uniformly from the filled cells with
  // RandomStream(seed, island, generation, p, kArchive); a random genome while the archive is
  // empty (no valid evaluation yet).
  Population next(const Population& evaluated, std::int64_t generation) override {
    (void)evaluated;
    const std::vector<std::ptrdiff_t> filled = archive_.filled();
    Population pop = make_population(population_, genes_.size());
    for (int p = 0; p < population_; ++p) {
      RandomStream stream(seed_, island_, generation, p, Purpose::kArchive);
      if (filled.empty()) {
        pop.set_genome(p, config_.start == MapElitesStart::kRandom ? random_genome(genes_, stream)
                                                                   : about_centre(stream));
        continue;
      }
      const Eigen::VectorXd x = archive_.genotype(draw_elite(filled, stream));
      const Eigen::VectorXd y = archive_.genotype(draw_elite(filled, stream));
      const double line = config_.line_sigma * stream.normal();
      Eigen::VectorXd child(x.size());
      for (Eigen::Index k = 0; k < x.size(); ++k) {
        child(k) = x(k) + config_.iso_sigma * stream.normal() + line * (y(k) - x(k));
      }
      repair_into_unit_box(child);
      pop.set_genome(p, decode_genotype(child, genes_));
      pop.origin[p] = Origin::kOffspring;
    }
    return pop;
  }

  int state_size() const override { return static_cast<int>(archive_.values().size()); }
  std::vector<StateField> state_layout() const override { return archive_.layout(); }
  std::vector<double> state() const override { return archive_.values(); }
  Archive archive() const override { return archive_.shape(); }
  std::vector<double> cell_centres() const override { return archive_.centres(); }
  void restore(std::span<const double> state, std::int64_t generation) override {
    archive_.restore(state, generation, population_);
  }

 private:
  // The box's centre + iso_sigma N(0, I) in the unit box, repaired into it: pyribs' x0 + N(0,
  // sigma^2) of an empty archive (the line term of two equal parents is 0).
  Genome about_centre(RandomStream& stream) const {
    Eigen::VectorXd x(genes_.size());
    for (Eigen::Index k = 0; k < x.size(); ++k) x(k) = 0.5 + config_.iso_sigma * stream.normal();
    repair_into_unit_box(x);
    return decode_genotype(x, genes_);
  }

  GeneSpec genes_;
  MapElitesConfig config_;
  int population_;
  std::uint64_t seed_, island_;
  EliteArchive archive_;
};

}  // namespace

std::optional<std::pair<double, double>> descriptor_range(std::string_view name,
                                                          const GeneSpec& genes,
                                                          std::span<const Measure> measures) {
  if (const int k = genes.find(name); k >= 0) {
    const Gene& gene = genes.genes[k];
    return std::pair{gene.lower, gene.upper};
  }
  for (const Measure& m : measures) {
    if (name == m.name) return std::pair{m.lower, m.upper};
  }
  return std::nullopt;
}

std::ptrdiff_t draw_elite(const std::vector<std::ptrdiff_t>& filled, RandomStream& stream) {
  EVOWALK_CHECK(!filled.empty());
  const auto n = std::ssize(filled);
  return filled[std::min(n - 1,
                         static_cast<std::ptrdiff_t>(stream.uniform() * static_cast<double>(n)))];
}

int map_elites_cells(const MapElitesConfig& config) {
  if (config.cells > 0) return config.cells;
  int cells = 1;
  for (int b : config.bins) cells *= b;
  return cells;
}

std::unique_ptr<Algorithm> MapElitesPlugin::make(const AlgorithmContext& context,
                                                 const MapElitesConfig& config) {
  return std::make_unique<MapElites>(context, config);
}

}  // namespace evowalk
