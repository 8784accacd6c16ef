// The Hybrid Predictive Network (HPN, DESIGN.md "Prediction"): a predictive autoencoder from a
// window of VelocityMaps and kinematic matrices K to the next VM and K, and the prediction chain
// (paper Algorithm 1). libtorch is private: this header includes no torch header (pimpl).
#pragma once

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace foresight::predictor {

struct HpnShape {
  int channels = 4;  ///< VM channels per frame
  int height = 32;
  int width = 128;
  int k_rows = 9;    ///< K is k_rows x 5
  int window = 3;    ///< frames in the input (1 = only the current observation)
  int latent = 512;
  size_t frame_floats() const { return static_cast<size_t>(channels) * height * width; }
  size_t k_floats() const { return static_cast<size_t>(k_rows) * 5; }
};

/// A batch in the dataset layout: vm_in B x window x C x H x W (oldest first), k_in
/// B x window x rows x 5, vm_out B x C x H x W, k_out B x rows x 5.
struct HpnBatch {
  int size = 0;
  const float* vm_in = nullptr;
  const float* k_in = nullptr;
  const float* vm_out = nullptr;
  const float* k_out = nullptr;
};

/// Thrown by train_step when the loss or a gradient is NaN or infinite; nothing was applied.
class HpnNonFiniteLoss : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct HpnLoss {
  double total = 0, vm = 0, k = 0;  ///< total = vm + k (mean squared errors)
};

/// The GP correction of the chain's K (paper: "the GP-corrected K'", DESIGN.md "Prediction"):
/// for chain step m (0 = t+1) and K row r, mask[m * rows + r] = 1 replaces the HPN's predicted row
/// by k[(m * rows + r) * 5 .. + 5) (0 keeps the HPN's row). Built from kinematic predictions by
/// k_correction.hpp; rows are those of the last observed K (the chain keeps their identities).
struct KCorrection {
  int steps = 0;               ///< chain steps M it covers (must equal predict_chain's steps)
  int rows = 0;                ///< K rows (must equal HpnShape::k_rows)
  std::vector<float> k;        ///< steps x rows x 5, the environment's normalised K units
  std::vector<uint8_t> mask;   ///< steps x rows, 1 (any nonzero) = replace the row, 0 = keep the HPN's
};

struct ChainResult {
  std::vector<float> vm;     ///< M x C x H x W (the HPN's)
  std::vector<float> k;      ///< M x rows x 5: K' (the corrected K where a correction was given)
  std::vector<float> k_raw;  ///< M x rows x 5: the HPN's own K output at each step, uncorrected
};

class HybridPredictiveNetwork {
 public:
  HybridPredictiveNetwork(const HpnShape& shape, double learning_rate = 1e-3, uint64_t seed = 0);
  ~HybridPredictiveNetwork();
  HybridPredictiveNetwork(const HybridPredictiveNetwork&) = delete;
  HybridPredictiveNetwork& operator=(const HybridPredictiveNetwork&) = delete;

  const HpnShape& shape() const;
  int64_t parameter_count() const;
  /// Width of the flattened CNN output (= the K branch's last layer).
  int64_t flat_features() const;

  /// One Adam step on the MSE of VM_{t+1} plus the MSE of K_{t+1}; returns the loss before it.
  /// Throws HpnNonFiniteLoss (no step taken) for a NaN/infinite loss or gradient.
  HpnLoss train_step(const HpnBatch& batch);
  /// The loss without any update (no gradient).
  HpnLoss evaluate(const HpnBatch& batch);
  /// One step for `batch` windows: vm_next (batch x C x H x W), k_next (batch x rows x 5).
  void predict(const float* vm_window, const float* k_window, int batch, float* vm_next, float* k_next);
  /// Algorithm 1 for one window: M HPN steps, each output appended to the window (oldest dropped).
  /// With `correction`, step m's K rows are replaced where its mask says so, and that corrected
  /// K' is both returned and fed back as the newest window frame for step m + 1 (the VM stays the
  /// HPN's). Throws std::invalid_argument if the correction's steps, rows or sizes do not match.
  ChainResult predict_chain(const float* vm_window, const float* k_window, int steps,
                            const KCorrection* correction = nullptr);

  /// Algorithm 1 for `batch` windows at once, one batched HPN call per step (the AVs of a scene):
  /// vm_windows batch x window x C x H x W, k_windows batch x window x rows x 5 (oldest first);
  /// corrections nullptr or `batch` pointers (each nullptr: none for that window). out[b] as
  /// predict_chain would return it for window b; `out` is resized to `batch`, its buffers reused.
  void predict_chain_batch(const float* vm_windows, const float* k_windows, int batch, int steps,
                           const KCorrection* const* corrections, std::vector<ChainResult>* out);

  /// One trainable tensor of the network, in registration order, as a view into its (CPU) data:
  /// what the weight blob of the weights topic carries (learner/nets/hpn_weights.hpp).
  struct ParameterView {
    std::string name;
    std::vector<int64_t> shape;
    float* data;
    int64_t numel;
  };
  std::vector<ParameterView> parameters();
  /// The network and its Adam moments as bytes (a torch archive): a learner checkpoint's HPN part.
  std::string save_state() const;
  /// Replaces the network and the optimizer from save_state() bytes; throws std::runtime_error on
  /// bytes that do not load (another shape, truncated) and then changes nothing.
  void load_state(const std::string& bytes);

  void save(const std::string& path) const;  ///< weights (torch archive) and PATH.json (shape)
  /// Loads a model saved by save(); throws std::runtime_error.
  static std::unique_ptr<HybridPredictiveNetwork> load(const std::string& path);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace foresight::predictor
