// The learner's rate limiter, in the manner of Reverb's SampleToInsertRatio (deepmind/reverb
// rate_limiter.h, Acme's samples_per_insert with an error buffer): the transitions drawn for
// updates (samples) are held at `samples_per_insert` per environment step received (insert), once
// `min_size_to_sample` inserts have arrived, within a band of +-`tolerance` samples:
//
//   diff = samples_per_insert * (inserts - min_size_to_sample) - samples
//   a sample of `batch` is allowed      when inserts >= min_size_to_sample and diff - batch >= -tolerance
//   an insert is allowed (a grant)      when inserts <  min_size_to_sample or  diff + samples_per_insert <= tolerance
//
// The learner waits when it is ahead (no sample allowed); the actors wait when their credit is
// spent: the learner hands out the inserts still allowed (`ceiling() - inserts`) as credit over DDS
// (the Schedule message's grants). With both sides held to the band, a run of E environment steps
// makes the same number of updates on any machine and under any load (to within tolerance / batch).
// Pure and single-threaded: the learner process owns it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <vector>

namespace foresight::learner {

struct RateLimiterConfig {
  double samples_per_insert = 0;  ///< 0: off (every sample and insert allowed once min_size_to_sample is reached)
  int64_t min_size_to_sample = 500;
  double tolerance = 256;         ///< [samples] the band either side of the ratio; at least one batch
  int64_t max_inserts = 0;        ///< the budget in environment steps (fleet.max_env_steps); 0: none
  /// The budget counts as spent this many inserts before max_inserts: the actors step all their
  /// AVs at once, so the last few steps of the budget may fit no actor's round (fleet.actors x
  /// actor.envs x n_avs - 1) and would never come
  int64_t budget_slack = 0;
};

class RateLimiter {
 public:
  /// Throws std::invalid_argument for samples_per_insert < 0, min_size_to_sample < 1, tolerance < 0,
  /// max_inserts < 0 or budget_slack < 0.
  explicit RateLimiter(const RateLimiterConfig& config);

  bool enabled() const { return config_.samples_per_insert > 0; }
  /// Whether `batch` samples may be drawn now.
  bool can_sample(int batch) const;
  /// The inserts allowed in all (received ones included): min_size_to_sample + (samples + tolerance)
  /// / samples_per_insert, capped at max_inserts; unlimited (max_inserts or INT64_MAX) when off.
  int64_t ceiling() const;
  /// Inserts still allowed: ceiling() - inserts, at least 0.
  int64_t credit() const;
  /// The environment-step budget is spent (max_inserts > 0 and reached).
  bool budget_spent() const { return config_.max_inserts > 0 && inserts_ + config_.budget_slack >= config_.max_inserts; }

  void inserted(int64_t n = 1) { inserts_ += n; }
  void sampled(int64_t n) { samples_ += n; }
  /// A resumed learner starts from its checkpoint's counts.
  void restore(int64_t inserts, int64_t samples) {
    inserts_ = inserts;
    samples_ = samples;
  }
  int64_t inserts() const { return inserts_; }
  int64_t samples() const { return samples_; }
  /// Samples per insert so far after the prefill (0 before it).
  double ratio() const;
  const RateLimiterConfig& config() const { return config_; }

 private:
  RateLimiterConfig config_;
  int64_t inserts_ = 0, samples_ = 0;
};

/// The learner's credit split over the actor processes (instances) that sent in the last
/// `active_s` seconds: each active instance may have sent up to received + credit / active; an
/// instance not heard from yet may send `newcomer` = credit / (active + 1) (so a late joiner starts).
struct Grants {
  std::vector<uint64_t> instances;
  std::vector<uint64_t> ceilings;  ///< per instance: the AV steps it may have sent to this learner in all
  uint64_t newcomer = 0;
};

class GrantBook {
 public:
  /// The most senders listed (the actors refuse longer lists: WeightsInbox::kMaxGrants); beyond
  /// it the senders gone quiet are forgotten first, so forged instances cannot grow the book.
  static constexpr size_t kMaxSenders = 4096;
  explicit GrantBook(double active_s = 10.0) : active_s_(active_s) {}
  /// `n` AV steps of actor process `instance` received at `now`.
  void received(uint64_t instance, uint64_t n, double now);
  Grants grants(int64_t credit, double now) const;
  size_t active(double now) const;

 private:
  struct Sender {
    uint64_t received = 0;
    double last = 0;
  };
  double active_s_;
  std::map<uint64_t, Sender> senders_;
};

}  // namespace foresight::learner
