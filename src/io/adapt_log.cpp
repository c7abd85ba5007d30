#include "adapt_log.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>
#include <system_error>

#include "error.hpp"
#include "h5.hpp"
#include "metrics.hpp"
#include "runlog_format.hpp"
#include "text.hpp"
#include "walker.hpp"

namespace evowalk {
namespace {

hsize_t extent(std::size_t n) { return static_cast<hsize_t>(n); }

// The datasets of one metric of kMetrics: its own, or one per leg.
std::vector<std::string> metric_datasets(const Metric& m) {
  if (m.legs == nullptr) return {cat("trial/", m.name)};
  std::vector<std::string> names;
  for (const char* leg : kLegNames) names.push_back(cat("trial/", m.name, "_", leg));
  return names;
}

void write_metrics(h5::File& file, const std::vector<EvalResult>& results) {
  const hsize_t t = extent(results.size());
  for (const Metric& m : kMetrics) {
    const std::vector<std::string> names = metric_datasets(m);
    for (std::size_t leg = 0; leg < names.size(); ++leg) {
      if (m.count != nullptr) {
        std::vector<std::int64_t> column;
        for (const EvalResult& r : results) column.push_back(r.*m.count);
        file.write(names[leg], column, {t});
      } else {
        std::vector<double> column;
        for (const EvalResult& r : results) column.push_back(m.real ? r.*m.real : (r.*m.legs)[leg]);
        file.write(names[leg], column, {t});
      }
    }
  }
}

// Reads whole datasets of the shapes the log must have, naming the file and dataset if not.
class Reader {
 public:
  explicit Reader(h5::File& file) : file_(file) {}

  template <typename T>
  std::vector<T> read(const std::string& name, const std::vector<hsize_t>& dims) {
    h5::Dataset d = file_.open(name);
    if (d.dims() != dims) {
      throw InputError(cat(file_.path(), ": ", name, ": shape ", shape_text(d.dims()),
                           ", expected ", shape_text(dims)));
    }
    hsize_t n = 1;
    for (hsize_t e : dims) n *= e;
    std::vector<T> out(n);
    if (n > 0) d.read(std::vector<hsize_t>(dims.size(), 0), dims, out.data());
    return out;
  }

  // The length of one-dimensional dataset `name`.
  std::size_t length(const std::string& name) {
    const std::vector<hsize_t> dims = file_.open(name).dims();
    if (dims.size() != 1) {
      throw InputError(
          cat(file_.path(), ": ", name, ": shape ", shape_text(dims), ", expected one dimension"));
    }
    return static_cast<std::size_t>(dims[0]);
  }

  std::vector<std::string> strings(const std::string& name, std::size_t count) {
    std::vector<std::string> out = file_.open(name).read_strings();
    if (out.size() != count) {
      throw InputError(cat(file_.path(), ": ", name, ": ", out.size(), " names, expected ", count));
    }
    return out;
  }

  int count(const char* name, std::int64_t lowest) {
    const std::int64_t value = file_.int_attribute(name);
    if (value < lowest || value > std::int64_t{1} << 30) {
      throw InputError(
          cat(file_.path(), ": attribute ", name, " is ", value, ", expected a count"));
    }
    return static_cast<int>(value);
  }

  template <typename E, std::size_t N>
  E name(const char* attribute, const std::array<Named<E>, N>& names) {
    const std::string text = file_.string_attribute(attribute);
    const std::optional<E> parsed = parse_name(names, text);
    if (!parsed) {
      throw InputError(cat(file_.path(), ": attribute ", attribute, " is \"", text, "\""));
    }
    return *parsed;
  }

