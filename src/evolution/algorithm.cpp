#include "algorithm.hpp"

#include <iterator>

#include "check.hpp"
#include "names.hpp"

namespace evowalk {
namespace {

// An algorithm whose next generation is a function of the population alone (no state): its
// generation 0 is random_population's, each next one `breed`'s.
using Breed = Population (*)(const Population&, const GeneSpec&, const GaConfig&, std::uint64_t,
                             std::uint64_t, std::uint64_t);
template <Breed breed>
class Stateless final : public Algorithm {
 public:
  explicit Stateless(const AlgorithmContext& c)
      : genes_(c.genes), config_(c.ga), seed_(c.seed), island_(c.island) {}
  Population initial() override {
    return random_population(genes_, config_.population, seed_, island_);
  }
  Population next(const Population& evaluated, std::int64_t generation) override {
    return breed(evaluated, genes_, config_, seed_, island_, generation);
  }

 private:
  GeneSpec genes_;
  GaConfig config_;
  std::uint64_t seed_, island_;
};
// The seed's GA (ga.hpp): elitism, tournaments, crossover and mutation.
using GeneticAlgorithm = Stateless<next_generation>;
// The GA's baseline: its elites kept, every other individual drawn afresh.
using RandomSearch = Stateless<random_search_generation>;

template <typename T>
std::unique_ptr<Algorithm> make(const AlgorithmContext& context) {
  return std::make_unique<T>(context);
}

// A name table (names.hpp) whose entries also make the algorithm.
struct Entry {
  AlgorithmKind value;
  const char* name;
  std::unique_ptr<Algorithm> (*make)(const AlgorithmContext&);
};

// The registry: one line per algorithm.
constexpr Entry kRegistry[] = {
    {AlgorithmKind::kGa, "ga", make<GeneticAlgorithm>},
    {AlgorithmKind::kRandomSearch, "random_search", make<RandomSearch>},
    {AlgorithmKind::kCmaes, "cmaes", make_cmaes},
    {AlgorithmKind::kMapElites, "map_elites", make_map_elites},
};

const Entry& entry(AlgorithmKind kind) {
  for (const Entry& e : kRegistry) {
    if (e.value == kind) return e;
  }
  EVOWALK_CHECK(false);
  return kRegistry[0];
}

}  // namespace

const char* algorithm_kind_name(AlgorithmKind kind) { return entry(kind).name; }

std::optional<AlgorithmKind> parse_algorithm_kind(std::string_view name) {
  return parse_name(kRegistry, name);
}

std::vector<std::string_view> algorithm_kind_names() { return names_of(kRegistry); }

std::unique_ptr<Algorithm> make_algorithm(AlgorithmKind kind, const AlgorithmContext& context) {
  return entry(kind).make(context);
}

}  // namespace evowalk
