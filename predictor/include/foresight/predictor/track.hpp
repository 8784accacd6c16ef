// One vehicle's kinematic track as plain data, and its CSV form `t,x,y,v,psi` (one row per
// sample, uniformly sampled, SI units). Reading validates everything a predictor assumes; a bad
// file is a TrackError "FILE:LINE: problem" that names the offending line and cell.
#pragma once

#include <iosfwd>
#include <stdexcept>
#include <string>
#include <vector>

namespace foresight::predictor {

struct KinematicState {
  double t = 0.0;    ///< time [s]
  double x = 0.0;    ///< longitudinal position, world frame [m]
  double y = 0.0;    ///< lateral position, world frame [m]
  double v = 0.0;    ///< speed along the heading [m/s]
  double psi = 0.0;  ///< heading, counter-clockwise from +x [rad]
};

using Track = std::vector<KinematicState>;

class TrackError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

constexpr int kMinTrackRows = 3;
constexpr double kUniformTolerance = 1e-6;  ///< allowed |dt_i - dt| / dt [-]

/// Parses a track CSV; `name` is the file name used in messages. Enforces the exact header
/// `t,x,y,v,psi`, 5 finite numeric cells per row, at least kMinTrackRows rows and strictly
/// increasing, uniform times. Blank lines are ignored.
Track parse_track_csv(std::istream& in, const std::string& name);
/// Opens and parses `path`; an unreadable file is a TrackError too.
Track read_track_csv(const std::string& path);
void write_track_csv(std::ostream& out, const Track& track);
/// Writes `path` (throws TrackError if it cannot be written).
void write_track_csv(const std::string& path, const Track& track);

/// Sampling interval of a uniformly sampled track [s] ((t_last - t_first) / (n - 1)).
double sampling_interval(const Track& track);

/// The most prediction times horizon_times() returns.
inline constexpr int kMaxHorizonSteps = 100000;

/// The times after the last sample at the track's sampling interval up to `horizon` [s]:
/// t_last + k dt for k = 1 .. floor(horizon / dt). Throws std::invalid_argument if horizon <= 0,
/// shorter than one interval, or more than kMaxHorizonSteps intervals.
std::vector<double> horizon_times(const Track& track, double horizon);

/// A training or evaluation example cut from a longer track: `history` observed samples followed
/// by the `future` samples to predict (same sampling interval, future[0] one interval after
/// history.back()).
struct TrackWindow {
  Track history;
  Track future;
};

/// Every window of `history` + `future` consecutive samples of each track, starting every
/// `stride` samples (tracks too short give none). Throws std::invalid_argument if history < 2,
/// future < 1 or stride < 1.
std::vector<TrackWindow> make_track_windows(const std::vector<Track>& tracks, int history, int future, int stride);

/// Indirect rows: speed v[k] [m/s] and heading psi[k] [rad] at times[k] as given, positions by
/// forward Euler from `last` (the last observation): x_k = x_{k-1} + v_{k-1} cos(psi_{k-1}) (t_k - t_{k-1}),
/// y likewise, with row -1 = `last` (the update highway-env's vehicles use). Shared by GP-indirect,
/// the LSTM/AE indirect nets and eval's diagnostic variants.
Track integrate_forward_euler(const KinematicState& last, const std::vector<double>& times, const double* v,
                              const double* psi);

}  // namespace foresight::predictor
