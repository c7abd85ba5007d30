#pragma once

#include <cstdint>
#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include "error.hpp"
#include "h5.hpp"
#include "runlog.hpp"
#include "runlog_format.hpp"
#include "text.hpp"

// Reading an existing run log, for the readers of runlog.hpp and for RunLog::resume.
namespace evowalk {

// An existing log opened to read; the constructor validates file, schema and version.
class LogReader {
 public:
  explicit LogReader(const std::string& path) : file_(open_checked(path)) {
    if (!file_.has_attribute("schema")) {
      throw InputError(cat(path, ": not an evowalk run log (no schema attribute)"));
    }
    const std::string schema = file_.string_attribute("schema");
    if (schema != kSchema) {
      throw InputError(cat(path, ": not an evowalk run log (schema is \"", schema,
                           "\", expected \"", kSchema, "\")"));
    }
    const std::int64_t version = file_.int_attribute("schema_version");
    if (version < kOldestRunLogSchemaVersion || version > kRunLogSchemaVersion) {
      throw InputError(cat(path, ": unsupported schema_version ", version, " (this evowalk reads ",
                           kOldestRunLogSchemaVersion, " to ", kRunLogSchemaVersion, ")"));
    }
    islands = count_attribute("islands");
    population = count_attribute("population");
    genes = count_attribute("genes");
    scenarios = file_.has_attribute("scenarios") ? count_attribute("scenarios") : 1;
    if (version >= 3 && file_.exists("algorithm/state_size")) {
      const auto n = static_cast<hsize_t>(islands);
      h5::Dataset sizes = file_.open("algorithm/state_size");
      if (sizes.dims() != std::vector<hsize_t>{n}) {
        throw InputError(cat(path, ": algorithm/state_size: shape ", shape_text(sizes.dims()),
                             ", expected (", n, ")"));
      }
      state_sizes.resize(n);
      sizes.read({0}, {n}, state_sizes.data());
      state_width = 0;
      for (std::int64_t size : state_sizes) {
        if (size < 0) throw InputError(cat(path, ": algorithm/state_size is negative"));
        state_width = std::max(state_width, static_cast<hsize_t>(size));
      }
    }
    archives.resize(static_cast<std::size_t>(islands));
    if (version >= 6 && file_.exists("algorithm/archive_cells")) read_archive_shape();
    if (file_.has_attribute(kGenomePolicyAttribute)) {
      const std::string policy = file_.string_attribute(kGenomePolicyAttribute);
      const std::optional<GenomePolicy> parsed = parse_name(kGenomePolicyNames, policy);
      if (!parsed || *parsed == GenomePolicy::kAll || version < 5) {
        throw InputError(cat(path, ": attribute ", kGenomePolicyAttribute, " is \"", policy,
                             "\", expected \"keys\" or \"elites\" (in a log of version 5 on)"));
      }
      genome_policy = *parsed;
    }
    if (file_.has_attribute(kStatePolicyAttribute)) {
      const std::string policy = file_.string_attribute(kStatePolicyAttribute);
      const std::optional<StatePolicy> parsed = parse_name(kStatePolicyNames, policy);
      if (!parsed || *parsed == StatePolicy::kAll || version < 7) {
        throw InputError(cat(path, ": attribute ", kStatePolicyAttribute, " is \"", policy,
                             "\", expected \"latest\" (in a log of version 7 on)"));
      }
      state_policy = *parsed;
    }
    generations_ = file_.open("generations_completed").read_scalar<std::int64_t>();
    if (generations_ < 0) {
      throw InputError(cat(path, ": generations_completed is negative (", generations_, ")"));
    }
  }

  const std::string& path() const { return file_.path(); }
  h5::File& file() { return file_; }
  std::int64_t generations() const { return generations_; }

  // Opens a dataset of shape (g, row...) holding at least every complete generation; with
  // `per_generation` false, of shape (n, row...) for any n.
  h5::Dataset open(const std::string& name, const std::vector<hsize_t>& row,
                   bool per_generation = true) {
    h5::Dataset d = file_.open(name);
    const std::vector<hsize_t> dims = d.dims();
    bool ok = dims.size() == row.size() + 1 &&
              (!per_generation || dims[0] >= static_cast<hsize_t>(generations_));
    for (std::size_t a = 0; ok && a < row.size(); ++a) ok = dims[a + 1] == row[a];
    if (!ok) {
      std::string expected = per_generation ? cat("(>= ", generations_) : std::string("(n");
      for (hsize_t extent : row) expected += cat(", ", extent);
      throw InputError(
          cat(path(), ": ", name, ": shape ", shape_text(dims), ", expected ", expected, ")"));
    }
    return d;
  }

