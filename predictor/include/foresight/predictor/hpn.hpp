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
  /// Feature maps of the encoder's convolutions: maps, 2 maps, 2 maps (the decoder mirrors them).
  /// The paper's 32, 64, 64 is maps = 32; a smaller value cuts the chain's cost on a CPU.
  int maps = 32;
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

/// The HPN's VM output layer. kSigmoid: VM_{t+1} = sigmoid(decoder) (the original HPN).
/// kResidual: the decoder predicts the change D from the window's newest frame VM_t,
/// VM_{t+1} = clamp(VM_t + D, 0, 1), D starting at 0 (the untrained HPN is the persistence
/// baseline). kResidualVehicles: residual on the vehicle layers (>= 1: AVs, HVs, mission vehicle),
/// sigmoid on the road layer (0), whose lane markings move with the ego and which persistence
/// predicts worse than an empty frame (with one VM channel, summed layers, it is kSigmoid).
enum class VmHead { kSigmoid, kResidual, kResidualVehicles };

/// VmHead's names in MODEL.json and on the command line: sigmoid, residual, residual-vehicles.
const char* vm_head_name(VmHead head);
/// Throws std::invalid_argument for an unknown name.
VmHead vm_head_from_name(const std::string& name);

/// How the HPN is trained and what its VM head outputs (docs/predictor.md "HPN: predicting the
/// other vehicles"). The defaults are the best configuration measured there and apply to new
/// HPNs; a model file written before these options existed loads as HpnOptions::legacy().
struct HpnOptions {
  /// Loss weight of a vehicle pixel: a pixel of a layer >= 1 (AVs, HVs, mission vehicle) that is
  /// nonzero in the target VM_{t+1} or in the window's last frame VM_t; every other pixel (the
  /// road layer, empty cells) weighs 1. The VM loss is the mean of weight x squared error over all
  /// pixels, so 1 is the plain MSE. With one VM channel (summed layers) no pixel is weighted.
  double vehicle_weight = 10.0;
  VmHead vm_head = VmHead::kResidualVehicles;
  /// Outside training (predict, predict_chain, evaluate): cells of the vehicle layers (>= 1)
  /// predicted below this value are set to 0, so faint changes on empty cells do not pile up
  /// along the chain (a vehicle's cell is lmap(relative speed, [-20, 20] m/s -> [0, 1]), about
  /// 0.5). 0 = off; in [0, 1).
  double vehicle_floor = 0.15;
  /// The behaviour of the original HPN (plain MSE, sigmoid head): models saved without options.
  static HpnOptions legacy() { return HpnOptions{1.0, VmHead::kSigmoid, 0.0}; }
};

struct HpnLoss {
  double total = 0, vm = 0, k = 0;  ///< total = vm + k; vm is the (vehicle-weighted) VM loss, k the K MSE
  double vm_mse = 0;                ///< the unweighted VM MSE per pixel (= vm when vehicle_weight is 1)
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

/// Replaces the rows of chain step `step`'s K (rows x 5 floats at `k`) that `correction` masks.
void apply_correction(const KCorrection& correction, int step, float* k);

struct ChainResult {
  std::vector<float> vm;     ///< M x C x H x W (the HPN's)
  std::vector<float> k;      ///< M x rows x 5: K' (the corrected K where a correction was given)
  std::vector<float> k_raw;  ///< M x rows x 5: the HPN's own K output at each step, uncorrected
};

class HybridPredictiveNetwork {
 public:
  /// Throws std::invalid_argument for a size below 1 or a vehicle_weight that is not finite and > 0.
  HybridPredictiveNetwork(const HpnShape& shape, double learning_rate = 1e-3, uint64_t seed = 0,
                          const HpnOptions& options = HpnOptions{});
  ~HybridPredictiveNetwork();
  HybridPredictiveNetwork(const HybridPredictiveNetwork&) = delete;
  HybridPredictiveNetwork& operator=(const HybridPredictiveNetwork&) = delete;

  const HpnShape& shape() const;
  const HpnOptions& options() const;
  int64_t parameter_count() const;
  /// Width of the flattened CNN output (= the K branch's last layer).
  int64_t flat_features() const;

  /// One Adam step on the VM loss of VM_{t+1} (vehicle-weighted MSE, HpnOptions) plus the MSE of
  /// K_{t+1}; returns the loss before it.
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

  /// Weights (torch archive) and PATH.json (shape and options).
  void save(const std::string& path) const;
  /// Loads a model saved by save(); a PATH.json without the options' keys (older files) loads with
  /// HpnOptions::legacy() values for them. Throws std::runtime_error.
  static std::unique_ptr<HybridPredictiveNetwork> load(const std::string& path);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace foresight::predictor
