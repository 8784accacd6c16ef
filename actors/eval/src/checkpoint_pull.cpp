#include "checkpoint_pull.hpp"

#include "foresight/common/chunks.hpp"
#include "foresight/transport/dds.hpp"
#include "foresight/common/log.hpp"
#include "foresight/common/process.hpp"
#include "foresight/fleet/contract_msg.hpp"
#include "foresight/fleet/learner_choice.hpp"
#include "foresight/nets/checkpoint.hpp"

#include "foresightPubSubTypes.h"

#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/core/status/SubscriptionMatchedStatus.hpp>

#include <algorithm>
#include <cstdio>
#include <stdexcept>
#include <vector>

using namespace eprosima::fastdds::dds;

namespace foresight::eval {
namespace {

constexpr double kResendS = 5;  ///< no answer to a request this long (matching raced it): ask again
constexpr uint64_t kMinBound = 64ULL << 20;

std::string megabytes(uint64_t bytes) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f MB", static_cast<double>(bytes) / 1e6);
  return text;
}

std::string seconds(double s) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f s", s);
  return text;
}

std::string short_name(const msg::LearnerAnnouncement& a) {
  return "the learner on host " + a.host() + " pid " + std::to_string(a.pid());
}

/// One pull and its state: the learner followed, the request in flight and its chunks.
class Pull {
 public:
  explicit Pull(const PullOptions& o) : o_(o), requester_(new_process_instance()), participant_("foresight-eval") {
    learners_ = participant_.reader(participant_.topic(net::kLearnerTopic, new msg::LearnerAnnouncementPubSubType()),
                                    "latest_reader");
    announcements_ = participant_.reader(
        participant_.topic(net::kCheckpointsTopic, new msg::CheckpointAnnouncementPubSubType()), "latest_reader");
    requests_ = participant_.writer(participant_.topic(net::kCheckpointRequestTopic, new msg::CheckpointRequestPubSubType()),
                                    "checkpoint_request_writer");
    chunks_ = participant_.reader(participant_.topic(net::kCheckpointDataTopic, new msg::CheckpointChunkPubSubType()),
                                  "checkpoint_data_reader");
  }

  PulledCheckpoint run() {
    t0_ = monotonic_seconds();
    const double deadline = t0_ + o_.timeout_s;
    while (monotonic_seconds() < deadline) {
      take_announcements();
      if (have_learner_ && request_ == 0 && matched()) send_request();
      if (request_ != 0 && !answered_ && monotonic_seconds() - sent_at_ > kResendS && matched()) {
        log::info("eval: no answer from ", short_name(learner_), " yet: asking again");
        send_request();
      }
      note_learner_gone();
      if (take_chunks()) return finish();
      chunks_->wait_for_unread_message(eprosima::fastrtps::Duration_t(0, 20000000));
    }
    throw std::runtime_error(timeout_text());
  }

 private:
  bool matched() {
    PublicationMatchedStatus w;
    SubscriptionMatchedStatus r;
    requests_->get_publication_matched_status(w);
    chunks_->get_subscription_matched_status(r);
    return w.current_count > 0 && r.current_count > 0;
  }

  std::string what_asked() const {
    return o_.version < 0 ? std::string("the newest checkpoint") : "checkpoint v" + std::to_string(o_.version);
  }

  void send_request() {
    msg::CheckpointRequest r;
    r.requester(requester_);
    r.request(++request_);
    r.version(o_.version);
    requests_->write(&r);
    sent_at_ = monotonic_seconds();
    answered_ = false;
    assembler_ = net::ChunkAssembler{};
    assembler_.max_total_bytes = bound();
    printed_percent_ = -1;
    log::info("eval: asked ", short_name(learner_), " for ", what_asked(), " (request ", request_, ")");
  }

  /// The largest file accepted: twice the announced size of this learner's newest checkpoint (an
  /// older one of the same network has the same size), else the assembler's default (1 GiB); never
  /// above the evaluator's own bound (PullOptions::max_bytes: a forged announcement of 1.5 GB lifted
  /// it to 3 GB).
  uint64_t bound() const {
    uint64_t b = net::ChunkAssembler::kDefaultMaxTotalBytes;
    if (have_checkpoint_ && checkpoint_.learner_instance() == learner_.learner_instance() && checkpoint_.size_bytes() > 0)
      b = std::min(b, std::max<uint64_t>(2 * checkpoint_.size_bytes(), kMinBound));
    return o_.max_bytes > 0 ? std::min(b, o_.max_bytes) : b;
  }

