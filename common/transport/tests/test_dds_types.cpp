// The type support every Participant registers (net::checked_type): a malformed sample is refused
// by deserialize() instead of throwing Fast CDR's BadParamException through Fast DDS into the
// listener's thread (docs/fuzzing.md, found by tests/fuzz/fuzz_ingest).
#include "foresight/transport/dds.hpp"

#include "foresightPubSubTypes.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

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

// The identity a secured participant takes, and the unicast discovery peers (docs/distributed.md
// "A fleet on several machines").
TEST(Security, theRoleComesFromTheProcessUnlessTheEnvironmentNamesOne) {
  unsetenv("FORESIGHT_SECURITY_ROLE");
  EXPECT_EQ(foresight::net::security_role("foresight-learner"), "learner");
  EXPECT_EQ(foresight::net::security_role("foresight-actor-3"), "actor");
  EXPECT_EQ(foresight::net::security_role("foresight-actor-3-sender"), "actor");
  EXPECT_EQ(foresight::net::security_role("foresight-monitor"), "monitor");
  EXPECT_EQ(foresight::net::security_role("foresight-eval"), "evaluator");
  EXPECT_THROW(foresight::net::security_role("foresight-inject"), std::runtime_error);
  setenv("FORESIGHT_SECURITY_ROLE", "actor", 1);
  EXPECT_EQ(foresight::net::security_role("foresight-inject"), "actor");
  unsetenv("FORESIGHT_SECURITY_ROLE");
}

TEST(Security, peersAreCheckedIPv4Addresses) {
  setenv("FORESIGHT_PEERS", "10.0.0.1, 10.0.0.2,,10.0.0.3", 1);
  EXPECT_EQ(foresight::net::discovery_peers(), (std::vector<std::string>{"10.0.0.1", "10.0.0.2", "10.0.0.3"}));
  setenv("FORESIGHT_PEERS", "10.0.0.1,gpu1", 1);
  EXPECT_THROW(foresight::net::discovery_peers(), std::invalid_argument);
  unsetenv("FORESIGHT_PEERS");
  EXPECT_TRUE(foresight::net::discovery_peers().empty());
}
