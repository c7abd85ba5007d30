#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "random.hpp"

namespace evowalk {

// A genome is a plain vector of gene values; a permutation block holds the integers 0..n-1.
using Genome = std::vector<double>;

struct Gene {
  std::string name;
  std::string unit;
  double lower;
  double upper;
};

// A run of consecutive genes that together hold a permutation of 0..size-1 (the seed's leg
// order). Such genes are inherited and mutated as one unit, never drawn independently.
struct PermutationBlock {
  int first;
  int size;
  std::string name;
};

// The genes of a problem: names, units, ranges and permutation blocks.
struct GeneSpec {
  std::vector<Gene> genes;
  std::vector<PermutationBlock> blocks;

  int size() const { return static_cast<int>(genes.size()); }
  // The block that gene k belongs to, or nullptr for a real-valued gene.
  const PermutationBlock* block_of(int k) const;
  // Index of the gene called `name`, or -1.
  int find(std::string_view name) const;
};

// Parses "v0,v1,..." into a genome for `spec`; throws InputError naming `what` (the argument or
// key the text came from) and the offending value.
Genome parse_genome(std::string_view text, const GeneSpec& spec, std::string_view what);

// Throws InputError naming `what` unless `genome` has the right length, finite values within
// the ranges and valid permutation blocks.
void validate_genome(const Genome& genome, const GeneSpec& spec, std::string_view what);

// Draws a genome uniformly within the ranges, each permutation block a uniform shuffle.
Genome random_genome(const GeneSpec& spec, RandomStream& stream);

// Formats a genome as "v0,v1,..." with round-trip precision.
std::string format_genome(const Genome& genome);

}  // namespace evowalk
