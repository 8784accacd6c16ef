#include "foresight/transport/dds.hpp"

#include "foresight/common/log.hpp"

#include <fastcdr/exceptions/Exception.h>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastrtps/utils/IPLocator.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <memory>
#include <stdexcept>

namespace foresight::net {
using namespace eprosima::fastdds::dds;

std::string qos_profile_path() {
  if (const char* env = std::getenv("FORESIGHT_QOS")) return env;
  return FORESIGHT_DEFAULT_QOS;
}

int domain_id() {
  const char* env = std::getenv("FORESIGHT_DOMAIN");
  if (!env) return 0;
  char* end = nullptr;
  const long d = std::strtol(env, &end, 10);
  if (!end || *end || d < 0 || d > 232) throw std::invalid_argument("FORESIGHT_DOMAIN must be an integer in [0, 232]");
  return static_cast<int>(d);
}

std::string security_role(const std::string& participant_name) {
  if (const char* env = std::getenv("FORESIGHT_SECURITY_ROLE"); env && *env) return env;
  for (const char* role : {"learner", "actor", "monitor", "eval"}) {
    const std::string prefix = std::string("foresight-") + role;
    if (participant_name.compare(0, prefix.size(), prefix) == 0) return role == std::string("eval") ? "evaluator" : role;
  }
  throw std::runtime_error("FORESIGHT_SECURITY is set but participant '" + participant_name +
                           "' has no security role: set FORESIGHT_SECURITY_ROLE (learner, actor, monitor, evaluator)");
}

void apply_security(const std::string& dir, const std::string& role, DomainParticipantQos* qos) {
  const auto need = [&](const std::string& file) {
    const std::string path = dir + "/" + file;
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) throw std::runtime_error("FORESIGHT_SECURITY: cannot read " + path + " (made by deploy/security/make-security.sh)");
    std::fclose(f);
    return "file://" + path;
  };
  auto& props = qos->properties().properties();
  const auto add = [&](const std::string& name, const std::string& value) { props.emplace_back(name, value); };
  add("dds.sec.auth.plugin", "builtin.PKI-DH");
  add("dds.sec.auth.builtin.PKI-DH.identity_ca", need("ca.pem"));
  add("dds.sec.auth.builtin.PKI-DH.identity_certificate", need(role + "/cert.pem"));
  add("dds.sec.auth.builtin.PKI-DH.private_key", need(role + "/key.pem"));
  add("dds.sec.access.plugin", "builtin.Access-Permissions");
  add("dds.sec.access.builtin.Access-Permissions.permissions_ca", need("ca.pem"));
  add("dds.sec.access.builtin.Access-Permissions.governance", need("governance.p7s"));
  add("dds.sec.access.builtin.Access-Permissions.permissions", need("permissions.p7s"));
  add("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
}

std::vector<std::string> discovery_peers() {
  std::vector<std::string> peers;
  const char* env = std::getenv("FORESIGHT_PEERS");
  if (!env) return peers;
  std::string item;
  for (const char* c = env;; ++c) {
    if (*c == ',' || *c == ' ' || *c == '\0') {
      if (!item.empty()) {
        if (!eprosima::fastrtps::rtps::IPLocator::isIPv4(item)) {
          throw std::invalid_argument("FORESIGHT_PEERS: '" + item + "' is not an IPv4 address (a comma-separated list of them)");
        }
        peers.push_back(item);
      }
      item.clear();
      if (*c == '\0') break;
    } else {
      item += *c;
    }
  }
  return peers;
}

std::string security_dir() {
  const char* env = std::getenv("FORESIGHT_SECURITY");
  return env ? env : "";
}

Participant::Participant(const std::string& name) {
  auto* factory = DomainParticipantFactory::get_instance();
  static bool loaded = false;
  if (!loaded) {
    const std::string path = qos_profile_path();
    if (factory->load_XML_profiles_file(path) != ReturnCode_t::RETCODE_OK) {
      throw std::runtime_error("cannot load DDS QoS profiles from '" + path + "' (set FORESIGHT_QOS)");
    }
    loaded = true;
  }
  DomainParticipantQos pqos;
  if (factory->get_participant_qos_from_profile("foresight_participant", pqos) != ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("QoS profile 'foresight_participant' missing in " + qos_profile_path());
  }
  pqos.name(name);
  const std::string secure = security_dir();
  if (!secure.empty()) apply_security(secure, security_role(name), &pqos);
  // Simple discovery by unicast to known hosts (no multicast needed): every participant id of the
  // domain on each address (the UDP transport's maxInitialPeersRange in the QoS file)
  for (const auto& peer : discovery_peers()) {
    eprosima::fastrtps::rtps::Locator_t loc;
    loc.kind = LOCATOR_KIND_UDPv4;
    eprosima::fastrtps::rtps::IPLocator::setIPv4(loc, peer);
    loc.port = 0;
    pqos.wire_protocol().builtin.initialPeersList.push_back(loc);
  }
  participant_ = factory->create_participant(domain_id(), pqos);
  if (!participant_) {
    throw std::runtime_error("cannot create DDS participant on domain " + std::to_string(domain_id()) +
                             (secure.empty() ? std::string()
                                             : " with the security of " + secure + " (role " + security_role(name) +
                                                   "; a certificate or signed document that does not verify?)"));
  }
  publisher_ = participant_->create_publisher(PUBLISHER_QOS_DEFAULT);
  subscriber_ = participant_->create_subscriber(SUBSCRIBER_QOS_DEFAULT);
  if (!publisher_ || !subscriber_) throw std::runtime_error("cannot create DDS publisher/subscriber");
}

Participant::~Participant() {
  if (!participant_) return;
  participant_->delete_contained_entities();
  DomainParticipantFactory::get_instance()->delete_participant(participant_);
}

namespace {

class CheckedTopicDataType : public TopicDataType {
 public:
  explicit CheckedTopicDataType(TopicDataType* inner) : inner_(inner) {
    setName(inner_->getName());
    m_typeSize = inner_->m_typeSize;
    m_isGetKeyDefined = inner_->m_isGetKeyDefined;
    auto_fill_type_object(inner_->auto_fill_type_object());
    auto_fill_type_information(inner_->auto_fill_type_information());
  }
  bool serialize(void* data, eprosima::fastrtps::rtps::SerializedPayload_t* payload) override {
    return inner_->serialize(data, payload);
  }
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    try {
      return inner_->deserialize(payload, data);
    } catch (const eprosima::fastcdr::exception::Exception&) {
      return false;
    }
  }
  std::function<uint32_t()> getSerializedSizeProvider(void* data) override {
    return inner_->getSerializedSizeProvider(data);
  }
  void* createData() override { return inner_->createData(); }
  void deleteData(void* data) override { inner_->deleteData(data); }
  bool getKey(void* data, eprosima::fastrtps::rtps::InstanceHandle_t* handle, bool force_md5) override {
    return inner_->getKey(data, handle, force_md5);
  }
  bool is_bounded() const override { return inner_->is_bounded(); }
  bool is_plain() const override { return inner_->is_plain(); }
  bool construct_sample(void* memory) const override { return inner_->construct_sample(memory); }

