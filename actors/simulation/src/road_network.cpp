#include "foresight/sim/road_network.hpp"

#include <deque>
#include <limits>
#include <stdexcept>

namespace foresight::sim {

int RoadNetwork::node(const std::string& name) {
  const int id = find_node(name);
  if (id >= 0) return id;
  node_names_.push_back(name);
  out_.emplace_back();
  return static_cast<int>(node_names_.size()) - 1;
}

int RoadNetwork::find_node(const std::string& name) const {
  for (size_t i = 0; i < node_names_.size(); ++i) {
    if (node_names_[i] == name) return static_cast<int>(i);
  }
  return -1;
}

int RoadNetwork::road_of(int from, int to) const {
  if (from < 0 || from >= static_cast<int>(out_.size())) return -1;
  for (int r : out_[from]) {
    if (roads_[r].to == to) return r;
  }
  return -1;
}

LaneIndex RoadNetwork::add_lane(const std::string& from, const std::string& to, const Lane& lane) {
  const int f = node(from), t = node(to);
  int r = road_of(f, t);
  if (r < 0) {
    roads_.push_back({f, t, {}});
    r = static_cast<int>(roads_.size()) - 1;
    out_[f].push_back(r);
  }
  const int flat_index = static_cast<int>(lanes_.size());
  lanes_.push_back(lane);
  const LaneIndex index{f, t, static_cast<int>(roads_[r].lanes.size())};
  roads_[r].lanes.push_back(flat_index);
  flat_to_index_.push_back(index);
  rebuild_order();
  return index;
}

void RoadNetwork::rebuild_order() {
  // Python dicts iterate `from` nodes in the order they were first given an outgoing road.
  graph_order_.clear();
  std::vector<int> from_order;
  for (const auto& road : roads_) {
    bool seen = false;
    for (int f : from_order) seen |= (f == road.from);
    if (!seen) from_order.push_back(road.from);
  }
  for (int f : from_order) {
    for (int r : out_[f]) {
      for (int l : roads_[r].lanes) graph_order_.push_back(l);
    }
  }
}

int RoadNetwork::flat(const LaneIndex& index) const {
  const int r = road_of(index.from, index.to);
  if (r < 0) throw std::out_of_range("no road from node " + std::to_string(index.from) + " to " + std::to_string(index.to));
  const auto& lanes = roads_[r].lanes;
  const int id = index.id < 0 ? 0 : index.id;
  if (id >= static_cast<int>(lanes.size())) throw std::out_of_range("lane id " + std::to_string(id) + " out of range");
  return lanes[id];
}

int RoadNetwork::lanes_on_road(int from, int to) const {
  const int r = road_of(from, to);
  return r < 0 ? 0 : static_cast<int>(roads_[r].lanes.size());
}

std::vector<int> RoadNetwork::successors(int from) const {
  std::vector<int> out;
  if (from < 0 || from >= static_cast<int>(out_.size())) return out;
  for (int r : out_[from]) out.push_back(roads_[r].to);
  return out;
}

LaneIndex RoadNetwork::closest_lane_index(Vec2 position, double heading) const {
  int best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  for (int l : graph_order_) {
    const double d = lanes_[l].distance_with_heading(position, heading);
    if (d < best_d) {
      best_d = d;
      best = l;
    }
  }
  if (best < 0) best = graph_order_.at(0);  // every distance overflowed (a position of 1e308): the first lane
  return flat_to_index_[best];
}

LaneIndex RoadNetwork::closest_lane_index(Vec2 position) const {
  int best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  for (int l : graph_order_) {
    const double d = lanes_[l].distance(position);
    if (d < best_d) {
      best_d = d;
      best = l;
    }
  }
  if (best < 0) best = graph_order_.at(0);  // every distance overflowed: the first lane
  return flat_to_index_[best];
}

std::pair<int, double> RoadNetwork::next_lane_given_next_road(int from, int to, int id, int next_to, int next_id,
                                                              Vec2 position) const {
  const int n_next = lanes_on_road(to, next_to);
  if (lanes_on_road(from, to) == n_next) {
    if (next_id < 0) next_id = id;
  } else {
    double best = std::numeric_limits<double>::infinity();
    for (int l = 0; l < n_next; ++l) {
      const double d = lane({to, next_to, l}).distance(position);
      if (d < best) {
        best = d;
        next_id = l;
      }
    }
  }
  return {next_id, lane({to, next_to, next_id}).distance(position)};
}

LaneIndex RoadNetwork::next_lane(const LaneIndex& current, Route* route, Vec2 position) const {
  int next_to = -1, next_id = -1;
  if (route && !route->empty()) {
    if (route->front().same_road(current)) route->erase(route->begin());
    if (!route->empty() && route->front().from == current.to) {
      next_to = route->front().to;
      next_id = route->front().id;
    }
  }
  const Lane& cur = lane(current);
  const Vec2 projected = cur.position(cur.local_coordinates(position).s, 0.0);
  if (next_to < 0) {
    if (current.to >= static_cast<int>(out_.size()) || out_[current.to].empty()) return current;
    double best = std::numeric_limits<double>::infinity();
    int best_to = -1, best_id = -1;
    for (int r : out_[current.to]) {
      const auto [nid, d] = next_lane_given_next_road(current.from, current.to, current.id, roads_[r].to, -1, projected);
      if (d < best) {
        best = d;
        best_to = roads_[r].to;
        best_id = nid;
      }
    }
    return {current.to, best_to, best_id};
  }
  const auto [nid, d] = next_lane_given_next_road(current.from, current.to, current.id, next_to, next_id, projected);
  (void)d;
  return {current.to, next_to, nid};
}

std::vector<int> RoadNetwork::shortest_path(int start, int goal) const {
  if (start < 0 || goal < 0) return {};
  std::deque<std::vector<int>> queue;
  queue.push_back({start});
  while (!queue.empty()) {
    auto path = std::move(queue.front());
    queue.pop_front();
    const int node_id = path.back();
    if (out_[node_id].empty()) return {};
    for (int r : out_[node_id]) {
      const int next = roads_[r].to;
      bool visited = false;
      for (int p : path) visited |= (p == next);
      if (visited) continue;
      auto extended = path;
      extended.push_back(next);
      if (next == goal) return extended;
      if (!out_[next].empty()) queue.push_back(std::move(extended));
    }
  }
  return {};
}

int RoadNetwork::side_lanes(const LaneIndex& index, LaneIndex out[2]) const {
  int n = 0;
  if (index.id > 0) out[n++] = {index.from, index.to, index.id - 1};
  if (index.id < lanes_on_road(index.from, index.to) - 1) out[n++] = {index.from, index.to, index.id + 1};
  return n;
}

std::pair<Vec2, double> RoadNetwork::position_heading_along_route(const Route& route, double longitudinal,
                                                                  double lateral) const {
  size_t k = 0;
  while (route.size() - k > 1 && longitudinal > lane(route[k]).length) {
    longitudinal -= lane(route[k]).length;
    ++k;
  }
  const Lane& l = lane(route[k]);
  return {l.position(longitudinal, lateral), l.heading_at(longitudinal)};
}

void RoadNetwork::add_straight_road(int lanes, double start, double length, double speed_limit,
                                    const std::string& from, const std::string& to, double width) {
  for (int i = 0; i < lanes; ++i) {
    Lane l = Lane::straight({start, i * width}, {start + length, i * width}, width, speed_limit);
    l.line_types[0] = i == 0 ? LineType::kContinuousLine : LineType::kStriped;
    l.line_types[1] = i == lanes - 1 ? LineType::kContinuousLine : LineType::kNone;
    add_lane(from, to, l);
  }
}

}  // namespace foresight::sim
