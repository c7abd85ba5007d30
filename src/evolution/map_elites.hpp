#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "fields.hpp"
#include "genome.hpp"
#include "measure.hpp"
#include "names.hpp"

// MAP-Elites (Mouret & Clune, "Illuminating search spaces by mapping elites", 2015): an archive
// of cells over behaviour descriptors, each holding the fittest individual seen whose
// descriptors fall in it; every generation is made of variations of elites drawn uniformly from
// the archive. The variation is Iso+LineDD (Vassiliades & Mouret, "Discovering the elite
// hypervolume by leveraging interspecies correlation", 2018) in the unit box of the genes.
namespace evowalk {

struct AlgorithmContext;
class Algorithm;

// The most cells a grid archive may have (bins of at most 1,000, 100, 20 or 10 for 1 to 4
// descriptors), and a CVT archive; and the most points its centres may be made from.
inline constexpr int kMaxMapElitesCells = 10'000;
inline constexpr int kMaxCvtCells = 1'000'000;
inline constexpr int kMaxCvtSamples = 10'000'000;

// Where generation 0 comes from: uniform in the genes' box, or about the box's centre (as
// pyribs' emitters start from x0: centre + iso_sigma N(0, I) in the unit box).
enum class MapElitesStart : std::int8_t { kRandom = 0, kCentre = 1 };
inline constexpr std::array<Named<MapElitesStart>, 2> kMapElitesStartNames = {{
    {MapElitesStart::kRandom, "random"},
    {MapElitesStart::kCentre, "centre"},
}};

// The `[map_elites]` table.
struct MapElitesConfig {
  // 1 to kMaxDescriptors names, each a measure of the problem (a gait descriptor) or a gene of
  // the task.
  std::vector<std::string> descriptors = {"front_duty", "hind_duty"};
  std::vector<int> bins = {10, 10};  // cells along each descriptor
  // Each descriptor's range, split into its bins; a value outside goes to the edge cell. Resolved
  // by the job reader: a gait descriptor's default range, or a gene's bounds.
  std::vector<double> lower, upper;
  // A child of elites x and y (unit box): x + iso_sigma N(0, I) + line_sigma N(0, 1) (y - x),
  // clamped into the box.
  double iso_sigma = 0.05;
  double line_sigma = 0.2;
  // QD-score = sum over filled cells of (fitness - qd_offset): pick it at or below the worst
  // fitness so that every elite adds to the score (the analysis reads it from the job).
  double qd_offset = 0;
  // 0: the archive is the grid of `bins`. Above 0: CVT-MAP-Elites, an archive of that many
  // cells over the descriptors' ranges (bins unused), each the region nearest to its centre; the
  // centres are cvt_centres() of cvt_samples points drawn from the run's seed, after at most
  // cvt_iterations of Lloyd's iterations, the same for every island.
  int cells = 0;
  int cvt_samples = 100'000;
  int cvt_iterations = 20;
  // Generation 0, and any generation while the archive is empty.
  MapElitesStart start = MapElitesStart::kRandom;
  bool operator==(const MapElitesConfig&) const = default;
};

// The keys of the `[map_elites]` table (fields.hpp) that need no more checks than their range;
// descriptors, bins, lower and upper are read and checked by the job reader, and resolved from
// the problem's measures and genes.
void fields(const MapElitesConfig&, auto&& visit) {
  visit("descriptors", &MapElitesConfig::descriptors);
  visit("bins", &MapElitesConfig::bins);
  visit("lower", &MapElitesConfig::lower);
  visit("upper", &MapElitesConfig::upper);
  visit("iso_sigma", &MapElitesConfig::iso_sigma, 0, 1);
  visit("line_sigma", &MapElitesConfig::line_sigma, 0, 10);
  visit("qd_offset", &MapElitesConfig::qd_offset, -1e12, 1e12);
  visit({"cells", kAddedLater}, &MapElitesConfig::cells, 0, kMaxCvtCells);
  visit({"cvt_samples", kAddedLater}, &MapElitesConfig::cvt_samples, 1, kMaxCvtSamples);
  visit({"cvt_iterations", kAddedLater}, &MapElitesConfig::cvt_iterations, 0, 1000);
  visit({"start", kAddedLater}, &MapElitesConfig::start, choices(kMapElitesStartNames));
}

// The default range of descriptor `name` for a problem with genes `genes` and measures
// `measures` (the measure's range, or the gene's bounds); nullopt if it is neither.
std::optional<std::pair<double, double>> descriptor_range(std::string_view name,
                                                          const GeneSpec& genes,
                                                          std::span<const Measure> measures);

// The most descriptors an archive may span: the walker's four legs' duty factors.
inline constexpr int kMaxDescriptors = 4;

// Cells of the archive: `cells` for a CVT, else the product of the bins.
int map_elites_cells(const MapElitesConfig& config);

class RandomStream;
// One of `filled` (not empty), drawn uniformly with one uniform number of `stream`.
std::ptrdiff_t draw_elite(const std::vector<std::ptrdiff_t>& filled, RandomStream& stream);

// The MAP-Elites island of the algorithm registry.
struct MapElitesPlugin {
  static constexpr const char* kName = "map_elites";
  using Config = MapElitesConfig;
  static std::unique_ptr<Algorithm> make(const AlgorithmContext& context,
                                         const MapElitesConfig& config);
};

}  // namespace evowalk
