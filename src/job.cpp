#include "job.hpp"

#include <toml++/toml.h>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <set>
#include <sstream>
#include <vector>

#include "check.hpp"
#include "error.hpp"
#include "text.hpp"

namespace evowalk {
namespace {

// A TOML float that reads back as exactly v (always with a '.' or an exponent).
std::string toml_float(double v) {
  std::string t = to_text(v);
  if (t.find_first_of(".eE") == std::string::npos) t += ".0";
  return t;
}

template <std::size_t N>
std::string toml_floats(const std::array<double, N>& values) {
  std::string out = "[";
  for (std::size_t i = 0; i < N; ++i) out += cat(i > 0 ? ", " : "", toml_float(values[i]));
  return out + "]";
}

std::string toml_string(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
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

// Reads one TOML table, key by key, and reports every key it was not asked for as unknown.
class TableReader {
 public:
  TableReader(const toml::table* table, std::string prefix, std::string_view source)
      : table_(table), prefix_(std::move(prefix)), source_(source) {}

  [[noreturn]] void fail(const toml::node* node, std::string_view key,
                         std::string_view message) const {
    std::string where(source_);
    // A value from --set or from a sweep point is named by that, not by the file.
    if (node != nullptr && node->source().path != nullptr && *node->source().path != source_) {
      where = *node->source().path;  // a value given on the command line
    } else if (node != nullptr && node->source().begin.line > 0) {
      where = cat(where, ":", node->source().begin.line, ":", node->source().begin.column);
    }
    throw InputError(cat(where, ": ", prefix_, key, ": ", message));
  }

  const toml::node* get(std::string_view key) {
    known_.emplace_back(key);
    return table_ == nullptr ? nullptr : table_->get(key);
  }

  double number(std::string_view key, double fallback, double lo, double hi) {
    const toml::node* node = get(key);
    if (node == nullptr) return fallback;
    return checked_number(node, key, lo, hi);
  }

  int integer(std::string_view key, int fallback, int lo, int hi) {
    return static_cast<int>(integer64(key, fallback, lo, hi));
  }

  std::int64_t integer64(std::string_view key, std::int64_t fallback, std::int64_t lo,
                         std::int64_t hi) {
    const toml::node* node = get(key);
    if (node == nullptr) return fallback;
    const auto value = node->value_exact<std::int64_t>();
    if (!value || *value < lo || *value > hi) {
      fail(node, key, cat("expected an integer in [", lo, ", ", hi, "], got ", describe(*node)));
    }
    return *value;
  }

  template <std::size_t N>
  std::array<double, N> numbers(std::string_view key, std::array<double, N> fallback, double lo,
                                double hi) {
    const toml::node* node = get(key);
    if (node == nullptr) return fallback;
    return checked_numbers<N>(node, key, lo, hi);
  }

  std::string choice(std::string_view key, std::string fallback,
                     std::initializer_list<std::string_view> allowed) {
    const toml::node* node = get(key);
    if (node == nullptr) return fallback;
    std::string options;
    for (auto a : allowed) options += cat(options.empty() ? "" : ", ", "'", a, "'");
    const auto value = node->value_exact<std::string>();
    if (!value || std::find(allowed.begin(), allowed.end(), *value) == allowed.end()) {
      fail(node, key, cat("expected one of ", options, ", got ", describe(*node)));
    }
    return *value;
  }

  std::string string(std::string_view key, std::string fallback) {
    const toml::node* node = get(key);
    if (node == nullptr) return fallback;
    const auto value = node->value_exact<std::string>();
    if (!value || value->empty()) {
      fail(node, key, cat("expected a non-empty string, got ", describe(*node)));
    }
    return *value;
  }

  bool boolean(std::string_view key, bool fallback) {
    const toml::node* node = get(key);
    if (node == nullptr) return fallback;
    const auto value = node->value_exact<bool>();
    if (!value) fail(node, key, cat("expected true or false, got ", describe(*node)));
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
        fail(&node, key.str(), cat("unknown key", suggestion(key.str(), known_)));
      }
    }
  }

