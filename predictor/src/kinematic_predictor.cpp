#include "foresight/predictor/kinematic_predictor.hpp"

#include "foresight/predictor/baselines.hpp"
#include "foresight/predictor/gp_predictor.hpp"

namespace foresight::predictor {

const std::vector<std::string>& kinematic_method_names() {
  static const std::vector<std::string> names{"gp-direct",   "gp-indirect", "lstm-direct", "lstm-indirect",
                                              "cs",          "ca",          "ae-direct",   "ae-indirect"};
  return names;
}

std::unique_ptr<KinematicPredictor> make_kinematic_predictor(const std::string& method,
                                                             const PredictorOptions& options) {
  if (method == "cs") return std::make_unique<ConstantSpeedPredictor>();
  if (method == "ca") return std::make_unique<ConstantAccelerationPredictor>();
  if (method == "gp-direct") return std::make_unique<GpDirectPredictor>(options);
  if (method == "gp-indirect") return std::make_unique<GpIndirectPredictor>(options);
  if (method == "lstm-direct" || method == "lstm-indirect" || method == "ae-direct" || method == "ae-indirect") {
    throw NotImplementedError("method '" + method +
                              "' needs a trained libtorch model: make it with make_any_kinematic_predictor "
                              "(sequence_predictors.hpp)");
  }
  std::string known;
  for (const auto& n : kinematic_method_names()) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument("unknown method '" + method + "' (known: " + known + ")");
}

}  // namespace foresight::predictor
