#include "foresight/learner/replay_buffer.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace foresight::learner {

const char* to_string(PushResult r) {
  switch (r) {
    case PushResult::kStored: return "stored";
    case PushResult::kBadFrameSize: return "bad frame size";
    case PushResult::kNonFinite: return "non-finite value";
    case PushResult::kBadAction: return "action out of range";
    case PushResult::kBadStep: return "step out of order";
    case PushResult::kBadExtras: return "K or predicted frames missing or of the wrong size";
  }
  return "?";
}

ReplayBuffer::ReplayBuffer(const nets::NetworkShape& shape, const ReplayConfig& config)
    : shape_(shape), config_(config), codec_(config.frame_value_max) {
  nets::plan_vfn(shape);  // validates the shape
  if (config.capacity < 1) throw std::invalid_argument("replay capacity must be >= 1");
  if (!(config.crash_share >= 0.0 && config.crash_share <= 1.0))
    throw std::invalid_argument("replay crash_share must be in [0, 1]");
  if (config.crash_steps_before < 0) throw std::invalid_argument("replay crash_steps_before must be >= 0");
  if (config.predicted_frames < 0 || config.predicted_frames >= shape.frames)
    throw std::invalid_argument("replay predicted_frames must be in [0, frames)");
  if (config.k_floats < 0) throw std::invalid_argument("replay k_floats must be >= 0");
  k_in_stack_ = shape.k_floats > 0;
  if (k_in_stack_ && (config.k_floats < 1 || shape.k_floats != shape.frames * config.k_floats))
    throw std::invalid_argument("replay: a kinematic network input of " + std::to_string(shape.k_floats) +
                                " floats needs K of " + std::to_string(shape.frames) + " frames stored (k_floats " +
                                std::to_string(config.k_floats) + ")");
  rebalance_ = config.crash_share > 0.0;
  frame_bytes_ = static_cast<size_t>(shape.frame_floats());
  history_frames_ = shape.frames - config.predicted_frames;
  const size_t cap = static_cast<size_t>(config.capacity);
  // Default-initialised: pages are committed by the OS only as frames are written.
  pixels_.reset(new uint8_t[cap * frame_bytes_]);
  if (config.predicted_frames > 0) predicted_.reset(new uint8_t[cap * frame_bytes_ * config.predicted_frames]);
  if (config.k_floats > 0) k_.reset(new float[cap * static_cast<size_t>(config.k_floats)]);
  if (k_in_stack_ && config.predicted_frames > 0)
    predicted_k_.reset(new float[cap * static_cast<size_t>(config.predicted_frames) * static_cast<size_t>(config.k_floats)]);
  frames_.resize(cap);
  trans_.resize(cap);
  leaves_ = 1;
  while (leaves_ < cap) leaves_ <<= 1;
  tree_.assign(2 * leaves_, 0.0);
  crash_tree_.assign(2 * leaves_, 0.0);
  streams_.reserve(cap);
}

size_t ReplayBuffer::bytes_for(const nets::NetworkShape& shape, int capacity, int predicted_frames, int k_floats) {
  size_t leaves = 1;
  while (leaves < static_cast<size_t>(capacity)) leaves <<= 1;
  const size_t cap = static_cast<size_t>(capacity);
  return cap * static_cast<size_t>(shape.frame_floats()) * (1 + static_cast<size_t>(predicted_frames)) +
         cap * static_cast<size_t>(k_floats) * sizeof(float) + cap * (sizeof(FrameMeta) + sizeof(TransMeta)) +
         4 * leaves * sizeof(double) + cap * (sizeof(StreamState) + sizeof(uint64_t) + 2 * sizeof(void*));
}

uint64_t ReplayBuffer::rejected() const {
  uint64_t n = 0;
  for (int i = 1; i < kPushResultCount; ++i) n += counters_.rejected[i];
  return n;
}

