#include "foresight/predictor/look_ahead.hpp"

#include "foresight/predictor/env_tracks.hpp"

#include <cmath>
#include <stdexcept>

namespace foresight::predictor {

LookAhead::~LookAhead() = default;

namespace {

/// Any KinematicPredictor over the env's tracks; `substeps` for integrating predictors.
class KinematicLookAhead : public LookAhead {
 public:
  KinematicLookAhead(std::string name, std::unique_ptr<KinematicPredictor> predictor, bool substeps)
      : name_(std::move(name)), predictor_(std::move(predictor)), substeps_(substeps) {}
  const char* name() const override { return name_.c_str(); }

  void predict(const env::MultiAgentEnv& env, int agent, const std::vector<double>& times,
               std::vector<PerceivedFuture>* out) override {
    if (agent < 0 || agent >= env.agent_count()) {
      throw std::invalid_argument("look-ahead: agent " + std::to_string(agent) + " out of range (the environment has " +
                                  std::to_string(env.agent_count()) + " agents)");
    }
    const double now = env.simulation().time();
    double previous = now;
    for (double t : times) {
      if (!(t > previous)) throw std::invalid_argument("look-ahead: times must increase after now");
      previous = t;
    }
    const sim::Road& road = env.simulation().road();
    const int rows = env.config().observation.k_rows();
    const int* ids = env.k_row_ids(agent);
    size_t used = 0;
    for (int r = 1; r < rows; ++r) {
      if (ids[r] < 0) continue;
      const int index = road.index_of_id(ids[r]);
      if (index < 0) continue;  // left the road since the observation (cannot happen between steps)
      const sim::Vehicle& v = road.vehicles()[static_cast<size_t>(index)];
      if (out->size() <= used) out->resize(used + 1);
      PerceivedFuture& f = (*out)[used++];
      f.vehicle_id = ids[r];
      f.length = v.length;
      f.width = v.width;
      if (reader_.read(env, ids[r], &track_) >= 2) {
        predict_at(*predictor_, track_, times, substeps_, &f.states, &fine_);
      } else {  // constant speed from the current state
        f.states.resize(times.size());
        const double c = std::cos(v.heading), s = std::sin(v.heading);
        for (size_t k = 0; k < times.size(); ++k) {
          const double d = v.speed * (times[k] - now);
          f.states[k] = {times[k], v.position.x + d * c, v.position.y + d * s, v.speed, v.heading};
        }
      }
    }
    out->resize(used);
  }

 private:
  std::string name_;
  std::unique_ptr<KinematicPredictor> predictor_;
  bool substeps_;
  EnvTrackReader reader_;
  Track track_;
  std::vector<double> fine_;
};

}  // namespace

const std::vector<std::string>& look_ahead_names() {
  static const std::vector<std::string> names{"cs", "gp-indirect"};
  return names;
}

PredictorOptions default_look_ahead_options() {
  PredictorOptions o;
  // foresight-predict fit-gp --vehicles all over 40,259 11-sample windows (2 s at 5 Hz) of 60
  // mixed-behaviour episodes of each scenario (predictor/config/look_ahead_gp.json, docs/safety.md).
  GpHyperparameters speed;
  speed.linear_variance = 0.2078;
  speed.signal_variance = 1.511;
  speed.length_scale = 0.5356;
  speed.noise_variance = 0.007442;
  GpHyperparameters heading;
  heading.linear_variance = 1e-5;  // the fit's lower bound: no linear trend in heading
  heading.signal_variance = 0.5823;
  heading.length_scale = 0.3760;
  heading.noise_variance = 0.02819;
  o.speed = speed;
  o.heading = heading;
  return o;
}

std::unique_ptr<LookAhead> make_look_ahead(const std::string& method, const PredictorOptions& options) {
  if (method == "cs") return std::make_unique<KinematicLookAhead>(method, make_kinematic_predictor("cs"), false);
  if (method == "gp-indirect") {
    return std::make_unique<KinematicLookAhead>(method, make_kinematic_predictor("gp-indirect", options), true);
  }
  std::string known;
  for (const auto& n : look_ahead_names()) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument("unknown look-ahead '" + method + "' (known: " + known + ")");
}

}  // namespace foresight::predictor
