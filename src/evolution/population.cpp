#include "population.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "check.hpp"
#include "random.hpp"

namespace evowalk {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The value a fitness is ranked by: an unevaluated individual (NaN) ranks below every other.
double rank_key(double fitness) {
  return std::isnan(fitness) ? -std::numeric_limits<double>::infinity() : fitness;
}

}  // namespace

const char* origin_name(Origin origin) { return name_of(kOriginNames, origin); }

Genome Population::genome(Eigen::Index p) const {
  EVOWALK_CHECK(p >= 0 && p < size());
  Genome g(genomes.cols());
  for (Eigen::Index k = 0; k < genomes.cols(); ++k) g[k] = genomes(p, k);
  return g;
}

void Population::set_genome(Eigen::Index p, const Genome& genome) {
  EVOWALK_CHECK(p >= 0 && p < size());
  EVOWALK_CHECK(std::ssize(genome) == genomes.cols());
  for (Eigen::Index k = 0; k < genomes.cols(); ++k) genomes(p, k) = genome[k];
}

Population make_population(int size, int genes) {
  EVOWALK_CHECK(size >= 0 && genes >= 0);
  Population pop;
  pop.genomes = Population::GenomeMatrix::Zero(size, genes);
  pop.fitness = Eigen::VectorXd::Constant(size, kNaN);
  pop.origin.assign(size, Origin::kRandom);
  pop.parents.assign(size, {-1, -1});
  return pop;
}

Population random_population(const GeneSpec& spec, int size, std::uint64_t seed,
                             std::uint64_t island) {
  Population pop = make_population(size, spec.size());
  for (int p = 0; p < size; ++p) {
    RandomStream stream(seed, island, 0, p, Purpose::kInitial);
    pop.set_genome(p, random_genome(spec, stream));
  }
  return pop;
}

std::vector<int> elite_indices(const Eigen::VectorXd& fitness, int count) {
  EVOWALK_CHECK(count >= 0 && count <= fitness.size());
  std::vector<int> order(fitness.size());
  std::iota(order.begin(), order.end(), 0);
  const auto fitter = [&](int i, int j) {
    const double fi = rank_key(fitness[i]);
    const double fj = rank_key(fitness[j]);
    return fi > fj || (fi == fj && i < j);
  };
  std::partial_sort(order.begin(), order.begin() + count, order.end(), fitter);
  order.resize(count);
  return order;
}

}  // namespace evowalk
