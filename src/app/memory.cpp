#include "memory.hpp"

#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>

#include "check.hpp"
#include "cma_me.hpp"
#include "episode.hpp"
#include "error.hpp"
#include "map_elites.hpp"
#include "problem.hpp"
#include "terrain.hpp"
#include "text.hpp"

namespace evowalk {
namespace {

constexpr double kKiB = 1024;
constexpr double kMiB = 1024 * kKiB;
constexpr double kGiB = 1024 * kMiB;

// Measured (docs/results.md, "Memory per rank"): the resident memory of a run of a tiny job,
// which is the program, its libraries and HDF5's caches; what Open MPI adds to each rank; one
// thread's Bullet world of the walker; and each terrain box in it (a shape, a static body, a
// broadphase proxy).
constexpr double kProgramBytes = 24 * kMiB;
constexpr double kMpiBytes = 8 * kMiB;
constexpr double kWorldBytes = 512 * kKiB;
constexpr double kWorldBoxBytes = 2 * kKiB;

// The heap's header of every allocation, and a vector with its allocation.
constexpr double kAllocation = 16;
constexpr double kVectorBytes = sizeof(std::vector<double>) + kAllocation;
// Per island, besides its individuals: the allocations of its population, results, record
// entries and the algorithm object.
constexpr double kIslandBytes = 1 * kKiB;

// Copies of each result the run holds at once: the previous generation's (for the elites) and
// this one's; while it is evaluated, the share this rank evaluated and the gathered whole (with
// the gather's receive buffer under MPI, which this share then is a fraction of); the record
// assembled for the log, whose vectors grow by doubling; and the two generations the log
// writer may hold (recorder.hpp's kQueued).
constexpr double kResultCopies = 6;
constexpr double kQueued = 2;
// Of a generation's state (an archive, a covariance's triangle): the record and the writer's
// two; the writer's buffer that pads every island's to the widest adds one more.
constexpr double kRecordCopies = 1 + kQueued;
// HDF5 compresses each row of the log as one chunk: it holds the chunk and the filter's output.
constexpr double kChunkCopies = 2;

// The doubles a generation's log record and the writer hold per (individual, scenario) besides
// the results: the work list's entry (a vector grown by doubling), the writer's buffers of one
// metric, the steps and the termination.
constexpr double kUnitBytes = 2 * 8 + 8 + 8 + 1;
// A walker's fields besides its genome and results: fitness, origin and parents in its island,
// origin and parents in the record and the writer's two, the writer's parents buffer.
constexpr double kWalkerBytes = 8 + 1 + 16 + kRecordCopies * (1 + 16) + 16;

// The bytes of a gene's description (an island's algorithm holds a copy of the gene table).
double gene_bytes(const Gene& gene) {
  const auto heap = [](const std::string& s) {
    return s.size() > 15 ? static_cast<double>(s.size()) + 1 + kAllocation : 0.0;
  };
  return sizeof(Gene) + heap(gene.name) + heap(gene.unit);
}

// The bytes of one scenario's terrain (make_terrain): its height grid and its boxes.
double terrain_bytes(const TerrainConfig& t) {
  double bytes = sizeof(Terrain);
  if (t.kind == TerrainKind::kRough || t.kind == TerrainKind::kSlope) {
    // As terrain.cpp's fill_grid: 5 m behind the start, to start + length, across the width.
    const double nx = std::ceil((t.start + t.length + 5) / t.resolution) + 1;
    const double nz = std::ceil(t.width / t.resolution) + 1;
    bytes += nx * nz * 8;
  }
  return bytes;
}

// The boxes of one scenario's terrain: its steps and obstacles.
double terrain_boxes(const TerrainConfig& t) {
  double boxes = t.obstacles;
  if (t.kind == TerrainKind::kSteps && t.length >= t.step_depth) {
    boxes += std::floor((t.length - t.step_depth) / t.step_spacing) + 1;
  }
  return boxes;
}

// The islands of each algorithm.
struct IslandKinds {
  double cmaes = 0;
  double map_elites = 0;
  double cma_me = 0;     // CMA-ME and CMA-MAE islands
  double emitters = 0;   // over all of them
  double annealing = 0;  // CMA-MAE islands, which keep a threshold per cell
};

IslandKinds island_kinds(const Job& job) {
  IslandKinds kinds;
  const auto add = [&](AlgorithmKind kind, double islands) {
    if (kind == algorithm_kind<CmaesPlugin>()) kinds.cmaes += islands;
    if (kind == algorithm_kind<MapElitesPlugin>()) kinds.map_elites += islands;
    if (kind == algorithm_kind<CmaMePlugin>()) {
      kinds.cma_me += islands;
      kinds.emitters += islands * job.config<CmaMePlugin>().emitters;
    }
    if (kind == algorithm_kind<CmaMaePlugin>()) {
      kinds.cma_me += islands;
      kinds.annealing += islands;
      kinds.emitters += islands * job.config<CmaMaePlugin>().emitters;
    }
  };
  if (job.algorithm.islands.empty()) {
    add(job.algorithm.kind, job.islands.count);
  } else {
    for (AlgorithmKind kind : job.algorithm.islands) add(kind, 1);
  }
  return kinds;
}

// Adds `bytes` to the term called `name`, making it (with `remedy`) if it is not there yet.
void add(std::vector<MemoryTerm>& terms, const std::string& name, double bytes,
         const std::string& remedy) {
  for (MemoryTerm& term : terms) {
    if (term.name == name) {
      term.bytes += bytes;
      return;
    }
  }
  terms.push_back({name, bytes, remedy});
}

std::string to_fixed(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
}

// The lowest memory limit of this process's memory cgroups (v2 memory.max, v1
// memory.limit_in_bytes), the cgroup and its ancestors, if any is set.
std::optional<double> cgroup_limit() {
  std::ifstream in("/proc/self/cgroup");
  std::optional<double> lowest;
  std::string line;
  while (std::getline(in, line)) {
    // "0::/path" (v2) or "4:memory:/path" (v1).
    const std::size_t first = line.find(':');
    const std::size_t second = line.find(':', first + 1);
    if (first == std::string::npos || second == std::string::npos) continue;
    const std::string controllers = line.substr(first + 1, second - first - 1);
    std::string path = line.substr(second + 1);
    std::string root;
    std::string file;
    if (line.compare(0, first, "0") == 0 && controllers.empty()) {
      root = "/sys/fs/cgroup";
      file = "memory.max";
    } else if (("," + controllers + ",").find(",memory,") != std::string::npos) {
      root = "/sys/fs/cgroup/memory";
      file = "memory.limit_in_bytes";
    } else {
      continue;
    }
    for (;;) {
      std::ifstream limit(cat(root, path, path.empty() || path.back() == '/' ? "" : "/", file));
      std::string text;
      double value = 0;
      if (limit >> text) {
        const auto parsed = std::from_chars(text.data(), text.data() + text.size(), value);
        // "max", or v1's "no limit" (a page-rounded 2^63), set no limit.
        if (parsed.ec == std::errc() && value > 0 && value < 0x1.0p62) {
          lowest = std::min(lowest.value_or(value), value);
        }
      }
      if (path.empty() || path == "/") break;
      path = path.substr(0, path.rfind('/'));
    }
  }
  return lowest;
}

}  // namespace

double MemoryEstimate::total() const {
  double sum = 0;
  for (const MemoryTerm& term : terms) sum += term.bytes;
  return sum;
}

const MemoryTerm& MemoryEstimate::largest() const {
  EVOWALK_CHECK(!terms.empty());
  return *std::max_element(
      terms.begin(), terms.end(),
      [](const MemoryTerm& a, const MemoryTerm& b) { return a.bytes < b.bytes; });
}

MemoryEstimate estimate_memory(const Job& job, int ranks, int threads) {
  EVOWALK_CHECK(ranks >= 1 && threads >= 1);
  MemoryEstimate estimate;
  estimate.ranks = ranks;
  estimate.threads = threads;
  std::vector<MemoryTerm>& terms = estimate.terms;
  const double islands = job.islands.count;
  const double population = job.island.population;
  const double walkers = islands * population;
  const double n = job.eval.genes.size();
  const double k = job.eval.scenarios.count;
  const double units = walkers * k;
  const double mine = 1.0 / ranks;
  const Problem& problem = problem_of(job.eval.task);
  const std::string gene_count = problem.gene_count_key(job.eval.task);

  const std::string populations = "populations and results";
  const std::string fewer_walkers =
      cat("fewer islands (islands.count = ", job.islands.count, ") or walkers per island (",
          "ga.population = ", job.island.population, ")",
          gene_count.empty() ? "" : cat(", or fewer genes (", gene_count, ")"));
  const std::string scenario_results = "scenario results";
  const std::string fewer_scenarios =
      cat("fewer scenarios (scenarios.count = ", job.eval.scenarios.count,
          ") or walkers (islands.count x ga.population = ", walkers, ")");
  // Every walker's results and genome; each (walker, scenario) episode's own results with
  // several scenarios; each island's copy of the gene table.
  double gene_table = 0;
  for (const Gene& gene : job.eval.genes.genes) gene_table += gene_bytes(gene);
  add(terms, populations,
      walkers * (kResultCopies * sizeof(EvalResult) + kWalkerBytes) +
          // Genomes: the islands', the evaluated share's (each a vector), the record's and the
          // writer's two.
          walkers * n * 8 * (1 + mine + kRecordCopies) + walkers * (24 + mine * kVectorBytes) +
          islands * (kIslandBytes + gene_table),
      fewer_walkers);
  if (k > 1) {
    add(terms, scenario_results,
        units * (kResultCopies * sizeof(EvalResult) + kUnitBytes) +
            // Each walker's scenarios are a vector of their own, this generation's, the previous
            // one's and a migration's copy of them.
            walkers * 3 * kVectorBytes,
        fewer_scenarios);
  } else {
    add(terms, populations, units * kUnitBytes, fewer_walkers);
  }

  // The algorithms' state: each island's, the record's copy and the writer's two, and the
  // writer's buffer of every island's padded to the widest.
  const IslandKinds kinds = island_kinds(job);
  const CmaesConfig& cmaes = job.config<CmaesPlugin>();
  const std::string covariance = cmaes.separable
                                     ? "algorithm states (separable CMA-ES)"
                                     : "algorithm states (CMA-ES covariance and its decomposition)";
  const std::string restarts =
      cmaes.restarts > 0 ? cat(", or fewer cmaes.restarts (", cmaes.restarts, ")") : "";
  const std::string fewer_genes =
      gene_count.empty() ? std::string("fewer genes") : cat("fewer genes (", gene_count, ")");
  const std::string cmaes_remedy =
      cmaes.separable ? cat(fewer_genes, ", or fewer CMA-ES islands", restarts)
                      : cat("set cmaes.separable = true (a diagonal covariance: memory and time "
                            "O(n) instead of n x n), or use ",
                            fewer_genes, " or fewer CMA-ES islands", restarts);
  const std::string archives = "MAP-Elites archives";
  const double cells = map_elites_cells(job.config<MapElitesPlugin>());
  const std::string archive_remedy =
      cat("fewer map_elites.bins cells (", cells,
          " now) or fewer islands (islands.count = ", job.islands.count, ")");
  double widest = 0;  // doubles of the widest state
  std::string widest_name;
  std::string widest_remedy;
  if (kinds.cmaes > 0) {
    // IPOP: the genotypes of an unfinished update of the last restart's lambda (cmaes.hpp).
    const double pending = (std::ldexp(1.0, cmaes.restarts) - 1) * population;
    const double state = 3 * n + 2 + (cmaes.separable ? n : n * (n + 1) / 2) +
                         (cmaes.restarts > 0 ? 4 + pending * (n + 2) : 0);
    // C, B and C^{-1/2} (n x n each, or n if separable) and the vectors; the island being
    // updated also holds the eigen solver's matrix (or, after it, B^T) and its generation's
    // genotypes and steps; a restart builds a new search beside the old one.
    const double search = cmaes.separable ? 6 * n * 8 : 3 * n * n * 8 + 4 * n * 8;
    const double updating =
        (cmaes.separable ? 0 : n * n * 8) + 2 * population * n * 8 + population * kVectorBytes;
    const double restart = cmaes.restarts > 0 ? (cmaes.separable ? search : 4 * n * n * 8) : 0;
    add(terms, covariance,
        kinds.cmaes * (search + pending * (n * 8 + kVectorBytes + 9) + kRecordCopies * state * 8) +
            updating + restart,
        cmaes_remedy);
    widest = state;
    widest_name = covariance;
    widest_remedy = cmaes_remedy;
  }
  if (kinds.map_elites + kinds.cma_me > 0) {
    const double width =
        3 + static_cast<double>(job.config<MapElitesPlugin>().descriptors.size()) + n;
    const double state = cells * width;
    // The archive of each island, and the list of its filled cells while it breeds.
    add(terms, archives,
        (kinds.map_elites + kinds.cma_me) * (1 + kRecordCopies) * state * 8 + cells * 8,
        archive_remedy);
    if (state > widest) {
      widest = state;
      widest_name = archives;
      widest_remedy = archive_remedy;
    }
  }
  if (kinds.cma_me > 0) {
    // Each emitter is a full CMA-ES (C, B, C^{-1/2} and the vectors, as a CMA-ES island's) and
    // its state; CMA-MAE keeps a threshold per cell; a told generation's genotypes, cells and
    // descriptors.
    const double emitter = 3 * n + 3 + n * (n + 1) / 2;
    const std::string remedy =
        cat("fewer emitters (cma_me.emitters, cma_mae.emitters) or ", fewer_genes);
    add(terms, "algorithm states (CMA-ME emitters)",
        kinds.emitters * (3 * n * n * 8 + 4 * n * 8 + kRecordCopies * emitter * 8) +
            kinds.annealing * (1 + kRecordCopies) * cells * 8 +
            population * (2 * n * 8 + 3 * kVectorBytes),
        remedy);
    const double fixed = kinds.emitters / kinds.cma_me * emitter + cells;
    if (fixed > widest) {
      widest = fixed;
      widest_name = "algorithm states (CMA-ME emitters)";
      widest_remedy = remedy;
    }
  }
  // The writer's buffer of real values holds a state row or a metric's row, whichever is longer.
  const double state_row = islands * widest * 8;
  if (state_row > units * 8) add(terms, widest_name, state_row - units * 8, widest_remedy);
  // The largest row HDF5 compresses at once: the genomes, a metric of every episode, or the
  // states.
  const double genome_row = walkers * n * 8;
  const double metric_row = units * 8;
  if (genome_row >= metric_row && genome_row >= state_row) {
    add(terms, populations, kChunkCopies * genome_row, fewer_walkers);
  } else if (metric_row >= state_row) {
    add(terms, k > 1 ? scenario_results : populations, kChunkCopies * metric_row,
        k > 1 ? fewer_scenarios : fewer_walkers);
  } else {
    add(terms, widest_name, kChunkCopies * state_row, widest_remedy);
  }

  if (problem.has_physics()) {
    const TerrainConfig& t = job.eval.terrain;
    const double boxes = terrain_boxes(t);
    if (!t.plain()) {
      // A redrawn set is built while the last one is still held.
      const double sets = job.eval.scenarios.mode == ScenarioMode::kRedrawn ? 2 : 1;
      add(terms, "scenario terrains", sets * k * (terrain_bytes(t) + boxes * sizeof(TerrainBox)),
          cat("a coarser terrain.resolution (", t.resolution,
              " m now), a shorter terrain.length or narrower terrain.width, fewer "
              "terrain.obstacles, or fewer scenarios (scenarios.count = ",
              job.eval.scenarios.count, ")"));
    }
    add(terms, "physics worlds, one per thread", threads * (kWorldBytes + boxes * kWorldBoxBytes),
        cat("fewer threads (parallel.threads; ", threads, " now) or fewer terrain.obstacles"));
  }
  add(terms, "the program and its libraries", kProgramBytes + (ranks > 1 ? kMpiBytes : 0), "");
  return estimate;
}

int memory_threads(const Job& job, int ranks_on_node) {
  if (job.parallel.threads > 0) return job.parallel.threads;
  const char* set = std::getenv("OMP_NUM_THREADS");
  if (set != nullptr && *set != '\0') return omp_get_max_threads();
  return std::max(1, omp_get_num_procs() / std::max(1, ranks_on_node));
}

SweepMemory estimate_sweep_memory(const std::vector<SweepPoint>& points, int ranks,
                                  int ranks_on_node) {
  EVOWALK_CHECK(!points.empty());
  SweepMemory largest;
  bool first = true;
  for (const SweepPoint& point : points) {
    MemoryEstimate estimate =
        estimate_memory(point.job, ranks, memory_threads(point.job, ranks_on_node));
    if (first || estimate.total() > largest.estimate.total()) {
      largest = {std::move(estimate), point.index, point.dir};
      first = false;
    }
  }
  return largest;
}

SweepMemory estimate_sweep_memory(const Job& job, int ranks, int ranks_on_node) {
  return estimate_sweep_memory(sweep_points(job), ranks, ranks_on_node);
}

MemoryLimit memory_limit(int ranks_on_node) {
  EVOWALK_CHECK(ranks_on_node >= 1);
  if (const char* set = std::getenv(kMemoryLimitVariable); set != nullptr) {
    const std::string_view text(set);
    double bytes = 0;
    const auto parsed = std::from_chars(text.data(), text.data() + text.size(), bytes);
    if (parsed.ec != std::errc() || parsed.ptr != text.data() + text.size() ||
        !std::isfinite(bytes) || bytes <= 0) {
      throw InputError(cat(kMemoryLimitVariable, ": expected a positive number of bytes, got \"",
                           printable(text), "\""));
    }
    return {bytes, cat(kMemoryLimitVariable, "=", text)};
  }
  double node =
      static_cast<double>(sysconf(_SC_PHYS_PAGES)) * static_cast<double>(sysconf(_SC_PAGE_SIZE));
  std::string of = cat("this machine's ", format_bytes(node));
  if (const std::optional<double> cgroup = cgroup_limit(); cgroup && *cgroup < node) {
    node = *cgroup;
    of = cat("the ", format_bytes(node), " its memory cgroup allows");
  }
  const std::string shared =
      ranks_on_node > 1 ? cat(", shared by ", ranks_on_node, " ranks on this node") : "";
  const double share = kMemoryFraction * node / ranks_on_node;
  const std::string fraction = cat(std::lround(kMemoryFraction * 100), "% of ", of, shared);
  if (share > kMemoryCapBytes) {
    return {kMemoryCapBytes, cat("the cap per rank; ", fraction, " would be more")};
  }
  return {share, fraction};
}

void check_memory(const MemoryEstimate& estimate, const MemoryLimit& limit, std::string_view what) {
  if (estimate.total() <= limit.bytes) return;
  const MemoryTerm& largest = estimate.largest();
  throw InputError(
      cat(what, ": needs an estimated ", format_bytes(estimate.total()),
          " of memory per rank, more than the limit of ", format_bytes(limit.bytes), " (",
          limit.source, "); the largest part is ", largest.name, ", ", format_bytes(largest.bytes),
          largest.remedy.empty() ? std::string("; run it on a machine with more memory")
                                 : cat(": ", largest.remedy)));
}

std::string format_bytes(double bytes) {
  if (bytes < kKiB) return cat(std::llround(bytes), " bytes");
  if (bytes < kMiB) return cat(to_fixed(bytes / kKiB), " KiB");
  if (bytes < kGiB) return cat(to_fixed(bytes / kMiB), " MiB");
  if (bytes < 1024 * kGiB) return cat(to_fixed(bytes / kGiB), " GiB");
  return cat(to_fixed(bytes / (1024 * kGiB)), " TiB");
}

std::string memory_summary(const MemoryEstimate& estimate) {
  const MemoryTerm& largest = estimate.largest();
  return cat(format_bytes(estimate.total()), " estimated (largest: ", largest.name, ", ",
             format_bytes(largest.bytes), ")");
}

}  // namespace evowalk