  void take_announcements() {
    SampleInfo info;
    msg::CheckpointAnnouncement c;
    while (announcements_->take_next_sample(&c, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      checkpoint_ = c;
      have_checkpoint_ = true;
    }
    msg::LearnerAnnouncement a;
    while (learners_->take_next_sample(&a, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      SubscriptionMatchedStatus writers;
      learners_->get_subscription_matched_status(writers);
      // which learner is followed: the actors' rule (fleet::LearnerChoice); announcements of new
      // instances every 0.3 s made every pull fail ("restarted again")
      switch (choice_.add(a, monotonic_seconds(), writers.current_count)) {
        case fleet::LearnerChoice::Verdict::kFirst:
          learner_ = a;
          have_learner_ = true;
          log::info("eval: found ", fleet::describe_learner(a), ", weights version ", a.version(), ", on DDS domain ",
                    net::domain_id());
          break;
        case fleet::LearnerChoice::Verdict::kSame:
          choice_.refresh(a, monotonic_seconds());
          learner_ = a;
          break;
        case fleet::LearnerChoice::Verdict::kReplaced:
        case fleet::LearnerChoice::Verdict::kPrecedes:
          restarted(choice_.followed());
          break;
        case fleet::LearnerChoice::Verdict::kContender:
          if (++ignored_ == 1)
            log::warn("eval: another learner announces itself on the domain (", fleet::describe_learner(a), "); pulling from ",
                      short_name(learner_), ", the one followed (the actors' rule: docs/reliability.md, row 16k)");
          break;
      }
    }
  }

  /// Another learner instance announced itself: the learner was restarted.
  void restarted(const msg::LearnerAnnouncement& a) {
    if (request_ == 0 || !answered_) {  // nothing asked yet, or nothing received: simply follow the new one
      if (request_ != 0) log::info("eval: now pulling from ", short_name(a), " (", short_name(learner_), " sent nothing)");
      learner_ = a;
      request_ = 0;  // sent once the new learner's writer and reader match
      gone_noted_ = false;
      return;
    }
    if (++restarts_ > 1)
      throw std::runtime_error("the learner restarted again during the pull of " + what_asked() + " (now " +
                               fleet::describe_learner(a) + "), after " + progress_text() + "; nothing written");
    log::warn("eval: the learner restarted during the pull (", progress_text(), " from ", short_name(learner_),
              "): pulling again from ", short_name(a));
    learner_ = a;
    request_ = 0;  // sent once the new learner's writer and reader match
    answered_ = false;
    assembler_ = net::ChunkAssembler{};
    gone_noted_ = false;
  }

  void note_learner_gone() {
    if (request_ == 0 || gone_noted_) return;
    SubscriptionMatchedStatus r;
    chunks_->get_subscription_matched_status(r);
    if (r.current_count > 0) return;
    gone_noted_ = true;
    gone_at_ = monotonic_seconds() - t0_;
    log::warn("eval: ", short_name(learner_), " went away during the pull (", progress_text(),
              "); waiting for it to come back until the timeout");
  }

  /// Takes the chunks that arrived; true when the checkpoint is complete and verified.
  bool take_chunks() {
    SampleInfo info;
    msg::CheckpointChunk m;
    while (chunks_->take_next_sample(&m, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data || m.requester() != requester_ || m.request() != request_ || request_ == 0) continue;
      if (m.learner_instance() != learner_.learner_instance()) continue;  // another learner's answer: not ours
      if (!m.error().empty())
        throw std::runtime_error(short_name(learner_) + " cannot serve " + what_asked() + ": " + m.error());
      if (!answered_) {
        answered_ = true;
        record_ = m.record();
        version_ = m.version();
        total_ = m.total_bytes();
        chunk_count_ = m.chunks();
      }
      const uint64_t refused = assembler_.refused, corrupt = assembler_.corrupt;
      const bool done = assembler_.add(static_cast<int64_t>(request_), m.chunk(), m.chunks(), m.total_bytes(), m.checksum(),
                                       m.bytes(), &blob_);
      if (assembler_.refused > refused)
        throw std::runtime_error(short_name(learner_) + " announced a checkpoint of " + std::to_string(m.total_bytes()) +
                                 " bytes in " + std::to_string(m.chunks()) + " chunks; at most " +
                                 std::to_string(assembler_.max_total_bytes) + " bytes are accepted (twice the announced size)");
      if (assembler_.corrupt > corrupt) {
        corrupted();
        return false;
      }
      print_progress();
      if (done) return true;
    }
    return false;
  }

  void corrupted() {
    const std::string what = "checkpoint v" + std::to_string(version_) + " (" + megabytes(total_) + ") from " +
                             short_name(learner_) + ": the XXH3-64 of the assembled file does not match the one its chunks carry";
    if (++mismatches_ > 1)
      throw std::runtime_error(what + ", again after asking a second time (chunks corrupted on the way, or by the sender); "
                                      "nothing written");
    log::warn("eval: ", what, "; asking again");
    send_request();
  }

  std::string progress_text() const {
    if (request_ == 0 || !answered_) return "no chunk received";
    return std::to_string(assembler_.received) + " of " + std::to_string(chunk_count_) + " chunks of checkpoint v" +
           std::to_string(version_) + " (" + megabytes(static_cast<uint64_t>(static_cast<double>(total_) * assembler_.received /
                                                                             std::max<uint32_t>(chunk_count_, 1))) +
           " of " + megabytes(total_) + ")";
  }

  void print_progress() {
    const int percent = static_cast<int>(100.0 * assembler_.received / std::max<uint32_t>(chunk_count_, 1));
    if (percent / 10 == printed_percent_ / 10 && printed_percent_ >= 0) return;
    printed_percent_ = percent;
    log::info("eval: pulling checkpoint v", version_, " (", megabytes(total_), ") from ", short_name(learner_), ": ", percent,
              "%");
  }

  PulledCheckpoint finish() {
    const uint64_t size = blob_.size();
    nets::CheckpointFiles f;
    try {
      f = nets::check_checkpoint_files(record_, std::move(blob_));
    } catch (const std::exception& e) {
      throw std::runtime_error("checkpoint v" + std::to_string(version_) + " from " + short_name(learner_) +
                               " arrived whole but does not fit its record: " + e.what() + "; nothing written");
    }
    if (o_.verify) {  // before anything is written: a forged file must not replace a good one of that name
      try {
        o_.verify(f);
      } catch (const std::exception& e) {
        throw std::runtime_error("checkpoint v" + std::to_string(version_) + " from " + short_name(learner_) +
                                 " arrived whole and matches its checksum, but does not load: " + e.what() +
                                 "; nothing written (the files in " + o_.dir + " are as they were)");
      }
    }
    PulledCheckpoint p;
    p.json_path = nets::write_checkpoint_files(o_.dir, f);
    p.version = f.version;
    p.updates = f.updates;
    p.bytes = size;
    log::info("eval: pulled checkpoint v", p.version, " (", p.updates, " updates, ", megabytes(size), ", ", chunk_count_,
              " chunks) from ", short_name(learner_), " in ", seconds(monotonic_seconds() - t0_), " -> ", p.json_path);
    return p;
  }

  std::string timeout_text() const {
    const std::string after = "after " + seconds(o_.timeout_s) + " (--pull-timeout)";
    if (!have_learner_)
      return "no learner announced itself on DDS domain " + std::to_string(net::domain_id()) + " " + after +
             " (is one running, with this FORESIGHT_DOMAIN?)";
    if (request_ == 0)
      return fleet::describe_learner(learner_) + " did not match the checkpoint topics " + after +
             " (a learner that does not serve checkpoints?)";
    if (!answered_) return "no answer from " + fleet::describe_learner(learner_) + " to a request for " + what_asked() + " " + after;
    std::string text = "the pull timed out " + after + ": received " + progress_text() + " from " + short_name(learner_);
    if (gone_noted_) text += ", which went away at " + seconds(gone_at_);
    return text + "; nothing written";
  }

  const PullOptions o_;
  const uint64_t requester_;
  net::Participant participant_;
  DataReader* learners_ = nullptr;
  DataReader* announcements_ = nullptr;
  DataWriter* requests_ = nullptr;
  DataReader* chunks_ = nullptr;

  msg::LearnerAnnouncement learner_;
  bool have_learner_ = false;
  msg::CheckpointAnnouncement checkpoint_;
  bool have_checkpoint_ = false;
  uint64_t request_ = 0;  ///< the request in flight (0: none yet)
  double t0_ = 0, sent_at_ = 0, gone_at_ = 0;
  bool answered_ = false, gone_noted_ = false;
  int restarts_ = 0, mismatches_ = 0;
  fleet::LearnerChoice choice_;
  uint64_t ignored_ = 0;  ///< announcements of other learners while the followed one is there
  net::ChunkAssembler assembler_;
  std::vector<uint8_t> blob_;
  std::string record_;
  int64_t version_ = -1;
  uint64_t total_ = 0;
  uint32_t chunk_count_ = 0;
  int printed_percent_ = -1;
};

}  // namespace

PulledCheckpoint pull_checkpoint(const PullOptions& options) { return Pull(options).run(); }

}  // namespace foresight::eval