ReplayStats ReplayBuffer::stats() const {
  ReplayStats s = counters_;
  s.transitions = live_transitions_;
  s.sampleable = sampleable_;
  s.frames = live_frames_;
  s.streams = streams_.size();
  s.bytes = bytes_for(shape_, config_.capacity, config_.predicted_frames, config_.k_floats);
  s.crash_transitions = crash_live_;
  s.sampled = sampled_;
  s.crash_sampled = crash_sampled_;
  for (const FrameMeta& f : frames_) s.bytes += f.late_users.capacity() * sizeof(f.late_users[0]);
  return s;
}

PushResult ReplayBuffer::push(uint64_t stream, int t, const float* frame, int action, float reward, bool done,
                              bool unsafe, bool crashed) {
  return push(stream, t, frame, frame_bytes_, action, reward, done, unsafe, crashed);
}

PushResult ReplayBuffer::push(uint64_t stream, int t, const float* frame, size_t frame_floats, int action,
                              float reward, bool done, bool unsafe, bool crashed) {
  return push_frame(stream, t, frame, nullptr, frame_floats, nullptr, action, reward, done, unsafe, crashed);
}

PushResult ReplayBuffer::push_encoded(uint64_t stream, int t, const uint8_t* frame, size_t frame_bytes, int action,
                                      float reward, bool done, bool unsafe, bool crashed) {
  return push_frame(stream, t, nullptr, frame, frame_bytes, nullptr, action, reward, done, unsafe, crashed);
}

PushResult ReplayBuffer::push_encoded(uint64_t stream, int t, const uint8_t* frame, size_t frame_bytes,
                                      const FrameExtras& extras, int action, float reward, bool done, bool unsafe,
                                      bool crashed) {
  return push_frame(stream, t, nullptr, frame, frame_bytes, &extras, action, reward, done, unsafe, crashed);
}

PushResult ReplayBuffer::push_frame(uint64_t stream, int t, const float* frame, const uint8_t* encoded, size_t size,
                                    const FrameExtras* extras, int action, float reward, bool done, bool unsafe,
                                    bool crashed) {
  ++counters_.pushes;
  auto reject = [this](PushResult r) {
    ++counters_.rejected[static_cast<int>(r)];
    return r;
  };
  if ((frame == nullptr && encoded == nullptr) || size != frame_bytes_) return reject(PushResult::kBadFrameSize);
  if (action < 0 || action >= shape_.actions) return reject(PushResult::kBadAction);
  if (!std::isfinite(reward)) return reject(PushResult::kNonFinite);
  if (t < 0) return reject(PushResult::kBadStep);
  if (const PushResult r = check_frame(frame, encoded, size, extras); r != PushResult::kStored) return reject(r);

  auto it = streams_.find(stream);
  if (it != streams_.end() && !frame_live(it->second.frame)) {  // its frames are gone: start afresh
    streams_.erase(it);
    it = streams_.end();
  }
  if (it != streams_.end()) {
    const StreamState& st = it->second;
    if (t < st.last_t || (t == st.last_t && !unsafe && st.has_real)) return reject(PushResult::kBadStep);
  }

  const TransitionInfo info{stream, t, action, reward, done, unsafe, crashed};
  const bool terminal = done || unsafe;
  Link tr;
  if (it == streams_.end()) {
    const Link f = store_frame(frame, encoded, extras, Link{});
    tr = store_transition(f, Link{}, info, terminal);
    streams_.emplace(stream, StreamState{t, f, unsafe ? Link{} : tr, !unsafe, Link{}});
  } else {
    StreamState& st = it->second;
    if (t == st.last_t) {  // the real action and the masked unsafe ones of one step share a frame
      tr = store_transition(st.frame, unsafe ? Link{} : st.prev_real, info, terminal);
      frames_[st.frame.slot].late_users.emplace_back(tr.slot, tr.gen);
      if (!unsafe) {
        st.pending = tr;
        st.has_real = true;
      }
    } else {
      const bool consecutive = t == st.last_t + 1;
      const Link f = store_frame(frame, encoded, extras, consecutive ? st.frame : Link{});
      if (trans_live(st.pending) && !trans_[st.pending.slot].ready) {
        if (consecutive) {
          trans_[st.pending.slot].next = f;
          make_ready(st.pending.slot);
        } else {
          ++counters_.orphaned;  // a step went missing: transition last_t has no next state
        }
      }
      const Link prev_real = consecutive && st.has_real ? st.pending : Link{};
      tr = store_transition(f, unsafe ? Link{} : prev_real, info, terminal);
      st = StreamState{t, f, unsafe ? Link{} : tr, !unsafe, prev_real};
    }
  }
  if (crashed) mark_before_crash(tr);
  if (streams_.size() > 2 * static_cast<size_t>(config_.capacity)) prune_streams();
  return PushResult::kStored;
}

