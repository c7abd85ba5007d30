#include "algorithm.hpp"

#include <iterator>

#include "check.hpp"

namespace evowalk {
namespace {

// The seed's GA (ga.hpp): elitism, tournaments, crossover and mutation.
class GeneticAlgorithm final : public Algorithm {
 public:
  explicit GeneticAlgorithm(const AlgorithmContext& c)
      : genes_(c.genes), config_(c.ga), seed_(c.seed), island_(c.island) {}
  Population initial() override {
    return random_population(genes_, config_.population, seed_, island_);
  }
  Population next(const Population& evaluated, std::int64_t generation) override {
    return next_generation(evaluated, genes_, config_, seed_, island_,
                           static_cast<std::uint64_t>(generation));
  }

 private:
  GeneSpec genes_;
  GaConfig config_;
  std::uint64_t seed_, island_;
};

// The GA's baseline: its elites kept, every other individual drawn afresh.
class RandomSearch final : public Algorithm {
 public:
  explicit RandomSearch(const AlgorithmContext& c)
      : genes_(c.genes), config_(c.ga), seed_(c.seed), island_(c.island) {}
  Population initial() override {
    return random_population(genes_, config_.population, seed_, island_);
  }
  Population next(const Population& evaluated, std::int64_t generation) override {
    return random_search_generation(evaluated, genes_, config_, seed_, island_,
                                    static_cast<std::uint64_t>(generation));
  }

 private:
  GeneSpec genes_;
  GaConfig config_;
  std::uint64_t seed_, island_;
};

template <typename T>
std::unique_ptr<Algorithm> make(const AlgorithmContext& context) {
  return std::make_unique<T>(context);
}

struct Entry {
  AlgorithmKind kind;
  const char* name;
  std::unique_ptr<Algorithm> (*make)(const AlgorithmContext&);
};

// The registry: one line per algorithm.
constexpr Entry kRegistry[] = {
    {AlgorithmKind::kGa, "ga", make<GeneticAlgorithm>},
    {AlgorithmKind::kRandomSearch, "random_search", make<RandomSearch>},
    {AlgorithmKind::kCmaes, "cmaes", make_cmaes},
};

const Entry& entry(AlgorithmKind kind) {
  for (const Entry& e : kRegistry) {
    if (e.kind == kind) return e;
  }
  EVOWALK_CHECK(false);
  return kRegistry[0];
}

}  // namespace

const char* algorithm_kind_name(AlgorithmKind kind) { return entry(kind).name; }

std::optional<AlgorithmKind> parse_algorithm_kind(std::string_view name) {
  for (const Entry& e : kRegistry) {
    if (name == e.name) return e.kind;
  }
  return std::nullopt;
}

std::vector<std::string_view> algorithm_kind_names() {
  std::vector<std::string_view> names;
  for (const Entry& e : kRegistry) names.emplace_back(e.name);
  return names;
}

std::unique_ptr<Algorithm> make_algorithm(AlgorithmKind kind, const AlgorithmContext& context) {
  return entry(kind).make(context);
}

}  // namespace evowalk
