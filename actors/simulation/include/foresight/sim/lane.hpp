// Lane geometry of the simulator: straight, sinusoidal and circular lanes with the local
// (longitudinal s, lateral r) frame of highway-env v1.7.1. A lane is a plain value; the kind is a
// tag rather than a virtual class so lanes sit contiguously and calls inline on the hot path.
#pragma once

#include "foresight/common/geometry.hpp"

namespace foresight::sim {

enum class LineType { kNone = 0, kStriped = 1, kContinuous = 2, kContinuousLine = 3 };
enum class LaneKind { kStraight, kSine, kCircular };

struct LaneCoords {
  double s = 0.0;  ///< longitudinal position along the lane [m]
  double r = 0.0;  ///< lateral offset, positive to the lane's left in highway-env's frame [m]
};

struct Lane {
  static constexpr double kDefaultWidth = 4.0;   // [m]
  static constexpr double kVehicleLength = 5.0;  // [m] margin used by on_lane/after_end

  LaneKind kind = LaneKind::kStraight;
  double width = kDefaultWidth;  // [m]
  double length = 0.0;           // [m]
  double speed_limit = 20.0;     // [m/s]
  int priority = 0;
  bool forbidden = false;  ///< other vehicles may not change lane into it
  bool conflict_area = false;  ///< inside a junction (used only by RoadRules::committed_keep_going)
  LineType line_types[2] = {LineType::kStriped, LineType::kStriped};

  // straight and sine
  Vec2 start, end, direction, direction_lateral;
  double heading = 0.0;  // [rad]
  // sine
  double amplitude = 0.0, pulsation = 0.0, phase = 0.0;
  // circular
  Vec2 center;
  double radius = 0.0, start_phase = 0.0, end_phase = 0.0;
  double turn = 1.0;  ///< +1 clockwise (highway-env's convention), -1 counter-clockwise

  static Lane straight(Vec2 start, Vec2 end, double width = kDefaultWidth, double speed_limit = 20.0);
  static Lane sine(Vec2 start, Vec2 end, double amplitude, double pulsation, double phase,
                   double width = kDefaultWidth, double speed_limit = 20.0);
  static Lane circular(Vec2 center, double radius, double start_phase, double end_phase, bool clockwise = true,
                       double width = kDefaultWidth, double speed_limit = 20.0);

  Vec2 position(double s, double r) const;
  double heading_at(double s) const;
  double width_at(double /*s*/) const { return width; }
  LaneCoords local_coordinates(Vec2 p) const;

  bool on_lane(LaneCoords c, double margin = 0.0) const {
    return std::abs(c.r) <= width_at(c.s) / 2.0 + margin && -kVehicleLength <= c.s && c.s < length + kVehicleLength;
  }
  bool on_lane(Vec2 p, double margin = 0.0) const { return on_lane(local_coordinates(p), margin); }
  bool is_reachable_from(Vec2 p) const {
    if (forbidden) return false;
    const auto c = local_coordinates(p);
    return std::abs(c.r) <= 2.0 * width_at(c.s) && 0.0 <= c.s && c.s < length + kVehicleLength;
  }
  bool after_end(Vec2 p) const { return local_coordinates(p).s > length - kVehicleLength / 2.0; }
  /// L1 distance from a position to the lane [m].
  double distance(Vec2 p) const {
    const auto c = local_coordinates(p);
    return std::abs(c.r) + std::max(c.s - length, 0.0) + std::max(0.0 - c.s, 0.0);
  }
  /// Distance plus heading_weight * |heading difference| (the lane-index rule).
  double distance_with_heading(Vec2 p, double h, double heading_weight = 1.0) const {
    const auto c = local_coordinates(p);
    const double angle = std::abs(local_angle(h, c.s));
    return std::abs(c.r) + std::max(c.s - length, 0.0) + std::max(0.0 - c.s, 0.0) + heading_weight * angle;
  }
  double local_angle(double h, double s) const { return wrap_to_pi(h - heading_at(s)); }
};

inline Vec2 Lane::position(double s, double r) const {
  switch (kind) {
    case LaneKind::kStraight:
      return start + direction * s + direction_lateral * r;
    case LaneKind::kSine: {
      const double rr = r + amplitude * std::sin(pulsation * s + phase);
      return start + direction * s + direction_lateral * rr;
    }
    case LaneKind::kCircular: {
      const double phi = turn * s / radius + start_phase;
      return center + Vec2{std::cos(phi), std::sin(phi)} * (radius - r * turn);
    }
  }
  return {};
}

inline double Lane::heading_at(double s) const {
  switch (kind) {
    case LaneKind::kStraight:
      return heading;
    case LaneKind::kSine:
      return heading + std::atan(amplitude * pulsation * std::cos(pulsation * s + phase));
    case LaneKind::kCircular:
      return turn * s / radius + start_phase + kPi / 2.0 * turn;
  }
  return 0.0;
}

inline LaneCoords Lane::local_coordinates(Vec2 p) const {
  switch (kind) {
    case LaneKind::kStraight: {
      const Vec2 d = p - start;
      return {d.dot(direction), d.dot(direction_lateral)};
    }
    case LaneKind::kSine: {
      const Vec2 d = p - start;
      const double s = d.dot(direction);
      return {s, d.dot(direction_lateral) - amplitude * std::sin(pulsation * s + phase)};
    }
    case LaneKind::kCircular: {
      const Vec2 d = p - center;
      double phi = std::atan2(d.y, d.x);
      phi = start_phase + wrap_to_pi(phi - start_phase);
      const double rr = d.norm();
      return {turn * (phi - start_phase) * radius, turn * (radius - rr)};
    }
  }
  return {};
}

}  // namespace foresight::sim
