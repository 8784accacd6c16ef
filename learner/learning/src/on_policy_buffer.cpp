#include "foresight/learner/on_policy_buffer.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace foresight::learner {

OnPolicyBuffer::OnPolicyBuffer(const nets::NetworkShape& shape, const A2cConfig& config, double frame_value_max)
    : shape_(shape), config_(config), codec_(frame_value_max) {
  nets::plan_vfn(shape);  // validates the shape
  if (config.n_steps < 1) throw std::invalid_argument("OnPolicyBuffer: n_steps must be >= 1");
  if (!(config.gamma >= 0.0 && config.gamma <= 1.0)) throw std::invalid_argument("OnPolicyBuffer: gamma must be in [0, 1]");
  if (config.max_policy_lag < 0) throw std::invalid_argument("OnPolicyBuffer: max_policy_lag must be >= 0");
  if (config.buffer_capacity < 1) throw std::invalid_argument("OnPolicyBuffer: buffer_capacity must be >= 1");
  frame_bytes_ = static_cast<size_t>(shape.frame_floats());
}

PushResult OnPolicyBuffer::push(uint64_t stream, int t, const uint8_t* frame, size_t frame_bytes, int action,
                                float reward, bool done, bool unsafe, int64_t policy_version) {
  ++counters_.pushes;
  auto reject = [this](PushResult r) {
    ++counters_.rejected[static_cast<int>(r)];
    return r;
  };
  if (frame == nullptr || frame_bytes != frame_bytes_) return reject(PushResult::kBadFrameSize);
  if (action < 0 || action >= shape_.actions) return reject(PushResult::kBadAction);
  if (!std::isfinite(reward)) return reject(PushResult::kNonFinite);
  if (t < 0) return reject(PushResult::kBadStep);
  auto it = streams_.find(stream);
  const int last_t = it == streams_.end() || it->second.steps.empty() ? -1 : it->second.steps.back().t;
  if (it != streams_.end() && t <= last_t) return reject(PushResult::kBadStep);

  Frame f = std::make_shared<const std::vector<uint8_t>>(frame, frame + frame_bytes);
  const Step step{t, std::move(f), action, reward, done, policy_version};
  if (unsafe) {
    // A one-step terminal sample of s_t (its history: the stream's steps up to t-1) and the
    // masked action; it does not enter the stream (the real step of t follows).
    Sample u;
    if (it != streams_.end() && t == last_t + 1) {
      Stream tmp;  // the stream's last N-1 frames, then s_t
      const std::deque<Step>& steps = it->second.steps;
      const size_t keep = std::min(steps.size(), static_cast<size_t>(shape_.frames - 1));
      tmp.steps.assign(steps.end() - static_cast<std::ptrdiff_t>(keep), steps.end());
      tmp.steps.push_back(step);
      u.state = stack_of(tmp, tmp.steps.size() - 1);
    } else {
      u.state.assign(static_cast<size_t>(shape_.frames), step.frame);
    }
    u.action = action;
    u.partial_return = reward;
    u.discount = 0.0f;
    u.version = policy_version;
    ready_.push_back(std::move(u));
    ++counters_.samples;
    enforce_capacity();
    return PushResult::kStored;
  }

  if (it == streams_.end()) it = streams_.emplace(stream, Stream{}).first;
  Stream& s = it->second;
  if (!s.steps.empty() && t != last_t + 1) cut(s);  // a lost step: restart after the gap
  s.steps.push_back(step);
  s.last_push = ++pushes_;
  ++waiting_;
  const size_t last = s.steps.size() - 1;
  const size_t n = static_cast<size_t>(config_.n_steps);
  // steps with n successors: bootstrapped from the newest (also when it is the terminal one)
  for (; last - s.waiting_from >= n; ++s.waiting_from, --waiting_) complete(s, s.waiting_from, n, true);
  if (done) {  // the others' returns end with the terminal step's reward
    for (size_t i = s.waiting_from; i <= last; ++i) complete(s, i, last - i + 1, false);
    waiting_ -= last + 1 - s.waiting_from;
    streams_.erase(it);
  } else {
    trim(s);
  }
  enforce_capacity();
  return PushResult::kStored;
}

std::vector<OnPolicyBuffer::Frame> OnPolicyBuffer::stack_of(const Stream& s, size_t i) const {
  const int n = shape_.frames;
  std::vector<Frame> frames(static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) {
    const std::ptrdiff_t idx = static_cast<std::ptrdiff_t>(i) - (n - 1 - k);
    frames[static_cast<size_t>(k)] = s.steps[static_cast<size_t>(std::max<std::ptrdiff_t>(idx, 0))].frame;
  }
  return frames;
}

