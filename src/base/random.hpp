#pragma once

#include <Random123/philox.h>

#include <cmath>
#include <concepts>
#include <cstdint>
#include <numbers>

namespace evowalk {

// What a random stream is used for; part of every stream's key so uses never share numbers.
enum class Purpose : std::uint64_t {
  kInitial = 1,
  kSelection = 2,
  kCrossover = 3,
  kMutation = 4,
  kMigration = 5,
  kScenario = 6,   // a scenario's seed and randomized physics
  kTerrain = 7,    // the noise of rough ground
  kObstacles = 8,  // where obstacles lie
  kPush = 9,       // when and where pushes go
  kNoise = 10,     // noise on joint targets
  kSample = 11,    // CMA-ES samples
  kArchive = 12,   // MAP-Elites: the elites drawn and their variation
  // Noise on what a controller senses.
  kSensorNoise = 13,
  kCentroids = 14,  // the points a CVT archive's cells are made from
  kDamage = 15,     // the leg a scenario's damage strikes
  kAdapt = 16,      // the trials `evowalk adapt` draws for its random baseline
  kTest = 100,
};

// Counter-based random stream (Philox4x64-10) keyed by (seed, island, generation, individual,
// purpose). Two streams with the same key give the same numbers on any thread or rank.
class RandomStream {
 public:
  RandomStream(std::uint64_t seed, std::uint64_t island, std::uint64_t generation,
               std::uint64_t individual, Purpose purpose)
      : key_{{seed, island}},
        counter_{{generation, individual, static_cast<std::uint64_t>(purpose) << 32, 0}} {}

  // Next 64 uniformly distributed bits.
  std::uint64_t next_u64() {
    if (used_ == 4) {
      block_ = philox_(counter_, key_);
      ++counter_.v[3];
      used_ = 0;
    }
    return block_.v[used_++];
  }

  // Uniform double in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(next_u64() >> 11) * 0x1.0p-53; }

  // Uniform double in [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }

  // Standard normal draw by Box-Muller from two uniforms; the second variate is discarded, so
  // no value is carried over between calls.
  double normal() {
    const double u1 = 1.0 - uniform();  // in (0, 1], so the logarithm is finite
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
  }

  // Uniform integer in [0, n), of n's type, without modulo bias; n must be positive.
  template <std::integral Int>
  Int below(Int n) {
    const auto bound = static_cast<std::uint64_t>(n);
    const std::uint64_t limit = ~std::uint64_t{0} - (~std::uint64_t{0} % bound);
    std::uint64_t x = next_u64();
    while (x >= limit) x = next_u64();
    return static_cast<Int>(x % bound);
  }

 private:
  using Philox = r123::Philox4x64;
  Philox philox_;
  Philox::key_type key_;
  Philox::ctr_type counter_;
  Philox::ctr_type block_{};
  int used_ = 4;
};

}  // namespace evowalk
