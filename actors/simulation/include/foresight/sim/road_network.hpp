// The road network: a directed graph whose edges ("roads") hold parallel lanes, with highway-env's
// routing rules (closest lane with heading, next lane at the end of a road, breadth-first routes).
// Node names are strings in configs and fixtures and small integers inside.
#pragma once

#include "foresight/sim/lane.hpp"

#include <string>
#include <vector>

namespace foresight::sim {

/// (from node, to node, lane id); id -1 stands for highway-env's None ("any lane of this road").
struct LaneIndex {
  int from = -1;
  int to = -1;
  int id = -1;
  bool operator==(const LaneIndex& o) const { return from == o.from && to == o.to && id == o.id; }
  bool operator!=(const LaneIndex& o) const { return !(*this == o); }
  bool same_road(const LaneIndex& o) const { return from == o.from && to == o.to; }
  bool valid() const { return from >= 0; }
};

using Route = std::vector<LaneIndex>;

class RoadNetwork {
 public:
  int node(const std::string& name);             ///< id of a node, created on first use
  int find_node(const std::string& name) const;  ///< -1 if absent
  const std::string& node_name(int id) const { return node_names_[id]; }
  int node_count() const { return static_cast<int>(node_names_.size()); }

  /// Adds a lane on the road from -> to; returns its index.
  LaneIndex add_lane(const std::string& from, const std::string& to, const Lane& lane);

  const Lane& lane(const LaneIndex& index) const { return lanes_[flat(index)]; }
  Lane& lane(const LaneIndex& index) { return lanes_[flat(index)]; }
  /// Position of the lane in the flat list (also its cache slot in Road); id -1 means lane 0.
  int flat(const LaneIndex& index) const;
  int lane_count() const { return static_cast<int>(lanes_.size()); }
  const Lane& lane_at(int flat_index) const { return lanes_[flat_index]; }
  LaneIndex index_at(int flat_index) const { return flat_to_index_[flat_index]; }
  /// Lanes on the road from -> to (0 if the road does not exist).
  int lanes_on_road(int from, int to) const;
  bool has_road(int from, int to) const { return road_of(from, to) >= 0; }
  /// Destination nodes of the roads leaving `from`, in insertion order.
  std::vector<int> successors(int from) const;

  /// highway-env's get_closest_lane_index: argmin of distance_with_heading over every lane, in
  /// graph order (first minimum wins).
  LaneIndex closest_lane_index(Vec2 position, double heading) const;
  LaneIndex closest_lane_index(Vec2 position) const;

  /// Lane to follow after the end of `current` (may pop the first element of `route`).
  LaneIndex next_lane(const LaneIndex& current, Route* route, Vec2 position) const;
  /// Shortest path of node ids from start to goal by breadth-first search; empty if none.
  std::vector<int> shortest_path(int start, int goal) const;
  /// Lanes beside `index` on the same road: left (id-1) first, then right (id+1).
  int side_lanes(const LaneIndex& index, LaneIndex out[2]) const;
  /// Position and heading at `longitudinal` along a route of lanes.
  std::pair<Vec2, double> position_heading_along_route(const Route& route, double longitudinal, double lateral) const;

  /// highway-env's straight_road_network: `lanes` parallel lanes of `width` from (start, 0) along x.
  void add_straight_road(int lanes, double start, double length, double speed_limit, const std::string& from,
                         const std::string& to, double width = Lane::kDefaultWidth);

 private:
  struct RoadEdge {
    int from, to;
    std::vector<int> lanes;  // flat indices
  };
  int road_of(int from, int to) const;
  std::pair<int, double> next_lane_given_next_road(int from, int to, int id, int next_to, int next_id,
                                                   Vec2 position) const;
  void rebuild_order();

  std::vector<std::string> node_names_;
  std::vector<Lane> lanes_;
  std::vector<LaneIndex> flat_to_index_;
  std::vector<RoadEdge> roads_;           // insertion order
  std::vector<std::vector<int>> out_;     // per node: road ids in insertion order
  std::vector<int> graph_order_;          // flat lane indices in Python dict iteration order
};

}  // namespace foresight::sim
