// The paper's learned kinematic baselines (PE comparison of GP D/I, LSTM D/I, AE D/I, CS, CA):
// small libtorch networks from the last H observed samples of a track to its next F samples at
// the model's fixed sampling interval dt.
//   Frame: every feature is relative to the last observed sample L, in the frame with origin at
//   (x_L, y_L) and x axis along psi_L, so one model serves the whole road and any heading.
//   direct   (lstm-direct, ae-direct):     inputs per history sample (dx, dy) [m] (optionally v
//            [m/s]); outputs the F future (dx, dy); v and psi of each row from the displacement
//            since the previous row (as GP-direct).
//   indirect (lstm-indirect, ae-indirect): inputs per history sample (v [m/s], psi - psi_L [rad],
//            psi unwrapped); outputs the F future (v, psi - psi_L); positions by forward Euler from
//            the last observed state (exactly as GP-indirect).
//   Inputs and outputs are standardised per channel (mean and std over every time step of the
//   training windows; a channel with std < 1e-6, e.g. dy of straight-only data, keeps std 1).
//   LSTM: LSTM encoder (1 layer, hidden 64) over the H steps, final hidden state -> FC 128 -> ReLU
//   -> FC F*2. AE: MLP over the flattened window H*C -> 128 -> 64 (latent) -> 128 -> F*2, ReLU
//   after every layer but the last. Adam, MSE on the standardised outputs.
// libtorch is private: this header includes no torch header (pimpl).
#pragma once

#include "foresight/predictor/kinematic_predictor.hpp"
#include "foresight/predictor/track.hpp"

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace foresight::predictor {

/// True for lstm-direct, lstm-indirect, ae-direct, ae-indirect.
bool is_sequence_method(const std::string& method);

struct SequenceNetOptions {
  std::string method = "lstm-indirect";  ///< lstm-direct | lstm-indirect | ae-direct | ae-indirect
  double dt = 0.0;                       ///< sampling interval [s]; 0: taken from the training windows
  int history = 11;                      ///< H observed samples used (2 s at 5 Hz)
  int future = 20;                       ///< F predicted samples (4 s at 5 Hz)
  bool speed_input = false;              ///< direct only: v as a third input channel
  int lstm_hidden = 64;                  ///< LSTM state width
  int fc_hidden = 128;                   ///< LSTM head: FC width before the output layer
  int ae_hidden = 128;                   ///< AE: encoder and decoder hidden width
  int ae_latent = 64;                    ///< AE: latent width
};

struct SequenceTrainOptions {
  int epochs = 20;
  int batch = 64;
  double learning_rate = 1e-3;
  uint64_t seed = 0;  ///< shuffle stream (RandomStream(seed, 5)); the weights use the constructor's seed
};

/// One epoch of training. Validation fields are NaN without validation windows.
struct SequenceEpochRecord {
  int epoch = 0;                        ///< 1-based
  double train_loss = 0.0;              ///< mean over the epoch's windows (each before its step), standardised MSE
  double validation_loss = 0.0;         ///< after the epoch, standardised MSE
  double validation_final_error = 0.0;  ///< mean displacement error at step F [m]
  double validation_mean_error = 0.0;   ///< mean displacement error over steps 1..F [m]
  double seconds = 0.0;                 ///< wall time of the epoch (training and validation)
};

/// Displacement errors of predicted grids against windows' futures [m].
struct DisplacementErrors {
  double final_error = 0.0;  ///< mean over windows of |p_F - p̂_F|
  double mean_error = 0.0;   ///< mean over windows and steps of |p_k - p̂_k|
};
/// `predicted[i]` against the first predicted[i].size() rows of `windows[i].future` (the final
/// error at the last predicted row); NaN for no windows. Throws std::invalid_argument for
/// mismatched counts, an empty prediction or a future shorter than its prediction.
DisplacementErrors displacement_errors(const std::vector<TrackWindow>& windows, const std::vector<Track>& predicted);

class SequencePredictor : public KinematicPredictor {
 public:
  /// An untrained network (weights seeded with torch::manual_seed(seed), which seeds libtorch's
  /// global generator). Throws std::invalid_argument for an unknown method or sizes < 1
  /// (history < 2). Normalisation statistics and (if options.dt is 0) dt are set by the first
  /// train() or fit_normalization().
  explicit SequencePredictor(const SequenceNetOptions& options, uint64_t seed = 0);
  ~SequencePredictor() override;
  SequencePredictor(const SequencePredictor&) = delete;
  SequencePredictor& operator=(const SequencePredictor&) = delete;

  const char* name() const override;
  const SequenceNetOptions& options() const;  ///< dt filled in once known
  int64_t parameter_count() const;
  /// Whether dt and the normalisation statistics are set (train, fit_normalization or load).
  bool ready() const;
  /// Largest prediction offset after the last sample: future * dt [s].
  double horizon() const;

  /// Sets dt (if 0) from the first window and the per-channel mean/std from all windows. Throws
  /// std::invalid_argument if a window is shorter than history/future or not sampled at dt.
  void fit_normalization(const std::vector<TrackWindow>& windows);

  /// Trains `options.epochs` epochs on `train` (shuffled each epoch), evaluating `validation`
  /// (may be empty) after each; calls `on_epoch` with each record and returns them all. The first
  /// call fits the normalisation on `train` unless it is already set (later calls keep it).
  std::vector<SequenceEpochRecord> train(const std::vector<TrackWindow>& train,
                                         const std::vector<TrackWindow>& validation,
                                         const SequenceTrainOptions& options = {},
                                         const std::function<void(const SequenceEpochRecord&)>& on_epoch = {});
  /// Standardised MSE on `windows` without any update (NaN for none).
  double evaluate_loss(const std::vector<TrackWindow>& windows);

  /// Predicts at `times` (increasing, each in (t_L, t_L + future*dt]; states linearly
  /// interpolated between the grid points t_L + k dt, k = 0..F, k = 0 being the last
  /// observation) from the last `history` samples of `track`. Throws std::invalid_argument for
  /// fewer samples, a sampling interval other than dt (1e-6 relative), a time beyond the horizon,
  /// or std::logic_error for a model that is not ready().
  Track predict(const Track& track, const std::vector<double>& times) override;
  /// The F grid states after each window's history (its last `history` samples), in batched
  /// forwards (for evaluation; the futures are not used).
  std::vector<Track> predict_windows(const std::vector<TrackWindow>& windows);

  /// Writes `path` (torch archive of the parameters) and `path`.json (format
  /// "foresight-kinematic-net", version 1, the options and the normalisation statistics).
  /// Throws std::logic_error if not ready(), std::runtime_error if a file cannot be written.
  void save(const std::string& path) const;
  /// Loads a model saved by save(); a missing, foreign or corrupt file is a std::runtime_error
  /// naming it.
  static std::unique_ptr<SequencePredictor> load(const std::string& path);

 private:
  struct Impl;
  explicit SequencePredictor(std::unique_ptr<Impl> impl);  ///< load()
  std::unique_ptr<Impl> impl_;
};

/// Every method of the comparison by name: cs, ca, gp-direct, gp-indirect through
/// make_kinematic_predictor(method, options) (`model_path` ignored); lstm-*, ae-* load the model
/// at `model_path` (SequencePredictor::load; `options` unused). Throws std::invalid_argument for
/// an unknown method, an lstm/ae method with an empty path (a trained model is needed) or a model
/// file of another method.
std::unique_ptr<KinematicPredictor> make_any_kinematic_predictor(const std::string& method,
                                                                 const PredictorOptions& options,
                                                                 const std::string& model_path);

}  // namespace foresight::predictor
