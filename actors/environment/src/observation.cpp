#include "foresight/env/observation.hpp"

#include <algorithm>
#include <cstring>

namespace foresight::env {
using sim::Lane;
using sim::LaneKind;
using sim::LineType;
using sim::Road;
using sim::Vehicle;
using sim::VehicleKind;

namespace {

// Rasterisation in the VM's pixel frame, written here (not with OpenCV) so that it never
// allocates and its pixel rule is explicit: a pixel belongs to a shape when its centre does.
struct Frame {
  Vec2 p, dir, perp;
  double c0, r0, ppm;
  Vec2 pixel(Vec2 q) const {  // (column, row) in pixel units
    const Vec2 d = q - p;
    return {c0 + d.dot(dir) * ppm, r0 + d.dot(perp) * ppm};
  }
};

struct Plane {
  float* data;
  int width, height;
};

/// Fills a convex quadrilateral: pixels whose centre lies inside (or on an edge).
void fill_convex(Plane img, const Vec2 (&q)[4], float value) {
  double ymin = q[0].y, ymax = q[0].y;
  for (const auto& v : q) {
    ymin = std::min(ymin, v.y);
    ymax = std::max(ymax, v.y);
  }
  const int r_lo = std::max(0, static_cast<int>(std::ceil(ymin - 0.5)));
  const int r_hi = std::min(img.height - 1, static_cast<int>(std::floor(ymax - 0.5)));
  for (int r = r_lo; r <= r_hi; ++r) {
    const double y = r + 0.5;
    double xl = 1e300, xr = -1e300;
    for (int e = 0; e < 4; ++e) {
      const Vec2 a = q[e], b = q[(e + 1) % 4];
      if ((a.y <= y && y <= b.y) || (b.y <= y && y <= a.y)) {
        const double x = a.y == b.y ? std::min(a.x, b.x) : a.x + (y - a.y) * (b.x - a.x) / (b.y - a.y);
        const double x2 = a.y == b.y ? std::max(a.x, b.x) : x;
        xl = std::min(xl, x);
        xr = std::max(xr, x2);
      }
    }
    const int c_lo = std::max(0, static_cast<int>(std::ceil(xl - 0.5)));
    const int c_hi = std::min(img.width - 1, static_cast<int>(std::floor(xr - 0.5)));
    float* row = img.data + static_cast<size_t>(r) * img.width;
    for (int c = c_lo; c <= c_hi; ++c) row[c] = value;
  }
}

/// A one-pixel line: every pixel the segment passes through, sampled every half pixel.
void draw_line(Plane img, Vec2 a, Vec2 b, float value) {
  const Vec2 d = b - a;
  const int n = 1 + static_cast<int>(std::ceil(2.0 * std::max(std::abs(d.x), std::abs(d.y))));
  for (int k = 0; k <= n; ++k) {
    const Vec2 p = a + d * (static_cast<double>(k) / n);
    const int c = static_cast<int>(std::floor(p.x)), r = static_cast<int>(std::floor(p.y));
    if (c >= 0 && c < img.width && r >= 0 && r < img.height) img.data[static_cast<size_t>(r) * img.width + c] = value;
  }
}

void draw_polyline_segment(Plane img, const Frame& f, Vec2 a, Vec2 b) { draw_line(img, f.pixel(a), f.pixel(b), 1.0f); }

void draw_lane_markings(Plane img, const Frame& f, const Lane& lane, double radius) {
  // the part of the lane within `radius` of the ego (straight and sine lanes analytically, arcs
  // sampled every 2 m)
  double s0 = 0, s1 = lane.length;
  if (lane.kind != LaneKind::kCircular) {
    const double s_ego = (f.p - lane.start).dot(lane.direction);
    s0 = std::max(0.0, s_ego - radius);
    s1 = std::min(lane.length, s_ego + radius);
    if (s1 <= s0) return;
  }
  for (int side = 0; side < 2; ++side) {
    const LineType type = lane.line_types[side];
    if (type == LineType::kNone) continue;
    const double r = (side == 0 ? -0.5 : 0.5) * lane.width;
    const bool dashed = type == LineType::kStriped;
    const double step = dashed ? 3.0 : (lane.kind == LaneKind::kStraight ? s1 - s0 : 2.0);
    // dashes of 3 m every 9 m, anchored to the lane so that they do not crawl
    double s = dashed ? std::floor(s0 / 9.0) * 9.0 : s0;
    while (s < s1) {
      const double e = std::min(s + step, s1);
      const double a = std::max(s, s0);
      if (e > a) {
        const Vec2 pa = lane.position(a, r);
        if ((pa - f.p).norm() <= radius + step) draw_polyline_segment(img, f, pa, lane.position(e, r));
      }
      s += dashed ? 9.0 : step;
    }
  }
}

}  // namespace

ObservationConfig observation_preset(const std::string& name) {
  ObservationConfig c;
  c.preset = name;
  if (name == "paper") {
    c.width = 500;
    c.height = 64;
    c.pixels_per_metre = 2.0;
  } else if (name == "fast") {
    c.width = 128;
    c.height = 32;
    c.pixels_per_metre = 1.0;
  } else {
    throw std::invalid_argument("unknown observation preset '" + name + "' (paper, fast)");
  }
  return c;
}

ObservationConfig read_observation_config(ConfigSection s) {
  ObservationConfig c = observation_preset(s.choice("preset", "fast", {"paper", "fast"}));
  c.width = s.integer("width", c.width, 8, 2048);
  c.height = s.integer("height", c.height, 8, 512);
  c.pixels_per_metre = s.number("pixels_per_metre", c.pixels_per_metre, 0.1, 20);
  c.behind = s.number("behind", c.behind, 0, 1);
  c.speed_min = s.number("speed_min", c.speed_min, -100, 0);
  c.speed_max = s.number("speed_max", c.speed_max, 0.1, 100);
  c.summed = s.choice("layers", c.summed ? "summed" : "separate", {"separate", "summed"}) == "summed";
  c.perception_range = s.number("perception_range_m", "perception_range", c.perception_range, 1, 1000);
  c.cooperative = s.boolean("cooperative", c.cooperative);
  c.neighbours = s.integer("neighbours", c.neighbours, 0, 64);
  c.k_position_scale = s.number("k_position_scale", c.k_position_scale, 1, 10000);
  c.history_seconds = s.number("history_seconds", c.history_seconds, 0, 30);
  c.kinematic_rate = s.number("kinematic_rate_hz", "kinematic_rate", c.kinematic_rate, 0.5, 120);
  s.finish();
  return c;
}

void perceived_vehicles(const Road& road, const ObservationConfig& cfg, int ego, const std::vector<int>& av_indices,
                        std::vector<unsigned char>* visible) {
  const int n = road.vehicle_count();
  visible->assign(n, 0);
  const double r2 = cfg.perception_range * cfg.perception_range;
  const auto& vs = road.vehicles();
  auto mark_from = [&](int observer) {
    const Vec2 p = vs[observer].position;
    for (int k = 0; k < n; ++k) {
      if ((vs[k].position - p).squared_norm() <= r2) (*visible)[k] = 1;
    }
  };
  mark_from(ego);
  if (cfg.cooperative) {
    for (int a : av_indices) {
      if (a >= 0 && a != ego) mark_from(a);
    }
  }
}

float velocity_value(const ObservationConfig& cfg, const Vehicle& ego, const Vehicle& other) {
  const double v_long = other.speed * std::cos(other.heading - ego.heading);
  return static_cast<float>(clip(lmap(v_long - ego.speed, cfg.speed_min, cfg.speed_max, 0.0, 1.0), 0.0, 1.0));
}

void render_velocity_map(const Road& road, const ObservationConfig& cfg, int ego,
                         const std::vector<unsigned char>& visible, float* out) {
  const int w = cfg.width, h = cfg.height;
  std::memset(out, 0, cfg.frame_floats() * sizeof(float));
  const Vehicle& e = road.vehicles()[ego];
  Frame f;
  f.p = e.position;
  f.dir = e.direction();
  f.perp = {-f.dir.y, f.dir.x};
  f.c0 = w * cfg.behind;
  f.r0 = h / 2.0;
  f.ppm = cfg.pixels_per_metre;
  const double radius = std::hypot(std::max(f.c0, w - f.c0), h / 2.0) / f.ppm + 5.0;
  const size_t plane = static_cast<size_t>(w) * h;
  // With summed layers everything is drawn into one scratch plane per layer and added up.
  thread_local std::vector<float> scratch;
  float* planes[kLayerCount];
  if (cfg.summed) {
    scratch.assign(plane * kLayerCount, 0.0f);
    for (int l = 0; l < kLayerCount; ++l) planes[l] = scratch.data() + l * plane;
  } else {
    for (int l = 0; l < kLayerCount; ++l) planes[l] = out + l * plane;
  }
  {
    const auto& net = road.network();
    for (int l = 0; l < net.lane_count(); ++l) draw_lane_markings({planes[kRoadLayer], w, h}, f, net.lane_at(l), radius);
  }
  auto draw_vehicle = [&](const Vehicle& v, int layer) {
    if ((v.position - f.p).norm() > radius) return;
    const auto corners = rectangle_corners(v.position, v.length, v.width, v.heading);
    Vec2 pts[4];
    for (int k = 0; k < 4; ++k) pts[k] = f.pixel(corners[k]);
    fill_convex({planes[layer], w, h}, pts, velocity_value(cfg, e, v));
  };
  for (const auto& o : road.objects()) draw_vehicle(o, kHvLayer);
  const auto& vs = road.vehicles();
  for (int k = 0; k < road.vehicle_count(); ++k) {
    if (!visible[k] && k != ego) continue;
    const Vehicle& v = vs[k];
    const int layer = v.kind == VehicleKind::kControlled ? kAvLayer : v.is_mission ? kMissionLayer : kHvLayer;
    draw_vehicle(v, layer);
  }
  if (cfg.summed) {
    for (size_t i = 0; i < plane; ++i) {
      out[i] = planes[0][i] + planes[1][i] + planes[2][i] + planes[3][i];
    }
  }
}

void k_row(const ObservationConfig& cfg, Vec2 ego_position, double ego_heading, Vec2 position, double speed,
           double heading, float* out) {
  const Vec2 dir{std::cos(ego_heading), std::sin(ego_heading)}, perp{-dir.y, dir.x};
  const Vec2 d = position - ego_position;
  out[0] = 1.0f;
  // "+ 0.0f" turns -0 into 0 (the ego row is exactly zero)
  out[1] = static_cast<float>(d.dot(dir) / cfg.k_position_scale) + 0.0f;
  out[2] = static_cast<float>(d.dot(perp) / cfg.k_position_scale) + 0.0f;
  out[3] = static_cast<float>(speed / Vehicle::kMaxSpeed);
  out[4] = static_cast<float>(wrap_to_pi(heading - ego_heading) / kPi) + 0.0f;
}

void kinematic_matrix(const Road& road, const ObservationConfig& cfg, int ego, const std::vector<unsigned char>& visible,
                      float* out, int* row_ids) {
  const int rows = cfg.k_rows();
  std::fill(out, out + rows * ObservationConfig::kColumns, 0.0f);
  if (row_ids) std::fill(row_ids, row_ids + rows, -1);
  const auto& vs = road.vehicles();
  const Vehicle& e = vs[ego];
  auto write = [&](int row, const Vehicle& v) {
    k_row(cfg, e.position, e.heading, v.position, v.speed, v.heading, out + row * ObservationConfig::kColumns);
    if (row_ids) row_ids[row] = v.id;
  };
  write(0, e);
  // nearest perceived vehicles: partial selection over (distance, index) pairs on the stack
  thread_local std::vector<std::pair<double, int>> near;
  near.clear();
  for (int k = 0; k < road.vehicle_count(); ++k) {
    if (k == ego || !visible[k]) continue;
    near.emplace_back((vs[k].position - e.position).squared_norm(), k);
  }
  const int n = std::min<int>(cfg.neighbours, static_cast<int>(near.size()));
  std::partial_sort(near.begin(), near.begin() + n, near.end());
  for (int r = 0; r < n; ++r) write(1 + r, vs[near[r].second]);
}

}  // namespace foresight::env
