#include "map_elites.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>

#include "algorithm.hpp"
#include "check.hpp"
#include "cmaes.hpp"
#include "cvt.hpp"
#include "error.hpp"
#include "random.hpp"
#include "text.hpp"

namespace evowalk {
namespace {

// The cell of the archive within a descriptor's bins: value outside the range go to the edge.
int bin_of(double value, double lower, double upper, int bins) {
  const double at = std::floor((value - lower) / (upper - lower) * bins);
  return static_cast<int>(std::clamp(at, 0.0, static_cast<double>(bins - 1)));
}

// One island's archive, stored as the log stores it: per cell (row-major over the descriptors,
// the first slowest) fitness, the generation and index of the individual that is the elite, its
// descriptor values and its genome; every value of an empty cell NaN.
class MapElites final : public Algorithm {
 public:
  MapElites(const AlgorithmContext& c, const MapElitesConfig& config)
      : genes_(c.genes),
        config_(config),
        population_(c.island_settings.population),
        seed_(c.seed),
        island_(c.island),
        width_(3 + std::ssize(config_.descriptors) + genes_.size()),
        archive_(map_elites_cells(config_) * width_, std::numeric_limits<double>::quiet_NaN()) {
    if (config_.cells > 0) {
      centres_ = cvt_centres(config_.cells, config_.lower, config_.upper, config_.cvt_samples,
                             config_.cvt_iterations, c.seed);
      nearest_.emplace(centres_, static_cast<int>(config_.descriptors.size()));
    }
    for (const std::string& name : config_.descriptors) {
      std::ptrdiff_t source = genes_.find(name);
      if (source < 0) {
        const auto measure = std::find_if(c.measures.begin(), c.measures.end(),
                                          [&](const Measure& m) { return name == m.name; });
        EVOWALK_CHECK(measure != c.measures.end());
        source = -1 - (measure - c.measures.begin());
      }
      sources_.push_back(source);
    }
  }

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
    const auto d_count = std::ssize(sources_);
    std::vector<double> d(d_count);
    for (int p = 0; p < evaluated.size(); ++p) {
      const Evaluation& r = results[p];
      const double fitness = evaluated.fitness[p];
      if (!r.valid || !std::isfinite(fitness)) continue;
      const Genome genome = evaluated.genome(p);
      bool finite = true;
      for (std::ptrdiff_t k = 0; k < d_count; ++k) {
        const std::ptrdiff_t source = sources_[k];
        d[k] = source >= 0 ? genome[source] : r.measures[-1 - source];
        finite = finite && std::isfinite(d[k]);
      }
      if (!finite) continue;
      const std::ptrdiff_t cell = cell_of(d.data());
      double* block = archive_.data() + cell * width_;
      if (!std::isnan(block[0]) && !(fitness > block[0])) continue;
      block[0] = fitness;
      block[1] = static_cast<double>(generation);
      block[2] = p;
      std::copy(d.begin(), d.end(), block + 3);
      std::copy(genome.begin(), genome.end(), block + 3 + d_count);
    }
  }

