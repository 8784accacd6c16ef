// The HPN's weights as a blob of the weights topic (model 0, weights.hpp's format): the learner
// trains the HPN and broadcasts it, actors and the evaluator load it. Torch-free: it goes through
// HybridPredictiveNetwork::parameters().
#pragma once

#include "foresight/predictor/hpn.hpp"

#include <cstdint>
#include <vector>

namespace foresight::nets {

/// Every parameter of `hpn`, in registration order, as a weights blob carrying `version`.
std::vector<uint8_t> hpn_weights(predictor::HybridPredictiveNetwork& hpn, int64_t version);
/// Checks the blob against `hpn` (structure and checksum, parameter count, names, shapes, finite
/// values) and copies it in, all or nothing; returns its version. Throws std::runtime_error naming
/// what does not match; `hpn` is then unchanged.
int64_t load_hpn_weights(predictor::HybridPredictiveNetwork& hpn, const std::vector<uint8_t>& bytes);

}  // namespace foresight::nets
