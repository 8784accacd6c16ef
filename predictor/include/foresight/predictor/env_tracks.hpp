// Vehicle tracks out of a live MultiAgentEnv, and predictions of them at arbitrary times: the
// shared part of the chain's GP correction (k_correction.hpp) and the safety prioritizer's
// look-ahead (look_ahead.hpp). Library foresight_predict_data.
#pragma once

#include "foresight/env/env.hpp"
#include "foresight/predictor/kinematic_predictor.hpp"
#include "foresight/predictor/track.hpp"

#include <vector>

namespace foresight::predictor {

/// Reads env.kinematic_track() (oldest first, the last sample = the latest frame) into Tracks,
/// reusing its buffers: once warm, read() does not allocate.
class EnvTrackReader {
 public:
  /// Writes vehicle `vehicle_id`'s history into *track and returns its size (0 for an unknown id).
  int read(const env::MultiAgentEnv& env, int vehicle_id, Track* track);

 private:
  std::vector<env::KinematicSample> samples_;
};

/// Predicts `track` (>= 2 samples) at `times` (increasing, after its last sample) into *out (one
/// state per time). With `substeps`, the predictor is also asked at the track's own sampling
/// interval in between (each gap from the previous time, the first from the last sample, is cut
/// into max(1, round(gap / interval)) equal parts), so that a forward-Euler predictor
/// (GP-indirect) integrates in steps of the recorded interval instead of the requested spacing
/// (1 s at the default policy rate); only the states at `times` are kept. `fine` is scratch.
void predict_at(KinematicPredictor& predictor, const Track& track, const std::vector<double>& times, bool substeps,
                Track* out, std::vector<double>* fine);

}  // namespace foresight::predictor
