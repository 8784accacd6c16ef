#include "foresight/predictor/look_ahead.hpp"

#include "foresight/predictor/env_tracks.hpp"
#include "foresight/common/log.hpp"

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

KinematicState lerp_state(const KinematicState& a, const KinematicState& b, double t) {
  const double u = (t - a.t) / (b.t - a.t);
  return {t, a.x + u * (b.x - a.x), a.y + u * (b.y - a.y), a.v + u * (b.v - a.v),
          a.psi + u * wrap_to_pi(b.psi - a.psi)};
}

KinematicState constant_velocity(const KinematicState& a, double t) {
  const double d = a.v * (t - a.t);
  return {t, a.x + d * std::cos(a.psi), a.y + d * std::sin(a.psi), a.v, a.psi};
}

class ChainLookAhead : public LookAhead {
 public:
  explicit ChainLookAhead(const std::vector<ChainPrediction>* predictions) : predictions_(predictions) {}
  ~ChainLookAhead() override {
    // where the predicted rows came from (FORESIGHT_LOG=debug): the GP's futures or constant speed
    if (log::threshold() == log::Level::kDebug)
      log::write(log::Level::kDebug, "look-ahead hpn-gp: vehicle rows predicted from the GP's futures " + std::to_string(rows_gp_) +
                                         ", at constant speed " + std::to_string(rows_cv_));
  }
  const char* name() const override { return "hpn-gp"; }

  void predict(const env::MultiAgentEnv& env, int agent, const std::vector<double>& times,
               std::vector<PerceivedFuture>* out) override {
    const double now = env.simulation().time();
    if (agent < 0 || agent >= static_cast<int>(predictions_->size()) || (*predictions_)[agent].time != now) {
      throw std::logic_error("look-ahead hpn-gp: no prediction chain of agent " + std::to_string(agent) +
                             " at t = " + std::to_string(now) + " s (run the chain before the prioritizer)");
    }
    double previous = now;
    for (double t : times) {
      if (!(t > previous)) throw std::invalid_argument("look-ahead: times must increase after now");
      previous = t;
    }
    const ChainPrediction& p = (*predictions_)[agent];
    const env::ObservationConfig& oc = env.config().observation;
    const sim::Road& road = env.simulation().road();
    const int rows = oc.k_rows();
    const int* ids = env.k_row_ids(agent);
    size_t used = 0;
    for (int r = 1; r < rows; ++r) {
      if (ids[r] < 0) continue;
      const int index = road.index_of_id(ids[r]);
      if (index < 0) continue;
      const sim::Vehicle& v = road.vehicles()[static_cast<size_t>(index)];
      if (out->size() <= used) out->resize(used + 1);
      PerceivedFuture& f = (*out)[used++];
      f.vehicle_id = ids[r];
      f.length = v.length;
      f.width = v.width;
      // the chain's states of this row at t + m * interval
      const KinematicState current{now, v.position.x, v.position.y, v.speed, v.heading};
      chain_.resize(static_cast<size_t>(p.steps));
      const bool gp_row = static_cast<size_t>(r) < p.rows.size() && p.rows[r].vehicle_id == ids[r] &&
                          p.rows[r].states.size() == static_cast<size_t>(p.steps);
      ++(gp_row ? rows_gp_ : rows_cv_);
      // a row without the GP's future (its track has fewer than 2 samples: just after a reset, when
      // the HPN's input window is the reset frame repeated and its K' row is out of what it learned)
      // moves at constant speed, as in every look-ahead (LookAhead::predict). Reading the HPN's row
      // there instead made a trained HPN's first decisions of an episode unsafe: on the exit,
      // always-IDLE under it crashed in 80 % of 20 episodes, 30 % with constant speed there.
      for (int m = 0; m < p.steps; ++m) {
        const double tm = now + (m + 1) * p.interval;
        chain_[m] = gp_row ? p.rows[r].states[m] : constant_velocity(current, tm);
        chain_[m].t = tm;
      }
      f.states.resize(times.size());
      for (size_t k = 0; k < times.size(); ++k) {
        const double t = times[k];
        const KinematicState* before = &current;
        size_t m = 0;
        while (m < chain_.size() && chain_[m].t < t) before = &chain_[m++];
        f.states[k] = m < chain_.size() ? lerp_state(*before, chain_[m], t) : constant_velocity(*before, t);
      }
    }
    out->resize(used);
  }

