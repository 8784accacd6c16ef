// Fast DDS helpers for Foresight's processes (the transport edge only: cores never include this).
// A Participant loads the QoS profiles of deploy/qos/foresight_qos.xml, joins the domain given by
// FORESIGHT_DOMAIN (default 0) and owns every entity it creates.
#pragma once

#include "foresight/common/checksum.hpp"
#include "foresight/common/chunks.hpp"

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <map>
#include <string>
#include <vector>

namespace foresight::net {

/// Topic names (DESIGN.md "Processes and topics").
constexpr const char* kTransitionsTopic = "foresight/transitions";
constexpr const char* kEpisodesTopic = "foresight/episodes";
constexpr const char* kWeightsTopic = "foresight/weights";
constexpr const char* kScheduleTopic = "foresight/schedule";
constexpr const char* kStatusTopic = "foresight/status";
constexpr const char* kCheckpointsTopic = "foresight/checkpoints";
constexpr const char* kLearnerTopic = "foresight/learner";
constexpr const char* kCheckpointRequestTopic = "foresight/checkpoint_request";
constexpr const char* kCheckpointDataTopic = "foresight/checkpoint_data";
constexpr const char* kWatchRequestTopic = "foresight/watch_request";  ///< foresight-monitor's page asks an actor for an AvView
constexpr const char* kAvViewTopic = "foresight/av_view";

/// The QoS profile file: $FORESIGHT_QOS, else the one in the source tree this was built from.
std::string qos_profile_path();
/// $FORESIGHT_DOMAIN or 0.
int domain_id();
/// $FORESIGHT_SECURITY: a directory made by deploy/security/make-security.sh, or "" (security off).
/// When set, every Participant authenticates with its role's identity (ROLE/cert.pem, key.pem),
/// is access-controlled by the signed permissions and encrypts (docs/distributed.md "Security").
std::string security_dir();
/// $FORESIGHT_PEERS: IPv4 addresses (comma-separated) that simple discovery announces to by
/// unicast, for networks without multicast where the discovery server cannot be used (a secured
/// fleet: Fast DDS 2.9 has no secure discovery server). Empty when unset.
std::vector<std::string> discovery_peers();
/// The role whose identity a participant takes: $FORESIGHT_SECURITY_ROLE, else from its name
/// (foresight-learner, foresight-actor-N, foresight-monitor, foresight-eval...); throws if neither.
std::string security_role(const std::string& participant_name);

/// Wraps a generated type support (ownership taken) so that a malformed sample cannot throw out of
/// DataReader::take_next_sample: Fast CDR's BadParamException (an unknown encapsulation, a boolean
/// byte other than 0 or 1), which the generated deserialize() does not catch, would otherwise
/// unwind through Fast DDS into the listener's thread and end the process (std::terminate). Such
/// a sample is then handled as a truncated one is: deserialize() returns false, and Fast DDS 2.9
/// still hands the partly decoded sample to the reader, so handlers validate every field.
/// Participant::topic() applies it to every type.
eprosima::fastdds::dds::TopicDataType* checked_type(eprosima::fastdds::dds::TopicDataType* inner);

/// Transitions and episode summaries travel in the DDS partition of the learner instance they are
/// for: the learner reads only its own partition, an actor writes only into the partition of the
/// learner it follows. A reader elsewhere on the topic (a stray tool, a slow or stalled
/// subscriber) is then never matched with the actors' reliable writers and cannot fill their
/// histories (one that never took its samples stopped every actor: issue 23, item 6).
constexpr const char* kLearnerPartitionPrefix = "foresight.learner.";
/// "foresight.learner.<instance, 16 hex digits>"; instance 0 (no learner followed yet) matches no learner.
std::string learner_partition(uint64_t learner_instance);

class Participant {
 public:
  explicit Participant(const std::string& name);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  /// Registers the type (once, wrapped by checked_type()) and creates the topic; a topic of that
  /// name made before is returned again (`type`, owned, is then deleted).
  eprosima::fastdds::dds::Topic* topic(const std::string& name, eprosima::fastdds::dds::TopicDataType* type);
  /// A writer (reader) with a profile of deploy/qos/foresight_qos.xml; with `partition`, in a
  /// publisher (subscriber) of that DDS partition only (learner_partition()), so that it matches
  /// only readers (writers) of the same partition.
  eprosima::fastdds::dds::DataWriter* writer(eprosima::fastdds::dds::Topic* topic, const std::string& profile,
                                             eprosima::fastdds::dds::DataWriterListener* listener = nullptr,
                                             const std::string& partition = "");
  eprosima::fastdds::dds::DataReader* reader(eprosima::fastdds::dds::Topic* topic, const std::string& profile,
                                             eprosima::fastdds::dds::DataReaderListener* listener = nullptr,
                                             const std::string& partition = "");
  eprosima::fastdds::dds::DomainParticipant* get() { return participant_; }

 private:
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  std::map<std::string, eprosima::fastdds::dds::Topic*> topics_;
  std::map<std::string, eprosima::fastdds::dds::Publisher*> partition_publishers_;
  std::map<std::string, eprosima::fastdds::dds::Subscriber*> partition_subscribers_;
  std::vector<eprosima::fastdds::dds::TypeSupport> types_;
  eprosima::fastdds::dds::Publisher* publisher_in(const std::string& partition);
  eprosima::fastdds::dds::Subscriber* subscriber_in(const std::string& partition);
};

}  // namespace foresight::net