PushResult ReplayBuffer::check_frame(const float* frame, const uint8_t* encoded, size_t size,
                                     const FrameExtras* extras) const {
  if ((frame == nullptr && encoded == nullptr) || size != frame_bytes_) return PushResult::kBadFrameSize;
  if (frame != nullptr) {
    for (size_t i = 0; i < frame_bytes_; ++i)
      if (!std::isfinite(frame[i])) return PushResult::kNonFinite;
  }
  if (config_.k_floats > 0 || config_.predicted_frames > 0) {
    if (extras == nullptr) return PushResult::kBadExtras;
    if (config_.k_floats > 0 && (extras->k == nullptr || extras->k_size != static_cast<size_t>(config_.k_floats)))
      return PushResult::kBadExtras;
    if (config_.predicted_frames > 0 &&
        (extras->predicted == nullptr || extras->predicted_size != frame_bytes_ * config_.predicted_frames))
      return PushResult::kBadExtras;
    for (size_t i = 0; i < extras->k_size && config_.k_floats > 0; ++i)
      if (!std::isfinite(extras->k[i])) return PushResult::kNonFinite;
    if (predicted_k_) {
      const size_t want = static_cast<size_t>(config_.predicted_frames) * static_cast<size_t>(config_.k_floats);
      if (extras->predicted_k == nullptr || extras->predicted_k_size != want) return PushResult::kBadExtras;
      for (size_t i = 0; i < want; ++i)
        if (!std::isfinite(extras->predicted_k[i])) return PushResult::kNonFinite;
    }
  }
  return PushResult::kStored;
}

PushResult ReplayBuffer::push_final_observation(uint64_t stream, int t, const uint8_t* frame, size_t frame_bytes,
                                                const FrameExtras* extras) {
  return final_observation(stream, t, nullptr, frame, frame_bytes, extras);
}

PushResult ReplayBuffer::push_final_observation(uint64_t stream, int t, const float* frame, size_t frame_floats,
                                                const FrameExtras* extras) {
  return final_observation(stream, t, frame, nullptr, frame_floats, extras);
}

PushResult ReplayBuffer::final_observation(uint64_t stream, int t, const float* frame, const uint8_t* encoded,
                                           size_t size, const FrameExtras* extras) {
  ++counters_.pushes;
  auto reject = [this](PushResult r) {
    ++counters_.rejected[static_cast<int>(r)];
    return r;
  };
  if (const PushResult r = check_frame(frame, encoded, size, extras); r != PushResult::kStored) return reject(r);
  auto it = streams_.find(stream);
  if (it == streams_.end() || !frame_live(it->second.frame) || t != it->second.last_t + 1) return reject(PushResult::kBadStep);
  StreamState& st = it->second;
  if (!trans_live(st.pending) || trans_[st.pending.slot].ready) return reject(PushResult::kBadStep);  // nothing waits for it
  const Link f = store_frame(frame, encoded, extras, st.frame);
  trans_[st.pending.slot].next = f;
  make_ready(st.pending.slot);
  st = StreamState{t, f, Link{}, false, Link{}};  // the episode is over: nothing follows
  return PushResult::kStored;
}

