#include "resume_checks.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>

#include "bits.hpp"
#include "error.hpp"
#include "runlog.hpp"
#include "text.hpp"

namespace evowalk {

void check_archive_elites(const std::string& path, std::int64_t g, int island,
                          const std::vector<double>& state, const Algorithm& algorithm) {
  const Algorithm::Archive a = algorithm.archive();
  const std::vector<double> fitness = read_island_fitness(path, island, g + 1);
  const auto population = std::ssize(fitness) / (g + 1);
  const auto first = std::ssize(state) - std::ptrdiff_t{a.cells} * a.cell_size;
  for (int c = 0; c < a.cells; ++c) {
    const double* cell = state.data() + first + std::ptrdiff_t{c} * a.cell_size;
    if (std::isnan(cell[0])) continue;
    const double from = cell[1], index = cell[2];
    const bool named = from >= 0 && from <= static_cast<double>(g) && index >= 0 &&
                       index < static_cast<double>(population) && from == std::floor(from) &&
                       index == std::floor(index);
    const auto row =
        named ? static_cast<std::ptrdiff_t>(from) * population + static_cast<std::ptrdiff_t>(index)
              : 0;
    if (!named || !same_bits(cell[0], fitness[static_cast<std::size_t>(row)])) {
      throw InputError(cat("cell ", c, " holds fitness ", cell[0], " for generation ", from,
                           ", index ", index, ", which the log does not give that individual"));
    }
  }
}

void require_whole(const std::string& path, const GenerationRecord& record) {
  for (Eigen::Index row = 0; row < record.genomes.rows(); ++row) {
    if (record.genomes.row(row).hasNaN()) {
      throw InputError(cat(path, ": generation ", record.generation,
                           ", which the run continues from, lacks the genome of row ", row,
                           " (latest/ does not hold it)"));
    }
  }
}

void require_states(const std::string& path, std::int64_t g) {
  for (std::int64_t k = std::max<std::int64_t>(g - 1, 0); k <= g; ++k) {
    if (!holds_state(path, k)) {
      throw InputError(cat(path, ": the algorithm state of generation ", k,
                           ", which the run continues from, is not in the log (latest/state "
                           "holds only the latest generations)"));
    }
  }
}

}  // namespace evowalk