 private:
  std::unique_ptr<TopicDataType> inner_;
};

}  // namespace

TopicDataType* checked_type(TopicDataType* inner) { return new CheckedTopicDataType(inner); }

Topic* Participant::topic(const std::string& name, TopicDataType* type) {
  if (const auto it = topics_.find(name); it != topics_.end()) {  // one topic per name and participant
    delete type;
    return it->second;
  }
  TypeSupport support(checked_type(type));
  if (support.register_type(participant_) != ReturnCode_t::RETCODE_OK) {
    throw std::runtime_error("cannot register DDS type " + std::string(support.get_type_name()));
  }
  types_.push_back(support);
  Topic* t = participant_->create_topic(name, support.get_type_name(), TOPIC_QOS_DEFAULT);
  if (!t) throw std::runtime_error("cannot create DDS topic " + name);
  topics_[name] = t;
  return t;
}

Publisher* Participant::publisher_in(const std::string& partition) {
  if (partition.empty()) return publisher_;
  auto& p = partition_publishers_[partition];
  if (p == nullptr) {
    PublisherQos q = PUBLISHER_QOS_DEFAULT;
    q.partition().push_back(partition.c_str());
    p = participant_->create_publisher(q);
    if (p == nullptr) throw std::runtime_error("cannot create a DDS publisher in partition '" + partition + "'");
  }
  return p;
}

Subscriber* Participant::subscriber_in(const std::string& partition) {
  if (partition.empty()) return subscriber_;
  auto& s = partition_subscribers_[partition];
  if (s == nullptr) {
    SubscriberQos q = SUBSCRIBER_QOS_DEFAULT;
    q.partition().push_back(partition.c_str());
    s = participant_->create_subscriber(q);
    if (s == nullptr) throw std::runtime_error("cannot create a DDS subscriber in partition '" + partition + "'");
  }
  return s;
}

DataWriter* Participant::writer(Topic* topic, const std::string& profile, DataWriterListener* listener,
                                const std::string& partition) {
  DataWriter* w = publisher_in(partition)->create_datawriter_with_profile(topic, profile, listener);
  if (!w) {
    throw std::runtime_error("cannot create DDS writer on " + topic->get_name() + " with profile '" + profile + "'" +
                             (partition.empty() ? std::string() : " in partition '" + partition + "'") +
                             (security_dir().empty() ? std::string() : " (does this role's permission allow publishing it?)"));
  }
  return w;
}

DataReader* Participant::reader(Topic* topic, const std::string& profile, DataReaderListener* listener,
                                const std::string& partition) {
  DataReader* r = subscriber_in(partition)->create_datareader_with_profile(topic, profile, listener);
  if (!r) {
    throw std::runtime_error("cannot create DDS reader on " + topic->get_name() + " with profile '" + profile + "'" +
                             (partition.empty() ? std::string() : " in partition '" + partition + "'") +
                             (security_dir().empty() ? std::string() : " (does this role's permission allow subscribing to it?)"));
  }
  return r;
}

std::string learner_partition(uint64_t learner_instance) {
  char text[48];
  std::snprintf(text, sizeof text, "%s%016llx", kLearnerPartitionPrefix, static_cast<unsigned long long>(learner_instance));
  return text;
}

}  // namespace foresight::net
