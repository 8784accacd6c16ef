#include "checkpointer.hpp"

#include "foresight/common/log.hpp"
#include "foresight/nets/checkpoint.hpp"
#include "foresight/common/process.hpp"

#include "foresightPubSubTypes.h"

#include <fastdds/dds/publisher/DataWriter.hpp>

#include <filesystem>
#include <stdexcept>

namespace foresight::learner_app {

Checkpointer::Checkpointer(learner::Trainer& trainer, std::string dir, double every_s, std::string scenario,
                           uint64_t config_hash, eprosima::fastdds::dds::DataWriter* announcements, uint64_t instance,
                           nlohmann::json run)
    : trainer_(trainer), dir_(std::move(dir)), run_(std::move(run)), every_s_(every_s), scenario_(std::move(scenario)),
      config_hash_(config_hash), announcements_(announcements), instance_(instance) {}

learner::DqnTrainer& Checkpointer::dqn() {
  // the fleet config allows prediction only with the conv3d DQN (read_fleet_config)
  auto* d = dynamic_cast<learner::DqnTrainer*>(&trainer_);
  if (d == nullptr) throw std::logic_error("Checkpointer: the HPN is checkpointed with the DQN trainer only");
  return *d;
}

bool Checkpointer::resume(RunProgress* p) {
  nlohmann::json meta;
  if (hpn_ == nullptr) {
    if (!trainer_.load_latest_checkpoint(dir_, &meta)) return false;
  } else {
    if (!dqn().load_latest_checkpoint(dir_, &meta, [this](const nets::CheckpointContents& c) { hpn_->stage(c); }))
      return false;
    hpn_->apply_staged();
  }
  const nlohmann::json& m = nets::checkpoint_metrics(meta);
  p->version = m.value("version", int64_t{0});
  p->phase = m.value("phase", uint64_t{0});
  p->transitions = m.value("transitions", uint64_t{0});
  p->episodes = m.value("episodes", uint64_t{0});
  p->train_s = m.value("train_s", 0.0);
  p->env_steps = m.value("env_steps", uint64_t{0});
  p->samples = m.value("samples", uint64_t{0});
  saved_updates_ = trainer_.updates();
  saved_transitions_ = p->transitions;
  log::info("learner: resumed from checkpoint version ", p->version, " (", trainer_.updates(), " updates) in ", dir_);
  return true;
}

void Checkpointer::maybe_save(double now, const RunProgress& p) {
  if (last_ < 0) last_ = now;
  if (now - last_ < every_s_) return;
  last_ = now;
  // an idle learner does not rewrite the same checkpoint (a served one stays as it was announced)
  if (trainer_.updates() == saved_updates_ && p.transitions == saved_transitions_) return;
  save("periodic", p);
}

void Checkpointer::save(const char* why, const RunProgress& p) {
  nlohmann::json m{{"version", p.version},         {"phase", p.phase},
                         {"updates", trainer_.updates()}, {"transitions", p.transitions},
                         {"scenario", scenario_},         {"recent_crash_percent", p.recent_crash_percent},
                         {"recent_dt", p.recent_dt},      {"config_hash", config_hash_},
                         {"recent_masked_per_episode", p.recent_masked},
                         {"episodes", p.episodes},        {"train_s", p.train_s},
                         {"env_steps", p.env_steps},      {"samples", p.samples}};
  if (run_.is_object()) m.update(run_);
  if (hpn_ != nullptr) {
    m["hpn_updates"] = hpn_->updates();
    m["hpn_validation_loss"] = hpn_->validation_loss();
  }
  const std::string where =
      hpn_ != nullptr ? dqn().save_checkpoint(dir_, m, hpn_->checkpoint_blocks()) : trainer_.save_checkpoint(dir_, m);
  saved_updates_ = trainer_.updates();
  saved_transitions_ = p.transitions;
  last_saved_ = where;
  announce(where, p);
  log::info("learner: checkpoint v", p.version, " (", why, ") -> ", where);
  if (hpn_ != nullptr && std::string(why) == "final") {
    // the HPN as a model file of its own, for `foresight-predict eval --hpn` (PRE, chain strips)
    const std::string model = dir_ + "/hpn-final.pt";
    hpn_->network().save(model);
    log::info("learner: HPN (", hpn_->updates(), " updates) -> ", model);
  }
}

void Checkpointer::keep_curve(std::string dir, uint64_t every_env_steps) {
  curve_dir_ = std::move(dir);
  curve_every_ = every_env_steps;
  curve_next_ = every_env_steps;
}

void Checkpointer::maybe_curve(const RunProgress& p) {
  if (curve_every_ == 0 || p.env_steps < curve_next_) return;
  while (curve_next_ <= p.env_steps) curve_next_ += curve_every_;
  if (trainer_.updates() != saved_updates_ || p.transitions != saved_transitions_ || last_saved_.empty()) save("curve", p);
  copy_to_curve(p);
}

void Checkpointer::final_curve(const RunProgress& p) {
  if (curve_every_ == 0 || last_saved_.empty()) return;
  copy_to_curve(p);
}

void Checkpointer::copy_to_curve(const RunProgress& p) {
  // the record and its data file, as they are (the record names the file, checksums included)
  namespace fs = std::filesystem;
  try {
    fs::create_directories(curve_dir_);
    const fs::path record(last_saved_);
    const fs::path data = fs::path(record).replace_extension(".ckpt");
    fs::copy_file(data, fs::path(curve_dir_) / data.filename(), fs::copy_options::overwrite_existing);
    fs::copy_file(record, fs::path(curve_dir_) / record.filename(), fs::copy_options::overwrite_existing);
    log::info("learner: learning-curve checkpoint at ", p.env_steps, " AV steps (", trainer_.updates(), " updates) -> ",
              curve_dir_);
  } catch (const std::exception& e) {
    log::warn("learner: learning-curve checkpoint not kept: ", e.what());
  }
}

void Checkpointer::announce(const std::string& json_path, const RunProgress& p) {
  msg::CheckpointAnnouncement a;
  a.version(p.version);
  a.updates(static_cast<uint64_t>(trainer_.updates()));
  a.path(json_path);
  a.crash_percent(p.recent_crash_percent);
  a.dt(p.recent_dt);
  a.learner_instance(instance_);
  try {  // what a reader elsewhere needs: the record (small) and, from it, the file's size and checksum
    const nets::CheckpointFiles record = nets::read_checkpoint_record(json_path);
    a.size_bytes(record.meta.at("checkpoint_bytes").get<uint64_t>());
    if (record.meta.value("checksum_algorithm", std::string()) == "xxh3_64")
      a.checksum(std::stoull(record.meta.at("checkpoint_checksum").get<std::string>(), nullptr, 16));
    a.metrics(record.record);
  } catch (const std::exception& e) {
    log::warn("learner: checkpoint ", json_path, " announced without its record: ", e.what());
  }
  if (announcements_ != nullptr) announcements_->write(&a);
}

}  // namespace foresight::learner_app
