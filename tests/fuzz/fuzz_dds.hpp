// DDS samples in the fuzz targets: decoding the fuzz bytes as a sample's serialized payload
// (encapsulation + CDR) with the product's type support, as a DataReader does, and encoding
// samples for the seed corpora.
#pragma once

#include "fuzz_util.hpp"

#include "foresight/transport/dds.hpp"

#include <fastdds/rtps/common/SerializedPayload.h>

#include <cstring>
#include <memory>
#include <stdexcept>
#include <vector>

namespace foresight::fuzz {

/// Deserializes one sample from its serialized payload (encapsulation header + CDR) with the
/// product's type support (net::checked_type around the generated one, as Participant::topic
/// registers it). Returns what deserialize() returns; Fast DDS 2.9 ignores that value and hands
/// the (partly) decoded sample to the reader anyway, so the targets call the handler either way.
template <typename PubSubType, typename T>
bool decode_sample(const uint8_t* data, size_t size, T* out) {
  static const std::unique_ptr<eprosima::fastdds::dds::TopicDataType> type(net::checked_type(new PubSubType()));
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(size));
  if (size > 0) std::memcpy(payload.data, data, size);
  payload.length = static_cast<uint32_t>(size);
  return type->deserialize(&payload, out);
}

/// The serialized payload of one sample (for seed generation).
template <typename PubSubType, typename T>
std::vector<uint8_t> encode_sample(T& sample) {
  PubSubType type;
  const uint32_t max = type.getSerializedSizeProvider(&sample)();
  eprosima::fastrtps::rtps::SerializedPayload_t payload(max);
  if (!type.serialize(&sample, &payload)) throw std::runtime_error("serialize failed");
  return std::vector<uint8_t>(payload.data, payload.data + payload.length);
}

/// Appends one sample to a seed in the DDS targets' framing: {u8 kind, u16 length, length bytes}.
inline void append_sample(std::vector<uint8_t>& out, uint8_t kind, const std::vector<uint8_t>& payload) {
  out.push_back(kind);
  const auto n = static_cast<uint16_t>(payload.size());
  out.push_back(static_cast<uint8_t>(n & 0xff));
  out.push_back(static_cast<uint8_t>(n >> 8));
  out.insert(out.end(), payload.begin(), payload.end());
}

}  // namespace foresight::fuzz