  void check_generation(std::int64_t g) const {
    if (generations_ == 0) {
      throw InputError(cat(path(), ": generation ", g,
                           " is out of range: the log has no complete generation yet"));
    }
    if (g < 0 || g >= generations_) {
      throw InputError(cat(path(), ": generation ", g,
                           " is out of range: the log has generations 0 to ", generations_ - 1));
    }
  }

  void check_island(int island) const {
    if (island < 0 || island >= islands) {
      throw InputError(cat(path(), ": island ", island,
                           " is out of range: the log has islands 0 to ", islands - 1));
    }
  }

  // All three coordinates of one individual.
  void check_individual(std::int64_t g, int island, int index) const {
    check_generation(g);
    check_island(island);
    check_index(index);
  }

  void check_index(int index) const {
    if (index < 0 || index >= population) {
      throw InputError(cat(path(), ": index ", index,
                           " is out of range: each island has individuals 0 to ", population - 1));
    }
  }

  // The archive of every island after generation g (empty for an island without one): every
  // cell NaN, then archive/'s rows of generations 0 to g. Kept from one call to the next, so
  // that reading the generations in order reads each row once. Throws InputError if archive/
  // lacks the rows archive/changes counts or a row is not the change it should be.
  const std::vector<std::vector<double>>& archives_after(std::int64_t g);

  // Whether the log still holds generation g's algorithm state: always under log.state = "all",
  // while latest/state holds it under "latest".
  bool holds_state(std::int64_t g);

  // Generation g's rows of kept/ start at the returned row (under a genome policy other than
  // "all"), counted from population/genome_kept once; throws InputError if kept/ lacks them.
  hsize_t first_kept(std::int64_t g);
  // Generation g's population/genome_kept, one code per row.
  std::vector<std::int8_t> genome_kept(std::int64_t g);

  int islands = 0;
  int population = 0;
  GenomePolicy genome_policy = GenomePolicy::kAll;
  StatePolicy state_policy = StatePolicy::kAll;  // kLatest: latest/state, not algorithm/state
  int genes = 0;
  int scenarios = 1;
  std::vector<std::int64_t> state_sizes;     // per island; empty: no algorithm/ group
  hsize_t state_width = 0;                   // the largest of them
  std::vector<Algorithm::Archive> archives;  // per island: {0, 0} for none
  hsize_t archive_width = 0;                 // the largest cell

 private:
  static h5::File open_checked(const std::string& path) {
    std::error_code error;
    if (!std::filesystem::exists(path, error)) throw InputError(cat(path, ": no such file"));
    if (!h5::File::is_hdf5(path)) throw InputError(cat(path, ": not an HDF5 file"));
    return h5::File::open_read(path);
  }

  int count_attribute(const char* name) {
    const std::int64_t value = file_.int_attribute(name);
    if (value < 1 || value > std::numeric_limits<int>::max()) {
      throw InputError(
          cat(path(), ": attribute ", name, " is ", value, ", expected a positive count"));
    }
    return static_cast<int>(value);
  }

  // algorithm/archive_cells and archive_cell_size, checked.
  void read_archive_shape();

  h5::File file_;
  std::int64_t generations_ = 0;
  // archives_after's: the archives after generation archives_generation_ (-1: none read yet),
  // the next row of archive/, and archive/changes of every complete generation.
  std::vector<std::vector<double>> archives_;
  std::int64_t archives_generation_ = -1;
  hsize_t archive_row_ = 0;
  std::vector<std::int64_t> archive_changes_;
  std::vector<hsize_t> kept_before_;  // kept/ rows before each complete generation, and in all
};

// Generation `generation`; its migration rows start at `first_migration` if the caller knows
// (reading generations in order), else they are counted.
GenerationRecord read_generation(LogReader& log, std::int64_t generation,
                                 std::optional<hsize_t> first_migration = std::nullopt);

}  // namespace evowalk
