#include "foresight/fleet/decision_config.hpp"

#include "foresight/predictor/env_chain.hpp"
#include "foresight/predictor/hpn.hpp"

#include <memory>
#include <stdexcept>

namespace foresight::fleet {

int64_t enable_prediction(decision::Policy& policy, const FleetConfig& config, const predictor::PredictorOptions& gp,
                          double step_s, uint64_t seed) {
  if (!config.prediction.enabled) throw std::invalid_argument("the HPN chain needs the config's prediction section enabled");
  auto hpn = std::make_unique<predictor::HybridPredictiveNetwork>(hpn_shape(config), 1e-3, seed);
  const int64_t parameters = hpn->parameter_count();
  policy.enable_prediction(std::move(hpn),
                           std::make_unique<predictor::EnvChain>(config.prediction.horizon_steps, step_s, gp));
  return parameters;
}

}  // namespace foresight::fleet