 private:
  h5::File& file_;
};

// The settings of the model and the baselines, as root attributes.
struct SettingField {
  const char* name;
  double TrialAndErrorSettings::*top;
  double GpSettings::*gp;
};
constexpr std::array<SettingField, 5> kSettingFields = {{
    {"length", nullptr, &GpSettings::length},
    {"variance", nullptr, &GpSettings::variance},
    {"noise", nullptr, &GpSettings::noise},
    {"kappa", &TrialAndErrorSettings::kappa, nullptr},
    {"alpha", &TrialAndErrorSettings::alpha, nullptr},
}};

double& setting(TrialAndErrorSettings& s, const SettingField& f) {
  return f.top != nullptr ? s.*f.top : s.gp.*f.gp;
}

// What is wrong with the map of `in` as a log holds it, or "".
std::string map_problem(const AdaptInputs& in) {
  const std::size_t d = in.descriptors.size(), k = in.gene_names.size();
  if (in.cells.empty()) return "map/cell holds no elite";
  if (d < 1 || d > 4) return cat("map/descriptor_name names ", d, " descriptors, not 1 to 4");
  if (k < 1) return "genome/name names no gene";
  for (std::size_t j = 0; j < d; ++j) {
    if (!(std::isfinite(in.lower[j]) && std::isfinite(in.upper[j]) && in.lower[j] < in.upper[j])) {
      return cat("map/lower and map/upper: descriptor ", in.descriptors[j], " has the range [",
                 in.lower[j], ", ", in.upper[j], "], not a finite lower < upper");
    }
  }
  for (std::size_t c = 0; c < in.cells.size(); ++c) {
    if (in.cells[c] < 0 || (c > 0 && in.cells[c] <= in.cells[c - 1])) {
      return cat("map/cell[", c, "] is ", in.cells[c], ": the cells must ascend from 0");
    }
  }
  const auto finite = [](const std::vector<double>& v) {
    return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
  };
  if (!finite(in.fitness)) return "map/fitness holds a value that is not finite";
  if (!finite(in.descriptor_values)) return "map/descriptors holds a value that is not finite";
  if (!finite(in.genomes)) return "map/genome holds a value that is not finite";
  return "";
}

}  // namespace

std::string adapt_settings_problem(const AdaptInputs& in) {
  if (in.trials < 1 || in.trials > kMaxAdaptTrials) {
    return cat("--trials (max_trials): ", in.trials, " is out of range (1 .. ", kMaxAdaptTrials,
               ")");
  }
  if (in.ga_population < 2 || in.ga_population > 10'000) {
    return cat("--ga-population (ga_population): ", in.ga_population,
               " is out of range (2 .. 10000)");
  }
  const GpSettings& gp = in.settings.gp;
  const std::array<std::pair<const char*, double>, 2> positive = {
      {{"--length (length)", gp.length}, {"--variance (variance)", gp.variance}}};
  for (const auto& [name, value] : positive) {
    if (!(value > 0) || !std::isfinite(value)) {
      return cat(name, ": ", value, " must be a positive number");
    }
  }
  // Below this the kernel matrix of two elites of equal descriptors is too near singular.
  if (!(gp.noise >= 1e-9 * gp.variance) || !std::isfinite(gp.noise)) {
    return cat("--noise (noise): ", gp.noise, " must be at least 1e-9 x the variance");
  }
  if (!(in.settings.kappa >= 0) || !std::isfinite(in.settings.kappa)) {
    return cat("--kappa (kappa): ", in.settings.kappa, " must be 0 or more");
  }
  if (!(in.settings.alpha > 0 && in.settings.alpha <= 1)) {
    return cat("--alpha (alpha): ", in.settings.alpha, " is out of range (0, 1]");
  }
  return "";
}

void write_adapt_log(const std::string& path, const AdaptInputs& in, const AdaptTrials& out) {
  std::error_code error;
  if (std::filesystem::exists(path, error)) {
    throw InputError(cat(path,
                         ": exists; an adaptation never overwrites a file (give another "
                         "--out, or remove it)"));
  }
  const auto dir = std::filesystem::absolute(path).parent_path();
  if (!std::filesystem::is_directory(dir, error)) {
    throw InputError(cat(path, ": directory '", dir.string(), "' does not exist"));
  }
  const hsize_t cells = extent(in.cells.size()), d = extent(in.descriptors.size()),
                k = extent(in.gene_names.size()), t = extent(out.results.size());
  h5::File file = h5::File::create(path);
  file.attribute("schema", std::string(kAdaptSchema));
  file.attribute("schema_version", kAdaptSchemaVersion);
  file.attribute("evowalk_version", std::string(EVOWALK_VERSION));
  file.attribute("git_commit", std::string(EVOWALK_GIT_COMMIT));
  file.attribute("method", std::string(name_of(kAdaptMethodNames, in.method)));
  file.attribute("stop", std::string(name_of(kAdaptStopNames, out.stop)));
  file.attribute("map", in.map_path);
  file.attribute("map_seed", in.map_seed);
  file.attribute("map_island", std::int64_t{in.map_island});
  file.attribute("map_generation", in.map_generation);
  file.attribute("max_trials", std::int64_t{in.trials});
  file.attribute("seed", in.seed);
  file.attribute("ga_population", std::int64_t{in.ga_population});
  TrialAndErrorSettings settings = in.settings;
  for (const SettingField& f : kSettingFields) file.attribute(f.name, setting(settings, f));
  file.attribute("wall_seconds", out.wall_seconds);
  file.write_string("job", in.job_text);
  file.write_string("map_job", in.map_job_text);
  file.write_string("command", out.command);
  file.write_strings("genome/name", in.gene_names);
  file.write_strings("map/descriptor_name", in.descriptors);
  file.write("map/lower", in.lower, {d});
  file.write("map/upper", in.upper, {d});
  file.write("map/cell", in.cells, {cells});
  file.write("map/descriptors", in.descriptor_values, {cells, d});
  file.write("map/fitness", in.fitness, {cells});
  file.write("map/genome", in.genomes, {cells, k});
  std::vector<std::int64_t> trial_cell;
  std::vector<std::int8_t> valid, termination;
  std::vector<double> fitness;
  for (std::size_t j = 0; j < out.results.size(); ++j) {
    const std::int64_t row = out.map_row[j];
    trial_cell.push_back(row < 0 ? -1 : in.cells[static_cast<std::size_t>(row)]);
    valid.push_back(out.results[j].valid ? 1 : 0);
    termination.push_back(static_cast<std::int8_t>(out.results[j].termination));
    fitness.push_back(out.results[j].fitness);
  }
  file.write("trial/map_row", out.map_row, {t});
  file.write("trial/cell", trial_cell, {t});
  file.write("trial/genome", out.genomes, {t, k});
  file.write("trial/fitness", fitness, {t});
  file.write("trial/valid", valid, {t});
  file.write("trial/termination", termination, {t});
  write_metrics(file, out.results);
  file.write("trial/predicted_mean", out.predicted_mean, {t});
  file.write("trial/predicted_sd", out.predicted_sd, {t});
  file.write("trial/best_prediction", out.best_prediction, {t});
  if (!out.model_mean.empty()) {
    file.write("model/mean", out.model_mean, {t, cells});
    file.write("model/sd", out.model_sd, {t, cells});
  }
  file.close();
}

bool is_adapt_log(const std::string& path) {
  std::error_code error;
  if (!std::filesystem::is_regular_file(path, error) || !h5::File::is_hdf5(path)) return false;
  try {
    h5::File file = h5::File::open_read(path);
    return file.has_attribute("schema") && file.string_attribute("schema") == kAdaptSchema;
  } catch (const InputError&) {
    return false;
  }
}

AdaptLog read_adapt_log(const std::string& path) {
  std::error_code error;
  if (!std::filesystem::exists(path, error)) throw InputError(cat(path, ": no such file"));
  if (!h5::File::is_hdf5(path)) throw InputError(cat(path, ": not an HDF5 file"));
  h5::File file = h5::File::open_read(path);
  if (!file.has_attribute("schema") || file.string_attribute("schema") != kAdaptSchema) {
    throw InputError(cat(path, ": not an evowalk adaptation log (schema \"", kAdaptSchema, "\")"));
  }
  const std::int64_t version = file.int_attribute("schema_version");
  if (version != kAdaptSchemaVersion) {
    throw InputError(cat(path, ": unsupported schema_version ", version, " (this evowalk reads ",
                         kAdaptSchemaVersion, ")"));
  }
  Reader r(file);
  AdaptLog log;
  AdaptInputs& in = log.inputs;
  AdaptTrials& out = log.trials;
  in.method = r.name("method", kAdaptMethodNames);
  out.stop = r.name("stop", kAdaptStopNames);
  in.map_path = file.string_attribute("map");
  in.map_seed = file.uint_attribute("map_seed");
  in.map_island = r.count("map_island", 0);
  in.map_generation = file.int_attribute("map_generation");
  in.trials = r.count("max_trials", 1);
  in.seed = file.uint_attribute("seed");
  in.ga_population = r.count("ga_population", 2);
  for (const SettingField& f : kSettingFields) {
    setting(in.settings, f) = file.double_attribute(f.name);
  }
  out.wall_seconds = file.double_attribute("wall_seconds");
  in.job_text = file.open("job").read_string();
  in.map_job_text = file.open("map_job").read_string();
  out.command = file.open("command").read_string();
  const std::size_t k = r.length("genome/name");
  in.gene_names = r.strings("genome/name", k);
  const std::size_t d = r.length("map/descriptor_name");
  in.descriptors = r.strings("map/descriptor_name", d);
  in.lower = r.read<double>("map/lower", {d});
  in.upper = r.read<double>("map/upper", {d});
  const hsize_t cells = r.length("map/cell");
  in.cells = r.read<std::int64_t>("map/cell", {cells});
  in.descriptor_values = r.read<double>("map/descriptors", {cells, d});
  in.fitness = r.read<double>("map/fitness", {cells});
  in.genomes = r.read<double>("map/genome", {cells, k});
  const hsize_t t = r.length("trial/fitness");
  if (t < 1) throw InputError(cat(path, ": trial/fitness holds no trial"));
  out.map_row = r.read<std::int64_t>("trial/map_row", {t});
  for (std::int64_t row : out.map_row) {
    if (row < -1 || row >= static_cast<std::int64_t>(cells)) {
      throw InputError(cat(path, ": trial/map_row holds ", row, ", expected -1 to ", cells - 1));
    }
  }
  const auto trial_cell = r.read<std::int64_t>("trial/cell", {t});
  for (std::size_t j = 0; j < t; ++j) {
    const std::int64_t row = out.map_row[j];
    if (trial_cell[j] != (row < 0 ? -1 : in.cells[static_cast<std::size_t>(row)])) {
      throw InputError(cat(path, ": trial/cell[", j, "] is ", trial_cell[j],
                           ", not the cell of its trial/map_row ", row));
    }
  }
  out.genomes = r.read<double>("trial/genome", {t, k});
  const auto fitness = r.read<double>("trial/fitness", {t});
  const auto valid = r.read<std::int8_t>("trial/valid", {t});
  const auto termination = r.read<std::int8_t>("trial/termination", {t});
  out.results.resize(t);
  for (std::size_t j = 0; j < t; ++j) {
    out.results[j].fitness = fitness[j];
    out.results[j].valid = valid[j] != 0;
    const std::optional<Termination> reason =
        termination[j] >= 0 && termination[j] < std::ssize(kTerminationNames)
            ? std::optional(kTerminationNames[static_cast<std::size_t>(termination[j])].value)
            : std::nullopt;
    if (!reason) {
      throw InputError(
          cat(path, ": trial/termination holds ", int{termination[j]}, ", not a termination code"));
    }
    out.results[j].termination = *reason;
  }
  for (const Metric& m : kMetrics) {
    const std::vector<std::string> names = metric_datasets(m);
    for (std::size_t leg = 0; leg < names.size(); ++leg) {
      if (m.count != nullptr) {
        const auto column = r.read<std::int64_t>(names[leg], {t});
        for (std::size_t j = 0; j < t; ++j) out.results[j].*m.count = column[j];
      } else {
        const auto column = r.read<double>(names[leg], {t});
        for (std::size_t j = 0; j < t; ++j) {
          (m.real ? out.results[j].*m.real : (out.results[j].*m.legs)[leg]) = column[j];
        }
      }
    }
  }
  out.predicted_mean = r.read<double>("trial/predicted_mean", {t});
  out.predicted_sd = r.read<double>("trial/predicted_sd", {t});
  out.best_prediction = r.read<double>("trial/best_prediction", {t});
  if (file.exists("model/mean") || file.exists("model/sd")) {
    out.model_mean = r.read<double>("model/mean", {t, cells});
    out.model_sd = r.read<double>("model/sd", {t, cells});
  }
  for (const std::string& problem : {adapt_settings_problem(in), map_problem(in)}) {
    if (!problem.empty()) throw InputError(cat(path, ": ", problem));
  }
  if (std::ssize(out.map_row) > in.trials) {
    throw InputError(cat(path, ": ", t, " trials, more than max_trials (", in.trials, ")"));
  }
  return log;
}

}  // namespace evowalk
