// The one 8-bit code of VelocityMap frames, shared by the actor (frames on the wire), the replay
// (frames stored once) and the prediction datasets: q = round(clamp(v, 0, value_max) · 255 /
// value_max), v = q · value_max / 255. The value_max travels with the frames (TransitionBatch,
// dataset index), so the receiving side decodes exactly what the sending side meant, and bytes
// that arrive encoded are stored as they are. The largest decoding error inside the range is
// value_max / 510.
#pragma once

#include <cstddef>
#include <cstdint>

namespace foresight {

class FrameCodec {
 public:
  /// Throws std::invalid_argument unless value_max is finite and > 0.
  explicit FrameCodec(double value_max = 1.0);
  double value_max() const { return value_max_; }
  /// Encodes n values; returns how many were outside [0, value_max] (stored clipped).
  /// Non-finite values encode as 0 and count as clipped.
  size_t encode(const float* in, size_t n, uint8_t* out) const;
  void decode(const uint8_t* in, size_t n, float* out) const;
  float decode(uint8_t q) const { return lut_[q]; }

 private:
  double value_max_;
  float scale_;  ///< 255 / value_max
  float lut_[256];
};

}  // namespace foresight
