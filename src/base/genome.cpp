#include "genome.hpp"

#include <charconv>
#include <cmath>

#include "error.hpp"
#include "text.hpp"

namespace evowalk {
namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> split_commas(std::string_view text) {
  std::vector<std::string_view> parts;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = text.find(',', start);
    parts.push_back(trim(text.substr(start, comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return parts;
}

}  // namespace

const PermutationBlock* GeneSpec::block_of(int k) const {
  for (const auto& b : blocks) {
    if (k >= b.first && k < b.first + b.size) return &b;
  }
  return nullptr;
}

int GeneSpec::find(std::string_view name) const {
  for (int k = 0; k < size(); ++k) {
    if (genes[k].name == name) return k;
  }
  return -1;
}

Genome parse_genome(std::string_view text, const GeneSpec& spec, std::string_view what) {
  const auto parts = split_commas(text);
  if (std::ssize(parts) != spec.size()) {
    throw InputError(
        cat(what, ": expected ", spec.size(), " comma-separated gene values, got ", parts.size()));
  }
  Genome genome(parts.size());
  for (std::size_t k = 0; k < parts.size(); ++k) {
    const std::string_view part = parts[k];
    double value = 0;
    const char* end = part.data() + part.size();
    const auto [ptr, ec] = std::from_chars(part.data(), end, value);
    if (part.empty() || ec != std::errc() || ptr != end) {
      throw InputError(cat(what, ": gene ", k, " (", spec.genes[k].name, ") is '", part,
                           "', which is not a number"));
    }
    genome[k] = value;
  }
  validate_genome(genome, spec, what);
  return genome;
}

void validate_genome(const Genome& genome, const GeneSpec& spec, std::string_view what) {
  if (std::ssize(genome) != spec.size()) {
    throw InputError(cat(what, ": expected ", spec.size(), " genes, got ", genome.size()));
  }
  for (int k = 0; k < spec.size(); ++k) {
    const Gene& gene = spec.genes[k];
    const double v = genome[k];
    if (!std::isfinite(v)) {
      throw InputError(
          cat(what, ": gene ", k, " (", gene.name, ") is ", v, "; expected a finite number"));
    }
    if (spec.block_of(k) == nullptr && (v < gene.lower || v > gene.upper)) {
      throw InputError(cat(what, ": gene ", k, " (", gene.name, ") is ", v, ", outside its range [",
                           gene.lower, ", ", gene.upper, "] ", gene.unit));
    }
  }
  for (const auto& block : spec.blocks) {
    std::vector<bool> seen(block.size, false);
    std::string given;
    bool ok = true;
    for (int k = block.first; k < block.first + block.size; ++k) {
      const double v = genome[k];
      given += cat(given.empty() ? "" : ",", v);
      const bool integral = v == std::floor(v) && v >= 0 && v < block.size;
      if (!integral || seen[static_cast<int>(v)]) {
        ok = false;
      } else {
        seen[static_cast<int>(v)] = true;
      }
    }
    if (!ok) {
      throw InputError(cat(what, ": genes ", block.first, "-", block.first + block.size - 1, " (",
                           block.name, ") must be a permutation of 0..", block.size - 1,
                           ", each once; got ", given));
    }
  }
}

Genome random_genome(const GeneSpec& spec, RandomStream& stream) {
  Genome genome(spec.size());
  for (int k = 0; k < spec.size(); ++k) {
    const Gene& gene = spec.genes[k];
    if (spec.block_of(k) == nullptr) {
      genome[k] = stream.uniform(gene.lower, gene.upper);
    }
  }
  for (const auto& block : spec.blocks) {
    auto* first = genome.data() + block.first;
    for (int i = 0; i < block.size; ++i) first[i] = i;
    // Fisher-Yates shuffle.
    for (int i = block.size - 1; i > 0; --i) {
      const int j = stream.below(i + 1);
      std::swap(first[i], first[j]);
    }
  }
  return genome;
}

std::string format_genome(const Genome& genome) {
  std::string text;
  for (std::size_t k = 0; k < genome.size(); ++k) {
    if (k > 0) text += ',';
    text += to_text(genome[k]);
  }
  return text;
}

}  // namespace evowalk