void OnPolicyBuffer::complete(const Stream& s, size_t i, size_t k, bool bootstrap) {
  Sample x;
  x.state = stack_of(s, i);
  double g = 0.0, discount = 1.0;
  for (size_t j = 0; j < k; ++j) {
    g += discount * s.steps[i + j].reward;
    discount *= config_.gamma;
  }
  if (bootstrap) x.bootstrap = stack_of(s, i + k);
  x.action = s.steps[i].action;
  x.partial_return = static_cast<float>(g);
  x.discount = bootstrap ? static_cast<float>(discount) : 0.0f;
  x.version = s.steps[i].version;
  ready_.push_back(std::move(x));
  ++counters_.samples;
}

void OnPolicyBuffer::cut(Stream& s) {
  const size_t last = s.steps.size() - 1;
  for (size_t i = s.waiting_from; i < last; ++i) complete(s, i, last - i, true);
  if (s.waiting_from <= last) {
    waiting_ -= last + 1 - s.waiting_from;
    ++counters_.incomplete_dropped;  // the step before the gap: no successor, no return
  }
  s.steps.clear();
  s.waiting_from = 0;
}

void OnPolicyBuffer::trim(Stream& s) {
  const size_t history = static_cast<size_t>(shape_.frames - 1);
  while (s.waiting_from > history) {
    s.steps.pop_front();
    --s.waiting_from;
  }
}

void OnPolicyBuffer::enforce_capacity() {
  const size_t cap = static_cast<size_t>(config_.buffer_capacity);
  while (ready_.size() + waiting_ > cap) {
    if (!ready_.empty()) {
      ready_.pop_front();
      ++counters_.overflow_dropped;
      continue;
    }
    auto oldest = streams_.begin();
    for (auto it = streams_.begin(); it != streams_.end(); ++it)
      if (it->second.last_push < oldest->second.last_push) oldest = it;
    const size_t w = oldest->second.steps.size() - oldest->second.waiting_from;
    waiting_ -= w;
    counters_.overflow_dropped += w;
    streams_.erase(oldest);
  }
}

bool OnPolicyBuffer::fresh(int64_t version, int64_t current) const {
  return version >= 0 && version <= current && current - version <= config_.max_policy_lag;
}

void OnPolicyBuffer::write_stack(const std::vector<Frame>& frames, float* out) const {
  for (size_t k = 0; k < frames.size(); ++k) codec_.decode(frames[k]->data(), frame_bytes_, out + k * frame_bytes_);
}

bool OnPolicyBuffer::take(int batch, int64_t current_version, A2cBatch* out) {
  if (batch < 1) throw std::invalid_argument("OnPolicyBuffer::take: batch must be >= 1");
  if (out == nullptr) throw std::invalid_argument("OnPolicyBuffer::take: null output");
  const size_t before = ready_.size();
  ready_.erase(std::remove_if(ready_.begin(), ready_.end(),
                              [&](const Sample& x) { return !fresh(x.version, current_version); }),
               ready_.end());
  counters_.stale_dropped += before - ready_.size();
  if (ready_.size() < static_cast<size_t>(batch)) return false;
  const size_t stack = static_cast<size_t>(shape_.stack_floats());
  out->shape = shape_;
  out->size = batch;
  out->states.resize(static_cast<size_t>(batch) * stack);
  out->bootstrap_states.assign(static_cast<size_t>(batch) * stack, 0.0f);
  out->actions.resize(static_cast<size_t>(batch));
  out->partial_returns.resize(static_cast<size_t>(batch));
  out->bootstrap_discounts.resize(static_cast<size_t>(batch));
  out->policy_versions.resize(static_cast<size_t>(batch));
  for (size_t b = 0; b < static_cast<size_t>(batch); ++b) {
    const Sample& x = ready_.front();
    write_stack(x.state, out->states.data() + b * stack);
    if (!x.bootstrap.empty()) write_stack(x.bootstrap, out->bootstrap_states.data() + b * stack);
    out->actions[b] = x.action;
    out->partial_returns[b] = x.partial_return;
    out->bootstrap_discounts[b] = x.discount;
    out->policy_versions[b] = x.version;
    ready_.pop_front();
  }
  counters_.used += static_cast<uint64_t>(batch);
  return true;
}

OnPolicyStats OnPolicyBuffer::stats() const {
  OnPolicyStats s = counters_;
  s.ready = ready_.size();
  s.waiting = waiting_;
  s.streams = streams_.size();
  return s;
}

}  // namespace foresight::learner
