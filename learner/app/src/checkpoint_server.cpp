#include "checkpoint_server.hpp"

#include "foresight/common/chunks.hpp"
#include "foresight/transport/dds.hpp"
#include "foresight/common/log.hpp"
#include "foresight/common/process.hpp"

#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>

using namespace eprosima::fastdds::dds;

namespace foresight::learner_app {
namespace {

std::string megabytes(uint64_t bytes) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f MB", static_cast<double>(bytes) / 1e6);
  return text;
}

std::string who(const msg::CheckpointRequest& r) {
  return "request " + std::to_string(r.request()) + " of requester " + std::to_string(r.requester());
}

}  // namespace

bool find_served_checkpoint(const std::string& dir, int64_t version, nets::CheckpointFiles* out, std::string* error) {
  int64_t newest = -1;
  std::string unusable;  // why the one asked for could not be served
  // the records first (small): only the data file of the one asked for is read
  for (const auto& [updates, json_path] : nets::list_checkpoints(dir)) {
    nets::CheckpointFiles record;
    try {
      record = nets::read_checkpoint_record(json_path);
      if (newest < 0) newest = record.version;
      if (version >= 0 && record.version != version) continue;
      *out = nets::read_checkpoint_files(json_path);
      return true;
    } catch (const std::exception& e) {
      if (version >= 0 && record.version == version && unusable.empty()) unusable = e.what();
      log::warn("learner: checkpoint ", json_path, " (update ", updates, ") cannot be served: ", e.what());
    }
  }
  if (version < 0)
    *error = "this learner has no valid checkpoint yet";
  else if (!unusable.empty())
    *error = "the checkpoint of version " + std::to_string(version) + " in this learner is unusable: " + unusable;
  else
    *error = "no checkpoint of version " + std::to_string(version) + " in this learner; " +
             (newest >= 0 ? "newest is " + std::to_string(newest) : std::string("it has no valid checkpoint yet"));
  return false;
}

void CheckpointRequests::on_data_available(DataReader* reader) {
  msg::CheckpointRequest r;
  SampleInfo info;
  while (reader->take_next_sample(&r, &info) == ReturnCode_t::RETCODE_OK) {
    if (info.valid_data) add(r);
  }
}

void CheckpointRequests::add(const msg::CheckpointRequest& r) { add(r, monotonic_seconds()); }

uint64_t CheckpointRequests::rate_refused() {
  std::lock_guard<std::mutex> lock(mu_);
  return rate_refused_;
}

void CheckpointRequests::add(const msg::CheckpointRequest& r, double now) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (tokens_at_ >= 0) tokens_ = std::min(kBurst, tokens_ + (now - tokens_at_) * kPerMinute / 60.0);
    tokens_at_ = now;
    if (tokens_ < 1) {
      if (rate_refused_++ % 100 == 0)
        log::warn("learner: checkpoint requests beyond ", kPerMinute, " a minute (burst ", kBurst, "): refused ", who(r),
                  " (", rate_refused_, " refused so far)");
      return;
    }
    tokens_ -= 1;
    queue_.erase(std::remove_if(queue_.begin(), queue_.end(),
                                [&](const msg::CheckpointRequest& q) {
                                  return q.requester() == r.requester() && q.request() < r.request();
                                }),
                 queue_.end());
    if (queue_.size() >= kMaxQueued) {
      if (dropped_++ % 100 == 0)
        log::warn("learner: ", queue_.size(), " checkpoint requests waiting: dropped ", who(queue_.front()), " (", dropped_,
                  " so far)");
      queue_.pop_front();
    }
    queue_.push_back(r);
  }
  cv_.notify_one();
}

bool CheckpointRequests::next(msg::CheckpointRequest* out, double wait_s) {
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait_for(lock, std::chrono::duration<double>(wait_s), [this] { return closed_ || !queue_.empty(); });
  if (closed_ || queue_.empty()) return false;
  *out = queue_.front();
  queue_.pop_front();
  return true;
}

bool CheckpointRequests::superseded(const msg::CheckpointRequest& r) {
  std::lock_guard<std::mutex> lock(mu_);
  return std::any_of(queue_.begin(), queue_.end(), [&](const msg::CheckpointRequest& q) {
    return q.requester() == r.requester() && q.request() > r.request();
  });
}

void CheckpointRequests::close() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    closed_ = true;
  }
  cv_.notify_all();
}

size_t CheckpointRequests::queued() {
  std::lock_guard<std::mutex> lock(mu_);
  return queue_.size();
}

