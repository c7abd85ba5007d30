#pragma once

#include <array>
#include <cstdint>
#include <memory>

#include "fields.hpp"
#include "map_elites.hpp"
#include "names.hpp"

// CMA-ME (Fontaine, Togelius, Nikolaidis and Hoover, "Covariance Matrix Adaptation for the Rapid
// Illumination of Behavior Space", 2020) and CMA-MAE (Fontaine and Nikolaidis, "Covariance
// Matrix Adaptation MAP-Annealing", 2023): a MAP-Elites archive (the `[map_elites]` table's
// cells and descriptors) filled by emitters, each a CMA-ES that ranks its samples by what they
// did to the archive, as pyribs (its EvolutionStrategyEmitter, GridArchive and Scheduler) does.
//
// An island of population P runs E emitters of P / E samples each: emitter e owns individuals
// [e P / E, (e + 1) P / E) of every generation, drawn from its distribution with the keys of
// Cmaes::sample. Told a generation, the island
// 1. judges every sample against the archive as it was before the generation (pyribs' batch
//    add): its status (2: a new cell, 1: it beats the cell's threshold, 0: neither) and value;
// 2. updates the archive: each cell takes the fittest of the generation's samples that beat its
//    threshold (ties to the first);
// 3. updates each emitter from its own samples in the order of their rank, and restarts it, from
//    an elite drawn uniformly from the archive with RandomStream(seed, island, generation, e,
//    kArchive), with cma_me.sigma0 and C = I, when its CMA-ES stops (pyribs' tests: C's condition
//    number above 1e14, sigma sqrt(largest eigenvalue) below 1e-11, or the best and worst ranking
//    values within 1e-12).
//
// CMA-ME ("improvement emitters"): a cell's threshold is its elite's fitness (an empty cell's is
// minus infinity); a sample's value is its fitness in a new cell, else its fitness less the
// threshold; the ranking is by status, then value; the parents are the samples the archive took
// (pyribs' "filter" selection), and an emitter restarts also when it took none.
//
// CMA-MAE: each cell has a threshold apart from its elite, cma_mae.threshold_min while it is
// empty; a cell that k samples beat in a generation moves its threshold t to
// (1 - a)^k t + (1 - (1 - a)^k) mean(their fitness), a the learning rate; a sample's value is its
// fitness less the threshold, the ranking by value, the parents the best half. The archive pyribs
// reports (its result archive) holds each cell's fittest sample ever, which is the archive the
// log keeps; the thresholds are part of the state. pyribs restarts an emitter from an elite of its
// thresholded archive, whose elite of a cell is the last sample that beat the threshold; here the
// restart draws from the fittest ones, which the state holds.
//
// Immigrants (origin kMigrant) enter the archive like samples and their emitter's update as
// injected solutions (Cmaes::update). Generation 0 is each emitter's first samples: its mean is
// the box's centre under map_elites.start = "centre" (pyribs' x0), else uniform in the box from
// RandomStream(seed, island, 0, e, kInitial).
namespace evowalk {

struct AlgorithmContext;
class Algorithm;

// The most emitters an island may run.
inline constexpr int kMaxEmitters = 1000;

// The emitters' rank-one covariance update: the CMA-ES tutorial's, or pyribs' (c_1^2 for c_1, as
// its CMA-ES has had it since 2021), which its published tables were made with.
enum class RankOne : std::int8_t { kStandard = 0, kPyribs = 1 };
inline constexpr std::array<Named<RankOne>, 2> kRankOneNames = {{
    {RankOne::kStandard, "standard"},
    {RankOne::kPyribs, "pyribs"},
}};

// The `[cma_me]` table.
struct CmaMeConfig {
  int emitters = 15;     // the island's population splits into this many equal batches
  double sigma0 = 0.05;  // each emitter's initial step size, in the unit box of the genes
  RankOne rank_one = RankOne::kStandard;
  bool operator==(const CmaMeConfig&) const = default;
};

void fields(const CmaMeConfig&, auto&& visit) {
  visit("emitters", &CmaMeConfig::emitters, 1, kMaxEmitters);
  visit("sigma0", &CmaMeConfig::sigma0, 1e-9, 10);
  visit("rank_one", &CmaMeConfig::rank_one, choices(kRankOneNames));
}

// The `[cma_mae]` table.
struct CmaMaeConfig {
  int emitters = 15;
  double sigma0 = 0.05;
  double learning_rate = 0.01;  // the archive's: 1 makes thresholds elites' fitness, as CMA-ME's
  // The threshold of an empty cell, in units of fitness: a sample enters a cell only above it.
  // Pick it, like map_elites.qd_offset, at or below the fitness the search should count (pyribs'
  // 0 of its objective 100 + fitness on the sphere is -100).
  double threshold_min = 0;
  RankOne rank_one = RankOne::kStandard;
  bool operator==(const CmaMaeConfig&) const = default;
};

void fields(const CmaMaeConfig&, auto&& visit) {
  visit("emitters", &CmaMaeConfig::emitters, 1, kMaxEmitters);
  visit("sigma0", &CmaMaeConfig::sigma0, 1e-9, 10);
  visit("learning_rate", &CmaMaeConfig::learning_rate, 0, 1);
  visit("threshold_min", &CmaMaeConfig::threshold_min, -1e12, 1e12);
  visit("rank_one", &CmaMaeConfig::rank_one, choices(kRankOneNames));
}

struct IslandSettings;

// The two plug-ins of the algorithm registry. Both take their archive's cells and descriptors
// from `[map_elites]` (BuildsOn), whose other keys they do not use but start and qd_offset.
struct CmaMePlugin {
  static constexpr const char* kName = "cma_me";
  using Config = CmaMeConfig;
  using BuildsOn = MapElitesPlugin;
  static std::unique_ptr<Algorithm> make(const AlgorithmContext& context, const CmaMeConfig& config,
                                         const MapElitesConfig& archive);
  // The population must split into emitters of at least 2 samples each.
  static void check(const IslandSettings& island, const CmaMeConfig& config);
};

struct CmaMaePlugin {
  static constexpr const char* kName = "cma_mae";
  using Config = CmaMaeConfig;
  using BuildsOn = MapElitesPlugin;
  static std::unique_ptr<Algorithm> make(const AlgorithmContext& context,
                                         const CmaMaeConfig& config,
                                         const MapElitesConfig& archive);
  static void check(const IslandSettings& island, const CmaMaeConfig& config);
};

}  // namespace evowalk
