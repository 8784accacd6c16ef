#include "foresight/predictor/env_tracks.hpp"

#include <algorithm>
#include <cmath>

namespace foresight::predictor {

int EnvTrackReader::read(const env::MultiAgentEnv& env, int vehicle_id, Track* track) {
  const env::EnvConfig& ec = env.config();
  // The kinematic history holds at most history_seconds at no more than the simulation rate.
  const int capacity =
      2 + static_cast<int>(std::ceil(ec.observation.history_seconds * ec.scenario.simulation_frequency));
  if (samples_.size() < static_cast<size_t>(capacity)) samples_.resize(static_cast<size_t>(capacity));
  const int count = env.kinematic_track(vehicle_id, samples_.data(), capacity);
  track->resize(static_cast<size_t>(count));
  for (int i = 0; i < count; ++i) {
    const env::KinematicSample& s = samples_[static_cast<size_t>(i)];
    (*track)[static_cast<size_t>(i)] = KinematicState{s.t, s.x, s.y, s.v, s.psi};
  }
  return count;
}

void predict_at(KinematicPredictor& predictor, const Track& track, const std::vector<double>& times, bool substeps,
                Track* out, std::vector<double>* fine) {
  const size_t n = track.size();
  const double dt = n < 2 ? 0.0 : (track.back().t - track.front().t) / static_cast<double>(n - 1);
  if (!substeps || !(dt > 0)) {
    *out = predictor.predict(track, times);  // throws for fewer than 2 samples
    return;
  }
  fine->clear();
  double previous = track.back().t;
  for (double t : times) {
    const int parts = std::max(1, static_cast<int>(std::lround((t - previous) / dt)));
    for (int i = 1; i < parts; ++i) fine->push_back(previous + (t - previous) * i / parts);
    fine->push_back(t);  // exactly the requested time
    previous = t;
  }
  const Track predicted = predictor.predict(track, *fine);
  out->resize(times.size());
  size_t j = 0;
  for (size_t k = 0; k < times.size(); ++k) {
    while ((*fine)[j] != times[k]) ++j;
    (*out)[k] = predicted[j];
  }
}

}  // namespace foresight::predictor