  // Individual p: a variation of two elites drawn uniformly from the filled cells with
  // RandomStream(seed, island, generation, p, kArchive); a random genome while the archive is
  // empty (no valid evaluation yet).
  Population next(const Population& evaluated, std::int64_t generation) override {
    (void)evaluated;
    std::vector<std::ptrdiff_t> filled;
    for (std::ptrdiff_t c = 0; c < cells(); ++c) {
      if (!std::isnan(archive_[c * width_])) filled.push_back(c);
    }
    Population pop = make_population(population_, genes_.size());
    for (int p = 0; p < population_; ++p) {
      RandomStream stream(seed_, island_, generation, p, Purpose::kArchive);
      if (filled.empty()) {
        pop.set_genome(p, config_.start == MapElitesStart::kRandom ? random_genome(genes_, stream)
                                                                   : about_centre(stream));
        continue;
      }
      const Eigen::VectorXd x = elite(filled, stream);
      const Eigen::VectorXd y = elite(filled, stream);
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

  int state_size() const override { return static_cast<int>(archive_.size()); }
  std::vector<StateField> state_layout() const override {
    const auto cell_count = static_cast<int>(cells());
    return {{"cell/fitness", 1, cell_count},
            {"cell/generation", 1, cell_count},
            {"cell/index", 1, cell_count},
            {"cell/descriptors", static_cast<int>(sources_.size()), cell_count},
            {"cell/genome", genes_.size(), cell_count}};
  }
  std::vector<double> state() const override { return archive_; }
  Archive archive() const override { return {static_cast<int>(cells()), static_cast<int>(width_)}; }
  std::vector<double> cell_centres() const override {
    if (!centres_.empty()) return centres_;
    // The grid's: bin b of descriptor k is centred at lower + (b + 1/2) (upper - lower) / bins.
    const auto d = std::ssize(sources_);
    std::vector<double> centres(static_cast<std::size_t>(cells() * d));
    for (std::ptrdiff_t c = 0; c < cells(); ++c) {
      std::ptrdiff_t rest = c;
      for (std::ptrdiff_t k = d - 1; k >= 0; --k) {
        const int bins = config_.bins[static_cast<std::size_t>(k)];
        const auto b = static_cast<double>(rest % bins);
        rest /= bins;
        const double lower = config_.lower[static_cast<std::size_t>(k)];
        const double upper = config_.upper[static_cast<std::size_t>(k)];
        centres[static_cast<std::size_t>(c * d + k)] = lower + (b + 0.5) * (upper - lower) / bins;
      }
    }
    return centres;
  }
  // Each filled cell must hold an elite of a generation up to `generation`, of an index of the
  // island, whose descriptors fall in that very cell, and a valid genome.
  void restore(std::span<const double> state, std::int64_t generation) override {
    EVOWALK_CHECK(std::ssize(state) == std::ssize(archive_));
    const auto d_count = std::ssize(sources_);
    const auto count = [](double v, double below) {
      return v >= 0 && v < below && v == std::floor(v);
    };
    for (std::ptrdiff_t c = 0; c < cells(); ++c) {
      const std::span<const double> cell = state.subspan(c * width_, width_);
      if (std::all_of(cell.begin(), cell.end(), [](double v) { return std::isnan(v); })) continue;
      const bool fits = std::isfinite(cell[0]) &&
                        count(cell[1], static_cast<double>(generation) + 1) &&
                        count(cell[2], population_) &&
                        std::all_of(cell.begin() + 3, cell.begin() + 3 + d_count,
                                    [](double v) { return std::isfinite(v); });
      if (!fits) {
        throw InputError(cat("not a MAP-Elites archive: cell ", c,
                             " is neither empty nor a fitness, a generation up to ", generation,
                             ", an index below ", population_, " and finite descriptors"));
      }
      const std::ptrdiff_t home = cell_of(&cell[3]);
      if (home != c) {
        throw InputError(cat("not a MAP-Elites archive: the elite in cell ", c,
                             " has the descriptors of cell ", home));
      }
      const Genome genome(cell.begin() + 3 + d_count, cell.end());
      validate_genome(genome, genes_, cat("the elite of cell ", c));
    }
    archive_.assign(state.begin(), state.end());
  }

 private:
  // The genotype (unit box, random keys) of an elite drawn uniformly from the filled cells.
  Eigen::VectorXd elite(const std::vector<std::ptrdiff_t>& filled, RandomStream& stream) const {
    const auto n = std::ssize(filled);
    const auto pick =
        std::min(n - 1, static_cast<std::ptrdiff_t>(stream.uniform() * static_cast<double>(n)));
    const double* genes = archive_.data() + filled[pick] * width_ + 3 + std::ssize(sources_);
    return encode_genome(Genome(genes, genes + genes_.size()), genes_);
  }

  std::ptrdiff_t cells() const { return std::ssize(archive_) / width_; }

  // The box's centre + iso_sigma N(0, I) in the unit box, repaired into it: pyribs' x0 + N(0,
  // sigma^2) of an empty archive (the line term of two equal parents is 0).
  Genome about_centre(RandomStream& stream) const {
    Eigen::VectorXd x(genes_.size());
    for (Eigen::Index k = 0; k < x.size(); ++k) x(k) = 0.5 + config_.iso_sigma * stream.normal();
    repair_into_unit_box(x);
    return decode_genotype(x, genes_);
  }

  // The cell of finite descriptor values `d`: the nearest centre's of a CVT, else the grid's
  // (row-major over the descriptors, the first slowest; a value outside its range in the edge
  // bin).
  std::ptrdiff_t cell_of(const double* d) const {
    if (nearest_) return (*nearest_)(d);
    std::ptrdiff_t cell = 0;
    for (std::size_t k = 0; k < sources_.size(); ++k) {
      cell = cell * config_.bins[k] +
             bin_of(d[k], config_.lower[k], config_.upper[k], config_.bins[k]);
    }
    return cell;
  }

  GeneSpec genes_;
  MapElitesConfig config_;
  int population_;
  std::uint64_t seed_, island_;
  std::ptrdiff_t width_;                 // doubles per cell
  std::vector<std::ptrdiff_t> sources_;  // per descriptor: a gene index, or -1 - the measure's
  std::vector<double> archive_;
  std::vector<double> centres_;           // a CVT's, cells x descriptors; empty for a grid
  std::optional<NearestCentre> nearest_;  // over centres_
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
