#include "sweep_points.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include "check.hpp"
#include "error.hpp"
#include "job_reader.hpp"
#include "overrides.hpp"
#include "population.hpp"
#include "text.hpp"
#include "toml_reader.hpp"

// Sweeps: the [sweep] table and the points it expands to.
namespace evowalk {
namespace {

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

}  // namespace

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
  auto keys = job_keys(base);
  // The island-level settings also under their newer spelling.
  fields(IslandSettings{}, [&](Key key, auto...) { keys[cat("islands.", key.name)]; });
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

}  // namespace evowalk
