#include "foresight/common/frame_codec.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace foresight {

FrameCodec::FrameCodec(double value_max) : value_max_(value_max) {
  if (!(value_max > 0.0) || !std::isfinite(value_max))
    throw std::invalid_argument("frame value_max must be a finite number > 0, got " + std::to_string(value_max));
  scale_ = static_cast<float>(255.0 / value_max);
  for (int i = 0; i < 256; ++i) lut_[i] = static_cast<float>(i * value_max / 255.0);
}

size_t FrameCodec::encode(const float* in, size_t n, uint8_t* out) const {
  const float vmax = static_cast<float>(value_max_);
  size_t clipped = 0;
  for (size_t i = 0; i < n; ++i) {
    float v = in[i];
    if (!(v >= 0.0f && v <= vmax)) {  // also NaN
      ++clipped;
      v = v > vmax ? vmax : 0.0f;
    }
    out[i] = static_cast<uint8_t>(std::lround(v * scale_));
  }
  return clipped;
}

void FrameCodec::decode(const uint8_t* in, size_t n, float* out) const {
  for (size_t i = 0; i < n; ++i) out[i] = lut_[in[i]];
}

}  // namespace foresight