ReplayBuffer::Link ReplayBuffer::store_frame(const float* frame, const uint8_t* encoded, const FrameExtras* extras,
                                             Link prev) {
  const uint32_t slot = static_cast<uint32_t>(frame_head_ % config_.capacity);
  FrameMeta& m = frames_[slot];
  if (m.gen != 0) {
    // Transitions that reused this frame after it was stored may outlive it: retire them now.
    for (const auto& [tslot, tgen] : m.late_users)
      if (trans_[tslot].gen == tgen) invalidate(tslot);
  } else {
    ++live_frames_;
  }
  m.late_users.clear();
  m.gen = ++frame_head_;
  m.prev = prev;
  uint8_t* px = pixels_.get() + static_cast<size_t>(slot) * frame_bytes_;
  if (encoded != nullptr) {
    std::memcpy(px, encoded, frame_bytes_);
  } else {
    counters_.clipped_values += codec_.encode(frame, frame_bytes_, px);
  }
  if (config_.predicted_frames > 0)  // checked by push_frame
    std::memcpy(predicted_.get() + static_cast<size_t>(slot) * frame_bytes_ * config_.predicted_frames, extras->predicted,
                extras->predicted_size);
  if (config_.k_floats > 0)
    std::memcpy(k_.get() + static_cast<size_t>(slot) * config_.k_floats, extras->k, extras->k_size * sizeof(float));
  if (predicted_k_)
    std::memcpy(predicted_k_.get() + static_cast<size_t>(slot) * extras->predicted_k_size, extras->predicted_k,
                extras->predicted_k_size * sizeof(float));
  return Link{slot, m.gen};
}

ReplayBuffer::Link ReplayBuffer::store_transition(Link frame, Link prev, const TransitionInfo& info, bool ready) {
  const uint32_t slot = static_cast<uint32_t>(trans_head_ % config_.capacity);
  TransMeta& m = trans_[slot];
  if (m.gen != 0)
    invalidate(slot);
  m.gen = ++trans_head_;
  m.frame = frame;
  m.next = Link{};
  m.prev = prev;
  m.info = info;
  m.ready = false;
  ++live_transitions_;
  crash_live_ += info.crash;
  if (ready) make_ready(slot);
  return Link{slot, m.gen};
}

void ReplayBuffer::make_ready(uint32_t slot) {
  TransMeta& m = trans_[slot];
  m.ready = true;
  ++sampleable_;
  set_weight(tree_of(m.info), slot, weight_of(m.info));
}

void ReplayBuffer::invalidate(uint32_t slot) {
  TransMeta& m = trans_[slot];
  if (m.gen == 0) return;
  if (m.ready) {
    --sampleable_;
    set_weight(tree_of(m.info), slot, 0.0);
  }
  m.ready = false;
  m.gen = 0;
  --live_transitions_;
  crash_live_ -= m.info.crash;
}

void ReplayBuffer::mark_before_crash(Link crash) {
  Link l = trans_[crash.slot].prev;
  for (int k = 0; k < config_.crash_steps_before && trans_live(l); ++k) {
    TransMeta& m = trans_[l.slot];
    if (!m.info.crash) {
      if (m.ready) set_weight(tree_of(m.info), l.slot, 0.0);
      m.info.crash = true;
      ++crash_live_;
      if (m.ready) set_weight(tree_of(m.info), l.slot, weight_of(m.info));  // the weight may depend on it
    }
    l = m.prev;
  }
}

double ReplayBuffer::weight_of(const TransitionInfo& info) const {
  if (!weight_) return 1.0;
  const double w = weight_(info);
  return (w > 0.0 && std::isfinite(w)) ? w : 0.0;
}

void ReplayBuffer::set_weight(std::vector<double>& tree, uint32_t slot, double w) {
  size_t i = leaves_ + slot;
  tree[i] = w;
  // Parents are recomputed from their children (not updated by deltas), so no drift accumulates.
  for (i >>= 1; i >= 1; i >>= 1) tree[i] = tree[2 * i] + tree[2 * i + 1];
}

void ReplayBuffer::set_sampling_weight(std::function<double(const TransitionInfo&)> weight) {
  weight_ = std::move(weight);
  std::fill(tree_.begin(), tree_.end(), 0.0);
  std::fill(crash_tree_.begin(), crash_tree_.end(), 0.0);
  for (size_t s = 0; s < trans_.size(); ++s)
    if (trans_[s].gen != 0 && trans_[s].ready) tree_of(trans_[s].info)[leaves_ + s] = weight_of(trans_[s].info);
  for (size_t i = leaves_ - 1; i >= 1; --i) {
    tree_[i] = tree_[2 * i] + tree_[2 * i + 1];
    crash_tree_[i] = crash_tree_[2 * i] + crash_tree_[2 * i + 1];
  }
}

