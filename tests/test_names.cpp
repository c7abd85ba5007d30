// The name tables of the enums (src/base/names.hpp): every value has one name, every name parses
// back to its value, nothing else parses, and the enums a log stores as numbers list their names
// in value order.
#include "names.hpp"

#include <gtest/gtest.h>

#include <set>
#include <string>

#include "controller.hpp"
#include "episode.hpp"
#include "functions.hpp"
#include "ga.hpp"
#include "island.hpp"
#include "scenario.hpp"
#include "terrain.hpp"

namespace evowalk {
namespace {

template <typename Table>
void expect_round_trip(const Table& table) {
  std::set<std::string> seen;
  for (const auto& entry : table) {
    EXPECT_TRUE(seen.insert(entry.name).second) << "named twice: " << entry.name;
    EXPECT_STREQ(name_of(table, entry.value), entry.name);
    const auto back = parse_name(table, entry.name);
    ASSERT_TRUE(back) << entry.name;
    EXPECT_EQ(*back, entry.value) << entry.name;
    EXPECT_FALSE(parse_name(table, std::string(entry.name) + "x")) << entry.name;
  }
  EXPECT_EQ(names_of(table).size(), table.size());
  EXPECT_FALSE(parse_name(table, ""));
}

TEST(Names, EveryEnumTableRoundTrips) {
  expect_round_trip(kFitnessKindNames);
  expect_round_trip(kTerminationNames);
  expect_round_trip(kControllerKindNames);
  expect_round_trip(kScenarioModeNames);
  expect_round_trip(kAggregateNames);
  expect_round_trip(kTerrainKindNames);
  expect_round_trip(kTopologyNames);
  expect_round_trip(kMigrantSelectNames);
  expect_round_trip(kMigrantReplaceNames);
  expect_round_trip(kCrossoverKindNames);
  expect_round_trip(kMutationKindNames);
  expect_round_trip(kOriginNames);
  expect_round_trip(kFunctionKindNames);
}

TEST(Names, TheWrappersAgreeWithTheTables) {
  EXPECT_STREQ(fitness_kind_name(FitnessKind::kCostOfTransport), "cost_of_transport");
  EXPECT_EQ(parse_fitness_kind("speed"), FitnessKind::kSpeed);
  EXPECT_EQ(parse_terrain_kind("steps"), TerrainKind::kSteps);
  EXPECT_FALSE(parse_terrain_kind("hilly"));
  EXPECT_STREQ(topology_name(Topology::kTwoWayRing), "two_way_ring");
  EXPECT_STREQ(name_of(kOriginNames, static_cast<Origin>(99)), "unknown");
}

TEST(Names, EnumsLoggedAsNumbersAreInValueOrder) {
  // population/termination and population/origin store the value; their attributes list the
  // names by number.
  EXPECT_TRUE(in_value_order(kTerminationNames));
  EXPECT_TRUE(in_value_order(kOriginNames));
}

}  // namespace
}  // namespace evowalk