  static std::string describe(const toml::node& node) {
    std::ostringstream out;
    if (node.is_string()) {
      out << "the string \"" << *node.value<std::string>() << "\"";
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
  const toml::table* table_;
  std::string prefix_;
  std::string_view source_;
  std::vector<std::string> known_;
};

SimConfig read_sim(TableReader r) {
  SimConfig s;
  s.timestep = r.number("timestep", s.timestep, 1e-5, 0.05);
  s.solver_iterations = r.integer("solver_iterations", s.solver_iterations, 1, 1000);
  s.max_time = r.number("max_time", s.max_time, 0.01, 1e6);
  s.progress_window = r.number("progress_window", s.progress_window, 0, 1e6);
  s.progress_min = r.number("progress_min", s.progress_min, -1e3, 1e3);
  s.blowup_speed = r.number("blowup_speed", s.blowup_speed, 1, 1e6);
  if (s.progress_window > 0 && s.progress_window < s.timestep) {
    r.fail(r.get("progress_window"), "progress_window",
           cat("must be 0 (off) or at least one timestep (", s.timestep, " s)"));
  }
  r.finish();
  return s;
}

FitnessConfig read_fitness(TableReader r) {
  FitnessConfig f;
  f.target_distance = r.number("target_distance", f.target_distance, 1e-3, 1e6);
  f.speed_cap = r.number("speed_cap", f.speed_cap, 1e-6, 1e3);
  f.distance_weight = r.number("distance_weight", f.distance_weight, 0, 1e3);
  f.speed_weight = r.number("speed_weight", f.speed_weight, 0, 1e3);
  if (f.distance_weight + f.speed_weight <= 0) {
    r.fail(r.get("speed_weight"), "speed_weight",
           "distance_weight and speed_weight must not both be 0");
  }
  r.finish();
  return f;
}

WalkerSpec read_walker(TableReader r) {
  WalkerSpec w;
  constexpr double kMinLength = 1e-3;
  constexpr double kMaxLength = 100;
  constexpr double kMinMass = 1e-3;
  constexpr double kMaxMass = 1e4;
  w.body_size = r.numbers<3>("body_size", w.body_size, kMinLength, kMaxLength);
  w.body_mass = r.number("body_mass", w.body_mass, kMinMass, kMaxMass);
  w.head_radius = r.number("head_radius", w.head_radius, kMinLength, kMaxLength);
  w.head_length = r.number("head_length", w.head_length, 0, kMaxLength);
  w.head_mass = r.number("head_mass", w.head_mass, kMinMass, kMaxMass);
  w.upper_leg_length = r.number("upper_leg_length", w.upper_leg_length, kMinLength, kMaxLength);
  w.upper_leg_width = r.number("upper_leg_width", w.upper_leg_width, kMinLength, kMaxLength);
  w.upper_leg_mass = r.number("upper_leg_mass", w.upper_leg_mass, kMinMass, kMaxMass);
  w.lower_leg_length = r.number("lower_leg_length", w.lower_leg_length, kMinLength, kMaxLength);
  w.lower_leg_width = r.number("lower_leg_width", w.lower_leg_width, kMinLength, kMaxLength);
  w.lower_leg_mass = r.number("lower_leg_mass", w.lower_leg_mass, kMinMass, kMaxMass);
  w.leg_attach = r.numbers<3>("leg_attach", w.leg_attach, -kMaxLength, kMaxLength);
  for (const char* key : {"shoulder_limits", "elbow_limits"}) {
    auto& limits = std::string_view(key) == "shoulder_limits" ? w.shoulder_limits : w.elbow_limits;
    limits = r.numbers<2>(key, limits, -170, 170);
    if (!(limits[0] <= 0 && 0 <= limits[1] && limits[0] < limits[1])) {
      r.fail(r.get(key), key,
             cat("expected [lower, upper] degrees with lower <= 0 <= upper and lower < upper "
                 "(0 is the straight start pose), got [",
                 limits[0], ", ", limits[1], "]"));
    }
  }
  w.torque_limit = r.number("torque_limit", w.torque_limit, 1e-3, 1e6);
  w.ground_friction = r.number("ground_friction", w.ground_friction, 0, 100);
  w.leg_friction = r.number("leg_friction", w.leg_friction, 0, 100);
  w.body_friction = r.number("body_friction", w.body_friction, 0, 100);
  r.finish();
  return w;
}

ControllerConfig read_controller(TableReader r, const WalkerSpec& walker, std::string_view source) {
  ControllerConfig c;
  c.kind = r.choice("kind", "seed", {"seed", "sine"}) == "seed" ? ControllerKind::kSeed
                                                                : ControllerKind::kSine;
  c.reach_tolerance = r.number("reach_tolerance", c.reach_tolerance, 0.01, 90);
  c.sine_spring = r.number("sine_spring", c.sine_spring, 0, 1e5);
  c.sine_damper = r.number("sine_damper", c.sine_damper, 0, 1e4);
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
      const auto& bounds = admissible[static_cast<std::size_t>(k)];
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
  c.name = r.string("name", c.name);
  if (c.name.find_first_of("/\\") != std::string::npos || c.name == "." || c.name == "..") {
    r.fail(r.get("name"), "name", cat("must be a plain directory name, got \"", c.name, "\""));
  }
  c.seed = static_cast<std::uint64_t>(
      r.integer64("seed", static_cast<std::int64_t>(c.seed), 0, std::int64_t{1} << 62));
  c.generations = r.integer("generations", c.generations, 1, 10'000'000);
  c.fitness_threshold = r.number("fitness_threshold", c.fitness_threshold, 0, 1e12);
  c.output = r.string("output", c.output);
  r.finish();
  return c;
}

GaConfig read_ga(TableReader r) {
  GaConfig c;
  c.population = r.integer("population", c.population, 2, 10'000'000);
  c.elitism = r.integer("elitism", c.elitism, 0, 10'000'000);
  if (c.elitism >= c.population) {
    r.fail(r.get("elitism"), "elitism",
           cat("must be smaller than ga.population (", c.population, "), got ", c.elitism));
  }
  c.tournament_size = r.integer("tournament_size", c.tournament_size, 1, 10'000'000);
  if (c.tournament_size > c.population) {
    r.fail(r.get("tournament_size"), "tournament_size",
           cat("must not exceed ga.population (", c.population, "), got ", c.tournament_size));
  }
  c.crossover = r.choice("crossover", "uniform", {"uniform", "none"}) == "uniform"
                    ? CrossoverKind::kUniform
                    : CrossoverKind::kNone;
  c.mutation = r.choice("mutation", "reset", {"reset", "gaussian"}) == "reset"
                   ? MutationKind::kReset
                   : MutationKind::kGaussian;
  c.mutation_rate = r.number("mutation_rate", c.mutation_rate, 0, 1);
  c.mutation_sigma = r.number("mutation_sigma", c.mutation_sigma, 0, 10);
  c.boost = r.number("boost", c.boost, 0, 1);
  c.boost_below = r.number("boost_below", c.boost_below, -1e12, 1e12);
  c.reevaluate_elites = r.boolean("reevaluate_elites", c.reevaluate_elites);
  r.finish();
  return c;
}

IslandConfig read_islands(TableReader r, const GaConfig& ga) {
  IslandConfig c;
  c.count = r.integer("count", c.count, 1, 1'000'000);
  c.topology = *parse_topology(r.choice(
      "topology", "one_way_ring", {"one_way_ring", "two_way_ring", "full", "random", "none"}));
  c.interval = r.integer("interval", c.interval, 1, 10'000'000);
  c.migrants = r.integer("migrants", c.migrants, 0, 10'000'000);
  c.select = *parse_migrant_select(r.choice("select", "best", {"best", "random", "tournament"}));
  c.replace = *parse_migrant_replace(r.choice("replace", "worst", {"worst", "random"}));
  c.tournament_size = r.integer("tournament_size", c.tournament_size, 1, 10'000'000);
  c.random_degree = r.number("random_degree", c.random_degree, 0, 1e6);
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

ParallelConfig read_parallel(TableReader r) {
  ParallelConfig c;
  c.threads = r.integer("threads", c.threads, 0, 4096);
  r.finish();
  return c;
}

// Applies "dotted.key=value" to the parsed document. The value is read as TOML (so numbers,
// booleans, arrays and quoted strings keep their type); what is not TOML is taken as a string.
// `origin` names where the assignment comes from in error messages ("--set" or a sweep point).
void apply_override(toml::table& root, const std::string& assignment,
                    std::string_view origin = "--set") {
  const std::size_t eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw InputError(cat(origin, " ", assignment,
                         ": expected KEY=VALUE with a dotted key, such as "
                         "ga.mutation_rate=0.1"));
  }
  const std::string key = assignment.substr(0, eq);
  const std::string value = assignment.substr(eq + 1);
  const std::string source = cat(origin, " ", assignment);
  toml::table parsed;
  try {
    parsed = toml::parse(cat("value = ", value), source);
  } catch (const toml::parse_error&) {
    std::string quoted = "\"";
    for (char c : value) {
      if (c == '"' || c == '\\') quoted += '\\';
      quoted += c;
    }
    try {
      parsed = toml::parse(cat("value = ", quoted, "\""), source);
    } catch (const toml::parse_error&) {
      throw InputError(cat(source, ": the value is neither TOML nor a plain string"));
    }
  }
  toml::table* table = &root;
  std::size_t start = 0;
  while (true) {
    const std::size_t dot = key.find('.', start);
    const std::string part = key.substr(start, dot == std::string::npos ? dot : dot - start);
    if (part.empty()) throw InputError(cat(source, ": the key '", key, "' has an empty part"));
    if (dot == std::string::npos) {
      table->insert_or_assign(part, std::move(*parsed.get("value")));
      return;
    }
    auto [it, inserted] = table->emplace<toml::table>(part);
    if (!it->second.is_table()) {
      throw InputError(cat(source, ": '", key.substr(0, dot), "' is not a table"));
    }
    table = it->second.as_table();
    start = dot + 1;
  }
}

toml::table parse_document(std::string_view text, std::string_view source) {
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    const auto& where = e.source().begin;
    throw InputError(
        cat(source, ":", where.line, ":", where.column, ": not valid TOML: ", e.description()));
  }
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
  job.parallel = read_parallel(TableReader(top.table("parallel"), "parallel.", source));
  // The walker comes first: the controller's admissible gene ranges depend on its joint limits.
  job.eval.walker = read_walker(TableReader(top.table("walker"), "walker.", source));
  job.eval.sim = read_sim(TableReader(top.table("sim"), "sim.", source));
  job.eval.fitness = read_fitness(TableReader(top.table("fitness"), "fitness.", source));
  job.eval.controller = read_controller(TableReader(top.table("controller"), "controller.", source),
                                        job.eval.walker, source);
  top.table("sweep");  // known; read by read_sweep
  top.finish();
  job.eval.genes = gene_spec(job.eval.controller, job.eval.walker);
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
    for (const toml::node& value : *values) {
      std::string text = sweep_value_text(value, reader, key);
      if (std::find(found.axis.values.begin(), found.axis.values.end(), text) !=
          found.axis.values.end()) {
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
  c.repeats = reader.integer("repeats", c.repeats, 1, 1000000);
  c.ranks_per_run = reader.integer("ranks_per_run", c.ranks_per_run, 1, 1 << 20);
  std::vector<FoundAxis> found;
  collect_axes(sweep, "", reader, source, found);
  // In the order written in the file, then those given by --set.
  std::stable_sort(found.begin(), found.end(), [](const FoundAxis& a, const FoundAxis& b) {
    if (a.from_file != b.from_file) return a.from_file;
    return a.position.line != b.position.line ? a.position.line < b.position.line
                                              : a.position.column < b.position.column;
  });
  const auto keys = job_keys(resolved_toml(base));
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

std::vector<SweepPoint> sweep_points(const Job& job) {
  EVOWALK_CHECK(job.sweep.enabled);
  const auto& axes = job.sweep.axes;
  // Directory names use the last part of each key, or the whole key where two axes share it.
  std::vector<std::string> leaves;
  for (const auto& axis : axes) leaves.push_back(axis.key.substr(axis.key.rfind('.') + 1));
  std::vector<std::string> labels = leaves;
  for (std::size_t a = 0; a < axes.size(); ++a) {
    if (std::count(leaves.begin(), leaves.end(), leaves[a]) > 1) labels[a] = axes[a].key;
  }
  std::size_t combinations = 1;
  for (const auto& axis : axes) combinations *= axis.values.size();
  std::vector<SweepPoint> points;
  for (std::size_t c = 0; c < combinations; ++c) {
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
      assignments.push_back(cat("run.seed=", job.run.seed + static_cast<std::uint64_t>(repeat)));
      try {
        toml::table root = parse_document(job.text, job.path);
        for (const auto& assignment : job.overrides) apply_override(root, assignment);
        root.erase("sweep");
        for (const auto& assignment : assignments) apply_override(root, assignment, "sweep:");
        point.job = read_job(root, job.text, job.path, job.overrides);
      } catch (const InputError& e) {
        throw InputError(cat(job.path, ": sweep point ", point.index, " (", point.dir,
                             ") is invalid: ", e.what()));
      }
      points.push_back(std::move(point));
    }
  }
  return points;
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

Job load_job(const std::string& path, const std::vector<std::string>& overrides) {
  if (std::filesystem::is_directory(path))
    throw InputError(cat(path, ": is a directory, not a job file"));
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(cat(path, ": cannot open the job file"));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw InputError(cat(path, ": cannot read the job file"));
  return parse_job(text.str(), path, overrides);
}

}  // namespace evowalk

namespace evowalk {

std::string resolved_toml(const Job& job) {
  const auto& r = job.run;
  const auto& g = job.ga;
  const auto& s = job.eval.sim;
  const auto& f = job.eval.fitness;
  const auto& w = job.eval.walker;
  const auto& c = job.eval.controller;
  std::string t;
  t += cat("[run]\nname = ", toml_string(r.name), "\nseed = ", r.seed,
           "\ngenerations = ", r.generations,
           "\nfitness_threshold = ", toml_float(r.fitness_threshold),
           "\noutput = ", toml_string(r.output), "\n");
  t += cat("\n[ga]\npopulation = ", g.population, "\nelitism = ", g.elitism,
           "\ntournament_size = ", g.tournament_size, "\ncrossover = \"",
           g.crossover == CrossoverKind::kUniform ? "uniform" : "none", "\"\nmutation = \"",
           g.mutation == MutationKind::kReset ? "reset" : "gaussian",
           "\"\nmutation_rate = ", toml_float(g.mutation_rate),
           "\nmutation_sigma = ", toml_float(g.mutation_sigma), "\nboost = ", toml_float(g.boost),
           "\nboost_below = ", toml_float(g.boost_below),
           "\nreevaluate_elites = ", g.reevaluate_elites, "\n");
  const auto& is = job.islands;
  t += cat("\n[islands]\ncount = ", is.count, "\ntopology = \"", topology_name(is.topology),
           "\"\ninterval = ", is.interval, "\nmigrants = ", is.migrants, "\nselect = \"",
           migrant_select_name(is.select), "\"\nreplace = \"", migrant_replace_name(is.replace),
           "\"\ntournament_size = ", is.tournament_size,
           "\nrandom_degree = ", toml_float(is.random_degree), "\n");
  t += cat("\n[parallel]\nthreads = ", job.parallel.threads, "\n");
  t += cat("\n[sim]\ntimestep = ", toml_float(s.timestep),
           "\nsolver_iterations = ", s.solver_iterations, "\nmax_time = ", toml_float(s.max_time),
           "\nprogress_window = ", toml_float(s.progress_window),
           "\nprogress_min = ", toml_float(s.progress_min),
           "\nblowup_speed = ", toml_float(s.blowup_speed), "\n");
  t += cat("\n[fitness]\ntarget_distance = ", toml_float(f.target_distance),
           "\nspeed_cap = ", toml_float(f.speed_cap),
           "\ndistance_weight = ", toml_float(f.distance_weight),
           "\nspeed_weight = ", toml_float(f.speed_weight), "\n");
  t += cat("\n[walker]\nbody_size = ", toml_floats(w.body_size),
           "\nbody_mass = ", toml_float(w.body_mass), "\nhead_radius = ", toml_float(w.head_radius),
           "\nhead_length = ", toml_float(w.head_length), "\nhead_mass = ", toml_float(w.head_mass),
           "\nupper_leg_length = ", toml_float(w.upper_leg_length),
           "\nupper_leg_width = ", toml_float(w.upper_leg_width),
           "\nupper_leg_mass = ", toml_float(w.upper_leg_mass),
           "\nlower_leg_length = ", toml_float(w.lower_leg_length),
           "\nlower_leg_width = ", toml_float(w.lower_leg_width),
           "\nlower_leg_mass = ", toml_float(w.lower_leg_mass),
           "\nleg_attach = ", toml_floats(w.leg_attach),
           "\nshoulder_limits = ", toml_floats(w.shoulder_limits),
           "\nelbow_limits = ", toml_floats(w.elbow_limits),
           "\ntorque_limit = ", toml_float(w.torque_limit),
           "\nground_friction = ", toml_float(w.ground_friction),
           "\nleg_friction = ", toml_float(w.leg_friction),
           "\nbody_friction = ", toml_float(w.body_friction), "\n");
  t += cat("\n[controller]\nkind = \"", controller_kind_name(c.kind),
           "\"\nreach_tolerance = ", toml_float(c.reach_tolerance),
           "\nsine_spring = ", toml_float(c.sine_spring),
           "\nsine_damper = ", toml_float(c.sine_damper), "\n\n[controller.ranges]\n");
  const GeneSpec& genes = job.eval.genes;
  for (int k = 0; k < genes.size(); ++k) {
    if (genes.block_of(k) != nullptr) continue;
    const Gene& gene = genes.genes[static_cast<std::size_t>(k)];
    t += cat(gene.name, " = ", toml_floats(std::array{gene.lower, gene.upper}), "\n");
  }
  return t;
}

}  // namespace evowalk