CheckpointServer::CheckpointServer(net::Participant& p, CheckpointRequests& requests, std::string dir, size_t chunk_bytes,
                                   double bytes_per_s, uint64_t instance)
    : requests_(requests), dir_(std::move(dir)), chunk_bytes_(chunk_bytes), bytes_per_s_(bytes_per_s), instance_(instance) {
  writer_ = p.writer(p.topic(net::kCheckpointDataTopic, new msg::CheckpointChunkPubSubType()), "checkpoint_data_writer");
  p.reader(p.topic(net::kCheckpointRequestTopic, new msg::CheckpointRequestPubSubType()), "checkpoint_request_reader",
           &requests_);
  thread_ = std::thread([this] { run(); });
}

CheckpointServer::~CheckpointServer() {
  stop_ = true;
  requests_.close();
  if (thread_.joinable()) thread_.join();
  if (counts_.served + counts_.refused + counts_.aborted > 0)
    log::info("learner: checkpoint pulls: ", counts_.served.load(), " served (", megabytes(counts_.bytes), " sent), ",
              counts_.refused.load(), " refused, ", counts_.aborted.load(), " stopped");
}

void CheckpointServer::run() {
  msg::CheckpointRequest r;
  while (!stop_) {
    if (!requests_.next(&r, 0.2)) continue;
    try {
      serve(r);
    } catch (const std::exception& e) {  // a full disk or memory: this pull fails, training goes on
      ++counts_.aborted;
      log::error("learner: checkpoint ", who(r), " failed: ", e.what());
    }
  }
}

bool CheckpointServer::send(msg::CheckpointChunk& m, const msg::CheckpointRequest& r) {
  PublicationMatchedStatus matched;
  writer_->get_publication_matched_status(matched);
  if (matched.current_count == 0) {
    log::warn("learner: checkpoint ", who(r), ": the requester is gone (no reader matched); stopped after chunk ",
              m.chunk(), " of ", m.chunks());
    return false;
  }
  if (!writer_->write(&m)) {
    log::warn("learner: checkpoint ", who(r), ": the writer gave up at chunk ", m.chunk(), " of ", m.chunks(),
              " (a reader that does not take its samples?)");
    return false;
  }
  return true;
}

void CheckpointServer::serve(const msg::CheckpointRequest& r) {
  msg::CheckpointChunk m;
  m.requester(r.requester());
  m.request(r.request());
  m.learner_instance(instance_);
  m.version(r.version());
  nets::CheckpointFiles f;
  std::string error;
  if (!find_served_checkpoint(dir_, r.version(), &f, &error)) {
    ++counts_.refused;
    log::info("learner: checkpoint ", who(r), " refused: ", error);
    m.error(error);
    send(m, r);
    return;
  }
  const net::ChunkSplitter split(f.data, chunk_bytes_);
  m.version(f.version);
  m.updates(static_cast<uint64_t>(f.updates));
  m.record(f.record);
  m.chunks(split.chunks());
  m.total_bytes(split.total_bytes());
  m.checksum(split.checksum());
  log::info("learner: serving checkpoint v", f.version, " (", f.updates, " updates, ", megabytes(f.data.size()), ", ",
            split.chunks(), " chunks) to ", who(r));
  const double t0 = monotonic_seconds();
  uint64_t sent = 0;
  for (uint32_t c = 0; c < split.chunks(); ++c) {
    const auto [p, n] = split.chunk(c);
    m.chunk(c);
    m.bytes().assign(p, p + n);
    if (!send(m, r)) {
      ++counts_.aborted;
      return;
    }
    sent += n;
    counts_.bytes += n;
    // pacing (at most 1 s a sleep, so that a stop and a newer request are noticed)
    while (bytes_per_s_ > 0 && !stop_ && monotonic_seconds() < t0 + static_cast<double>(sent) / bytes_per_s_)
      pace(bytes_per_s_, t0, static_cast<long long>(sent));
    if (stop_ || requests_.superseded(r)) {
      ++counts_.aborted;
      log::info("learner: checkpoint ", who(r), " stopped after chunk ", c + 1, " of ", split.chunks(),
                stop_ ? " (the learner stops)" : " (the requester asked again)");
      return;
    }
  }
  ++counts_.served;
  log::info("learner: served checkpoint v", f.version, " (", megabytes(f.data.size()), ") to ", who(r), " in ",
            monotonic_seconds() - t0, " s");
}

}  // namespace foresight::learner_app
