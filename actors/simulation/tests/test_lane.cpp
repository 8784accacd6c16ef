#include "foresight/sim/road_network.hpp"

#include <gtest/gtest.h>

using namespace foresight;
using namespace foresight::sim;

TEST(Lane, localCoordinatesInvertPositionOnEveryKind) {
  const Lane lanes[] = {Lane::straight({1, 2}, {101, 52}), Lane::sine({0, 10}, {80, 10}, 3.25, 2 * kPi / 160, kPi / 2),
                        Lane::circular({0, 0}, 20, 0.4, -0.4, false), Lane::circular({500, 158}, 150, 3 * kPi / 2, 2 * kPi)};
  for (const auto& lane : lanes) {
    for (double s : {0.0, 5.0, 17.0}) {
      for (double r : {-1.5, 0.0, 2.0}) {
        const auto c = lane.local_coordinates(lane.position(s, r));
        EXPECT_NEAR(c.s, s, 1e-9);
        EXPECT_NEAR(c.r, r, 1e-9);
      }
    }
  }
}

TEST(RoadNetwork, closestLaneAndNextLaneFollowHighwayEnvRules) {
  RoadNetwork net;
  net.add_straight_road(2, 0, 100, 30, "a", "b");
  net.add_straight_road(3, 100, 100, 30, "b", "c");
  const LaneIndex li = net.closest_lane_index({50, 3.5}, 0.0);
  EXPECT_EQ(li.id, 1);
  // issue 12, item 4: a vehicle at 1e308 (every distance overflows) gets a lane, not index -1
  EXPECT_TRUE(net.closest_lane_index({1e308, 1e308}, 0.0).valid());
  EXPECT_TRUE(net.closest_lane_index({1e308, 1e308}).valid());
  // a road with a different lane count: pick the closest lane of the next road
  const LaneIndex next = net.next_lane(li, nullptr, {99, 3.5});
  EXPECT_EQ(net.node_name(next.from), "b");
  EXPECT_EQ(net.node_name(next.to), "c");
  EXPECT_EQ(next.id, 1);
  // at a dead end the lane stays the same
  EXPECT_EQ(net.next_lane(next, nullptr, {199, 4}), next);
  const auto path = net.shortest_path(net.find_node("a"), net.find_node("c"));
  ASSERT_EQ(path.size(), 3u);
  EXPECT_EQ(net.node_name(path[2]), "c");
}
