// The GP correction of the prediction chain's K (paper: "the GP-corrected K'", DESIGN.md
// "Prediction"): K rows computed with the environment's own row formula (env::k_row: the ego's
// predicted pose is the frame, the environment's normalisation) from kinematic predictions of the
// ego and of the vehicles in the rows of the last observed K, at the chain's future times. The
// chain keeps the row identities of the last observation: row r stays the vehicle that was row r
// at time t, even if the environment would order (or choose) the nearest vehicles differently at
// t + m. Library foresight_predict_data (links foresight_env and foresight_predictor).
#pragma once

#include "foresight/env/env.hpp"
#include "foresight/predictor/hpn.hpp"
#include "foresight/predictor/kinematic_predictor.hpp"
#include "foresight/predictor/track.hpp"

#include <vector>

namespace foresight::predictor {

/// env::k_row for two kinematic states (world frame: x, y [m], v [m/s], psi [rad]): the K row
/// of `other` as seen from `ego` (kColumns = 5 floats into `out`).
void k_row_from_states(const env::ObservationConfig& cfg, const KinematicState& ego, const KinematicState& other,
                       float* out);

/// One K row's vehicle and its predicted states at the chain's times.
struct RowFuture {
  int vehicle_id = -1;  ///< -1: a padding row (no vehicle)
  Track states;         ///< one state per chain step (world frame), or empty: not predicted
};

/// The correction for a chain of `steps` steps from `rows` (cfg.k_rows() entries, row 0 the ego):
///   - a vehicle row with states: the env's row of states[m] seen from the ego's states[m], mask 1;
///   - a padding row: all zero, as the environment writes it, mask 1 (the row identities are kept,
///     so an empty row stays empty, as in the paper's K' formed only from GP predictions);
///   - a vehicle row without states: mask 0 (the HPN's row is kept);
///   - an ego without states: every mask 0 (no frame to express the rows in).
/// Throws std::invalid_argument for steps < 1, a row count other than cfg.k_rows(), a padding ego
/// row or a states size other than 0 or `steps`.
KCorrection k_correction_from_futures(const env::ObservationConfig& cfg, const std::vector<RowFuture>& rows, int steps);

/// The correction for agent `agent`'s chain from its current K (k_frame(agent, 0)) in a live
/// environment: the rows' vehicles (MultiAgentEnv::k_row_ids) are predicted from their
/// kinematic_track() at now + m * interval, m = 1..steps (now = the simulation time; interval [s]
/// = the chain's step, 1 / policy_frequency for an HPN trained on the environment's frames).
/// The predictor is asked for every track sampling interval in between (forward-Euler predictors
/// integrate between requested times) and the states at the chain's times are kept. A vehicle
/// with fewer than 2 track samples (just after reset) is not predicted (mask 0). `predictor`
/// nullptr: GP-indirect with default options (a fit per vehicle and series). Throws
/// std::invalid_argument for a bad agent, steps < 1 or interval <= 0.
/// With `futures`, the per-row predictions the correction was built from go there too (row 0 the
/// ego; states empty where a row was not predicted): the chain's look-ahead reads them.
KCorrection k_correction_from_env(const env::MultiAgentEnv& env, int agent, int steps, double interval,
                                  KinematicPredictor* predictor = nullptr, std::vector<RowFuture>* futures = nullptr);

}  // namespace foresight::predictor