void ReplayBuffer::prune_streams() {
  for (auto it = streams_.begin(); it != streams_.end();) {
    if (!frame_live(it->second.frame))
      it = streams_.erase(it);
    else
      ++it;
  }
}

void ReplayBuffer::history_slots(Link last, int n, uint32_t* s) const {
  // Slots oldest first: follow prev links back from the newest frame; where a link is missing
  // (episode start, gap) or stale (evicted), repeat the oldest frame reached.
  s[n - 1] = last.slot;
  for (int k = n - 2; k >= 0; --k) {
    const Link& prev = frames_[s[k + 1]].prev;
    s[k] = frame_live(prev) ? prev.slot : s[k + 1];
  }
}

void ReplayBuffer::write_stack(Link last, float* out) const {
  const int n = history_frames_;
  uint32_t slots[256];
  std::vector<uint32_t> big;
  uint32_t* s = slots;
  if (n > 256) {
    big.resize(n);
    s = big.data();
  }
  history_slots(last, n, s);
  for (int k = 0; k < n; ++k) {
    const uint8_t* px = pixels_.get() + static_cast<size_t>(s[k]) * frame_bytes_;
    float* o = out + static_cast<size_t>(k) * frame_bytes_;
    codec_.decode(px, frame_bytes_, o);
  }
  // VFN+P: the newest frame's predicted frames o'_{t+1..t+M} after the history
  if (config_.predicted_frames > 0) {
    const size_t bytes = frame_bytes_ * config_.predicted_frames;
    codec_.decode(predicted_.get() + static_cast<size_t>(last.slot) * bytes, bytes, out + static_cast<size_t>(n) * frame_bytes_);
  }
  if (!k_in_stack_) return;
  // the kinematic input: K of each history frame, then (VFN+P) the newest frame's K' of each predicted one
  const size_t kf = static_cast<size_t>(config_.k_floats);
  float* ko = out + static_cast<size_t>(shape_.frames) * frame_bytes_;
  for (int k = 0; k < n; ++k) std::memcpy(ko + static_cast<size_t>(k) * kf, k_.get() + static_cast<size_t>(s[k]) * kf, kf * sizeof(float));
  if (predicted_k_) {
    const size_t m = static_cast<size_t>(config_.predicted_frames) * kf;
    std::memcpy(ko + static_cast<size_t>(n) * kf, predicted_k_.get() + static_cast<size_t>(last.slot) * m, m * sizeof(float));
  }
}

bool ReplayBuffer::sample_prediction(int batch, int window, RandomStream& rng, const std::function<bool(uint64_t)>& accept,
                                     PredictionBatch* out) const {
  if (batch < 1 || window < 1) throw std::invalid_argument("ReplayBuffer::sample_prediction: batch and window must be >= 1");
  *out = PredictionBatch{};
  if (config_.k_floats < 1 || sampleable_ == 0) return false;
  const size_t kf = static_cast<size_t>(config_.k_floats), ff = frame_bytes_, w = static_cast<size_t>(window);
  out->size = batch;
  out->window = window;
  out->vm_in.resize(static_cast<size_t>(batch) * w * ff);
  out->k_in.resize(static_cast<size_t>(batch) * w * kf);
  out->vm_out.resize(static_cast<size_t>(batch) * ff);
  out->k_out.resize(static_cast<size_t>(batch) * kf);
  std::vector<uint32_t> slots(w);
  const double total = tree_[1] + crash_tree_[1];
  int found = 0;
  for (long attempt = 0; found < batch && attempt < 64L * batch; ++attempt) {
    // uniform over every sampleable transition: a class in proportion to its weight, then within it
    const bool crash = crash_tree_[1] > 0.0 && rng.uniform() * total < crash_tree_[1];
    const std::vector<double>& tree = crash ? crash_tree_ : tree_;
    if (!(tree[1] > 0.0)) continue;
    const TransMeta& m = trans_[draw(tree, rng)];
    if (m.next.gen == 0 || m.info.unsafe || !frame_live(m.next) || !accept(m.info.stream)) continue;
    history_slots(m.frame, window, slots.data());
    for (size_t k = 0; k < w; ++k) {
      codec_.decode(pixels_.get() + static_cast<size_t>(slots[k]) * ff, ff, out->vm_in.data() + (found * w + k) * ff);
      std::memcpy(out->k_in.data() + (found * w + k) * kf, k_.get() + static_cast<size_t>(slots[k]) * kf, kf * sizeof(float));
    }
    codec_.decode(pixels_.get() + static_cast<size_t>(m.next.slot) * ff, ff, out->vm_out.data() + found * ff);
    std::memcpy(out->k_out.data() + found * kf, k_.get() + static_cast<size_t>(m.next.slot) * kf, kf * sizeof(float));
    ++found;
  }
  if (found < batch) {
    *out = PredictionBatch{};
    return false;
  }
  return true;
}

