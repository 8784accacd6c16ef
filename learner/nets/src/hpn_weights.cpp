#include "foresight/nets/hpn_weights.hpp"

#include "foresight/nets/weights.hpp"

#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

namespace foresight::nets {

std::vector<uint8_t> hpn_weights(predictor::HybridPredictiveNetwork& hpn, int64_t version) {
  const auto params = hpn.parameters();
  WeightsWriter w(version, static_cast<uint32_t>(params.size()));
  for (const auto& p : params) w.add(p.name, p.shape, p.data);
  return w.finish();
}

int64_t load_hpn_weights(predictor::HybridPredictiveNetwork& hpn, const std::vector<uint8_t>& bytes) {
  const WeightsView view = parse_weights(bytes);
  const auto params = hpn.parameters();
  if (view.parameters.size() != params.size()) {
    throw std::runtime_error("HPN weights: " + std::to_string(view.parameters.size()) + " parameters, the network has " +
                             std::to_string(params.size()));
  }
  for (size_t i = 0; i < params.size(); ++i) {
    const ParameterView& v = view.parameters[i];
    if (v.name != params[i].name || v.shape != params[i].shape) {
      throw std::runtime_error("HPN weights: parameter " + std::to_string(i) + " is '" + v.name +
                               "', the network's is '" + params[i].name + "' (or its shape differs)");
    }
    for (int64_t j = 0; j < v.numel; ++j) {
      float x;
      std::memcpy(&x, v.data + j * 4, 4);
      if (!std::isfinite(x)) throw std::runtime_error("HPN weights: parameter '" + v.name + "' has a non-finite value");
    }
  }
  for (size_t i = 0; i < params.size(); ++i)
    std::memcpy(params[i].data, view.parameters[i].data, static_cast<size_t>(params[i].numel) * 4);
  return view.version;
}

}  // namespace foresight::nets
