#include "foresight/learner/trainer.hpp"

#include "foresight/common/log.hpp"
#include "foresight/nets/weights.hpp"

#include <ctime>
#include <filesystem>

namespace foresight::learner {

std::string write_trainer_checkpoint(const std::string& dir, const TrainerRecord& r,
                                     const nets::CheckpointContents& contents, const nlohmann::json& metrics) {
  const nlohmann::json meta = {
      {"format", nets::kCheckpointFormat},
      {"model", r.model},
      {"version", r.updates},
      {"updates", r.updates},
      {"target_version", r.target_version},
      {"skipped_updates", r.skipped_updates},
      {"shape", nets::shape_json(r.shape)},
      {"config", r.config},
      {"config_hash", nets::hex64(r.config_hash)},
      {"created_unix", static_cast<int64_t>(std::time(nullptr))},
      {"metrics", metrics},
  };
  const std::string meta_path = nets::write_checkpoint(dir, r.updates, contents, meta);
  keep_newest_checkpoints(dir, r.updates, r.keep_checkpoints);
  return meta_path;
}

void log_resumed(const nets::Checkpoint& ck, uint64_t hash, const std::string& what, const std::string& trainer,
                 int64_t updates) {
  const std::string now = nets::hex64(hash);
  if (ck.meta.value("config_hash", std::string()) != now)
    log::warn("checkpoint ", ck.json_path, " was written with another ", what, " config (hash ",
              ck.meta.value("config_hash", std::string("?")), ", now ", now, "); resuming with the current one");
  log::info("resumed ", trainer, " from ", ck.json_path, " at update ", updates);
}

void keep_newest_checkpoints(const std::string& dir, int64_t newest, int keep) {
  namespace fs = std::filesystem;
  std::error_code ec;
  size_t kept = 0;
  for (const auto& [updates, path] : nets::list_checkpoints(dir)) {
    if (updates > newest) continue;  // issue 12, item 2
    if (++kept <= static_cast<size_t>(keep)) continue;
    fs::remove(path, ec);
    fs::path data = path;
    data.replace_extension(".ckpt");
    fs::remove(data, ec);
  }
}

bool resume_newest_checkpoint(const std::string& dir, const nets::NetworkShape& shape,
                              const std::function<void(const nets::Checkpoint&)>& apply, nlohmann::json* metadata) {
  for (const auto& [updates, meta_path] : nets::list_checkpoints(dir)) {
    try {
      const nets::Checkpoint ck = nets::read_checkpoint(meta_path, shape);
      apply(ck);
      if (metadata != nullptr) *metadata = ck.meta;
      return true;
    } catch (const nets::CheckpointShapeMismatch&) {
      throw;
    } catch (const std::exception& e) {
      log::error("checkpoint ", meta_path, " (update ", updates, ") is unusable: ", e.what(),
                 "; trying the previous one");
    }
  }
  return false;
}

}  // namespace foresight::learner
