#include "registry.hpp"

#include "check.hpp"

namespace evowalk {

Genome Algorithm::regenerate(int, std::int64_t) const {
  // The job reader refuses log.genomes = "keys" for an algorithm that does not regenerate.
  EVOWALK_CHECK(false);
  return {};
}

bool algorithm_regenerates(AlgorithmKind kind) {
  bool regenerates = false;
  for_each_algorithm([&]<typename P, int I>() {
    if constexpr (requires { P::kRegenerates; }) {
      if (kind.index == I) regenerates = P::kRegenerates;
    }
  });
  return regenerates;
}

const char* algorithm_kind_name(AlgorithmKind kind) {
  const char* name = nullptr;
  for_each_algorithm([&]<typename P, int I>() {
    if (kind.index == I) name = P::kName;
  });
  EVOWALK_CHECK(name != nullptr);
  return name;
}

std::optional<AlgorithmKind> parse_algorithm_kind(std::string_view name) {
  std::optional<AlgorithmKind> kind;
  for_each_algorithm([&]<typename P, int I>() {
    if (name == P::kName) kind = AlgorithmKind{I};
  });
  return kind;
}

std::vector<std::string_view> algorithm_kind_names() {
  std::vector<std::string_view> names;
  for_each_algorithm([&]<typename P, int>() { names.emplace_back(P::kName); });
  return names;
}

bool algorithm_reads(AlgorithmKind kind, AlgorithmKind table) {
  bool reads = kind == table;
  for_each_algorithm([&]<typename P, int I>() {
    if constexpr (requires { typename P::BuildsOn; }) {
      if (kind.index == I && algorithm_kind<typename P::BuildsOn>() == table) reads = true;
    }
  });
  return reads;
}

std::unique_ptr<Algorithm> make_algorithm(AlgorithmKind kind, const AlgorithmContext& context,
                                          const AlgorithmConfigs& configs) {
  std::unique_ptr<Algorithm> algorithm;
  for_each_algorithm([&]<typename P, int I>() {
    if (kind.index != I) return;
    if constexpr (requires { typename P::BuildsOn; }) {
      algorithm = P::make(context, std::get<I>(configs), config_of<typename P::BuildsOn>(configs));
    } else {
      algorithm = P::make(context, std::get<I>(configs));
    }
  });
  EVOWALK_CHECK(algorithm != nullptr);
  return algorithm;
}

}  // namespace evowalk