 private:
  const std::vector<ChainPrediction>* predictions_;
  Track chain_;
  uint64_t rows_gp_ = 0, rows_cv_ = 0;
};

/// Whether `method` names a union "A+B" of two different look-aheads (one '+'), and its parts.
bool union_parts(const std::string& method, std::string* a, std::string* b) {
  const size_t plus = method.find('+');
  if (plus == std::string::npos || method.find('+', plus + 1) != std::string::npos) return false;
  *a = method.substr(0, plus);
  *b = method.substr(plus + 1);
  return *a != *b;
}

}  // namespace

namespace {

/// "A+B": every vehicle as each of two look-aheads predicts it, both futures side by side, so the
/// prioritizer's time to collision is the smaller of the two predictions' (an action is safe only
/// if it is safe under both).
class UnionLookAhead final : public LookAhead {
 public:
  UnionLookAhead(std::string name, std::unique_ptr<LookAhead> a, std::unique_ptr<LookAhead> b)
      : name_(std::move(name)), a_(std::move(a)), b_(std::move(b)) {}
  const char* name() const override { return name_.c_str(); }
  void predict(const env::MultiAgentEnv& env, int agent, const std::vector<double>& times,
               std::vector<PerceivedFuture>* out) override {
    a_->predict(env, agent, times, out);
    b_->predict(env, agent, times, &second_);
    out->insert(out->end(), second_.begin(), second_.end());
  }

 private:
  std::string name_;
  std::unique_ptr<LookAhead> a_, b_;
  std::vector<PerceivedFuture> second_;
};

}  // namespace

std::unique_ptr<LookAhead> make_chain_look_ahead(const std::vector<ChainPrediction>* predictions) {
  if (predictions == nullptr) throw std::invalid_argument("look-ahead hpn-gp: no chain output to read");
  return std::make_unique<ChainLookAhead>(predictions);
}

const std::vector<std::string>& look_ahead_names() {
  static const std::vector<std::string> names{"cs", "gp-indirect", "hpn-gp", "hpn-gp+gp-indirect"};
  return names;
}

bool look_ahead_reads_chain(const std::string& method) {
  std::string a, b;
  return method == "hpn-gp" || (union_parts(method, &a, &b) && (a == "hpn-gp" || b == "hpn-gp"));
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

std::unique_ptr<LookAhead> make_look_ahead(const std::string& method, const PredictorOptions& options,
                                           const std::vector<ChainPrediction>* chain) {
  if (method == "cs") return std::make_unique<KinematicLookAhead>(method, make_kinematic_predictor("cs"), false);
  if (method == "gp-indirect") {
    return std::make_unique<KinematicLookAhead>(method, make_kinematic_predictor("gp-indirect", options), true);
  }
  if (std::string a, b; union_parts(method, &a, &b))  // "A+B", e.g. "hpn-gp+gp-indirect"
    return std::make_unique<UnionLookAhead>(method, make_look_ahead(a, options, chain), make_look_ahead(b, options, chain));
  if (method == "hpn-gp") {
    if (chain != nullptr) return make_chain_look_ahead(chain);
    throw std::invalid_argument("look-ahead 'hpn-gp' reads the HPN chain's output: it needs the chain (the config's prediction section enabled)");
  }
  std::string known;
  for (const auto& n : look_ahead_names()) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument("unknown look-ahead '" + method + "' (known: " + known + ")");
}

}  // namespace foresight::predictor
