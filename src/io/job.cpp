#include "job.hpp"

#include <toml++/toml.h>
#include <algorithm>
#include <array>
#include <cmath>
#include <concepts>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <optional>
#include <set>
#include <sstream>
#include <vector>

#include "check.hpp"
#include "error.hpp"
#include "map_elites.hpp"
#include "names.hpp"
#include "text.hpp"

namespace evowalk {
namespace {

// A TOML float that reads back as exactly v (always with a '.' or an exponent).
std::string toml_float(double v) {
  std::string t = to_text(v);
  if (t.find_first_of(".eE") == std::string::npos) t += ".0";
  return t;
}

std::string toml_string(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (u < 0x20 || u == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", u);
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

// "; did you mean 'x'?" for the nearest of `known`, if it is near enough to be a typo.
std::string suggestion(std::string_view key, const std::vector<std::string>& known) {
  std::string best;
  std::size_t best_distance = std::max<std::size_t>(3, key.size() / 3) + 1;
  for (const auto& k : known) {
    const std::size_t d = edit_distance(key, k);
    if (d < best_distance) {
      best_distance = d;
      best = k;
    }
  }
  return best.empty() ? "" : cat("; did you mean '", best, "'?");
}

// Keys added after the first logs were written are resolved only where one of them differs from
// its default, or where every key is asked for (see ResolvedKeys).
constexpr bool kAddedLater = true;

// A key of a table; a name alone is a key there from the first logs on.
struct Key {
  Key(const char* key_name, bool later = false) : name(key_name), added_later(later) {}
  const char* name;
  bool added_later;
};

// An enum value and its name in job files.
template <typename E>
struct Choice {
  E value;
  std::string_view name;
};
// The values an enum key may take, in the order error messages list them.
template <typename E>
using Choices = std::vector<Choice<E>>;

// The choices of an enum from its table of names (names.hpp), in table order.
template <typename E, std::size_t N>
Choices<E> choices(const std::array<Named<E>, N>& names) {
  Choices<E> out;
  for (const Named<E>& entry : names) out.push_back({entry.value, entry.name});
  return out;
}

// Reads one TOML table, key by key, and reports every key it was not asked for as unknown.
class TableReader {
 public:
  TableReader(const toml::table* table, std::string prefix, std::string_view source)
      : table_(table), prefix_(std::move(prefix)), source_(source) {}

  [[noreturn]] void fail(const toml::node* node, std::string_view key,
                         std::string_view message) const {
    fail_at(node != nullptr ? &node->source() : nullptr, key, message);
  }

  // As fail, at `region` (a key's or a value's place in the text).
  [[noreturn]] void fail_at(const toml::source_region* region, std::string_view key,
                            std::string_view message) const {
    std::string where(source_);
    // A value from --set or from a sweep point is named by that, not by the file.
    if (region != nullptr && region->path != nullptr && *region->path != source_) {
      where = *region->path;  // a value given on the command line
    } else if (region != nullptr && region->begin.line > 0) {
      where = cat(where, ":", region->begin.line, ":", region->begin.column);
    }
    throw InputError(cat(where, ": ", prefix_, printable(key), ": ", message));
  }

  const toml::node* get(std::string_view key) {
    known_.emplace_back(key);
    return table_ == nullptr ? nullptr : table_->get(key);
  }

  // Reads `key` into `v`, which keeps its value if the key is absent: a number, an integer or an
  // array of N numbers in [lo, hi], a boolean, a non-empty string, or one of `choices`.
  void read(std::string_view key, double& v, double lo, double hi) {
    if (const toml::node* node = get(key)) v = checked_number(node, key, lo, hi);
  }
  template <std::integral Int>  // int, std::uint64_t
  void read(std::string_view key, Int& v, std::int64_t lo, std::int64_t hi) {
    auto wide = static_cast<std::int64_t>(v);
    read_exact(key, wide, cat("an integer in [", lo, ", ", hi, "]"),
               [&](std::int64_t i) { return lo <= i && i <= hi; });
    v = static_cast<Int>(wide);
  }
  template <std::size_t N>
  void read(std::string_view key, std::array<double, N>& v, double lo, double hi) {
    if (const toml::node* node = get(key)) v = checked_numbers<N>(node, key, lo, hi);
  }
  void read(std::string_view key, bool& v) {
    read_exact(key, v, "true or false", [](bool) { return true; });
  }
  void read(std::string_view key, std::string& v) {
    read_exact(key, v, "a non-empty string", [](const std::string& s) { return !s.empty(); });
  }
  template <typename E>
  void read(std::string_view key, E& v, const Choices<E>& choices) {
    const toml::node* node = get(key);
    if (node == nullptr) return;
    std::vector<std::string_view> names;
    for (const auto& c : choices) names.push_back(c.name);
    const std::string name = checked_choice(node, key, names);
    for (const auto& c : choices) {
      if (c.name == name) v = c.value;
    }
  }
  // Arrays of any length are read by their table's read function, with array or choices.
  template <typename T, typename... Spec>
  void read(std::string_view, std::vector<T>&, const Spec&...) {}

  // An array of `size` entries, each one of `allowed`; empty if the key is absent or empty.
  std::vector<std::string> choices(std::string_view key, std::size_t size,
                                   const std::vector<std::string_view>& allowed) {
    const toml::node* node = get(key);
    if (node == nullptr) return {};
    const toml::array* array = node->as_array();
    if (array != nullptr && array->empty()) return {};
    if (array == nullptr || array->size() != size) {
      fail(node, key, cat("expected an array of ", size, " names, got ", describe(*node)));
    }
    std::vector<std::string> out;
    for (std::size_t i = 0; i < size; ++i) {
      out.push_back(checked_choice(array->get(i), cat(key, "[", i, "]"), allowed));
    }
    return out;
  }

  // An array of 1 to `most` entries, each read by `element(node, key)` (which refuses what it
  // cannot take); `fallback` if the key is absent. `size`, if given, is the length it must have.
  template <typename T, typename Element>
  std::vector<T> array(std::string_view key, std::vector<T> fallback, std::size_t most,
                       std::optional<std::size_t> size, Element element) {
    const toml::node* node = get(key);
    if (node == nullptr) return fallback;
    const toml::array* array = node->as_array();
    const bool fits = array != nullptr && !array->empty() && array->size() <= most &&
                      (!size || array->size() == *size);
    if (!fits) {
      fail(node, key,
           size
               ? cat("expected an array of ", *size, " (one per descriptor), got ", describe(*node))
               : cat("expected an array of 1 to ", most, ", got ", describe(*node)));
    }
    std::vector<T> out;
    for (std::size_t i = 0; i < array->size(); ++i) {
      out.push_back(element(array->get(i), cat(key, "[", i, "]")));
    }
    return out;
  }

  std::string checked_choice(const toml::node* node, std::string_view key,
                             const std::vector<std::string_view>& allowed) const {
    std::string options;
    for (auto a : allowed) options += cat(options.empty() ? "" : ", ", "'", a, "'");
    const auto value = node->value_exact<std::string>();
    if (!value || std::find(allowed.begin(), allowed.end(), *value) == allowed.end()) {
      fail(node, key, cat("expected one of ", options, ", got ", describe(*node)));
    }
    return *value;
  }

  const toml::table* table(std::string_view key) {
    const toml::node* node = get(key);
    if (node == nullptr) return nullptr;
    if (!node->is_table()) fail(node, key, cat("expected a table, got ", describe(*node)));
    return node->as_table();
  }

  double checked_number(const toml::node* node, std::string_view key, double lo, double hi) const {
    const auto value = node->is_number() ? node->value<double>() : std::nullopt;
    if (!value || !std::isfinite(*value) || *value < lo || *value > hi) {
      fail(node, key, cat("expected a number in [", lo, ", ", hi, "], got ", describe(*node)));
    }
    return *value;
  }

  template <std::size_t N>
  std::array<double, N> checked_numbers(const toml::node* node, std::string_view key, double lo,
                                        double hi) const {
    const toml::array* array = node->as_array();
    if (array == nullptr || array->size() != N) {
      fail(node, key, cat("expected an array of ", N, " numbers, got ", describe(*node)));
    }
    std::array<double, N> out{};
    for (std::size_t i = 0; i < N; ++i) {
      out[i] = checked_number(array->get(i), cat(key, "[", i, "]"), lo, hi);
    }
    return out;
  }

  // Throws for the first key of the table that no reader asked for.
  void finish() const {
    if (table_ == nullptr) return;
    for (auto&& [key, node] : *table_) {
      if (std::find(known_.begin(), known_.end(), key.str()) == known_.end()) {
        fail_at(&key.source(), key.str(), cat("unknown key", suggestion(key.str(), known_)));
      }
    }
  }

  static std::string describe(const toml::node& node) {
    std::ostringstream out;
    if (node.is_string()) {
      out << "the string \"" << printable(*node.value<std::string>()) << "\"";
    } else if (node.is_table()) {
      out << "a table";
    } else if (node.is_array()) {
      out << "an array of " << node.as_array()->size();
    } else {
      node.visit([&](auto&& v) { out << v; });
    }
    return out.str();
  }

 private:
  // Reads `key` into `v` if it is there, as exactly a T that `ok` accepts.
  template <typename T, typename Ok>
  void read_exact(std::string_view key, T& v, std::string_view expected, Ok ok) {
    const toml::node* node = get(key);
    if (node == nullptr) return;
    const auto value = node->value_exact<T>();
    if (!value || !ok(*value)) {
      fail(node, key, cat("expected ", expected, ", got ", describe(*node)));
    }
    v = *value;
  }

  const toml::table* table_;
  std::string prefix_;
  std::string_view source_;
  std::vector<std::string> known_;
};

// The keys of each table, in the order they are read, and resolved but for the keys added later,
// which are resolved after the others. visit(key, member, spec) for each: the spec is the range
// lo, hi of a number, an integer or each number of an array; the choices of an enum; or nothing,
// for a boolean, a string or an array read by hand. A range may depend on the keys before it in
// `c`, the table as read so far.
void fields(const RunConfig&, auto&& visit) {
  visit("name", &RunConfig::name);
  visit("seed", &RunConfig::seed, 0, std::int64_t{1} << 62);
  visit("generations", &RunConfig::generations, 1, kMaxGenerations);
  visit("fitness_threshold", &RunConfig::fitness_threshold, -1e12, 1e12);
  visit("output", &RunConfig::output);
  visit({"evaluations", kAddedLater}, &RunConfig::evaluations, 0, kMaxEvaluationBudget);
}

void fields(const TaskConfig& c, auto&& visit) {
  Choices<std::optional<FunctionKind>> kinds = {{std::nullopt, "walker"}};
  for (FunctionKind f : kFunctionKinds) kinds.push_back({f, function_kind_name(f)});
  visit("kind", &TaskConfig::function, kinds);
  visit("dimension", &TaskConfig::dimension, c.function ? function_min_dimension(*c.function) : 1,
        100'000);
}

void fields(const AlgorithmConfig&, auto&& visit) {
  Choices<AlgorithmKind> kinds;
  for (std::string_view name : algorithm_kind_names()) {
    kinds.push_back({*parse_algorithm_kind(name), name});
  }
  visit("kind", &AlgorithmConfig::kind, kinds);
  visit({"islands", kAddedLater}, &AlgorithmConfig::islands, kinds);
}

void fields(const CmaesConfig&, auto&& visit) {
  visit("sigma0", &CmaesConfig::sigma0, 1e-6, 10);
  visit("separable", &CmaesConfig::separable);
  visit({"restarts", kAddedLater}, &CmaesConfig::restarts, 0, kMaxCmaesRestarts);
}

void fields(const MapElitesConfig&, auto&& visit) {
  visit("descriptors", &MapElitesConfig::descriptors);
  visit("bins", &MapElitesConfig::bins);
  visit("lower", &MapElitesConfig::lower);
  visit("upper", &MapElitesConfig::upper);
  visit("iso_sigma", &MapElitesConfig::iso_sigma, 0, 1);
  visit("line_sigma", &MapElitesConfig::line_sigma, 0, 10);
  visit("qd_offset", &MapElitesConfig::qd_offset, -1e12, 1e12);
}

void fields(const GaConfig&, auto&& visit) {
  visit("population", &GaConfig::population, 2, kMaxWalkers);
  visit("elitism", &GaConfig::elitism, 0, 10'000'000);
  visit("tournament_size", &GaConfig::tournament_size, 1, 10'000'000);
  visit("crossover", &GaConfig::crossover, choices(kCrossoverKindNames));
  visit("mutation", &GaConfig::mutation, choices(kMutationKindNames));
  visit("mutation_rate", &GaConfig::mutation_rate, 0, 1);
  visit("mutation_sigma", &GaConfig::mutation_sigma, 0, 10);
  visit("boost", &GaConfig::boost, 0, 1);
  visit("boost_below", &GaConfig::boost_below, -1e12, 1e12);
  visit("reevaluate_elites", &GaConfig::reevaluate_elites);
}

void fields(const IslandConfig&, auto&& visit) {
  visit("count", &IslandConfig::count, 1, kMaxWalkers);
  visit("topology", &IslandConfig::topology, choices(kTopologyNames));
  visit("interval", &IslandConfig::interval, 1, 10'000'000);
  visit("migrants", &IslandConfig::migrants, 0, 10'000'000);
  visit("select", &IslandConfig::select, choices(kMigrantSelectNames));
  visit("replace", &IslandConfig::replace, choices(kMigrantReplaceNames));
  visit("tournament_size", &IslandConfig::tournament_size, 1, 10'000'000);
  visit("random_degree", &IslandConfig::random_degree, 0, 1e6);
}

void fields(const ParallelConfig&, auto&& visit) {
  visit("threads", &ParallelConfig::threads, 0, 4096);
  visit({"writer_rank", kAddedLater}, &ParallelConfig::writer_rank, choices(kWriterRankNames));
}

void fields(const SimConfig&, auto&& visit) {
  visit("timestep", &SimConfig::timestep, 1e-5, 0.05);
  visit("solver_iterations", &SimConfig::solver_iterations, 1, 1000);
  visit("max_time", &SimConfig::max_time, 0.01, 1e6);
  visit("progress_window", &SimConfig::progress_window, 0, 1e6);
  visit("progress_min", &SimConfig::progress_min, -1e3, 1e3);
  visit("blowup_speed", &SimConfig::blowup_speed, 1, 1e6);
}

void fields(const FitnessConfig&, auto&& visit) {
  visit({"kind", kAddedLater}, &FitnessConfig::kind, choices(kFitnessKindNames));
  visit({"min_speed", kAddedLater}, &FitnessConfig::min_speed, 1e-6, 1e3);
  visit({"cost_weight", kAddedLater}, &FitnessConfig::cost_weight, 0, 1e6);
  visit({"gate_stride", kAddedLater}, &FitnessConfig::gate_stride, 0, 360);
  visit("target_distance", &FitnessConfig::target_distance, 1e-3, 1e6);
  visit("speed_cap", &FitnessConfig::speed_cap, 1e-6, 1e3);
  visit("distance_weight", &FitnessConfig::distance_weight, 0, 1e3);
  visit("speed_weight", &FitnessConfig::speed_weight, 0, 1e3);
}

void fields(const WalkerSpec&, auto&& visit) {
  constexpr double kMinLength = 1e-3, kMaxLength = 100, kMinMass = 1e-3, kMaxMass = 1e4;
  visit("body_size", &WalkerSpec::body_size, kMinLength, kMaxLength);
  visit("body_mass", &WalkerSpec::body_mass, kMinMass, kMaxMass);
  visit("head_radius", &WalkerSpec::head_radius, kMinLength, kMaxLength);
  visit("head_length", &WalkerSpec::head_length, 0, kMaxLength);
  visit("head_mass", &WalkerSpec::head_mass, kMinMass, kMaxMass);
  visit("upper_leg_length", &WalkerSpec::upper_leg_length, kMinLength, kMaxLength);
  visit("upper_leg_width", &WalkerSpec::upper_leg_width, kMinLength, kMaxLength);
  visit("upper_leg_mass", &WalkerSpec::upper_leg_mass, kMinMass, kMaxMass);
  visit("lower_leg_length", &WalkerSpec::lower_leg_length, kMinLength, kMaxLength);
  visit("lower_leg_width", &WalkerSpec::lower_leg_width, kMinLength, kMaxLength);
  visit("lower_leg_mass", &WalkerSpec::lower_leg_mass, kMinMass, kMaxMass);
  visit("leg_attach", &WalkerSpec::leg_attach, -kMaxLength, kMaxLength);
  visit("shoulder_limits", &WalkerSpec::shoulder_limits, -170, 170);
  visit("elbow_limits", &WalkerSpec::elbow_limits, -170, 170);
  visit("torque_limit", &WalkerSpec::torque_limit, 1e-3, 1e6);
  visit("ground_friction", &WalkerSpec::ground_friction, 0, 100);
  visit("leg_friction", &WalkerSpec::leg_friction, 0, 100);
  visit("body_friction", &WalkerSpec::body_friction, 0, 100);
}

void fields(const TerrainConfig&, auto&& visit) {
  visit("kind", &TerrainConfig::kind, choices(kTerrainKindNames));
  visit("length", &TerrainConfig::length, 1, 10'000);
  visit("width", &TerrainConfig::width, 1, 1'000);
  visit("start", &TerrainConfig::start, 0, 1'000);
  visit("resolution", &TerrainConfig::resolution, 0.01, 10);
  visit("amplitude", &TerrainConfig::amplitude, 0, 10);
  visit("wavelength", &TerrainConfig::wavelength, 0.05, 1'000);
  visit("octaves", &TerrainConfig::octaves, 1, 8);
  visit("angle", &TerrainConfig::angle, -45, 45);
  visit("step_height", &TerrainConfig::step_height, 0.001, 10);
  visit("step_depth", &TerrainConfig::step_depth, 0.01, 1'000);
  visit("step_spacing", &TerrainConfig::step_spacing, 0.02, 1'000);
  visit("obstacles", &TerrainConfig::obstacles, 0, 100'000);
  visit("obstacle_size", &TerrainConfig::obstacle_size, 0.01, 100);
  visit("obstacle_height", &TerrainConfig::obstacle_height, 0.001, 100);
}

void fields(const PerturbationConfig&, auto&& visit) {
  visit("push_impulse", &PerturbationConfig::push_impulse, 0, 1e4);
  visit("push_interval", &PerturbationConfig::push_interval, 1e-3, 1e6);
  visit("target_noise", &PerturbationConfig::target_noise, 0, 90);
  visit("friction", &PerturbationConfig::friction, 0, 100);
  visit("mass", &PerturbationConfig::mass, 0.01, 100);
}

void fields(const ScenarioConfig&, auto&& visit) {
  visit("count", &ScenarioConfig::count, 1, 10'000);
  visit("mode", &ScenarioConfig::mode, choices(kScenarioModeNames));
  visit("aggregate", &ScenarioConfig::aggregate, choices(kAggregateNames));
  visit("quantile", &ScenarioConfig::quantile, 0, 1);
  visit("seed", &ScenarioConfig::seed, 0, std::int64_t{1} << 62);
}

// Its scalar keys; [controller.ranges] is read and resolved by hand.
void fields(const ControllerConfig&, auto&& visit) {
  visit("kind", &ControllerConfig::kind, choices(kControllerKindNames));
  visit("reach_tolerance", &ControllerConfig::reach_tolerance, 0.01, 90);
  visit("sine_spring", &ControllerConfig::sine_spring, 0, 1e5);
  visit("sine_damper", &ControllerConfig::sine_damper, 0, 1e4);
}

// The text of a value in resolved TOML; the range it was read in plays no part.
std::string toml_value(double v, const auto&...) { return toml_float(v); }
std::string toml_value(const std::string& s, const auto&...) { return toml_string(s); }
std::string toml_value(std::integral auto v, const auto&...) { return to_text(v); }
template <typename E>
std::string toml_value(E v, const Choices<E>& choices) {
  const auto it = std::find_if(choices.begin(), choices.end(),
                               [&](const Choice<E>& c) { return c.value == v; });
  EVOWALK_CHECK(it != choices.end());
  return toml_string(std::string(it->name));
}
// An array, [a, b, c].
template <typename Values>
std::string toml_array(const Values& values, const auto&... spec) {
  std::string out;
  for (const auto& v : values) out += cat(out.empty() ? "" : ", ", toml_value(v, spec...));
  return cat("[", out, "]");
}
template <std::size_t N>
std::string toml_value(const std::array<double, N>& v, const auto&...) {
  return toml_array(v);
}
template <typename T>
std::string toml_value(const std::vector<T>& v, const auto&... spec) {
  return toml_array(v, spec...);
}

// Reads the keys of `c` from `r`; after(key) runs right after each, for the checks that involve
// the keys before it.
template <typename Config>
void read_keys(TableReader& r, Config& c,
               const std::function<void(std::string_view)>& after = nullptr) {
  fields(c, [&](Key key, auto member, const auto&... spec) {
    r.read(key.name, c.*member, spec...);
    if (after) after(key.name);
  });
}

// Whether any key of `c` differs from its default.
template <typename Config>
bool differs_from_default(const Config& c) {
  const Config fallback{};
  bool differs = false;
  fields(c, [&](Key, auto member, const auto&...) { differs |= !(c.*member == fallback.*member); });
  return differs;
}

// Appends table `name` to resolved TOML `out` where the job uses it or `every` key is asked for:
// its keys, then those added later where one of them differs from its default or `every`.
template <typename Config>
void write_table(std::string& out, std::string_view name, const Config& c, bool every,
                 bool used = true) {
  if (!every && !used) return;
  out += cat(out.empty() ? "" : "\n", "[", name, "]\n");
  const Config fallback{};
  std::string later;
  bool later_differs = false;
  fields(c, [&](Key key, auto member, const auto&... spec) {
    (key.added_later ? later : out) += cat(key.name, " = ", toml_value(c.*member, spec...), "\n");
    later_differs |= key.added_later && !(c.*member == fallback.*member);
  });
  if (every || later_differs) out += later;
}

// Reads a table whose keys need no checks but their own.
template <typename Config>
Config read_table(TableReader r) {
  Config c;
  read_keys(r, c);
  r.finish();
  return c;
}

SimConfig read_sim(TableReader r) {
  SimConfig s;
  read_keys(r, s);
  if (s.progress_window > 0 && s.progress_window < s.timestep) {
    r.fail(r.get("progress_window"), "progress_window",
           cat("must be 0 (off) or at least one timestep (", s.timestep, " s)"));
  }
  r.finish();
  return s;
}

FitnessConfig read_fitness(TableReader r) {
  FitnessConfig f;
  read_keys(r, f);
  if (f.distance_weight + f.speed_weight + f.cost_weight <= 0) {
    r.fail(r.get("speed_weight"), "speed_weight",
           "distance_weight, speed_weight and cost_weight must not all be 0");
  }
  r.finish();
  return f;
}

TerrainConfig read_terrain(TableReader r) {
  TerrainConfig t;
  read_keys(r, t);
  if (t.step_depth >= t.step_spacing) {
    r.fail(r.get("step_depth"), "step_depth",
           cat("must be smaller than terrain.step_spacing (", t.step_spacing, " m), got ",
               t.step_depth));
  }
  // A grid point is 8 bytes, and each scenario holds its own grid.
  const double points = (t.length + t.start + 5) / t.resolution * (t.width / t.resolution);
  if ((t.kind == TerrainKind::kRough || t.kind == TerrainKind::kSlope) && points > 2e7) {
    r.fail(r.get("resolution"), "resolution",
           cat("makes a grid of ", std::llround(points),
               " points; at most 20,000,000 are allowed (coarsen the resolution or shrink "
               "terrain.length or terrain.width)"));
  }
  if (t.obstacle_size >= t.width) {
    r.fail(r.get("obstacle_size"), "obstacle_size",
           cat("must be smaller than terrain.width (", t.width, " m), got ", t.obstacle_size));
  }
  r.finish();
  return t;
}

PerturbationConfig read_perturbation(TableReader r) {
  PerturbationConfig p;
  read_keys(r, p);
  for (const char* key : {"friction", "mass"}) {
    const auto& range = std::string_view(key) == "friction" ? p.friction : p.mass;
    if (range[0] > range[1]) {
      r.fail(r.get(key), key,
             cat("expected [low, high] with low <= high, got [", range[0], ", ", range[1], "]"));
    }
  }
  r.finish();
  return p;
}

// `walkers`: individuals per generation over all islands.
ScenarioConfig read_scenarios(TableReader r, long long walkers) {
  ScenarioConfig c;
  constexpr long long kMaxEpisodes = static_cast<long long>(kMaxWalkers) * 10;
  read_keys(r, c, [&](std::string_view key) {
    if (key == "count" && c.count * walkers > kMaxEpisodes) {
      r.fail(r.get("count"), "count",
             cat(c.count, " scenarios of ", walkers,
                 " walkers are too many evaluations per generation; at most ", kMaxEpisodes,
                 " are allowed"));
    }
  });
  r.finish();
  return c;
}

WalkerSpec read_walker(TableReader r) {
  WalkerSpec w;
  read_keys(r, w, [&](std::string_view key) {
    if (key != "shoulder_limits" && key != "elbow_limits") return;
    const auto& limits = key == "shoulder_limits" ? w.shoulder_limits : w.elbow_limits;
    if (!(limits[0] <= 0 && 0 <= limits[1] && limits[0] < limits[1])) {
      r.fail(r.get(key), key,
             cat("expected [lower, upper] degrees with lower <= 0 <= upper and lower < upper "
                 "(0 is the straight start pose), got [",
                 limits[0], ", ", limits[1], "]"));
    }
  });
  r.finish();
  return w;
}

ControllerConfig read_controller(TableReader r, const WalkerSpec& walker, std::string_view source) {
  ControllerConfig c;
  read_keys(r, c);
  if (c.sine_spring + c.sine_damper <= 0) {
    r.fail(r.get("sine_damper"), "sine_damper", "sine_spring and sine_damper must not both be 0");
  }
  if (const toml::table* ranges = r.table("ranges")) {
    std::vector<std::array<double, 2>> admissible;
    const GeneSpec spec = default_gene_spec(c.kind, walker, &admissible);
    std::vector<std::string> names;
    for (const auto& g : spec.genes) names.push_back(g.name);
    TableReader rr(ranges, "controller.ranges.", source);
    for (auto&& [key, node] : *ranges) {
      const int k = spec.find(key.str());
      if (k < 0) {
        rr.fail(&node, key.str(),
                cat("no such gene for controller kind '", controller_kind_name(c.kind), "'",
                    suggestion(key.str(), names)));
      }
      if (spec.block_of(k) != nullptr) {
        rr.fail(&node, key.str(), "is part of a permutation block, whose range is fixed");
      }
      const auto& bounds = admissible[k];
      const auto range = rr.checked_numbers<2>(&node, key.str(), bounds[0], bounds[1]);
      if (range[0] > range[1]) {
        rr.fail(&node, key.str(),
                cat("expected [lower, upper] with lower <= upper, got [", range[0], ", ", range[1],
                    "]"));
      }
      c.ranges[std::string(key.str())] = range;
    }
  }
  r.finish();
  return c;
}

RunConfig read_run(TableReader r) {
  RunConfig c;
  read_keys(r, c, [&](std::string_view key) {
    if (key == "name" && !plain_name(c.name)) {
      r.fail(r.get("name"), "name",
             cat("must be a plain directory name (letters, digits and . _ - + = , @, not "
                 "starting with . or -, at most ",
                 kMaxNameLength, " characters), got \"", printable(c.name), "\""));
    }
  });
  if (std::any_of(c.output.begin(), c.output.end(),
                  [](char ch) { return static_cast<unsigned char>(ch) < 0x20 || ch == 0x7f; })) {
    r.fail(r.get("output"), "output",
           cat("must not contain control characters, got \"", printable(c.output), "\""));
  }
  // A budget alone decides how far a run goes.
  if (c.evaluations > 0 && r.get("generations") == nullptr) c.generations = kMaxGenerations;
  r.finish();
  return c;
}

GaConfig read_ga(TableReader r) {
  GaConfig c;
  read_keys(r, c, [&](std::string_view key) {
    if (key == "elitism" && c.elitism >= c.population) {
      r.fail(r.get("elitism"), "elitism",
             cat("must be smaller than ga.population (", c.population, "), got ", c.elitism));
    }
    if (key == "tournament_size" && c.tournament_size > c.population) {
      r.fail(r.get("tournament_size"), "tournament_size",
             cat("must not exceed ga.population (", c.population, "), got ", c.tournament_size));
    }
  });
  r.finish();
  return c;
}

IslandConfig read_islands(TableReader r, const GaConfig& ga) {
  IslandConfig c;
  read_keys(r, c, [&](std::string_view key) {
    if (key == "count" && static_cast<long long>(c.count) * ga.population > kMaxWalkers) {
      r.fail(
          r.get("count"), "count",
          cat(c.count, " islands of ga.population = ", ga.population, " make ",
              static_cast<long long>(c.count) * ga.population, " walkers per generation; at most ",
              kMaxWalkers, " are allowed (every rank holds about 1 kB per walker)"));
    }
  });
  // An island may receive from several others at once: the immigrants must fit beside its
  // elites, which are never replaced.
  const long long incoming = static_cast<long long>(c.migrants) * max_in_degree(c);
  if (incoming > ga.population - ga.elitism) {
    r.fail(r.get("migrants"), "migrants",
           cat("up to ", incoming, " immigrants per island (", c.migrants, " per edge, ",
               max_in_degree(c), " incoming edges) do not fit in ga.population - ga.elitism = ",
               ga.population - ga.elitism));
  }
  if (c.tournament_size > ga.population) {
    r.fail(r.get("tournament_size"), "tournament_size",
           cat("must not exceed ga.population (", ga.population, "), got ", c.tournament_size));
  }
  r.finish();
  return c;
}

AlgorithmConfig read_algorithm(TableReader r, int islands) {
  AlgorithmConfig c;
  read_keys(r, c);
  for (const std::string& name : r.choices("islands", islands, algorithm_kind_names())) {
    c.islands.push_back(*parse_algorithm_kind(name));
  }
  r.finish();
  return c;
}

// The names of the first `n` genes (all of them if there are fewer).
std::vector<std::string> first_genes(const GeneSpec& genes, std::size_t n) {
  std::vector<std::string> names;
  for (std::size_t k = 0; k < std::min(n, genes.genes.size()); ++k) {
    names.push_back(genes.genes[k].name);
  }
  return names;
}

// Descriptors name gait descriptors or genes of `genes`; ranges default to theirs.
MapElitesConfig read_map_elites(TableReader r, const GeneSpec& genes, bool walker) {
  MapElitesConfig c;
  std::string known;
  if (walker) {
    for (const GaitDescriptor& d : map_elites_descriptors()) {
      known += cat(known.empty() ? "" : ", ", d.name);
    }
  }
  const std::string expected =
      walker ? cat("a gait descriptor (", known, ") or a gene name") : "a gene name (x0, x1, ...)";
  c.descriptors = r.array<std::string>(
      "descriptors", walker ? c.descriptors : first_genes(genes, 2), 3, {},
      [&](const toml::node* node, const std::string& key) {
        const auto name = node->value_exact<std::string>();
        if (!name || !descriptor_range(*name, genes, walker)) {
          r.fail(node, key, cat("expected ", expected, ", got ", TableReader::describe(*node)));
        }
        return *name;
      });
  const std::size_t d = c.descriptors.size();
  for (std::size_t k = 0; k < d; ++k) {
    if (std::count(c.descriptors.begin(), c.descriptors.end(), c.descriptors[k]) > 1) {
      r.fail(r.get("descriptors"), "descriptors",
             cat("names \"", c.descriptors[k], "\" twice: descriptors must differ"));
    }
  }
  const int per_descriptor = d == 1 ? 1000 : d == 2 ? 100 : 20;
  c.bins = r.array<int>(
      "bins", std::vector<int>(d, std::min(10, per_descriptor)), 3, d,
      [&](const toml::node* node, const std::string& key) {
        const auto bins = node->value_exact<std::int64_t>();
        if (!bins || *bins < 1 || *bins > per_descriptor) {
          r.fail(node, key,
                 cat("expected an integer in [1, ", per_descriptor, "] (at most ",
                     kMaxMapElitesCells, " cells in all), got ", TableReader::describe(*node)));
        }
        return static_cast<int>(*bins);
      });
  std::vector<double> lower, upper;
  for (const std::string& name : c.descriptors) {
    const auto range = *descriptor_range(name, genes, walker);
    lower.push_back(range.first);
    upper.push_back(range.second);
  }
  auto number = [&](const toml::node* node, const std::string& key) {
    return r.checked_number(node, key, -1e12, 1e12);
  };
  c.lower = r.array<double>("lower", lower, 3, d, number);
  c.upper = r.array<double>("upper", upper, 3, d, number);
  for (std::size_t k = 0; k < d; ++k) {
    if (!(c.lower[k] < c.upper[k])) {
      r.fail(r.get("upper"), "upper",
             cat("descriptor ", c.descriptors[k], ": its range [", c.lower[k], ", ", c.upper[k],
                 "] is empty; lower must be below upper"));
    }
  }
  read_keys(r, c);
  r.finish();
  return c;
}

// toml++ parses a dotted key recursively, so a key of some ten thousand parts overflows the
// stack before it could be refused (arrays and inline tables it limits itself, to 256 levels):
// text is checked for its size and for the parts of its keys before it is parsed. Dots are
// counted outside strings and comments, between the characters that end a key or a value.
void check_shape(std::string_view text, std::string_view source) {
  if (text.size() > kMaxJobBytes) {
    throw InputError(cat(source, ": ", text.size(), " bytes; a job is at most ", kMaxJobBytes,
                         " bytes (1 MiB)"));
  }
  enum class State { kPlain, kBasic, kLiteral, kMultiBasic, kMultiLiteral, kComment };
  State state = State::kPlain;
  int parts = 1;
  std::size_t line = 1;
  std::size_t line_start = 0;
  auto at = [&](std::size_t i, std::string_view quote) {
    return text.substr(i, quote.size()) == quote;
  };
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '\n') {
      ++line;
      line_start = i + 1;
    }
    switch (state) {
      case State::kPlain:
        if (c == '#') {
          state = State::kComment;
        } else if (c == '"') {
          state = at(i, "\"\"\"") ? State::kMultiBasic : State::kBasic;
          if (state == State::kMultiBasic) i += 2;
        } else if (c == '\'') {
          state = at(i, "'''") ? State::kMultiLiteral : State::kLiteral;
          if (state == State::kMultiLiteral) i += 2;
        } else if (c == '.') {
          if (++parts > kMaxKeyParts) {
            throw InputError(cat(source, ":", line, ":", i - line_start + 1,
                                 ": a key of more than ", kMaxKeyParts,
                                 " dotted parts; keys nest at most ", kMaxKeyParts, " deep"));
          }
        } else if (std::string_view("=,[]{}\n").find(c) != std::string_view::npos) {
          parts = 1;
        }
        break;
      case State::kBasic:
      case State::kMultiBasic:
        if (c == '\\') {
          ++i;
        } else if (state == State::kBasic && (c == '"' || c == '\n')) {
          state = State::kPlain;
        } else if (state == State::kMultiBasic && at(i, "\"\"\"")) {
          state = State::kPlain;
          i += 2;
        }
        break;
      case State::kLiteral:
        if (c == '\'' || c == '\n') state = State::kPlain;
        break;
      case State::kMultiLiteral:
        if (at(i, "'''")) {
          state = State::kPlain;
          i += 2;
        }
        break;
      case State::kComment:
        if (c == '\n') {
          state = State::kPlain;
          parts = 1;
        }
        break;
    }
  }
}

toml::table parse_document(std::string_view text, std::string_view source) {
  check_shape(text, source);
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    const auto& where = e.source().begin;
    throw InputError(
        cat(source, ":", where.line, ":", where.column, ": not valid TOML: ", e.description()));
  }
}

// The first '=' of an assignment that is not inside a quoted key part.
std::size_t assignment_equals(std::string_view assignment) {
  char quote = 0;
  for (std::size_t i = 0; i < assignment.size(); ++i) {
    const char c = assignment[i];
    if (quote != 0) {
      if (c == quote) quote = 0;
    } else if (c == '"' || c == '\'') {
      quote = c;
    } else if (c == '=') {
      return i;
    }
  }
  return std::string_view::npos;
}

// Puts the one key path of `from` (a.b.c = value, as parsed) into `into`, replacing what is
// there. Tables the job does not have come over whole, with their place in the assignment.
void merge_assignment(toml::table& into, toml::table&& from, const std::string& prefix,
                      const std::string& source) {
  for (auto&& [part, node] : from) {
    const std::string key = cat(prefix, prefix.empty() ? "" : ".", part.str());
    const auto existing = into.find(part.str());
    toml::table* inner = node.as_table();
    if (existing != into.end() && inner != nullptr && !inner->is_inline()) {
      if (!existing->second.is_table()) {
        throw InputError(cat(source, ": '", printable(key), "' is not a table"));
      }
      merge_assignment(*existing->second.as_table(), std::move(*inner), key, source);
    } else {
      into.insert_or_assign(part, std::move(node));
    }
  }
}

// Applies "dotted.key=value" to the parsed document. The assignment is read as the TOML line
// `dotted.key = value`, so keys may be quoted ("sweep.\"ga.population\"=[10, 20]") and numbers,
// booleans, arrays and strings keep their type; a value that is not TOML is taken as a string.
// `origin` names where the assignment comes from in error messages ("--set" or a sweep point).
void apply_override(toml::table& root, const std::string& assignment,
                    std::string_view origin = "--set") {
  const std::string source = cat(origin, " ", printable(assignment));
  const std::size_t eq = assignment_equals(assignment);
  if (eq == std::string::npos || assignment.find_first_not_of(" \t") == eq) {
    throw InputError(cat(source,
                         ": expected KEY=VALUE with a dotted key, such as "
                         "ga.mutation_rate=0.1"));
  }
  const std::string key = assignment.substr(0, eq);
  const std::string value = assignment.substr(eq + 1);
  check_shape(assignment, source);
  auto parse = [&](const std::string& text) -> std::optional<toml::table> {
    try {
      return toml::parse(text, source);
    } catch (const toml::parse_error&) {
      return std::nullopt;
    }
  };
  std::optional<toml::table> parsed = parse(cat(key, " = ", value));
  if (!parsed) parsed = parse(cat(key, " = ", toml_string(value)));
  if (!parsed) {
    if (!parse(cat(key, " = 0"))) {
      throw InputError(cat(source, ": '", printable(key),
                           "' is not a key: dotted parts of letters, digits, _ and -, each "
                           "possibly quoted, such as ga.mutation_rate"));
    }
    throw InputError(cat(source, ": the value is neither TOML nor a plain string"));
  }
  merge_assignment(root, std::move(*parsed), "", source);
}

// Reads every table of a job but [sweep], which read_sweep reads.
Job read_job(const toml::table& root, std::string_view text, std::string_view source,
             const std::vector<std::string>& overrides) {
  Job job;
  job.path = std::string(source);
  job.text = std::string(text);
  job.overrides = overrides;
  TableReader top(&root, "", source);
  job.run = read_run(TableReader(top.table("run"), "run.", source));
  job.ga = read_ga(TableReader(top.table("ga"), "ga.", source));
  job.islands = read_islands(TableReader(top.table("islands"), "islands.", source), job.ga);
  job.algorithm =
      read_algorithm(TableReader(top.table("algorithm"), "algorithm.", source), job.islands.count);
  job.cmaes = read_table<CmaesConfig>(TableReader(top.table("cmaes"), "cmaes.", source));
  job.parallel =
      read_table<ParallelConfig>(TableReader(top.table("parallel"), "parallel.", source));
  // The walker comes first: the controller's admissible gene ranges depend on its joint limits.
  job.eval.walker = read_walker(TableReader(top.table("walker"), "walker.", source));
  job.eval.sim = read_sim(TableReader(top.table("sim"), "sim.", source));
  job.eval.fitness = read_fitness(TableReader(top.table("fitness"), "fitness.", source));
  job.eval.controller = read_controller(TableReader(top.table("controller"), "controller.", source),
                                        job.eval.walker, source);
  job.eval.terrain = read_terrain(TableReader(top.table("terrain"), "terrain.", source));
  job.eval.perturbation =
      read_perturbation(TableReader(top.table("perturbation"), "perturbation.", source));
  job.eval.scenarios =
      read_scenarios(TableReader(top.table("scenarios"), "scenarios.", source),
                     static_cast<long long>(job.islands.count) * job.ga.population);
  job.eval.task = read_table<TaskConfig>(TableReader(top.table("task"), "task.", source));
  if (job.eval.task.function && job.eval.scenarios.count > 1) {
    top.fail(root.at_path("scenarios.count").node(), "scenarios.count",
             cat("a function task (task.kind = \"", function_kind_name(*job.eval.task.function),
                 "\") has no physics to vary: it must be 1, got ", job.eval.scenarios.count));
  }
  job.eval.genes = job.eval.task.function ? function_gene_spec(job.eval.task)
                                          : gene_spec(job.eval.controller, job.eval.walker);
  job.map_elites = read_map_elites(TableReader(top.table("map_elites"), "map_elites.", source),
                                   job.eval.genes, !job.eval.task.function);
  top.table("sweep");  // known; read by read_sweep
  top.finish();
  return job;
}

// A sweep value as TOML text: numbers, booleans, strings, or arrays of numbers.
std::string sweep_value_text(const toml::node& node, const TableReader& reader,
                             const std::string& key) {
  if (const auto i = node.value_exact<std::int64_t>()) return to_text(*i);
  if (const auto d = node.value_exact<double>()) {
    if (!std::isfinite(*d)) reader.fail(&node, key, "expected finite numbers");
    return toml_float(*d);
  }
  if (const auto b = node.value_exact<bool>()) return to_text(*b);
  if (const auto str = node.value_exact<std::string>()) return toml_string(*str);
  if (const toml::array* array = node.as_array()) {
    std::string out = "[";
    for (std::size_t k = 0; k < array->size(); ++k) {
      const toml::node& element = *array->get(k);
      if (!element.is_number()) reader.fail(&element, key, "expected arrays of numbers only");
      out += cat(k > 0 ? ", " : "", sweep_value_text(element, reader, key));
    }
    return out + "]";
  }
  reader.fail(&node, key, "expected numbers, booleans, strings or arrays of numbers");
}

struct FoundAxis {
  bool from_file;  // false: from --set
  toml::source_position position;
  SweepAxis axis;
};

// Every axis below `table` (key prefix `prefix`), with where it was written.
void collect_axes(const toml::table& table, const std::string& prefix, const TableReader& reader,
                  std::string_view source, std::vector<FoundAxis>& out) {
  for (auto&& [part, node] : table) {
    const std::string key = cat(prefix, prefix.empty() ? "" : ".", part.str());
    if (prefix.empty() && (key == "repeats" || key == "ranks_per_run")) continue;
    if (const toml::table* inner = node.as_table()) {
      collect_axes(*inner, key, reader, source, out);
      continue;
    }
    const toml::array* values = node.as_array();
    if (values == nullptr || values->empty()) {
      reader.fail(&node, key, "expected a non-empty array of the values this key takes");
    }
    FoundAxis found{node.source().path != nullptr && *node.source().path == source,
                    node.source().begin,
                    {key, {}}};
    std::set<std::string> seen;
    for (const toml::node& value : *values) {
      std::string text = sweep_value_text(value, reader, key);
      if (!seen.insert(text).second) {
        reader.fail(&value, key, cat("the value ", text, " is listed twice"));
      }
      found.axis.values.push_back(std::move(text));
    }
    out.push_back(std::move(found));
  }
}

// Reads [sweep] against the job it varies: every axis must be a key of that job.
SweepConfig read_sweep(const toml::table& sweep, const Job& base, std::string_view source) {
  SweepConfig c;
  c.enabled = true;
  TableReader reader(&sweep, "sweep.", source);
  reader.read("repeats", c.repeats, 1, 1000000);
  reader.read("ranks_per_run", c.ranks_per_run, 1, 1 << 20);
  std::vector<FoundAxis> found;
  collect_axes(sweep, "", reader, source, found);
  // In the order written in the file, then those given by --set.
  std::stable_sort(found.begin(), found.end(), [](const FoundAxis& a, const FoundAxis& b) {
    if (a.from_file != b.from_file) return a.from_file;
    return a.position.line != b.position.line ? a.position.line < b.position.line
                                              : a.position.column < b.position.column;
  });
  const auto keys = job_keys(resolved_toml(base, ResolvedKeys::kEveryKey));
  std::vector<std::string> known;
  for (const auto& entry : keys) known.push_back(entry.first);
  for (auto& f : found) {
    const std::string& key = f.axis.key;
    const toml::node* node = sweep.at_path(key).node();
    if (key == "run.seed") reader.fail(node, key, "vary the seed with sweep.repeats instead");
    if (key == "run.name" || key == "run.output") {
      reader.fail(node, key, "every point of a sweep shares the sweep's name and output");
    }
    if (keys.count(key) == 0) {
      reader.fail(node, key, cat("not a key of the job", suggestion(key, known)));
    }
    c.axes.push_back(std::move(f.axis));
  }
  if (sweep_point_count(c) > kMaxSweepPoints) {
    std::string shape;
    for (const auto& axis : c.axes) shape += cat(axis.values.size(), " x ");
    throw InputError(cat(source, ": sweep: ", shape, c.repeats, " repeat(s) make more than ",
                         kMaxSweepPoints,
                         " points, the most one sweep may have; split it into several sweeps"));
  }
  return c;
}

}  // namespace

Job parse_job(std::string_view text, std::string_view source,
              const std::vector<std::string>& overrides) {
  toml::table root = parse_document(text, source);
  for (const auto& assignment : overrides) apply_override(root, assignment);
  Job job = read_job(root, text, source, overrides);
  // Read after the job it varies (a copy of the table would lose the positions in the file).
  if (const toml::table* sweep = TableReader(&root, "", source).table("sweep")) {
    job.sweep = read_sweep(*sweep, job, source);
  }
  return job;
}

std::size_t sweep_point_count(const SweepConfig& sweep) {
  std::size_t count = sweep.repeats;
  for (const auto& axis : sweep.axes) {
    // Checked: 16 axes of 16 values are 2^64 points, which would wrap to 0.
    if (axis.values.size() > kMaxSweepPoints || count * axis.values.size() > kMaxSweepPoints) {
      return kMaxSweepPoints + 1;
    }
    count *= axis.values.size();
  }
  return count;
}

std::vector<SweepPoint> sweep_points(const Job& job) {
  EVOWALK_CHECK(job.sweep.enabled);
  const auto& axes = job.sweep.axes;
  const std::size_t count = sweep_point_count(job.sweep);
  EVOWALK_CHECK(count <= kMaxSweepPoints);
  // Directory names use the last part of each key, or the whole key where two axes share it.
  std::vector<std::string> leaves;
  for (const auto& axis : axes) leaves.push_back(axis.key.substr(axis.key.rfind('.') + 1));
  std::vector<std::string> labels = leaves;
  for (std::size_t a = 0; a < axes.size(); ++a) {
    if (std::count(leaves.begin(), leaves.end(), leaves[a]) > 1) labels[a] = axes[a].key;
  }
  // The job without its sweep, parsed once; every point starts from a copy of it.
  toml::table base = parse_document(job.text, job.path);
  for (const auto& assignment : job.overrides) apply_override(base, assignment);
  base.erase("sweep");
  const auto repeats = job.sweep.repeats;
  std::vector<SweepPoint> points;
  points.reserve(count);
  for (std::size_t c = 0; c < count / repeats; ++c) {
    // Mixed-radix digits of c, the last axis fastest.
    std::vector<std::size_t> digit(axes.size());
    std::size_t rest = c;
    for (std::size_t a = axes.size(); a-- > 0;) {
      digit[a] = rest % axes[a].values.size();
      rest /= axes[a].values.size();
    }
    for (int repeat = 0; repeat < job.sweep.repeats; ++repeat) {
      SweepPoint point;
      point.index = static_cast<int>(points.size());
      point.repeat = repeat;
      std::vector<std::string> assignments;
      for (std::size_t a = 0; a < axes.size(); ++a) {
        const std::string& value = axes[a].values[digit[a]];
        point.parameters.emplace_back(axes[a].key, value);
        assignments.push_back(cat(axes[a].key, "=", value));
        std::string shown = value.front() == '"' ? value.substr(1, value.size() - 2) : value;
        std::replace(shown.begin(), shown.end(), '/', '_');
        shown.erase(std::remove(shown.begin(), shown.end(), ' '), shown.end());
        point.dir += cat(labels[a], "=", shown, ",");
      }
      point.dir += cat("repeat=", repeat);
      assignments.push_back(cat("run.seed=", job.run.seed + repeat));
      try {
        toml::table root = base;
        for (const auto& assignment : assignments) apply_override(root, assignment, "sweep:");
        point.job = read_job(root, "", job.path, job.overrides);
      } catch (const InputError& e) {
        throw InputError(cat(job.path, ": sweep point ", point.index, " (", point.dir,
                             ") is invalid: ", e.what()));
      }
      points.push_back(std::move(point));
    }
  }
  return points;
}

bool plain_name(std::string_view name) {
  if (name.empty() || name.size() > kMaxNameLength || name[0] == '.' || name[0] == '-') {
    return false;
  }
  return std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
           std::string_view("._-+=,@").find(c) != std::string_view::npos;
  });
}

std::map<std::string, std::string> job_keys(const std::string& resolved) {
  std::map<std::string, std::string> keys;
  std::istringstream in(resolved);
  std::string line;
  std::string table;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (line[0] == '[') {
      table = line.substr(1, line.find(']') - 1);
      continue;
    }
    const std::size_t eq = line.find(" = ");
    if (eq != std::string::npos) keys[table + "." + line.substr(0, eq)] = line.substr(eq + 3);
  }
  return keys;
}

JobDifference compare_jobs(const std::string& logged, const std::string& wanted) {
  const auto a = job_keys(logged);
  const auto b = job_keys(wanted);
  std::set<std::string> keys;
  for (const auto& [key, value] : a) {
    const auto it = b.find(key);
    if (it == b.end() || it->second != value) keys.insert(key);
  }
  for (const auto& [key, value] : b) {
    if (a.count(key) == 0) keys.insert(key);
  }
  JobDifference d;
  for (const auto& key : keys) {
    if (key == "run.output" || key == "parallel.threads" || key == "parallel.writer_rank") {
      d.neutral.push_back(key);
    } else if (key == "run.generations" || key == "run.fitness_threshold" ||
               key == "run.evaluations") {
      d.extent.push_back(key);
    } else {
      d.other.push_back(key);
    }
  }
  // The texts may differ where no key does (a comment, the order): treat that as another key.
  if (keys.empty() && logged != wanted) d.other.push_back("(none by key; the texts differ)");
  return d;
}

const char* reached_limit(const RunConfig& run, double best, std::int64_t spent,
                          std::int64_t generations) {
  if (best >= run.fitness_threshold) return "fitness_threshold";
  if (run.evaluations > 0 && spent >= run.evaluations) return "evaluations";
  if (generations >= run.generations) return "generations";
  return "";
}

RunConfig run_limits(const std::string& resolved) {
  toml::table root;
  try {
    root = toml::parse(resolved);
  } catch (const toml::parse_error& e) {
    throw InputError(cat("the logged job is not TOML: ", e.description()));
  }
  RunConfig c;
  const toml::node_view run = root["run"];
  c.generations = run["generations"].value_or(c.generations);
  c.fitness_threshold = run["fitness_threshold"].value_or(c.fitness_threshold);
  c.evaluations = run["evaluations"].value_or(c.evaluations);
  return c;
}

std::string key_list(const std::vector<std::string>& keys) {
  std::string out;
  for (const auto& key : keys) out += cat(out.empty() ? "" : ", ", key);
  return out;
}

Job load_job(const std::string& path, const std::vector<std::string>& overrides) {
  if (std::filesystem::is_directory(path))
    throw InputError(cat(path, ": is a directory, not a job file"));
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(cat(path, ": cannot open the job file"));
  // Read at most one byte past the limit: a device or a pipe may never end (/dev/zero).
  std::string text(kMaxJobBytes + 1, '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  if (in.bad()) throw InputError(cat(path, ": cannot read the job file"));
  text.resize(in.gcount());
  if (text.size() > kMaxJobBytes) {
    throw InputError(cat(path, ": larger than ", kMaxJobBytes,
                         " bytes (1 MiB), the limit for a "
                         "job file"));
  }
  return parse_job(text, path, overrides);
}

std::string resolved_toml(const Job& job, ResolvedKeys keys) {
  const bool every = keys == ResolvedKeys::kEveryKey;
  const EvalSettings& e = job.eval;
  const AlgorithmConfig& a = job.algorithm;
  std::string t;
  write_table(t, "run", job.run, every);
  write_table(t, "task", e.task, every, e.task.function.has_value());
  write_table(t, "algorithm", a, every, differs_from_default(a));
  write_table(t, "cmaes", job.cmaes, every, a.uses(AlgorithmKind::kCmaes));
  write_table(t, "map_elites", job.map_elites, every, a.uses(AlgorithmKind::kMapElites));
  write_table(t, "ga", job.ga, every);
  write_table(t, "islands", job.islands, every);
  write_table(t, "parallel", job.parallel, every);
  write_table(t, "sim", e.sim, every);
  write_table(t, "fitness", e.fitness, every);
  write_table(t, "walker", e.walker, every);
  write_table(t, "terrain", e.terrain, every, !e.terrain.plain());
  write_table(t, "perturbation", e.perturbation, every, differs_from_default(e.perturbation));
  write_table(t, "scenarios", e.scenarios, every, differs_from_default(e.scenarios));
  write_table(t, "controller", e.controller, every);
  t += "\n[controller.ranges]\n";
  // The controller's genes, even where a function task evaluates others.
  const GeneSpec genes = gene_spec(e.controller, e.walker);
  for (int k = 0; k < genes.size(); ++k) {
    if (genes.block_of(k) != nullptr) continue;
    const Gene& gene = genes.genes[k];
    t += cat(gene.name, " = ", toml_value(std::array{gene.lower, gene.upper}), "\n");
  }
  return t;
}

}  // namespace evowalk
