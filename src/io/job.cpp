#include "job.hpp"

#include <fmt/format.h>
#include <toml++/toml.h>
#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <span>
#include <type_traits>
#include <vector>

#include "check.hpp"
#include "error.hpp"
#include "job_reader.hpp"
#include "names.hpp"
#include "overrides.hpp"
#include "problem.hpp"
#include "tables.hpp"
#include "text.hpp"
#include "toml_reader.hpp"

// The job reader: every table read through its field table (tables.hpp, and each algorithm's
// beside it) with the checks that involve more than one key, and the job resolved back to TOML.
namespace evowalk {
namespace {

SimConfig read_sim(TableReader r) {
  SimConfig s;
  read_keys(r, s);
  if (s.progress_window > 0 && s.progress_window < s.timestep) {
    r.fail(r.get("progress_window"), "progress_window",
           cat("must be 0 (off) or at least one timestep (", s.timestep, " s)"));
  }
  if (!solver_takes_order(s.solver, s.row_order)) {
    r.fail(r.get("row_order"), "row_order",
           "\"randomized\" needs sim.solver = \"sequential_impulse\": Bullet's NNCG solver keeps "
           "each row's conjugate direction at the row's place in the order, so a shuffled order "
           "hands it to another row");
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

// The walker's damage; `walker` for the limits a locked joint's angle must keep to.
DamageConfig read_damage(TableReader r, const WalkerSpec& walker) {
  DamageConfig d;
  read_keys(r, d);
  if (d.kind == DamageKind::kLocked) {
    const auto& limits =
        d.joint == DamagedJoint::kShoulder ? walker.shoulder_limits : walker.elbow_limits;
    if (d.angle < limits[0] || d.angle > limits[1]) {
      r.fail(
          r.get("angle"), "angle",
          cat("a locked ", d.joint == DamagedJoint::kShoulder ? "shoulder" : "elbow",
              " is held within its limits [", limits[0], ", ", limits[1], "] deg, got ", d.angle));
    }
  }
  if (d.kind == DamageKind::kShort &&
      d.fraction * walker.lower_leg_length < walker.lower_leg_width) {
    r.fail(
        r.get("fraction"), "fraction",
        cat("leaves a lower segment of ", fmt::format("{:g}", d.fraction * walker.lower_leg_length),
            " m, shorter than it is wide (", walker.lower_leg_width,
            " m): that is damage.kind = \"missing_lower\""));
  }
  r.finish();
  return d;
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

// The keys of the linear and mlp controllers: `hidden` (mlp only) and `inputs`.
void read_network(TableReader& r, ControllerConfig& c) {
  c.hidden = r.array<int>("hidden", c.hidden, kMaxHiddenLayers, {},
                          [&](const toml::node* node, const std::string& key) {
                            const auto width = node->value_exact<std::int64_t>();
                            if (!width || *width < 1 || *width > kMaxLayerWidth) {
                              r.fail(node, key,
                                     cat("expected a layer width in [1, ", kMaxLayerWidth,
                                         "], got ", TableReader::describe(*node)));
                            }
                            return static_cast<int>(*width);
                          });
  std::vector<std::string_view> allowed;
  for (Sensor s : kPolicyInputs) allowed.push_back(name_of(kSensorNames, s));
  c.inputs =
      r.array<Sensor>("inputs", c.inputs, kPolicyInputs.size(), {},
                      [&](const toml::node* node, const std::string& key) {
                        return *parse_name(kSensorNames, r.checked_choice(node, key, allowed));
                      });
  for (Sensor s : kPolicyInputs) {
    if (std::count(c.inputs.begin(), c.inputs.end(), s) > 1) {
      r.fail(r.get("inputs"), "inputs",
             cat("names \"", name_of(kSensorNames, s), "\" twice: inputs must differ"));
    }
  }
  // In the order of the sensor vector, which is the order the network reads them in.
  const auto position = [](Sensor s) {
    return std::find(kPolicyInputs.begin(), kPolicyInputs.end(), s) - kPolicyInputs.begin();
  };
  std::sort(c.inputs.begin(), c.inputs.end(),
            [&](Sensor a, Sensor b) { return position(a) < position(b); });
  // A network's keys set to other than their defaults for another kind are a mistake.
  const ControllerConfig fallback;
  const bool network = c.kind == ControllerKind::kLinear || c.kind == ControllerKind::kMlp;
  if (c.hidden != fallback.hidden && c.kind != ControllerKind::kMlp) {
    r.fail(r.get("hidden"), "hidden",
           cat("applies to kind 'mlp', not to '", controller_kind_name(c.kind), "'"));
  }
  if (c.inputs != fallback.inputs && !network) {
    r.fail(r.get("inputs"), "inputs",
           cat("applies to kinds 'linear' and 'mlp', not to '", controller_kind_name(c.kind), "'"));
  }
}

ControllerConfig read_controller(TableReader r, const WalkerSpec& walker, std::string_view source) {
  ControllerConfig c;
  read_keys(r, c);
  if (c.sine_spring + c.sine_damper <= 0) {
    r.fail(r.get("sine_damper"), "sine_damper", "sine_spring and sine_damper must not both be 0");
  }
  read_network(r, c);
  if (const toml::table* ranges = r.table("ranges")) {
    std::vector<std::array<double, 2>> admissible;
    const GeneSpec spec = default_gene_spec(c, walker, &admissible);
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

// The island-level settings (IslandSettings), from `[islands]` or from `[ga]`, where they were
// first spelled; a key in both is refused. `spelled` gets each key's full name as given, for the
// messages of the checks that involve it.
IslandSettings read_island_settings(TableReader& ga, TableReader& islands,
                                    std::map<std::string, std::string>& spelled) {
  IslandSettings c;
  fields(c, [&](Key key, auto member, const auto&... spec) {
    const toml::node* in_ga = ga.get(key.name);
    const toml::node* in_islands = islands.get(key.name);
    if (in_ga != nullptr && in_islands != nullptr) {
      islands.fail(in_islands, key.name,
                   cat("is also given as ga.", key.name, "; give one (islands.", key.name,
                       " is its newer spelling)"));
    }
    TableReader& from = in_ga != nullptr ? ga : islands;
    from.read(key.name, c.*member, spec...);
    spelled[key.name] = cat(in_islands != nullptr ? "islands." : "ga.", key.name);
  });
  if (c.elitism >= c.population) {
    TableReader& from = spelled["elitism"] == "islands.elitism" ? islands : ga;
    from.fail(from.get("elitism"), "elitism",
              cat("must be smaller than ", spelled["population"], " (", c.population, "), got ",
                  c.elitism));
  }
  return c;
}

GaConfig read_ga(TableReader r, const IslandSettings& island,
                 const std::map<std::string, std::string>& spelled) {
  GaConfig c;
  read_keys(r, c, [&](std::string_view key) {
    if (key == "tournament_size" && c.tournament_size > island.population) {
      r.fail(r.get("tournament_size"), "tournament_size",
             cat("must not exceed ", spelled.at("population"), " (", island.population, "), got ",
                 c.tournament_size));
    }
  });
  r.finish();
  return c;
}

IslandConfig read_islands(TableReader r, const IslandSettings& island,
                          const std::map<std::string, std::string>& spelled) {
  IslandConfig c;
  const std::string& population = spelled.at("population");
  read_keys(r, c, [&](std::string_view key) {
    if (key == "count" && static_cast<long long>(c.count) * island.population > kMaxWalkers) {
      r.fail(r.get("count"), "count",
             cat(c.count, " islands of ", population, " = ", island.population, " make ",
                 static_cast<long long>(c.count) * island.population,
                 " walkers per generation; at most ", kMaxWalkers,
                 " are allowed (every rank holds about 1 kB per walker)"));
    }
  });
  // An island may receive from several others at once: the immigrants must fit beside its
  // elites, which are never replaced.
  const long long incoming = static_cast<long long>(c.migrants) * max_in_degree(c);
  if (incoming > island.population - island.elitism) {
    r.fail(r.get("migrants"), "migrants",
           cat("up to ", incoming, " immigrants per island (", c.migrants, " per edge, ",
               max_in_degree(c), " incoming edges) do not fit in ", population, " - ",
               spelled.at("elitism"), " = ", island.population - island.elitism));
  }
  if (c.tournament_size > island.population) {
    r.fail(
        r.get("tournament_size"), "tournament_size",
        cat("must not exceed ", population, " (", island.population, "), got ", c.tournament_size));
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

// Descriptors name measures of the problem (gait descriptors) or genes of `genes`; ranges
// default to theirs.
MapElitesConfig read_map_elites(TableReader r, const GeneSpec& genes,
                                std::span<const Measure> measures) {
  MapElitesConfig c;
  const bool walker = !measures.empty();
  std::string known;
  for (const Measure& m : measures) known += cat(known.empty() ? "" : ", ", m.name);
  const std::string expected =
      walker ? cat("a gait descriptor (", known, ") or a gene name") : "a gene name (x0, x1, ...)";
  c.descriptors = r.array<std::string>(
      "descriptors", walker ? c.descriptors : first_genes(genes, 2), kMaxDescriptors, {},
      [&](const toml::node* node, const std::string& key) {
        const auto name = node->value_exact<std::string>();
        if (!name || !descriptor_range(*name, genes, measures)) {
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
  const int per_descriptor = d == 1 ? 1000 : d == 2 ? 100 : d == 3 ? 20 : 10;
  c.bins = r.array<int>(
      "bins", std::vector<int>(d, std::min(10, per_descriptor)), kMaxDescriptors, d,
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
    const auto range = *descriptor_range(name, genes, measures);
    lower.push_back(range.first);
    upper.push_back(range.second);
  }
  auto number = [&](const toml::node* node, const std::string& key) {
    return r.checked_number(node, key, -1e12, 1e12);
  };
  c.lower = r.array<double>("lower", lower, kMaxDescriptors, d, number);
  c.upper = r.array<double>("upper", upper, kMaxDescriptors, d, number);
  for (std::size_t k = 0; k < d; ++k) {
    if (!(c.lower[k] < c.upper[k])) {
      r.fail(r.get("upper"), "upper",
             cat("descriptor ", c.descriptors[k], ": its range [", c.lower[k], ", ", c.upper[k],
                 "] is empty; lower must be below upper"));
    }
  }
  read_keys(r, c);
  if (c.cells > 0 && c.cvt_samples < c.cells) {
    r.fail(r.get("cvt_samples"), "cvt_samples",
           cat("is ", c.cvt_samples, ", but a CVT of ", c.cells,
               " cells (map_elites.cells) is made from at least as many points"));
  }
  r.finish();
  return c;
}

}  // namespace

// Reads every table of a job but [sweep], which read_sweep reads.
Job read_job(const toml::table& root, std::string_view text, std::string_view source,
             const std::vector<std::string>& overrides) {
  Job job;
  job.path = std::string(source);
  job.text = std::string(text);
  job.overrides = overrides;
  TableReader top(&root, "", source);
  auto reader = [&](const char* table) {
    return TableReader(top.table(table), cat(table, "."), source);
  };
  job.run = read_run(reader("run"));
  // [ga] holds the GA's keys and, as first spelled, the island-level ones.
  TableReader ga = reader("ga");
  TableReader islands = reader("islands");
  std::map<std::string, std::string> spelled;
  job.island = read_island_settings(ga, islands, spelled);
  job.islands = read_islands(islands, job.island, spelled);
  job.algorithm = read_algorithm(reader("algorithm"), job.islands.count);
  job.parallel = read_table<ParallelConfig>(reader("parallel"));
  job.log = read_table<LogConfig>(reader("log"));
  if (job.log.genomes == GenomePolicy::kKeys && job.log.state == StatePolicy::kLatest) {
    top.fail(root.at_path("log.state").node(), "log.state",
             "\"latest\" keeps only the latest generations' algorithm states, and log.genomes = "
             "\"keys\" makes every generation's genomes again from the state before it: choose "
             "log.state = \"all\", or log.genomes = \"all\" or \"elites\"");
  }
  if (job.log.genomes == GenomePolicy::kKeys) {
    for (int i = 0; i < job.islands.count; ++i) {
      const AlgorithmKind kind = job.algorithm.of_island(i);
      if (algorithm_regenerates(kind)) continue;
      std::string able;
      for (std::string_view name : algorithm_kind_names()) {
        if (algorithm_regenerates(*parse_algorithm_kind(name))) {
          able += cat(able.empty() ? "" : ", ", name);
        }
      }
      top.fail(root.at_path("log.genomes").node(), "log.genomes",
               cat("\"keys\" leaves out the genomes the algorithm can make again from its logged "
                   "state, and island ",
                   i, "'s algorithm \"", algorithm_kind_name(kind),
                   "\" cannot; choose \"all\" or \"elites\", or an algorithm that regenerates (",
                   able, ")"));
    }
  }
  // The walker comes first: the controller's admissible gene ranges depend on its joint limits.
  job.eval.walker = read_walker(reader("walker"));
  job.eval.sim = read_sim(reader("sim"));
  job.eval.fitness = read_fitness(reader("fitness"));
  job.eval.controller = read_controller(reader("controller"), job.eval.walker, source);
  job.eval.terrain = read_terrain(reader("terrain"));
  job.eval.perturbation = read_perturbation(reader("perturbation"));
  job.eval.damage = read_damage(reader("damage"), job.eval.walker);
  job.eval.scenarios = read_scenarios(
      reader("scenarios"), static_cast<long long>(job.islands.count) * job.island.population);
  job.eval.task = read_table<TaskConfig>(reader("task"));
  const Problem& problem = problem_of(job.eval.task);
  if (!problem.has_physics() && job.eval.scenarios.count > 1) {
    top.fail(root.at_path("scenarios.count").node(), "scenarios.count",
             cat("a function task (task.kind = \"", function_kind_name(*job.eval.task.function),
                 "\") has no physics to vary: it must be 1, got ", job.eval.scenarios.count));
  }
  if (!problem.has_physics() && job.eval.damage.kind != DamageKind::kNone) {
    top.fail(root.at_path("damage.kind").node(), "damage.kind",
             cat("a function task (task.kind = \"", function_kind_name(*job.eval.task.function),
                 "\") has no walker to damage: it must be \"none\""));
  }
  if (job.eval.damage.drawn() && job.eval.scenarios.count < 2) {
    top.fail(root.at_path("damage.leg").node(), "damage.leg",
             "\"drawn\" draws the leg of each scenario, and the log keeps each one in its "
             "scenario/ group: scenarios.count must be at least 2");
  }
  job.eval.genes = problem.genes(job.eval);
  // Every registered algorithm's table, whichever islands run it: its field table, and the
  // checks of those whose keys depend on others.
  for_each_algorithm([&]<typename P, int I>() {
    auto& config = std::get<I>(job.configs);
    if constexpr (std::is_same_v<P, GaPlugin>) {
      config = read_ga(ga, job.island, spelled);
    } else if constexpr (std::is_same_v<P, MapElitesPlugin>) {
      config = read_map_elites(reader(P::kName), job.eval.genes, problem.measures());
    } else if constexpr (!std::is_same_v<typename P::Config, NoConfig>) {
      config = read_table<typename P::Config>(reader(P::kName));
    }
  });
  // The checks a plug-in makes of the island-level settings, where an island runs it.
  for_each_algorithm([&]<typename P, int I>() {
    if constexpr (requires { P::check(job.island, std::get<I>(job.configs)); }) {
      if (!job.algorithm.uses(algorithm_kind<P>())) return;
      try {
        P::check(job.island, std::get<I>(job.configs));
      } catch (const InputError& e) {
        throw InputError(cat(source, ": ", e.what()));
      }
    }
  });
  top.table("sweep");  // known; read by read_sweep
  top.finish();
  return job;
}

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

bool plain_name(std::string_view name) {
  if (name.empty() || name.size() > kMaxNameLength || name[0] == '.' || name[0] == '-') {
    return false;
  }
  return std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
           std::string_view("._-+=,@").find(c) != std::string_view::npos;
  });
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

namespace {

// The tables of the resolved job, in order, each with its keys as (key, TOML value text). The
// one list of tables: resolved_toml writes it, job_keys and so compare_jobs read it.
std::vector<std::pair<std::string, TableText::Keys>> resolved_tables(const Job& job, bool every) {
  std::vector<std::pair<std::string, TableText::Keys>> tables;
  const auto table = [&](std::string name, const auto& config, bool used = true) {
    if (!every && !used) return;
    TableText text(every);
    text.add(config);
    tables.emplace_back(std::move(name), text.keys());
  };
  const EvalSettings& e = job.eval;
  const AlgorithmConfig& a = job.algorithm;
  table("run", job.run);
  table("task", e.task, e.task.function.has_value());
  table("algorithm", a, differs_from_default(a));
  // Each algorithm's own table where an island runs it or one that builds on it; the GA's
  // always, in [ga] below.
  const auto read_by_an_island = [&](AlgorithmKind kind) {
    for (int i = 0; i < job.islands.count; ++i) {
      if (algorithm_reads(a.of_island(i), kind)) return true;
    }
    return false;
  };
  for_each_algorithm([&]<typename P, int I>() {
    if constexpr (!std::is_same_v<P, GaPlugin> && !std::is_same_v<typename P::Config, NoConfig>) {
      table(P::kName, std::get<I>(job.configs), read_by_an_island(algorithm_kind<P>()));
    }
  });
  // [ga]: the island-level settings as logs have always had them, around the GA's own keys.
  TableText ga(every);
  const auto reevaluation = [](const Key& key) {
    return std::string_view(key.name) == "reevaluate_elites";
  };
  ga.add(job.island, [&](const Key& key) { return !reevaluation(key); });
  ga.add(job.config<GaPlugin>());
  ga.add(job.island, reevaluation);
  tables.emplace_back("ga", ga.keys());
  table("islands", job.islands);
  table("parallel", job.parallel);
  table("log", job.log, differs_from_default(job.log));
  table("sim", e.sim);
  table("fitness", e.fitness);
  table("walker", e.walker);
  table("terrain", e.terrain, !e.terrain.plain());
  table("perturbation", e.perturbation, differs_from_default(e.perturbation));
  table("scenarios", e.scenarios, differs_from_default(e.scenarios));
  table("damage", e.damage, differs_from_default(e.damage));
  table("controller", e.controller);
  // The controller's genes, even where a function task evaluates others; of a network's
  // thousands of weights, only those whose range differs from the default.
  TableText::Keys ranges;
  const GeneSpec genes = gene_spec(e.controller, e.walker);
  const bool network =
      e.controller.kind == ControllerKind::kLinear || e.controller.kind == ControllerKind::kMlp;
  for (int k = 0; k < genes.size(); ++k) {
    if (genes.block_of(k) != nullptr) continue;
    const Gene& gene = genes.genes[k];
    if (network && !e.controller.ranges.contains(gene.name)) continue;
    ranges.push_back({toml_key(gene.name), toml_value(std::array{gene.lower, gene.upper}), {}});
  }
  tables.emplace_back("controller.ranges", std::move(ranges));
  return tables;
}

}  // namespace

std::string resolved_toml(const Job& job, ResolvedKeys keys) {
  std::string t;
  for (const auto& [name, entries] : resolved_tables(job, keys == ResolvedKeys::kEveryKey)) {
    t += cat(t.empty() ? "" : "\n", "[", name, "]\n");
    for (const TableText::Entry& e : entries) t += cat(e.key, " = ", e.value, "\n");
  }
  return t;
}

std::map<std::string, std::string> job_keys(const Job& job) {
  std::map<std::string, std::string> keys;
  for (const auto& [name, entries] : resolved_tables(job, true)) {
    for (const TableText::Entry& e : entries) keys[cat(name, ".", e.key)] = e.value;
  }
  return keys;
}

std::vector<KeySpec> key_specs() {
  std::vector<KeySpec> specs;
  for (const auto& [name, entries] : resolved_tables(parse_job("", "the defaults"), true)) {
    if (name == "controller.ranges") continue;
    for (const TableText::Entry& e : entries) {
      specs.push_back({cat(name, ".", e.key), e.value, e.range});
    }
  }
  return specs;
}

}  // namespace evowalk
