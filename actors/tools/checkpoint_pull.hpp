// foresight-eval --from-fleet: pulls a checkpoint from the learner over DDS (docs/distributed.md
// "Pulling checkpoints over DDS"), for an evaluator on a host that shares no file system with it.
// It joins $FORESIGHT_DOMAIN, waits for the learner's announcement, asks for the checkpoint on
// foresight/checkpoint_request, assembles the chunks of foresight/checkpoint_data (bounded by the
// announced size, XXH3-64 of the whole file verified) and writes the .ckpt and then the .json
// into its own directory, each atomically: a pull that fails leaves no file. DDS stays in the .cpp.
#pragma once

#include <cstdint>
#include <string>

namespace foresight::eval {

struct PullOptions {
  int64_t version = -1;   ///< the weights version asked for; -1: the newest
  double timeout_s = 60;  ///< the whole pull, waiting for the learner included
  std::string dir;        ///< where the checkpoint is written
};

struct PulledCheckpoint {
  int64_t version = -1, updates = 0;
  uint64_t bytes = 0;
  std::string json_path;  ///< the record written into PullOptions::dir
};

/// Pulls one checkpoint. A learner restarted during the pull (another instance announced) makes
/// it start again from the new one, once; an assembled file whose checksum does not match makes it
/// ask again, once. Throws std::runtime_error naming what happened (the learner's refusal, a
/// second restart or mismatch, what had arrived at the timeout); nothing is written then.
PulledCheckpoint pull_checkpoint(const PullOptions& options);

}  // namespace foresight::eval
