// What the learner process needs of whichever trainer the config picks (learner.algorithm): the
// double DQN (DqnTrainer) or the advantage actor-critic (A2cTrainer). Both train a network of
// foresight_nets, publish it as weight blobs, and checkpoint and resume it (nets/checkpoint.hpp).
#pragma once

#include "foresight/nets/checkpoint.hpp"
#include "foresight/nets/network_shape.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace foresight::learner {

/// Thrown by a trainer's update when the loss or the gradient norm is NaN or infinite; the
/// update was not applied.
class NonFiniteLossError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Trainer {
 public:
  virtual ~Trainer() = default;
  virtual int64_t updates() const = 0;
  virtual int64_t skipped_updates() const = 0;  ///< updates refused for a non-finite loss
  /// The network actors run (version = updates()), and its frozen copy w- (an on-policy trainer
  /// has none: the same network).
  virtual std::vector<uint8_t> online_weights() const = 0;
  virtual std::vector<uint8_t> target_weights() const = 0;
  virtual const nets::NetworkShape& shape() const = 0;
  /// Writes a checkpoint (atomic, nets::write_checkpoint) with `metadata` under "metrics" and
  /// keeps the newest keep_checkpoints; returns the .json path.
  virtual std::string save_checkpoint(const std::string& dir, const nlohmann::json& metadata) = 0;
  /// Resumes from the newest valid checkpoint in `dir`; false if there is none.
  virtual bool load_latest_checkpoint(const std::string& dir, nlohmann::json* metadata) = 0;
};

/// What a trainer's checkpoint record says of it beside the run's metrics.
struct TrainerRecord {
  std::string model;            ///< "vfn" (DQN) | "a2c"
  int64_t updates = 0;          ///< also the file name's number and the "version"
  int64_t target_version = 0;   ///< the update count of w- (= updates without a frozen copy)
  int64_t skipped_updates = 0;
  nets::NetworkShape shape{0, 0, 0, 0, 0};
  nlohmann::json config;        ///< the algorithm's section
  uint64_t config_hash = 0;
  int keep_checkpoints = 3;
};
/// The record of an algorithm's trainer (`Config`: DqnConfig, A2cConfig, with their to_json and
/// config_hash beside them).
template <class Config>
TrainerRecord trainer_record(std::string model, int64_t updates, int64_t target_version, int64_t skipped,
                             const nets::NetworkShape& shape, const Config& config) {
  TrainerRecord r;
  r.model = std::move(model);
  r.updates = updates;
  r.target_version = target_version;
  r.skipped_updates = skipped;
  r.shape = shape;
  r.config = to_json(config);
  r.config_hash = config_hash(config, shape);
  r.keep_checkpoints = config.keep_checkpoints;
  return r;
}
/// After a resume from `ck`: warns when it was written with another config than the current one
/// (`hash`: config_hash of the current config; `what`: "DQN", "A2C") and logs the resume.
void log_resumed(const nets::Checkpoint& ck, uint64_t hash, const std::string& what, const std::string& trainer,
                 int64_t updates);
/// Writes <dir>/vfn-<updates>.ckpt and its .json record (format, model, version, updates,
/// target_version, skipped_updates, shape, config, config_hash, created_unix, `metrics`), then
/// applies the retention below. Returns the .json path; throws std::runtime_error.
std::string write_trainer_checkpoint(const std::string& dir, const TrainerRecord& record,
                                     const nets::CheckpointContents& contents, const nlohmann::json& metrics);

/// Retention after writing checkpoint `newest`: keeps the `keep` newest of those numbered up to
/// it (it counts) and deletes the older ones, metadata first, so a half-deleted one is simply
/// invisible. Checkpoints numbered above it (another run's, or corrupt leftovers) are not this
/// run's to delete.
void keep_newest_checkpoints(const std::string& dir, int64_t newest, int keep);

/// The resume walk: reads the checkpoints of `dir` newest first (nets::read_checkpoint) and hands
/// each to `apply`, which loads it or throws (then nothing of it may have been applied); the
/// first that applies wins (its metadata to `metadata`, may be null). Unusable ones are logged and
/// skipped; a CheckpointShapeMismatch is rethrown (another network). False if none applied.
bool resume_newest_checkpoint(const std::string& dir, const nets::NetworkShape& shape,
                              const std::function<void(const nets::Checkpoint&)>& apply, nlohmann::json* metadata);

}  // namespace foresight::learner
