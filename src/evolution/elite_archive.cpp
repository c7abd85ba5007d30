#include "elite_archive.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "check.hpp"
#include "cmaes.hpp"
#include "error.hpp"
#include "text.hpp"

namespace evowalk {
namespace {

// The bin of a value within a descriptor's bins: values outside the range go to the edge.
int bin_of(double value, double lower, double upper, int bins) {
  const double at = std::floor((value - lower) / (upper - lower) * bins);
  return static_cast<int>(std::clamp(at, 0.0, static_cast<double>(bins - 1)));
}

}  // namespace

EliteArchive::EliteArchive(const AlgorithmContext& c, const MapElitesConfig& config)
    : genes_(c.genes),
      config_(config),
      width_(3 + std::ssize(config_.descriptors) + genes_.size()),
      values_(map_elites_cells(config_) * width_, std::numeric_limits<double>::quiet_NaN()) {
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

bool EliteArchive::descriptors(const Genome& genome, const Evaluation& e,
                               std::span<double> d) const {
  EVOWALK_CHECK(std::ssize(d) == std::ssize(sources_));
  if (!e.valid) return false;
  bool finite = true;
  for (std::size_t k = 0; k < sources_.size(); ++k) {
    const std::ptrdiff_t source = sources_[k];
    d[k] = source >= 0 ? genome[source] : e.measures[-1 - source];
    finite = finite && std::isfinite(d[k]);
  }
  return finite;
}

std::ptrdiff_t EliteArchive::cell_of(const double* d) const {
  if (nearest_) return (*nearest_)(d);
  std::ptrdiff_t cell = 0;
  for (std::size_t k = 0; k < sources_.size(); ++k) {
    cell =
        cell * config_.bins[k] + bin_of(d[k], config_.lower[k], config_.upper[k], config_.bins[k]);
  }
  return cell;
}

bool EliteArchive::offer(std::ptrdiff_t cell, double fitness, std::int64_t generation, int index,
                         std::span<const double> d, const Genome& genome) {
  double* block = values_.data() + cell * width_;
  if (!std::isnan(block[0]) && !(fitness > block[0])) return false;
  block[0] = fitness;
  block[1] = static_cast<double>(generation);
  block[2] = index;
  std::copy(d.begin(), d.end(), block + 3);
  std::copy(genome.begin(), genome.end(), block + 3 + std::ssize(sources_));
  return true;
}

std::vector<std::ptrdiff_t> EliteArchive::filled() const {
  std::vector<std::ptrdiff_t> cells_filled;
  for (std::ptrdiff_t c = 0; c < cells(); ++c) {
    if (!std::isnan(values_[c * width_])) cells_filled.push_back(c);
  }
  return cells_filled;
}

Eigen::VectorXd EliteArchive::genotype(std::ptrdiff_t cell) const {
  const double* genes = values_.data() + cell * width_ + 3 + std::ssize(sources_);
  return encode_genome(Genome(genes, genes + genes_.size()), genes_);
}

std::vector<Algorithm::StateField> EliteArchive::layout() const {
  const auto cell_count = static_cast<int>(cells());
  return {{"cell/fitness", 1, cell_count},
          {"cell/generation", 1, cell_count},
          {"cell/index", 1, cell_count},
          {"cell/descriptors", descriptor_count(), cell_count},
          {"cell/genome", genes_.size(), cell_count}};
}

Algorithm::Archive EliteArchive::shape() const {
  return {static_cast<int>(cells()), static_cast<int>(width_)};
}

std::vector<double> EliteArchive::centres() const {
  if (!centres_.empty()) return centres_;
  // The grid's: bin b of descriptor k is centred at lower + (b + 1/2) (upper - lower) / bins.
  const auto d = std::ssize(sources_);
  std::vector<double> out(static_cast<std::size_t>(cells() * d));
  for (std::ptrdiff_t c = 0; c < cells(); ++c) {
    std::ptrdiff_t rest = c;
    for (std::ptrdiff_t k = d - 1; k >= 0; --k) {
      const int bins = config_.bins[static_cast<std::size_t>(k)];
      const auto b = static_cast<double>(rest % bins);
      rest /= bins;
      const double lower = config_.lower[static_cast<std::size_t>(k)];
      const double upper = config_.upper[static_cast<std::size_t>(k)];
      out[static_cast<std::size_t>(c * d + k)] = lower + (b + 0.5) * (upper - lower) / bins;
    }
  }
  return out;
}

void EliteArchive::restore(std::span<const double> state, std::int64_t generation, int population) {
  EVOWALK_CHECK(std::ssize(state) == std::ssize(values_));
  const auto d_count = std::ssize(sources_);
  const auto count = [](double v, double below) {
    return v >= 0 && v < below && v == std::floor(v);
  };
  for (std::ptrdiff_t c = 0; c < cells(); ++c) {
    const std::span<const double> cell = state.subspan(c * width_, width_);
    if (std::all_of(cell.begin(), cell.end(), [](double v) { return std::isnan(v); })) continue;
    const bool fits = std::isfinite(cell[0]) &&
                      count(cell[1], static_cast<double>(generation) + 1) &&
                      count(cell[2], population) &&
                      std::all_of(cell.begin() + 3, cell.begin() + 3 + d_count,
                                  [](double v) { return std::isfinite(v); });
    if (!fits) {
      throw InputError(cat("not a MAP-Elites archive: cell ", c,
                           " is neither empty nor a fitness, a generation up to ", generation,
                           ", an index below ", population, " and finite descriptors"));
    }
    const std::ptrdiff_t home = cell_of(&cell[3]);
    if (home != c) {
      throw InputError(cat("not a MAP-Elites archive: the elite in cell ", c,
                           " has the descriptors of cell ", home));
    }
    const Genome genome(cell.begin() + 3 + d_count, cell.end());
    validate_genome(genome, genes_, cat("the elite of cell ", c));
  }
  values_.assign(state.begin(), state.end());
}

}  // namespace evowalk
