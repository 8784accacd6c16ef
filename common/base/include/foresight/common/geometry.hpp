// Geometry helpers shared by the simulator and observation code: a 2D vector, the angle and
// modulo conventions of highway-env (Python semantics), and the separating-axis test used for
// collisions. Everything is header-only and allocation-free because it sits on the hot path.
#pragma once

#include <array>
#include <cmath>
#include <limits>

namespace foresight {

constexpr double kPi = 3.14159265358979323846;

struct Vec2 {
  double x = 0.0;
  double y = 0.0;

  Vec2 operator+(Vec2 o) const { return {x + o.x, y + o.y}; }
  Vec2 operator-(Vec2 o) const { return {x - o.x, y - o.y}; }
  Vec2 operator*(double s) const { return {x * s, y * s}; }
  Vec2 operator/(double s) const { return {x / s, y / s}; }
  Vec2 operator-() const { return {-x, -y}; }
  Vec2& operator+=(Vec2 o) {
    x += o.x;
    y += o.y;
    return *this;
  }
  double dot(Vec2 o) const { return x * o.x + y * o.y; }
  double norm() const { return std::sqrt(x * x + y * y); }
  double squared_norm() const { return x * x + y * y; }
};

/// Python's float modulo: the result has the sign of the divisor (highway-env relies on it).
inline double py_mod(double a, double b) {
  double r = std::fmod(a, b);
  if (r != 0.0 && ((r < 0.0) != (b < 0.0))) r += b;
  return r;
}

/// Wraps an angle to [-pi, pi) exactly as highway-env's utils.wrap_to_pi.
inline double wrap_to_pi(double x) { return py_mod(x + kPi, 2.0 * kPi) - kPi; }

/// Keeps a divisor away from zero, preserving its sign (highway-env's utils.not_zero).
inline double not_zero(double x, double eps = 1e-2) {
  if (std::abs(x) > eps) return x;
  return x >= 0.0 ? eps : -eps;
}

inline double clip(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

/// Linear map of v from [x0, x1] to [y0, y1].
inline double lmap(double v, double x0, double x1, double y0, double y1) {
  return y0 + (v - x0) * (y1 - y0) / (x1 - x0);
}

/// Corners of an oriented rectangle, in the order highway-env's RoadObject.polygon() uses:
/// (-l/2,-w/2), (-l/2,+w/2), (+l/2,+w/2), (+l/2,-w/2), rotated by heading about the centre.
inline std::array<Vec2, 4> rectangle_corners(Vec2 centre, double length, double width, Vec2 direction) {
  const double c = direction.x, s = direction.y;
  const double hl = length / 2.0, hw = width / 2.0;
  const double local[4][2] = {{-hl, -hw}, {-hl, hw}, {hl, hw}, {hl, -hw}};
  std::array<Vec2, 4> out;
  for (int i = 0; i < 4; ++i) {
    out[i] = {c * local[i][0] - s * local[i][1] + centre.x, s * local[i][0] + c * local[i][1] + centre.y};
  }
  return out;
}
inline std::array<Vec2, 4> rectangle_corners(Vec2 centre, double length, double width, double heading) {
  return rectangle_corners(centre, length, width, Vec2{std::cos(heading), std::sin(heading)});
}

struct PolygonContact {
  bool intersecting = false;    ///< the rectangles overlap now
  bool will_intersect = false;  ///< they overlap after the relative displacement
  Vec2 translation;             ///< minimum translation that separates them (valid if will_intersect)
};

/// Separating-axis test of two convex quadrilaterals with a displacement of `a` relative to `b`
/// (highway-env's utils.are_polygons_intersecting, including its choice of translation axis).
inline PolygonContact polygons_intersect(const std::array<Vec2, 4>& a, const std::array<Vec2, 4>& b,
                                         Vec2 displacement_a, Vec2 displacement_b) {
  PolygonContact out{true, true, {}};
  double min_distance = std::numeric_limits<double>::infinity();
  Vec2 axis{};
  const Vec2 centre_diff = (a[0] + a[1] + a[2] + a[3]) * 0.25 - (b[0] + b[1] + b[2] + b[3]) * 0.25;
  const Vec2 rel = displacement_a - displacement_b;
  const std::array<Vec2, 4>* polys[2] = {&a, &b};
  for (const auto* poly : polys) {
    for (int e = 0; e < 4; ++e) {
      const Vec2 p1 = (*poly)[e];
      const Vec2 p2 = (*poly)[(e + 1) % 4];
      Vec2 normal{-p2.y + p1.y, p2.x - p1.x};
      normal = normal / normal.norm();
      double min_a = std::numeric_limits<double>::infinity(), max_a = -min_a;
      double min_b = min_a, max_b = -min_a;
      for (int k = 0; k < 4; ++k) {
        const double pa = a[k].dot(normal), pb = b[k].dot(normal);
        min_a = pa < min_a ? pa : min_a;
        max_a = pa > max_a ? pa : max_a;
        min_b = pb < min_b ? pb : min_b;
        max_b = pb > max_b ? pb : max_b;
      }
      auto interval_distance = [](double lo_a, double hi_a, double lo_b, double hi_b) {
        return lo_a < lo_b ? lo_b - hi_a : lo_a - hi_b;
      };
      if (interval_distance(min_a, max_a, min_b, max_b) > 0) out.intersecting = false;
      const double vp = normal.dot(rel);
      if (vp < 0) {
        min_a += vp;
      } else {
        max_a += vp;
      }
      const double distance = interval_distance(min_a, max_a, min_b, max_b);
      if (distance > 0) out.will_intersect = false;
      if (!out.intersecting && !out.will_intersect) return out;
      if (std::abs(distance) < min_distance) {
        min_distance = std::abs(distance);
        axis = centre_diff.dot(normal) > 0 ? normal : -normal;
      }
    }
  }
  if (out.will_intersect) out.translation = axis * min_distance;
  return out;
}

}  // namespace foresight
