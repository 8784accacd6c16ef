// The "prediction" section of a fleet config (VFN+P): the HPN chain the actors and the evaluator
// run (horizon M, the HPN's size) and how the learner trains the HPN. The prediction module reads
// and validates it, with its defaults here beside the reader; the fleet config composes it.
#pragma once

#include "foresight/common/config.hpp"

#include <string>

namespace foresight::predictor {

/// "prediction": VFN+P (docs/prediction.md) — the actors run the HPN prediction chain (paper
/// Algorithm 1, GP-corrected K' with the safety section's GP options) for every AV and the VFN
/// sees the history and the M predicted frames; the learner trains the HPN from the replay and
/// broadcasts it as model 0.
struct PredictionConfig {
  bool enabled = false;
  int horizon_steps = 4;                 ///< M predicted frames o'_{t+1..t+M} (paper: 4 s at 1 Hz)
  int latent = 512;                      ///< the HPN's latent width
  /// the HPN's feature maps (HpnShape::maps: maps, 2 maps, 2 maps; the paper's 32, 64, 64 is 32).
  /// 8 keeps an actor's VFN+P step with 3 AVs within 10 ms on one core (docs/prediction.md)
  int maps = 8;
  double learning_rate = 1e-3;           ///< the HPN's Adam
  int batch_size = 32;
  double updates_per_vfn_update = 0.25;  ///< HPN updates per VFN update (the training ratio)
  int publish_every = 10;                ///< HPN updates between broadcasts of model 0
  double validation_share = 0.1;         ///< share of streams held out of HPN training (validation loss)
  int validation_every = 50;             ///< HPN updates between validation losses
  int validation_batches = 4;            ///< batches per validation loss
  std::string init_model;                ///< an HPN saved by `foresight-predict train`: the starting point ("" = random)
  /// HPN updates the learner makes alone, on the first transitions, before the first VFN update
  /// (so that VFN+P's predicted frames come from a trained HPN); 0: none (init_model may give one)
  int warmup_updates = 300;
};

/// Reads the section (keys, ranges: docs/distributed.md, "The fleet config"); throws ConfigError
/// naming the file and the key. Calls section.finish().
PredictionConfig read_prediction_config(ConfigSection section);

}  // namespace foresight::predictor
