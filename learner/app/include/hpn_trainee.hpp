// VFN+P's second network in the learner: the HPN trained from the same replay as the VFN (the
// consecutive frames and K rows of a stream are its training pairs), at prediction.
// updates_per_vfn_update HPN updates per VFN update, with its own Adam, a NaN check, and a
// validation loss on the streams held out of its training (prediction.validation_share). Its
// weights go out as model 0 on the weights topic; a checkpoint holds it beside the VFN.
#pragma once

#include "foresight/common/random.hpp"
#include "foresight/fleet/fleet_config.hpp"
#include "foresight/learner/replay_buffer.hpp"
#include "foresight/nets/checkpoint.hpp"
#include "foresight/predictor/hpn.hpp"

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace foresight::learner_app {

/// True for the streams held out of HPN training (a hash of the stream id, `share` of them).
bool held_out_stream(uint64_t stream, double share);

class HpnTrainee {
 public:
  /// The fleet's HPN (fleet::hpn_shape); from prediction.init_model when given (its shape must
  /// match; throws std::runtime_error).
  explicit HpnTrainee(const fleet::FleetConfig& config);
  ~HpnTrainee();

  /// After one VFN update: the HPN updates it is owed (the ratio accumulates); returns how many ran.
  int after_vfn_update(const learner::ReplayBuffer& replay);
  /// One HPN update on a batch of non-held-out pairs; false if the replay has too few. A
  /// non-finite loss is logged, counted in skipped(), and nothing applied.
  bool train_once(const learner::ReplayBuffer& replay);
  /// The validation loss over prediction.validation_batches held-out batches; -1 if there are none.
  double validate(const learner::ReplayBuffer& replay);
  /// The VM loss of the HPN and of persistence (the untrained HPN predicts VM_{t+1} = VM_t) on the
  /// same held-out batches (training pairs when nothing is held out); {-1, -1} when there are none.
  std::pair<double, double> vm_loss_against_persistence(const learner::ReplayBuffer& replay);
  /// True once every prediction.publish_every updates (and at the first call): time to broadcast.
  bool publish_due();

  /// Model 0's blob, version = updates().
  std::vector<uint8_t> weights();
  /// The checkpoint blocks (weights blob and network + Adam state).
  nets::CheckpointContents checkpoint_blocks() const;
  /// Checks a checkpoint's HPN blocks; throws std::runtime_error if they are missing or do not
  /// load. Keeps them staged for apply_staged() (the updates count is the weights blob's version).
  void stage(const nets::CheckpointContents& contents);
  void apply_staged();

  predictor::HybridPredictiveNetwork& network() { return *hpn_; }
  int64_t updates() const { return updates_; }
  int batch_size() const { return cfg_.batch_size; }
  int64_t skipped() const { return skipped_; }
  double loss() const { return loss_; }
  double validation_loss() const { return validation_loss_; }

 private:
  fleet::PredictionConfig cfg_;
  std::unique_ptr<predictor::HybridPredictiveNetwork> hpn_;
  RandomStream rng_{4242, 3};
  learner::PredictionBatch batch_;
  double credit_ = 0;
  int64_t updates_ = 0, skipped_ = 0, last_published_ = -1;
  double loss_ = 0, validation_loss_ = -1;
  std::string staged_state_;
  int64_t staged_updates_ = -1;
};

}  // namespace foresight::learner_app