uint32_t ReplayBuffer::draw(const std::vector<double>& tree, RandomStream& rng) const {
  const double total = tree[1];
  size_t i = 1;
  for (int attempt = 0;; ++attempt) {
    double u = rng.uniform() * total;
    i = 1;
    while (i < leaves_) {
      const double left = tree[2 * i];
      if (u < left) {
        i = 2 * i;
      } else {
        u -= left;
        i = 2 * i + 1;
      }
    }
    // Rounding can walk into a zero-weight leaf at the right edge; draw again.
    if (tree[i] > 0.0 || attempt > 64) break;
  }
  if (!(tree[i] > 0.0)) {  // pathological rounding: take the first leaf with weight
    i = 1;
    while (i < leaves_) i = tree[2 * i] > 0.0 ? 2 * i : 2 * i + 1;
  }
  return static_cast<uint32_t>(i - leaves_);
}

bool ReplayBuffer::sample(int batch, RandomStream& rng, Batch* out) const {
  if (batch < 1) throw std::invalid_argument("ReplayBuffer::sample: batch must be >= 1");
  if (out == nullptr) throw std::invalid_argument("ReplayBuffer::sample: null output");
  // crash_tree_ holds weight only when re-balancing; then a draw picks its class first.
  const double total = tree_[1], crash_total = crash_tree_[1];
  if (sampleable_ == 0 || !(total > 0.0 || crash_total > 0.0)) {
    *out = Batch{};
    return false;
  }
  const double share = !(crash_total > 0.0) ? 0.0 : !(total > 0.0) ? 1.0 : config_.crash_share;
  const size_t stack = static_cast<size_t>(shape_.stack_floats());
  out->shape = shape_;
  out->size = batch;
  out->states.resize(batch * stack);
  out->next_states.resize(batch * stack);
  out->actions.resize(batch);
  out->rewards.resize(batch);
  out->dones.resize(batch);
  out->info.resize(batch);
  uint64_t crash_drawn = 0;
  for (int b = 0; b < batch; ++b) {
    const bool from_crash = share >= 1.0 || (share > 0.0 && rng.uniform() < share);
    const TransMeta& m = trans_[draw(from_crash ? crash_tree_ : tree_, rng)];
    crash_drawn += m.info.crash;
    const bool terminal = m.next.gen == 0;
    write_stack(m.frame, out->states.data() + b * stack);
    float* next = out->next_states.data() + b * stack;
    if (terminal)
      std::fill(next, next + stack, 0.0f);
    else
      write_stack(m.next, next);
    out->actions[b] = m.info.action;
    out->rewards[b] = m.info.reward;
    out->dones[b] = terminal ? 1.0f : 0.0f;
    out->info[b] = m.info;
  }
  sampled_ += static_cast<uint64_t>(batch);
  crash_sampled_ += crash_drawn;
  return true;
}

}  // namespace foresight::learner
