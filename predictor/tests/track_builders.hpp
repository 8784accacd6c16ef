// Builders of analytic and recorded tracks for the predictor tests, benchmark and accuracy report.
#pragma once

#include "foresight/predictor/track.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace foresight::predictor::testing {

/// n samples from t0 every dt [s] of a vehicle at speed v [m/s] along heading psi [rad].
inline Track straight_track(int n, double dt, double v, double psi, double x0 = 0.0, double y0 = 0.0,
                            double t0 = 0.0) {
  Track track;
  for (int i = 0; i < n; ++i) {
    const double tau = i * dt;
    track.push_back({t0 + tau, x0 + v * tau * std::cos(psi), y0 + v * tau * std::sin(psi), v, psi});
  }
  return track;
}

/// Constant acceleration a [m/s^2] from speed v0 [m/s] along heading psi [rad], exact positions.
inline Track constant_acceleration_track(int n, double dt, double v0, double a, double psi) {
  Track track;
  for (int i = 0; i < n; ++i) {
    const double tau = i * dt;
    const double s = v0 * tau + 0.5 * a * tau * tau;
    track.push_back({tau, s * std::cos(psi), s * std::sin(psi), v0 + a * tau, psi});
  }
  return track;
}

/// A smooth lane change (heading bump of amplitude psi_max [rad] over `duration` [s], starting at
/// `start` [s]) while speeding up at accel [m/s^2]; positions by forward Euler at dt / 20.
inline Track lane_change_track(int n, double dt, double v0, double accel, double psi_max, double start,
                               double duration) {
  auto heading = [&](double t) {
    if (t < start || t > start + duration) return 0.0;
    return psi_max * std::sin(2.0 * 3.14159265358979323846 * (t - start) / duration);
  };
  Track track;
  double x = 0.0, y = 0.0;
  const int sub = 20;
  for (int i = 0; i < n; ++i) {
    const double t = i * dt;
    track.push_back({t, x, y, v0 + accel * t, heading(t)});
    for (int k = 0; k < sub; ++k) {
      const double ts = t + k * dt / sub;
      const double v = v0 + accel * ts;
      x += v * std::cos(heading(ts)) * dt / sub;
      y += v * std::sin(heading(ts)) * dt / sub;
    }
  }
  return track;
}

/// Every vehicle's full track from a highway-env recording (shared/reference/highway_env format),
/// keeping every `stride`-th frame; crashed vehicles are cut at the crash.
inline std::vector<Track> highway_env_tracks(const std::string& path, int stride) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  const nlohmann::json doc = nlohmann::json::parse(in);
  const double dt = doc.at("dt").get<double>();
  const auto& steps = doc.at("steps");
  const size_t vehicles = steps.at(0).size();
  std::vector<Track> tracks(vehicles);
  std::vector<bool> alive(vehicles, true);
  for (size_t k = 0; k < steps.size(); k += static_cast<size_t>(stride)) {
    for (size_t i = 0; i < vehicles; ++i) {
      const auto& s = steps[k][i];
      if (!alive[i] || s.value("crashed", false)) {
        alive[i] = false;
        continue;
      }
      tracks[i].push_back({static_cast<double>(k) * dt, s.at("x").get<double>(), s.at("y").get<double>(),
                           s.at("speed").get<double>(), s.at("heading").get<double>()});
    }
  }
  return tracks;
}

}  // namespace foresight::predictor::testing
