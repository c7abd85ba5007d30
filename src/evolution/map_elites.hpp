#pragma once

#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "genome.hpp"

// MAP-Elites (Mouret & Clune, "Illuminating search spaces by mapping elites", 2015): an archive
// of cells over behaviour descriptors, each holding the fittest individual seen whose
// descriptors fall in it; every generation is made of variations of elites drawn uniformly from
// the archive. The variation is Iso+LineDD (Vassiliades & Mouret, "Discovering the elite
// hypervolume by leveraging interspecies correlation", 2018) in the unit box of the genes.
namespace evowalk {

struct AlgorithmContext;
class Algorithm;

// The `[map_elites]` table.
struct MapElitesConfig {
  // 1 to 3 names, each a gait descriptor (map_elites_descriptors()) or a gene of the task.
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
};

// A descriptor taken from an episode's metrics.
struct GaitDescriptor {
  const char* name;
  const char* unit;
  double lower, upper;  // the default range
  const char* meaning;
};
std::span<const GaitDescriptor> map_elites_descriptors();

// The default range of descriptor `name` for a task with genes `genes` (a gait descriptor's, or
// the gene's bounds); nullopt if it is neither. `walker` says whether gait descriptors exist.
std::optional<std::pair<double, double>> descriptor_range(std::string_view name,
                                                          const GeneSpec& genes, bool walker);

// The most cells an archive may have: each is logged with every generation.
inline constexpr int kMaxMapElitesCells = 10'000;

// Cells of the archive: the product of the bins.
int map_elites_cells(const MapElitesConfig& config);

// The MAP-Elites island of the algorithm registry.
std::unique_ptr<Algorithm> make_map_elites(const AlgorithmContext& context);

}  // namespace evowalk
