// Time to collision (TTC) of two oriented boxes, the safety prioritizer's per-step measure (paper
// Algorithm 2, "compute ttc between I_i and c using x, y, v, psi"). Each box moves at its current
// velocity vector v (cos psi, sin psi) with its heading held; TTC is the first time tau >= 0 at
// which the boxes overlap. Separating-axis test on the 4 box axes (each box's heading and its
// normal): along an axis n the gap between the projected intervals changes linearly,
//   d(tau) = (c_b - c_a).n + (u_b - u_a).n tau,   overlap on n  <=>  |d(tau)| < r_a + r_b,
// with r the projected half-extent (l/2 |dir.n| + w/2 |normal.n|), which gives an entry and an
// exit time per axis (all time if the relative speed along n is 0 and the intervals overlap, never
// if they do not). The boxes overlap while they overlap on every axis: TTC = max of the entries if
// that is <= the min of the exits and the exit is >= 0 (0 if they overlap now), +infinity
// otherwise. So TTC is "the time until the gap closes at the current closing speed, infinite when
// opening", and lateral overlap is judged exactly by the box projections: a vehicle in the next lane
// that keeps its lateral offset never collides, one that drifts towards the ego does when its box
// reaches the ego's. `lateral_margin` [m] widens both boxes (half of it on each side of each box),
// so that two parallel vehicles count as laterally overlapping when their gap is below it.
#pragma once

#include <limits>

namespace foresight::safety {

/// One vehicle at one instant (world frame).
struct BoxState {
  double x = 0, y = 0;           ///< centre [m]
  double psi = 0;                ///< heading [rad]
  double v = 0;                  ///< speed along the heading [m/s]
  double length = 5, width = 2;  ///< [m]
};

constexpr double kNoCollision = std::numeric_limits<double>::infinity();

/// TTC [s] of `a` and `b` under constant velocity, 0 if they overlap now, kNoCollision if they
/// never touch. `lateral_margin` >= 0 [m], see above.
double time_to_collision(const BoxState& a, const BoxState& b, double lateral_margin = 0.0);

}  // namespace foresight::safety
