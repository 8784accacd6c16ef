// The type support every Participant registers (net::checked_type): a malformed sample is refused
// by deserialize() instead of throwing Fast CDR's BadParamException through Fast DDS into the
// listener's thread (docs/fuzzing.md, found by tests/fuzz/fuzz_ingest).
#include "foresight/common/dds.hpp"

#include "foresightPubSubTypes.h"

#include <gtest/gtest.h>

#include <memory>

namespace {
using eprosima::fastrtps::rtps::SerializedPayload_t;

template <typename PubSub, typename T>
std::unique_ptr<SerializedPayload_t> encode(T& sample) {
  PubSub type;
  auto payload = std::make_unique<SerializedPayload_t>(type.getSerializedSizeProvider(&sample)());
  EXPECT_TRUE(type.serialize(&sample, payload.get()));
  return payload;
}
}  // namespace

TEST(CheckedType, aMalformedSampleIsRefusedInsteadOfThrowing) {
  foresight::msg::EpisodeSummary e;
  e.crashed(true);
  auto payload = encode<foresight::msg::EpisodeSummaryPubSubType>(e);
  // encapsulation (4 bytes), then actor u32, episode u64, two empty strings (u32 length + NUL): the
  // boolean `crashed` is CDR byte 29
  ASSERT_EQ(payload->data[4 + 29], 1);
  payload->data[4 + 29] = 2;
  foresight::msg::EpisodeSummary out;
  foresight::msg::EpisodeSummaryPubSubType generated;
  EXPECT_ANY_THROW(generated.deserialize(payload.get(), &out));  // the hazard: not caught by the generated code
  std::unique_ptr<eprosima::fastdds::dds::TopicDataType> checked(
      foresight::net::checked_type(new foresight::msg::EpisodeSummaryPubSubType()));
  EXPECT_FALSE(checked->deserialize(payload.get(), &out));
  payload->data[1] = 7;  // an unknown encapsulation
  EXPECT_FALSE(checked->deserialize(payload.get(), &out));
  payload->data[1] = 1;
  payload->data[4 + 29] = 1;
  EXPECT_TRUE(checked->deserialize(payload.get(), &out));
  EXPECT_TRUE(out.crashed());
  EXPECT_STREQ(checked->getName(), generated.getName());
  EXPECT_EQ(checked->m_typeSize, generated.m_typeSize);
}
