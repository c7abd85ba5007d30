#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "algorithm.hpp"
#include "cvt.hpp"
#include "genome.hpp"
#include "map_elites.hpp"

// The archive of elites that MAP-Elites and the CMA-ME family fill: `[map_elites]`'s cells over
// its descriptors (a grid of bins, or a CVT), each holding the fittest individual seen whose
// descriptors fall in it. It is stored as the log stores it: per cell (row-major over the
// descriptors, the first slowest) the elite's fitness, the generation and index of the
// individual it is, its descriptor values and its genome; every value of an empty cell NaN.
namespace evowalk {

class EliteArchive {
 public:
  EliteArchive(const AlgorithmContext& context, const MapElitesConfig& config);
  // It keeps a view of its own centres: moving keeps them, copying would not.
  EliteArchive(const EliteArchive&) = delete;
  EliteArchive& operator=(const EliteArchive&) = delete;
  EliteArchive(EliteArchive&&) = default;

  std::ptrdiff_t cells() const { return std::ssize(values_) / width_; }
  int descriptor_count() const { return static_cast<int>(sources_.size()); }

  // Fills `d` (descriptor_count() values) with the descriptors of an individual of genome
  // `genome` evaluated as `e`: each a gene of the genome or a measure of the evaluation. False
  // if the evaluation is invalid or a descriptor is not finite: the individual has no cell.
  bool descriptors(const Genome& genome, const Evaluation& e, std::span<double> d) const;

  // The cell of finite descriptor values `d`: the nearest centre's of a CVT, else the grid's (a
  // value outside its range in the edge bin).
  std::ptrdiff_t cell_of(const double* d) const;

  // The fitness of the elite in `cell`, NaN if it is empty.
  double fitness(std::ptrdiff_t cell) const { return values_[cell * width_]; }

  // Makes individual `index` of generation `generation` the elite of `cell`, if the cell is
  // empty or holds a lower fitness (an equal one keeps the elite there); whether it did.
  bool offer(std::ptrdiff_t cell, double fitness, std::int64_t generation, int index,
             std::span<const double> d, const Genome& genome);

  // The filled cells, in cell order.
  std::vector<std::ptrdiff_t> filled() const;

  // The genotype (unit box, random keys) of the elite in filled cell `cell`.
  Eigen::VectorXd genotype(std::ptrdiff_t cell) const;

  // The values as the log stores them (cells() x cell_size), their fields (the last of an
  // algorithm's state_layout()) and the archive's shape.
  const std::vector<double>& values() const { return values_; }
  std::vector<Algorithm::StateField> layout() const;
  Algorithm::Archive shape() const;

  // The point of descriptor space each cell stands for: a grid's bin centres, a CVT's centres.
  std::vector<double> centres() const;

  // Takes `values` (cells() x cell_size) as the archive after generation `generation` of an
  // island of `population`: each filled cell must hold an elite of a generation up to
  // `generation`, of an index below `population`, whose descriptors fall in that very cell, and
  // a valid genome. Throws InputError naming the first cell that does not; the archive is then
  // unchanged.
  void restore(std::span<const double> values, std::int64_t generation, int population);

 private:
  GeneSpec genes_;
  MapElitesConfig config_;
  std::ptrdiff_t width_;                 // doubles per cell
  std::vector<std::ptrdiff_t> sources_;  // per descriptor: a gene index, or -1 - the measure's
  std::vector<double> values_;
  std::vector<double> centres_;           // a CVT's, cells x descriptors; empty for a grid
  std::optional<NearestCentre> nearest_;  // over centres_
};

}  // namespace evowalk
