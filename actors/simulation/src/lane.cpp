#include "foresight/sim/lane.hpp"

namespace foresight::sim {

Lane Lane::straight(Vec2 start, Vec2 end, double width, double speed_limit) {
  Lane l;
  l.kind = LaneKind::kStraight;
  l.start = start;
  l.end = end;
  l.width = width;
  l.speed_limit = speed_limit;
  l.heading = std::atan2(end.y - start.y, end.x - start.x);
  l.length = (end - start).norm();
  l.direction = (end - start) / l.length;
  l.direction_lateral = {-l.direction.y, l.direction.x};
  return l;
}

Lane Lane::sine(Vec2 start, Vec2 end, double amplitude, double pulsation, double phase, double width,
                double speed_limit) {
  Lane l = straight(start, end, width, speed_limit);
  l.kind = LaneKind::kSine;
  l.amplitude = amplitude;
  l.pulsation = pulsation;
  l.phase = phase;
  return l;
}

Lane Lane::circular(Vec2 center, double radius, double start_phase, double end_phase, bool clockwise, double width,
                    double speed_limit) {
  Lane l;
  l.kind = LaneKind::kCircular;
  l.center = center;
  l.radius = radius;
  l.start_phase = start_phase;
  l.end_phase = end_phase;
  l.turn = clockwise ? 1.0 : -1.0;
  l.width = width;
  l.speed_limit = speed_limit;
  l.length = radius * (end_phase - start_phase) * l.turn;
  return l;
}

}  // namespace foresight::sim
