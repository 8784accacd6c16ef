// The VFN checkpoint on disk, for everyone who reads or writes one: the learner's trainer writes
// and resumes it, the evaluator and any other reader take its weights without building a trainer.
//
//   <dir>/vfn-<updates, 12 digits>.ckpt   "FSCKPT01", then three blocks (u64 length + bytes):
//                                          online weights blob, target weights blob, Adam state;
//                                          VFN+P adds two: the HPN's weights blob and its state
//                                          (network + Adam), so one file holds both networks
//   <dir>/vfn-<updates, 12 digits>.json   the commit record: format, shape, updates, versions,
//                                          checkpoint_file, checkpoint_bytes, checkpoint_checksum
//                                          (hex) and checksum_algorithm ("xxh3_64"; "fnv1a64" for
//                                          checkpoints written before XXH3, still read), metrics
//
// The .ckpt is written first and the .json that names it last, each renamed into place, so a
// reader sees a whole checkpoint or none.
#pragma once

#include "foresight/nets/network_shape.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace foresight::nets {

constexpr int kCheckpointFormat = 1;

struct CheckpointContents {
  std::vector<uint8_t> online, target;  ///< weight blobs (weights.hpp)
  std::string optimizer;                ///< the trainer's optimizer state, opaque here
  std::vector<uint8_t> hpn;             ///< VFN+P: the HPN's weights blob (hpn_weights.hpp); empty: none
  std::string hpn_state;                ///< VFN+P: the HPN and its Adam (HybridPredictiveNetwork::save_state)
};

/// A checkpoint written for another network: a configuration error, not corruption.
class CheckpointShapeMismatch : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// "vfn-000000001234"
std::string checkpoint_stem(int64_t updates);
/// Metadata files (vfn-<digits>.json exactly) in `dir`, newest (most updates) first.
std::vector<std::pair<int64_t, std::string>> list_checkpoints(const std::string& dir);
/// {channels, frames, height, width, actions} and, for any network but the VFN (conv3d-q),
/// "network": network_name(shape); a checkpoint of another network is a CheckpointShapeMismatch.
nlohmann::json shape_json(const NetworkShape& shape);

std::vector<uint8_t> encode_checkpoint(const CheckpointContents& contents);
/// Throws std::runtime_error on a bad magic, a truncated block or trailing bytes.
CheckpointContents decode_checkpoint(const std::vector<uint8_t>& bytes);

/// Writes <stem>.ckpt then <stem>.json (the given metadata plus checkpoint_file, checkpoint_bytes,
/// checkpoint_checksum, checksum_algorithm), each atomically; creates `dir`. Returns the .json
/// path. Throws std::runtime_error (after removing what it wrote).
std::string write_checkpoint(const std::string& dir, int64_t updates, const CheckpointContents& contents,
                             nlohmann::json metadata);

struct Checkpoint {
  std::string json_path;
  nlohmann::json meta;
  CheckpointContents contents;
};
/// Reads and verifies one checkpoint (format, shape, the record's values — updates equal to the
/// file name's, target_version in [0, updates], non-negative integer skipped_updates and
/// metrics.version/phase/transitions —, size and checksum of the data file, the container). Throws CheckpointShapeMismatch for another shape, std::runtime_error otherwise.
Checkpoint read_checkpoint(const std::string& json_path, const NetworkShape& shape);

/// A checkpoint as its two files, for moving it whole (served and pulled over DDS:
/// foresight-eval --from-fleet): the record's text as on disk and the data file's bytes, verified
/// (format, the record's values, the data file's size and checksum) but not decoded, so no network
/// shape is needed and the data exists once.
struct CheckpointFiles {
  std::string json_path;
  std::string record;         ///< the .json file's text, byte for byte
  nlohmann::json meta;        ///< the record, parsed
  std::vector<uint8_t> data;  ///< the .ckpt file
  int64_t updates = 0;        ///< the record's updates (= the file name's number)
  int64_t version = -1;       ///< the weights version the learner had (the record's metrics.version; -1: none)
};
/// The record of `json_path` alone (format and values checked; the data file not read):
/// CheckpointFiles without `data`. Throws std::runtime_error when it is unusable.
CheckpointFiles read_checkpoint_record(const std::string& json_path);
/// read_checkpoint_record and the data file, verified. Throws std::runtime_error.
CheckpointFiles read_checkpoint_files(const std::string& json_path);
/// A record and a data file as a pull delivered them, checked as read_checkpoint_files checks
/// files on disk (and the record must name <stem>.ckpt of its own updates). Throws
/// std::runtime_error naming what does not fit.
CheckpointFiles check_checkpoint_files(const std::string& record, std::vector<uint8_t> data);
/// Checks files as a pull delivered them against the network that will load them, before they are
/// written (a forged file with a valid checksum replaced a good one of that name): the record's
/// shape, the data file decoded, its online weights (with `need_hpn` the HPN's too) whole. Throws
/// CheckpointShapeMismatch for another shape, std::runtime_error otherwise.
void verify_checkpoint_files(const CheckpointFiles& files, const NetworkShape& shape, bool need_hpn);
/// Writes checked files into `dir` under their own name (creates `dir`): <stem>.ckpt, then
/// <stem>.json with the record byte for byte, each atomically, so that a reader sees the whole
/// checkpoint or none of it. Returns the .json path; throws std::runtime_error after removing
/// what it wrote.
std::string write_checkpoint_files(const std::string& dir, const CheckpointFiles& files);

/// The online weights of the newest valid checkpoint in `dir` (updates < 0), or of the one written
/// after `updates` updates. Unusable checkpoints are logged and skipped (newest-first search);
/// false when none is usable (or the named one is missing or unusable). Throws
/// CheckpointShapeMismatch when a checkpoint is for another network. `metadata` may be null.
/// With `hpn_weights`, a checkpoint must also hold the HPN (VFN+P), whose weights blob goes there.
bool load_checkpoint_weights(const std::string& dir, int64_t updates, const NetworkShape& shape,
                             std::vector<uint8_t>* online_weights, nlohmann::json* metadata,
                             std::vector<uint8_t>* hpn_weights = nullptr);

/// The run metrics of a checkpoint record (`metadata` as load_checkpoint_weights gives it): its
/// "metrics" object, or the record itself where it has none (older records kept them at the top).
const nlohmann::json& checkpoint_metrics(const nlohmann::json& metadata);

}  // namespace foresight::nets
