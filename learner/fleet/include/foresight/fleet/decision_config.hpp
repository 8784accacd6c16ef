// The decision policy as a fleet config makes it, for every process that decides (the actor and
// the evaluator): one place that joins the config's prediction section to decision::Policy.
#pragma once

#include "foresight/decision/policy.hpp"
#include "foresight/fleet/fleet_config.hpp"

#include <cstdint>

namespace foresight::fleet {

/// VFN+P: gives `policy` the HPN chain of `config` (an HPN of hpn_shape(config), untrained until
/// weights are loaded: the chain then predicts by persistence; M = prediction.horizon_steps
/// frames, `step_s` apart: the scenario's policy step; K' corrected with the GP options `gp`: the
/// safety section's, the config's or a checkpoint's). `seed`: the HPN's initialisation. Returns
/// the HPN's parameter count (what its weight blobs may hold). Throws std::invalid_argument when
/// the config has no prediction section enabled.
int64_t enable_prediction(decision::Policy& policy, const FleetConfig& config, const predictor::PredictorOptions& gp,
                          double step_s, uint64_t seed = 0);

}  // namespace foresight::fleet
