#include "genome.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "controller.hpp"
#include "episode.hpp"
#include "error.hpp"
#include "random.hpp"
#include "test_support.hpp"
#include "walker.hpp"

namespace evowalk {
namespace {

using testing::error_of;

GeneSpec seed_spec() { return default_settings().genes; }

GeneSpec sine_spec() {
  ControllerConfig config;
  config.kind = ControllerKind::kSine;
  return gene_spec(config, WalkerSpec{});
}

// The seed's default genome, written out by hand rather than by format_genome.
constexpr std::string_view kSeedText = "500,80,-30,40,0,500,25,-80,1,1.2,0,1,2,3";

// kSeedText with gene k replaced by `value`.
std::string seed_text_with(std::size_t k, std::string_view value) {
  std::vector<std::string> parts;
  std::string part;
  for (char c : kSeedText) {
    if (c == ',') {
      parts.push_back(part);
      part.clear();
    } else {
      part += c;
    }
  }
  parts.push_back(part);
  parts.at(k) = std::string(value);
  std::string text;
  for (const auto& p : parts) {
    if (!text.empty()) text += ',';
    text += p;
  }
  return text;
}

std::string parse_error(std::string_view text, const GeneSpec& spec) {
  return error_of([&] { parse_genome(text, spec, "--genome"); });
}

bool bitwise_equal(const Genome& a, const Genome& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t k = 0; k < a.size(); ++k) {
    if (std::bit_cast<std::uint64_t>(a[k]) != std::bit_cast<std::uint64_t>(b[k])) return false;
  }
  return true;
}

TEST(GeneSpec, SeedSpecHasTheSeedGenesAndOneLegOrderBlock) {
  const GeneSpec spec = seed_spec();
  ASSERT_EQ(spec.size(), seed_gene::kCount);
  EXPECT_EQ(spec.find("shoulder_spring"), seed_gene::kShoulderSpring);
  EXPECT_EQ(spec.find("leg_time"), seed_gene::kLegTime);
  EXPECT_EQ(spec.find("leg_order_0"), seed_gene::kLegOrder);
  EXPECT_EQ(spec.find("leg_order_3"), seed_gene::kLegOrder + 3);
  EXPECT_EQ(spec.find("leg_order"), -1);
  EXPECT_EQ(spec.find("no_such_gene"), -1);
  ASSERT_EQ(spec.blocks.size(), 1u);
  EXPECT_EQ(spec.blocks[0].first, seed_gene::kLegOrder);
  EXPECT_EQ(spec.blocks[0].size, kLegs);
  EXPECT_EQ(spec.blocks[0].name, "leg_order");
  EXPECT_EQ(spec.block_of(seed_gene::kLegTime), nullptr);
  for (int k = seed_gene::kLegOrder; k < seed_gene::kCount; ++k) {
    EXPECT_EQ(spec.block_of(k), &spec.blocks[0]) << "gene " << k;
  }
  EXPECT_EQ(spec.block_of(seed_gene::kCount), nullptr);
}

TEST(GeneSpec, SineSpecHasThreeGenesPerJointAndAFrequency) {
  const GeneSpec spec = sine_spec();
  ASSERT_EQ(spec.size(), 3 * kJoints + 1);
  EXPECT_TRUE(spec.blocks.empty());
  EXPECT_EQ(spec.find("front_left_shoulder_amplitude"), 0);
  EXPECT_EQ(spec.find("hind_right_elbow_phase"), 3 * kJoints - 1);
  EXPECT_EQ(spec.find("frequency"), 3 * kJoints);
}

TEST(ParseGenome, ValidSeedGenomeParsesToExactValues) {
  const Genome genome = parse_genome(kSeedText, seed_spec(), "--genome");
  EXPECT_EQ(genome, seed_default_genome());
  EXPECT_EQ(genome[seed_gene::kLegTime], 1.2);
  EXPECT_NO_THROW(validate_genome(seed_default_genome(), seed_spec(), "--genome"));
}

TEST(ParseGenome, ParsesExponentsAndRangeBoundaries) {
  // 1e1 and 1000 are shoulder_spring's bounds, 5e-1 shoulder_damper's lower bound.
  const Genome genome =
      parse_genome("1e1,5e-1,-60,60,-20,1000,100,-110,5,2.5,3,2,1,0", seed_spec(), "g");
  const Genome expected{10, 0.5, -60, 60, -20, 1000, 100, -110, 5, 2.5, 3, 2, 1, 0};
  EXPECT_EQ(genome, expected);
}

TEST(ParseGenome, AcceptsSpacesAndTabsAroundValues) {
  const Genome genome = parse_genome(" 500 ,80,\t-30\t, 40,0 ,500,25,-80,1,1.2, 0,1 , 2,3  ",
                                     seed_spec(), "--genome");
  EXPECT_EQ(genome, seed_default_genome());
}

TEST(ParseGenome, RejectsWrongGeneCount) {
  const std::string thirteen(kSeedText.substr(0, kSeedText.rfind(',')));
  const std::string fifteen = std::string(kSeedText) + ",0";
  const std::string short_msg = parse_error(thirteen, seed_spec());
  EXPECT_CONTAINS(short_msg, "--genome: expected 14 comma-separated gene values, got 13");
  const std::string long_msg = parse_error(fifteen, seed_spec());
  EXPECT_CONTAINS(long_msg, "--genome: expected 14 comma-separated gene values, got 15");
  // The seed's genome is one gene short of the sine controller's 25.
  const std::string sine_msg = parse_error(kSeedText, sine_spec());
  EXPECT_CONTAINS(sine_msg, "expected 25 comma-separated gene values, got 14");
}

TEST(ParseGenome, RejectsANonNumberNamingGeneIndexAndName) {
  const std::string msg = parse_error(seed_text_with(2, "abc"), seed_spec());
  EXPECT_CONTAINS(msg, "--genome: gene 2 (shoulder_front) is 'abc', which is not a number");
  const std::string trailing = parse_error(seed_text_with(9, "1.2s"), seed_spec());
  EXPECT_CONTAINS(trailing, "gene 9 (leg_time) is '1.2s', which is not a number");
  const std::string sine_msg =
      parse_error("1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16,17,18,19,20,21,22,23,24,x", sine_spec());
  EXPECT_CONTAINS(sine_msg, "gene 24 (frequency) is 'x', which is not a number");
}

TEST(ParseGenome, RejectsAnEmptyValue) {
  const std::string msg = parse_error("500,,-30,40,0,500,25,-80,1,1.2,0,1,2,3", seed_spec());
  EXPECT_CONTAINS(msg, "gene 1 (shoulder_damper) is '', which is not a number");
  const std::string blank = parse_error(seed_text_with(13, "  "), seed_spec());
  EXPECT_CONTAINS(blank, "gene 13 (leg_order_3) is '', which is not a number");
}

TEST(ParseGenome, RejectsNanAndInfinity) {
  const std::string nan_msg = parse_error(seed_text_with(0, "nan"), seed_spec());
  EXPECT_CONTAINS(nan_msg, "--genome: gene 0 (shoulder_spring) is nan");
  EXPECT_CONTAINS(nan_msg, "expected a finite number");
  const std::string inf_msg = parse_error(seed_text_with(9, "inf"), seed_spec());
  EXPECT_CONTAINS(inf_msg, "gene 9 (leg_time) is inf");
  EXPECT_CONTAINS(inf_msg, "expected a finite number");
  const std::string minus_inf = parse_error(seed_text_with(4, "-inf"), seed_spec());
  EXPECT_CONTAINS(minus_inf, "gene 4 (shoulder_middle) is -inf");
  EXPECT_CONTAINS(minus_inf, "expected a finite number");
  // A non-finite value in the permutation block is reported as such, not as a bad permutation.
  const std::string in_block = parse_error(seed_text_with(11, "nan"), seed_spec());
  EXPECT_CONTAINS(in_block, "gene 11 (leg_order_1) is nan");
  EXPECT_CONTAINS(in_block, "expected a finite number");
}

TEST(ParseGenome, RejectsOutOfRangeNamingGeneValueAndRange) {
  const std::string low = parse_error(seed_text_with(0, "9.5"), seed_spec());
  EXPECT_CONTAINS(low, "--genome: gene 0 (shoulder_spring) is 9.5, outside its range [10, 1000]");
  EXPECT_CONTAINS(low, "N m/rad");
  const std::string high = parse_error(seed_text_with(9, "2.6"), seed_spec());
  EXPECT_CONTAINS(high, "gene 9 (leg_time) is 2.6, outside its range [0.2, 2.5] s");
  const std::string angle = parse_error(seed_text_with(2, "0"), seed_spec());
  EXPECT_CONTAINS(angle, "gene 2 (shoulder_front) is 0, outside its range [-60, -5] deg");
}

TEST(ParseGenome, RejectsAnInvalidLegOrderPermutation) {
  const std::map<std::string, std::string> bad_orders = {{"0,0,2,3", "duplicate"},
                                                         {"0,1,2,4", "too large"},
                                                         {"0,1.5,2,3", "not an integer"},
                                                         {"-1,1,2,3", "negative"},
                                                         {"3,3,3,3", "all the same"}};
  for (const auto& [order, why] : bad_orders) {
    const std::string text = "500,80,-30,40,0,500,25,-80,1,1.2," + order;
    const std::string msg = parse_error(text, seed_spec());
    EXPECT_CONTAINS(msg, "--genome: genes 10-13 (leg_order) must be a permutation of 0..3") << why;
    EXPECT_CONTAINS(msg, "got " + order) << why;
  }
}

TEST(ParseGenome, AcceptsEveryValidLegOrder) {
  std::array<int, kLegs> order{0, 1, 2, 3};
  int count = 0;
  do {
    std::string text = "500,80,-30,40,0,500,25,-80,1,1.2";
    for (int leg : order) {
      text += ',';
      text += std::to_string(leg);
    }
    const Genome genome = parse_genome(text, seed_spec(), "--genome");
    for (int i = 0; i < kLegs; ++i) {
      EXPECT_EQ(genome[static_cast<std::size_t>(seed_gene::kLegOrder + i)],
                order[static_cast<std::size_t>(i)]);
    }
    ++count;
  } while (std::next_permutation(order.begin(), order.end()));
  EXPECT_EQ(count, 24);
}

TEST(ValidateGenome, RejectsWrongLength) {
  Genome genome = seed_default_genome();
  genome.pop_back();
  const std::string msg = error_of([&] { validate_genome(genome, seed_spec(), "genome 7"); });
  EXPECT_CONTAINS(msg, "genome 7: expected 14 genes, got 13");
}

TEST(ValidateGenome, RejectsOutOfRangeAndBadPermutation) {
  Genome genome = seed_default_genome();
  genome[seed_gene::kElbowDamper] = 100.5;
  const std::string range = error_of([&] { validate_genome(genome, seed_spec(), "g"); });
  EXPECT_CONTAINS(range, "gene 6 (elbow_damper) is 100.5, outside its range [0.5, 100]");

  genome = seed_default_genome();
  genome[seed_gene::kLegOrder + 3] = 0;
  const std::string perm = error_of([&] { validate_genome(genome, seed_spec(), "g"); });
  EXPECT_CONTAINS(perm, "(leg_order) must be a permutation");
  EXPECT_CONTAINS(perm, "got 0,1,2,0");
}

TEST(ValidateGenome, UsesTheRangesOfTheGivenSpec) {
  ControllerConfig config;
  config.ranges["shoulder_spring"] = {600, 700};
  const GeneSpec narrowed = gene_spec(config, WalkerSpec{});
  const std::string msg =
      error_of([&] { validate_genome(seed_default_genome(), narrowed, "--genome"); });
  EXPECT_CONTAINS(msg, "gene 0 (shoulder_spring) is 500, outside its range [600, 700]");
}

// Checks that every draw is a valid genome of `spec` and that each real gene's draws come near
// both ends of its range.
void expect_draws_fill_ranges(const GeneSpec& spec, const std::vector<Genome>& draws) {
  for (int k = 0; k < spec.size(); ++k) {
    const auto uk = static_cast<std::size_t>(k);
    const Gene& gene = spec.genes[uk];
    double lowest = gene.upper;
    double highest = gene.lower;
    for (const auto& g : draws) {
      ASSERT_GE(g[uk], gene.lower) << gene.name;
      ASSERT_LE(g[uk], gene.upper) << gene.name;
      lowest = std::min(lowest, g[uk]);
      highest = std::max(highest, g[uk]);
    }
    if (spec.block_of(k) == nullptr) {
      const double width = gene.upper - gene.lower;
      EXPECT_LT(lowest, gene.lower + 0.01 * width) << gene.name;
      EXPECT_GT(highest, gene.upper - 0.01 * width) << gene.name;
    }
  }
  for (const auto& g : draws) {
    ASSERT_NO_THROW(validate_genome(g, spec, "random genome")) << format_genome(g);
  }
}

TEST(RandomGenome, SeedGenomesAreValidAndLegOrdersUniform) {
  const GeneSpec spec = seed_spec();
  constexpr int kDraws = 2400;
  std::vector<Genome> draws;
  std::map<std::array<int, kLegs>, int> counts;
  for (int i = 0; i < kDraws; ++i) {
    RandomStream stream(7, 0, 0, static_cast<std::uint64_t>(i), Purpose::kTest);
    draws.push_back(random_genome(spec, stream));
    ASSERT_EQ(draws.back().size(), 14u);
    std::array<int, kLegs> order{};
    for (int leg = 0; leg < kLegs; ++leg) {
      const double v = draws.back()[static_cast<std::size_t>(seed_gene::kLegOrder + leg)];
      ASSERT_EQ(v, static_cast<int>(v));
      order[static_cast<std::size_t>(leg)] = static_cast<int>(v);
    }
    std::array<int, kLegs> sorted = order;
    std::sort(sorted.begin(), sorted.end());
    ASSERT_EQ(sorted, (std::array<int, kLegs>{0, 1, 2, 3})) << format_genome(draws.back());
    ++counts[order];
  }
  expect_draws_fill_ranges(spec, draws);

  ASSERT_EQ(counts.size(), 24u) << "every leg order must occur";
  // Chi-square with 23 degrees of freedom: mean 23, and above 60 with probability ~4e-5. A
  // naive shuffle (swap with any position) would average about 94 here.
  const double expected = kDraws / 24.0;
  double chi_square = 0;
  for (const auto& [order, n] : counts) chi_square += (n - expected) * (n - expected) / expected;
  EXPECT_LT(chi_square, 60.0);
}

TEST(RandomGenome, SineGenomesAreValidAndFillTheirRanges) {
  const GeneSpec spec = sine_spec();
  std::vector<Genome> draws;
  RandomStream stream(7, 1, 0, 0, Purpose::kInitial);
  for (int i = 0; i < 2000; ++i) draws.push_back(random_genome(spec, stream));
  ASSERT_EQ(draws[0].size(), 25u);
  expect_draws_fill_ranges(spec, draws);
}

TEST(RandomGenome, HonoursNarrowedRanges) {
  ControllerConfig config;
  config.ranges["leg_time"] = {1.0, 1.0};
  config.ranges["elbow_front"] = {-50, -40};
  const GeneSpec spec = gene_spec(config, WalkerSpec{});
  for (std::uint64_t i = 0; i < 200; ++i) {
    RandomStream stream(3, 0, 0, i, Purpose::kTest);
    const Genome g = random_genome(spec, stream);
    EXPECT_EQ(g[seed_gene::kLegTime], 1.0);
    EXPECT_GE(g[seed_gene::kElbowFront], -50);
    EXPECT_LE(g[seed_gene::kElbowFront], -40);
  }
}

TEST(RandomGenome, SameKeyGivesTheSameGenome) {
  for (const GeneSpec& spec : {seed_spec(), sine_spec()}) {
    RandomStream a(42, 3, 5, 9, Purpose::kInitial);
    RandomStream b(42, 3, 5, 9, Purpose::kInitial);
    const Genome first = random_genome(spec, a);
    EXPECT_TRUE(bitwise_equal(first, random_genome(spec, b)));
    // The stream moves on: the next genome differs.
    EXPECT_NE(random_genome(spec, a), first);
  }
}

TEST(RandomGenome, DifferentKeysGiveDifferentGenomes) {
  const GeneSpec spec = seed_spec();
  RandomStream base_stream(42, 3, 5, 9, Purpose::kInitial);
  const Genome base = random_genome(spec, base_stream);
  const std::vector<RandomStream> others = {
      RandomStream(43, 3, 5, 9, Purpose::kInitial), RandomStream(42, 4, 5, 9, Purpose::kInitial),
      RandomStream(42, 3, 6, 9, Purpose::kInitial), RandomStream(42, 3, 5, 10, Purpose::kInitial),
      RandomStream(42, 3, 5, 9, Purpose::kMutation)};
  for (std::size_t i = 0; i < others.size(); ++i) {
    RandomStream stream = others[i];
    const Genome other = random_genome(spec, stream);
    // Real-valued genes are continuous draws, so none should coincide.
    for (int k = 0; k < seed_gene::kLegOrder; ++k) {
      EXPECT_NE(other[static_cast<std::size_t>(k)], base[static_cast<std::size_t>(k)])
          << "key " << i << ", gene " << k;
    }
  }
}

TEST(FormatGenome, WritesShortestRoundTripText) {
  EXPECT_EQ(format_genome(seed_default_genome()), kSeedText);
  EXPECT_EQ(format_genome({0.1, -2.5, 1e-05, 1.0 / 3.0}), "0.1,-2.5,1e-05,0.3333333333333333");
  EXPECT_EQ(format_genome({}), "");
}

TEST(FormatGenome, RoundTripsBitExactlyThroughParse) {
  for (const GeneSpec& spec : {seed_spec(), sine_spec()}) {
    for (std::uint64_t i = 0; i < 500; ++i) {
      RandomStream stream(11, 0, 0, i, Purpose::kTest);
      const Genome genome = random_genome(spec, stream);
      const std::string text = format_genome(genome);
      const Genome back = parse_genome(text, spec, "--genome");
      ASSERT_TRUE(bitwise_equal(back, genome)) << text;
      EXPECT_EQ(format_genome(back), text);
    }
  }
}

}  // namespace
}  // namespace evowalk
