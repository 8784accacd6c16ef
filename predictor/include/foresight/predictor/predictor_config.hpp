// PredictorOptions from a JSON config section (common/config.hpp), so every default of the GP
// predictors is a config value: the defaults are those of the option structs, the ranges are
// stated at each reader, and an unknown key is an error. Keys are listed in predictor/README.md.
#pragma once

#include "foresight/common/config.hpp"
#include "foresight/predictor/kinematic_predictor.hpp"

namespace foresight::predictor {

/// Reads {"gp": {...}, "fit": {...}, "history": N, "fixed": {"speed": {...}, ...}}; throws
/// ConfigError naming the file and key on a bad value. Calls section.finish().
PredictorOptions read_predictor_options(ConfigSection section);

/// The options as the JSON that read_predictor_options reads back to the same values (every key
/// written; `fixed` only for the series that have fixed hyperparameters).
nlohmann::json to_json(const PredictorOptions& options);

}  // namespace foresight::predictor
