// The seed GA's logs stay what they were: tests/reference/ holds three jobs and the logs that
// evowalk wrote for them before the algorithm seam (commit 3144c2f), and every build must write
// the same bits for them - every dataset and every attribute, timings, provenance and the
// version stamps aside. The logs were written on x86-64 with Debian 12's compiler, Bullet and
// glibc: the physics is only reproducible bit for bit on the same toolchain, so a failure on
// another platform says that, not that the GA changed.
#include <gtest/gtest.h>

#include <string>

#include "test_logs.hpp"
#include "test_support.hpp"

namespace {

using evowalk::testing::expect_same_run;
using evowalk::testing::read_all;
using evowalk::testing::read_attributes;
using evowalk::testing::run_evowalk;
using evowalk::testing::ScratchDir;

const std::string kReference = std::string(EVOWALK_SOURCE_DIR) + "/tests/reference/";

void expect_reference_bits(const std::string& name) {
  ScratchDir dir;
  const auto run = run_evowalk("run " + kReference + name + ".toml --quiet --out " + dir.path(""));
  ASSERT_EQ(run.code, 0) << run.output;
  const std::string log = dir.path(name + "/run.h5");
  const std::string reference = kReference + name + ".h5";
  expect_same_run(read_all(reference), read_all(log));
  auto expected = read_attributes(reference);
  auto actual = read_attributes(log);
  for (const char* stamp : {".@evowalk_version", ".@git_commit"}) {
    ASSERT_EQ(expected.erase(stamp), 1u) << stamp;
    ASSERT_EQ(actual.erase(stamp), 1u) << stamp;
  }
  ASSERT_GT(expected.size(), 10u);
  EXPECT_EQ(expected, actual);
}

TEST(Reference, TheSeedGaWritesTheBitsItWroteBeforeTheSeam) { expect_reference_bits("seed"); }

TEST(Reference, IslandsScenariosTerrainAndPushesWriteTheBitsTheyWroteBeforeTheSeam) {
  expect_reference_bits("ga");
}

TEST(Reference, RandomSearchWritesTheBitsItWroteBeforeTheSeam) {
  expect_reference_bits("random_search");
}

}  // namespace
