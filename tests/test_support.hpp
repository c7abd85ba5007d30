#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <vector>

#include "error.hpp"
#include "genome.hpp"
#include "random.hpp"

namespace evowalk::testing {

// The message of the InputError that f throws; a failure (and a message no check matches) if
// it throws none.
template <typename F>
std::string error_of(F f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected an InputError, none was thrown";
  return "(no InputError was thrown)";
}

// n random genomes of `spec`, genome k from the test stream (seed, 0, 0, k).
inline std::vector<Genome> random_genomes(const GeneSpec& spec, int n, std::uint64_t seed) {
  std::vector<Genome> genomes;
  for (int k = 0; k < n; ++k) {
    RandomStream stream(seed, 0, 0, static_cast<std::uint64_t>(k), Purpose::kTest);
    genomes.push_back(random_genome(spec, stream));
  }
  return genomes;
}

}  // namespace evowalk::testing

#define EXPECT_CONTAINS(text, part) EXPECT_PRED_FORMAT2(::testing::IsSubstring, part, text)
