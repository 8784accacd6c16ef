// foresight-eval --from-fleet: pulls a checkpoint from the learner over DDS (docs/distributed.md
// "Pulling checkpoints over DDS"), for an evaluator on a host that shares no file system with it.
// It joins $FORESIGHT_DOMAIN, waits for the learner's announcement, asks for the checkpoint on
// foresight/checkpoint_request, assembles the chunks of foresight/checkpoint_data (bounded by the
// announced size and by the evaluator's own, XXH3-64 of the whole file verified, decoded by the
// evaluator before anything is written) and writes the .ckpt and then the .json
// into its own directory, each atomically: a pull that fails leaves no file. DDS stays in the .cpp.
#pragma once

#include "foresight/nets/checkpoint.hpp"

#include <cstdint>
#include <functional>
#include <string>

namespace foresight::eval {

struct PullOptions {
  int64_t version = -1;   ///< the weights version asked for; -1: the newest
  double timeout_s = 60;  ///< the whole pull, waiting for the learner included
  std::string dir;        ///< where the checkpoint is written
  /// The largest file accepted whatever the learner announces (0: the assembler's 1 GiB): the
  /// evaluator's own network's checkpoint with a margin.
  uint64_t max_bytes = 0;
  /// Checks the whole, checksummed files before anything is written (the evaluator decodes them
  /// against its network); throws what does not fit. Empty: not checked.
  std::function<void(const nets::CheckpointFiles&)> verify;
};

struct PulledCheckpoint {
  int64_t version = -1, updates = 0;
  uint64_t bytes = 0;
  std::string json_path;  ///< the record written into PullOptions::dir
};

/// Pulls one checkpoint. The learner is chosen by the actors' rule (fleet::LearnerChoice: another
/// instance counts only once the followed one is gone, or when it precedes it persistently). A
/// learner restarted during the pull makes it start again from the new one, once; an assembled file whose checksum does not match makes it
/// ask again, once. Throws std::runtime_error naming what happened (the learner's refusal, a
/// second restart or mismatch, what had arrived at the timeout); nothing is written then.
PulledCheckpoint pull_checkpoint(const PullOptions& options);

}  // namespace foresight::eval
