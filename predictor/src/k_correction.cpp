#include "foresight/predictor/k_correction.hpp"

#include "foresight/predictor/env_tracks.hpp"
#include "foresight/predictor/gp_predictor.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace foresight::predictor {

namespace {

constexpr int kColumns = env::ObservationConfig::kColumns;
static_assert(kColumns == 5, "KCorrection stores 5 K columns per row");

}  // namespace

void k_row_from_states(const env::ObservationConfig& cfg, const KinematicState& ego, const KinematicState& other,
                       float* out) {
  env::k_row(cfg, Vec2{ego.x, ego.y}, ego.psi, Vec2{other.x, other.y}, other.v, other.psi, out);
}

KCorrection k_correction_from_futures(const env::ObservationConfig& cfg, const std::vector<RowFuture>& rows, int steps) {
  const std::string where = "K correction: ";
  if (steps < 1) throw std::invalid_argument(where + "steps must be at least 1, got " + std::to_string(steps));
  const int n = cfg.k_rows();
  if (static_cast<int>(rows.size()) != n) {
    throw std::invalid_argument(where + std::to_string(rows.size()) + " rows given, the observation's K has " +
                                std::to_string(n));
  }
  if (rows[0].vehicle_id < 0) throw std::invalid_argument(where + "row 0 (the ego) cannot be a padding row");
  for (int r = 0; r < n; ++r) {
    const size_t m = rows[r].states.size();
    if (m != 0 && m != static_cast<size_t>(steps)) {
      throw std::invalid_argument(where + "row " + std::to_string(r) + " has " + std::to_string(m) +
                                  " predicted states, expected 0 or " + std::to_string(steps));
    }
  }
  KCorrection c;
  c.steps = steps;
  c.rows = n;
  c.k.assign(static_cast<size_t>(steps) * n * kColumns, 0.0f);
  c.mask.assign(static_cast<size_t>(steps) * n, 0);
  const Track& ego = rows[0].states;
  if (ego.empty()) return c;  // no predicted ego pose: nothing can be expressed in its frame
  for (int m = 0; m < steps; ++m) {
    for (int r = 0; r < n; ++r) {
      const size_t cell = static_cast<size_t>(m) * n + r;
      if (rows[r].vehicle_id < 0) {
        c.mask[cell] = 1;  // padding: the zero row the environment writes
      } else if (!rows[r].states.empty()) {
        k_row_from_states(cfg, ego[m], rows[r].states[m], c.k.data() + cell * kColumns);
        c.mask[cell] = 1;
      }
    }
  }
  return c;
}

KCorrection k_correction_from_env(const env::MultiAgentEnv& env, int agent, int steps, double interval,
                                  KinematicPredictor* predictor, std::vector<RowFuture>* futures) {
  const std::string where = "K correction: ";
  if (agent < 0 || agent >= env.agent_count()) {
    throw std::invalid_argument(where + "agent " + std::to_string(agent) + " out of range (the environment has " +
                                std::to_string(env.agent_count()) + " agents)");
  }
  if (steps < 1) throw std::invalid_argument(where + "steps must be at least 1, got " + std::to_string(steps));
  if (!(interval > 0) || !std::isfinite(interval)) {
    throw std::invalid_argument(where + "the chain interval must be a positive number of seconds");
  }
  GpIndirectPredictor default_predictor;
  KinematicPredictor& p = predictor ? *predictor : default_predictor;

  const env::EnvConfig& ec = env.config();
  const int n = ec.observation.k_rows();
  const int* ids = env.k_row_ids(agent);
  const double now = env.simulation().time();
  std::vector<double> times(static_cast<size_t>(steps));
  for (int m = 0; m < steps; ++m) times[static_cast<size_t>(m)] = now + (m + 1) * interval;

  std::vector<RowFuture> rows(static_cast<size_t>(n));
  EnvTrackReader reader;
  Track track;
  std::vector<double> fine;
  for (int r = 0; r < n; ++r) {
    rows[r].vehicle_id = ids[r];
    if (ids[r] < 0) continue;
    if (reader.read(env, ids[r], &track) < 2) continue;  // no history to predict from yet
    predict_at(p, track, times, true, &rows[r].states, &fine);
  }
  KCorrection c = k_correction_from_futures(ec.observation, rows, steps);
  if (futures != nullptr) *futures = std::move(rows);
  return c;
}

}  // namespace foresight::predictor
