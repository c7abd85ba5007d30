#pragma once

#include <cstddef>
#include <memory>
#include <optional>
#include <string_view>
#include <tuple>
#include <utility>
#include <vector>

#include "algorithm.hpp"
#include "cma_me.hpp"
#include "cmaes.hpp"
#include "ga.hpp"
#include "map_elites.hpp"
#include "one_plus_lambda.hpp"
#include "openai_es.hpp"
#include "pgpe.hpp"

// The algorithm registry. An algorithm is a plug-in, a struct in its own header:
//
//   struct MyPlugin {
//     static constexpr const char* kName = "my_method";  // [algorithm] kind, and its table
//     using Config = MyConfig;  // its `[my_method]` table, with fields(const MyConfig&, visit)
//     static std::unique_ptr<Algorithm> make(const AlgorithmContext&, const MyConfig&);
//   };
//
// and one line in AlgorithmRegistry below. The job reader reads every plug-in's table through
// its field table, the resolved job writes it where an island runs it, `check` and the key
// reference list it, and the contract tests (tests/test_run.cpp, Budget/EveryAlgorithm) run it:
// nothing else needs to know it. A plug-in with nothing to set uses NoConfig (no table). One
// whose settings constrain the island's (an even population) may add
//   static void check(const IslandSettings&, const MyConfig&);  // throws InputError
// which the job reader calls where an island runs it, so that `check` refuses the job too. One
// whose every individual is a pure function of its logged state and its stream key also says
// `static constexpr bool kRegenerates = true;` and overrides Algorithm::regenerate, so a log can
// leave those genomes out (`[log] genomes`). One that builds on another's settings (CMA-ME on
// MAP-Elites' archive) says `using BuildsOn = OtherPlugin;` and takes them as a third argument of
// make; the resolved job then writes the other's table wherever it runs.
namespace evowalk {

template <typename... Plugins>
struct PluginList {
  static constexpr int size = sizeof...(Plugins);
};

// One line per algorithm, in the order job files, errors and logs list them. The first is the
// default.
using AlgorithmRegistry =
    PluginList<GaPlugin, RandomSearchPlugin, CmaesPlugin, MapElitesPlugin, OnePlusLambdaPlugin,
               OpenAiEsPlugin, PgpePlugin, CmaMePlugin, CmaMaePlugin>;

template <typename List>
struct ConfigsOf;
template <typename... Plugins>
struct ConfigsOf<PluginList<Plugins...>> {
  using type = std::tuple<typename Plugins::Config...>;
};
// Every algorithm's settings, one entry per plug-in, in registry order.
using AlgorithmConfigs = ConfigsOf<AlgorithmRegistry>::type;

namespace detail {
template <typename P, typename... Plugins>
constexpr int index_in(PluginList<Plugins...>) {
  int index = 0;
  int found = -1;
  ((std::is_same_v<P, Plugins> ? (found = index, ++index) : ++index), ...);
  return found;
}
template <typename F, typename... Plugins, std::size_t... I>
void visit_each(F& f, PluginList<Plugins...>, std::index_sequence<I...>) {
  (f.template operator()<Plugins, static_cast<int>(I)>(), ...);
}
}  // namespace detail

// The kind of plug-in P.
template <typename P>
constexpr AlgorithmKind algorithm_kind() {
  constexpr int index = detail::index_in<P>(AlgorithmRegistry{});
  static_assert(index >= 0, "not in AlgorithmRegistry");
  return AlgorithmKind{index};
}

// Calls f.template operator()<P, I>() for every plug-in P, I its index, in registry order.
template <typename F>
void for_each_algorithm(F&& f) {
  detail::visit_each(f, AlgorithmRegistry{}, std::make_index_sequence<AlgorithmRegistry::size>{});
}

// Plug-in P's settings in `configs`.
template <typename P>
const typename P::Config& config_of(const AlgorithmConfigs& configs) {
  return std::get<algorithm_kind<P>().index>(configs);
}
template <typename P>
typename P::Config& config_of(AlgorithmConfigs& configs) {
  return std::get<algorithm_kind<P>().index>(configs);
}

// Its name as job files spell it ("ga", "cmaes", ...).
const char* algorithm_kind_name(AlgorithmKind kind);
// The kind called `name`, or nullopt.
std::optional<AlgorithmKind> parse_algorithm_kind(std::string_view name);
// Every name, in registry order (for job-file errors).
std::vector<std::string_view> algorithm_kind_names();

// Whether an island running `kind` reads the settings of `table`: it is that algorithm, or one
// that builds on it (BuildsOn).
bool algorithm_reads(AlgorithmKind kind, AlgorithmKind table);

// Whether plug-in `kind` declares kRegenerates: its genomes can be made again from its state.
bool algorithm_regenerates(AlgorithmKind kind);

// The algorithm of `kind` for one island, made from its own entry of `configs`.
std::unique_ptr<Algorithm> make_algorithm(AlgorithmKind kind, const AlgorithmContext& context,
                                          const AlgorithmConfigs& configs);

}  // namespace evowalk
