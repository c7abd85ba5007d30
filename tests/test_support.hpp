#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <unistd.h>

#include <bit>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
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

// The bits of a double, for bitwise comparisons that also tell NaNs and signed zeros apart.
inline std::uint64_t bits(double v) { return std::bit_cast<std::uint64_t>(v); }

// Pearson's chi-square statistic of observed `counts` against probabilities `p` over `total`.
inline double chi_square(const std::vector<double>& counts, const std::vector<double>& p,
                         double total) {
  double chi2 = 0;
  for (std::size_t i = 0; i < counts.size(); ++i) {
    const double expected = p[i] * total;
    chi2 += (counts[i] - expected) * (counts[i] - expected) / expected;
  }
  return chi2;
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

// A fresh directory per test, removed afterwards.
class ScratchDir {
 public:
  ScratchDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = std::filesystem::temp_directory_path() /
            (std::string("evowalk_") + info->test_suite_name() + "_" + info->name() + "_" +
             std::to_string(::getpid()));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() { std::filesystem::remove_all(path_); }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;

  // Path of `name` inside the directory.
  std::string path(const std::string& name) const { return (path_ / name).string(); }
  // Writes `text` to `name` and returns its path.
  std::string file(const std::string& name, const std::string& text) const {
    std::ofstream(path_ / name) << text;
    return path(name);
  }

 private:
  std::filesystem::path path_;
};

// Exit code and output (stdout and stderr together) of one run of the evowalk binary.
struct Outcome {
  int code;
  std::string output;
};

// Runs `evowalk ARGS` through the shell (so ARGS may set variables or redirect) and waits.
inline Outcome run_evowalk(const std::string& args, const std::string& env = "") {
  const std::string command = env + " " + std::string(EVOWALK_BINARY) + " " + args + " 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  EXPECT_NE(pipe, nullptr);
  std::string output;
  char buf[4096];
  while (std::size_t n = std::fread(buf, 1, sizeof buf, pipe)) output.append(buf, n);
  const int status = pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, output};
}

}  // namespace evowalk::testing

#define EXPECT_CONTAINS(text, part) EXPECT_PRED_FORMAT2(::testing::IsSubstring, part, text)
