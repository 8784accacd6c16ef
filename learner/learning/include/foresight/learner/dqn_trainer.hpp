// Double DQN on the VFN (paper Algorithm 4): an online network w+ trained with Adam on replay
// minibatches and a frozen target network w- hard-copied from w+ every `target_update` updates;
// atomic checkpoints that can be resumed. libtorch stays behind a pimpl.
#pragma once

#include "foresight/learner/dqn_config.hpp"
#include "foresight/nets/checkpoint.hpp"
#include "foresight/nets/network_shape.hpp"
#include "foresight/learner/replay_buffer.hpp"
#include "foresight/learner/trainer.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace foresight::learner {

struct UpdateStats {
  double loss = 0.0;
  double grad_norm = 0.0;  ///< before clipping
  double mean_q = 0.0;     ///< mean Q_online(s, a) of the batch
};

class DqnTrainer : public Trainer {
 public:
  /// Seeds libtorch's global generator with `seed` before initialising w+ (w- = w+). Throws
  /// std::invalid_argument for an unknown/unavailable device or an invalid shape.
  DqnTrainer(const nets::NetworkShape& shape, const DqnConfig& config, const std::string& device,
             uint64_t seed);
  ~DqnTrainer() override;
  DqnTrainer(DqnTrainer&&) noexcept;
  DqnTrainer& operator=(DqnTrainer&&) noexcept;

  /// One Adam step on the batch: y = r + gamma (1 - done) Q_target(s', argmax_a Q_online(s', a)),
  /// loss = Huber/MSE(Q_online(s, a), y) averaged over the batch. Returns the loss. Throws
  /// NonFiniteLossError (nothing applied) on a NaN/inf loss or gradient, std::invalid_argument
  /// when the batch does not match the network shape.
  double update(const Batch& batch);
  const UpdateStats& last_update() const;

  /// Q-values of the online network, same layout as QPolicy::q_values.
  void q_values(const float* stacks, int batch, float* out);

  /// Weight blobs (foresight/nets/weights.hpp) with version = updates() for w+ and the
  /// update count of the last hard copy for w-.
  std::vector<uint8_t> online_weights() const override;
  std::vector<uint8_t> target_weights() const override;
  /// Replaces both networks (the optimizer's moments are kept). Both blobs are checked before
  /// either is applied; throws std::runtime_error and changes nothing if one is bad.
  void set_weights(const std::vector<uint8_t>& online, const std::vector<uint8_t>& target);

  int64_t updates() const override;
  int64_t skipped_updates() const override;  ///< updates refused for a non-finite loss
  int64_t parameter_count() const;
  const nets::NetworkShape& shape() const override;
  const DqnConfig& config() const;
  std::string device() const;

  /// Writes vfn-<updates>.ckpt (w+, w-, Adam state) then vfn-<updates>.json (format, version,
  /// updates, target version, shape, config, config hash, checkpoint size and FNV-1a 64 checksum,
  /// and `metadata` under "metrics"), each through a temporary file renamed into place, so a
  /// crash leaves either a whole checkpoint or none. Creates `dir`; keeps the newest
  /// `keep_checkpoints`. Returns the path of the .json. Throws std::runtime_error on failure
  /// (after removing what it wrote).
  std::string save_checkpoint(const std::string& dir, const nlohmann::json& metadata) override;
  /// Same, with more networks in the same file (VFN+P: `extra.hpn`, `extra.hpn_state`; the VFN's
  /// fields of `extra` are ignored), so that both are written, and resumed, as one.
  std::string save_checkpoint(const std::string& dir, const nlohmann::json& metadata,
                              const nets::CheckpointContents& extra);
  /// Resumes from the newest valid checkpoint in `dir`: false if there is none. A checkpoint
  /// whose metadata does not parse, whose file is missing or fails its checksum, or whose
  /// contents do not load is logged and skipped in favour of the previous one. Throws
  /// std::runtime_error if a checkpoint was written for another network shape. On success the
  /// full metadata JSON goes to `metadata` (may be null).
  bool load_latest_checkpoint(const std::string& dir, nlohmann::json* metadata) override;
  /// Same; `accept_extra` sees each candidate's contents before anything of it is applied and
  /// throws to declare it unusable (VFN+P: the HPN blocks are missing or do not load), so that
  /// either every network resumes from one checkpoint or none does. The caller applies what it
  /// staged only after a true return.
  bool load_latest_checkpoint(const std::string& dir, nlohmann::json* metadata,
                              const std::function<void(const nets::CheckpointContents&)>& accept_extra);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace foresight::learner
