#include "swarmpc/dds/bus.h"

#include <dds/dds.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "swarmpc/common/log.h"
#include "wire.h"

namespace swarmpc::dds {
namespace {

// Cyclone's own log (warnings, errors: e.g. "nonexist0: does not match an available interface")
// goes to swarmpc's log facade instead of stderr, and the last error of this thread is kept to
// explain a failed call in its DdsError.
thread_local std::string t_last_cyclone_error;

void CycloneLogSink(void*, const dds_log_data_t* data) {
  std::string_view text(data->message, data->size);  // without Cyclone's header
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.remove_suffix(1);
  LogLevel level = LogLevel::kDebug;
  if (data->priority & (DDS_LC_FATAL | DDS_LC_ERROR)) {
    level = LogLevel::kError;
    t_last_cyclone_error.assign(text);
  } else if (data->priority & DDS_LC_WARNING) {
    level = LogLevel::kWarning;
    t_last_cyclone_error.assign(text);
  } else if (data->priority & DDS_LC_INFO) {
    level = LogLevel::kInfo;
  }
  if (LogEnabled(level)) Log(level, "cyclonedds: " + std::string(text));
}

void InstallCycloneLogSink() {
  static std::once_flag once;
  std::call_once(once, [] { dds_set_log_sink(&CycloneLogSink, nullptr); });
}

// "dds_create_writer(rt/d3/cmd): Precondition Not Met [cyclonedds: ...]".
[[noreturn]] void Fail(const std::string& call, dds_return_t rc) {
  std::string message = call + ": " + dds_strretcode(rc);
  if (!t_last_cyclone_error.empty()) message += " [cyclonedds: " + t_last_cyclone_error + "]";
  throw DdsError(message);
}

dds_entity_t Check(dds_entity_t entity, const std::string& call) {
  if (entity < 0) Fail(call, entity);
  return entity;
}

void Check(dds_return_t rc, const char* call, const std::string& what) {
  if (rc < 0) Fail(std::string(call) + "(" + what + ")", rc);
}

// Domains this process created, by id, with the number of Participants in each. A domain can be
// created once per process (dds_create_domain fails with PRECONDITION_NOT_MET afterwards), and
// deleting it deletes everything in it, so it goes with its last Participant.
struct DomainRegistry {
  std::mutex mutex;
  struct Entry {
    dds_entity_t handle = 0;
    int participants = 0;
  };
  std::map<int, Entry> domains;
};

DomainRegistry& Domains() {
  static DomainRegistry* registry = new DomainRegistry;  // outlives static destructors
  return *registry;
}

using QosPtr = std::unique_ptr<dds_qos_t, decltype(&dds_delete_qos)>;

QosPtr TopicEndpointQos(const TopicQos& qos, bool writer, const std::string& topic) {
  if (qos.depth < 1) {
    throw DdsError("TopicQos for " + topic + ": depth must be >= 1 (is " +
                   std::to_string(qos.depth) + ")");
  }
  if (!(qos.liveliness_lease_s > 0.0) || !std::isfinite(qos.liveliness_lease_s)) {
    throw DdsError("TopicQos for " + topic + ": liveliness_lease_s must be finite and > 0 (is " +
                   std::to_string(qos.liveliness_lease_s) + ")");
  }
  QosPtr q(dds_create_qos(), &dds_delete_qos);
  dds_qset_reliability(q.get(), DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  dds_qset_durability(q.get(), DDS_DURABILITY_VOLATILE);
  dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, qos.depth);
  if (writer) {
    dds_qset_liveliness(q.get(), DDS_LIVELINESS_AUTOMATIC,
                        static_cast<dds_duration_t>(std::llround(qos.liveliness_lease_s * 1e9)));
    // Final types: XCDR1, as rmw_cyclonedds writes them (readers accept XCDR1 and XCDR2).
    const dds_data_representation_id_t xcdr1 = DDS_DATA_REPRESENTATION_XCDR1;
    dds_qset_data_representation(q.get(), 1, &xcdr1);
  } else {
    const dds_data_representation_id_t both[2] = {DDS_DATA_REPRESENTATION_XCDR1,
                                                  DDS_DATA_REPRESENTATION_XCDR2};
    dds_qset_data_representation(q.get(), 2, both);
  }
  return q;
}

void DeleteEntity(dds_entity_t entity) {
  // Already gone when its participant was deleted first: nothing to do.
  if (entity > 0) (void)dds_delete(entity);
}

}  // namespace

std::string DdsConfig::LoopbackXml(int max_participants) {
  // Participant indices 0..N-1: with unicast discovery Cyclone sends its SPDP announcements to
  // the port of every index on 127.0.0.1, so N is kept to what is needed. Index i listens on
  // ports 7400 + 250·domain + 10 + 2i (+1): beyond i = 119 they would run into the next
  // domain's ports, hence at most 120.
  const int max_index = std::max(1, std::min(max_participants, 120)) - 1;
  return "<CycloneDDS><Domain id=\"any\">"
         "<General><Interfaces><NetworkInterface name=\"lo\"/></Interfaces>"
         "<AllowMulticast>false</AllowMulticast></General>"
         "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
         "<MaxAutoParticipantIndex>" +
         std::to_string(max_index) +
         "</MaxAutoParticipantIndex>"
         "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery>"
         "</Domain></CycloneDDS>";
}

// ---- Participant --------------------------------------------------------------------------------

struct Participant::Impl {
  int domain = 0;
  bool registered = false;  // holds a reference in Domains()
  dds_entity_t participant = 0;
};

namespace {

// Deletes the participant and drops its reference to the domain (deleting the domain with its
// last Participant).
void Release(Participant::Impl& impl) {
  DeleteEntity(impl.participant);
  impl.participant = 0;
  if (!impl.registered) return;
  auto& registry = Domains();
  std::lock_guard lock(registry.mutex);
  auto it = registry.domains.find(impl.domain);
  if (it != registry.domains.end() && --it->second.participants == 0) {
    DeleteEntity(it->second.handle);
    registry.domains.erase(it);
  }
  impl.registered = false;
}

}  // namespace

Participant::Participant(const DdsConfig& config) : impl_(std::make_unique<Impl>()) {
  InstallCycloneLogSink();
  t_last_cyclone_error.clear();
  if (config.domain < 0 || config.domain > 230) {
    throw DdsError("DdsConfig.domain must be in 0..230 (is " + std::to_string(config.domain) + ")");
  }
  impl_->domain = config.domain;
  std::string xml = config.xml;
  if (xml.empty()) {
    const char* uri = std::getenv("CYCLONEDDS_URI");
    // $CYCLONEDDS_URI set: Cyclone reads it itself when the participant creates the domain.
    if (uri == nullptr || *uri == '\0') xml = DdsConfig::LoopbackXml();
  }
  {
    auto& registry = Domains();
    std::lock_guard lock(registry.mutex);
    auto it = registry.domains.find(config.domain);
    if (it == registry.domains.end() && !xml.empty()) {
      const dds_entity_t domain = dds_create_domain(config.domain, xml.c_str());
      if (domain > 0) {
        it = registry.domains.emplace(config.domain, DomainRegistry::Entry{domain, 0}).first;
      } else if (domain != DDS_RETCODE_PRECONDITION_NOT_MET) {
        // PRECONDITION_NOT_MET: the domain exists already, created implicitly by a participant
        // made outside the registry (from $CYCLONEDDS_URI); it keeps its configuration.
        Fail("dds_create_domain(" + std::to_string(config.domain) + ")", domain);
      }
    }
    // A domain of the registry (whatever this config says) stays until its last Participant
    // goes; one created implicitly by dds_create_participant is Cyclone's to delete.
    if (it != registry.domains.end()) {
      ++it->second.participants;
      impl_->registered = true;
    }
  }
  impl_->participant = dds_create_participant(config.domain, nullptr, nullptr);
  if (impl_->participant < 0) {
    const dds_return_t rc = impl_->participant;
    impl_->participant = 0;
    Release(*impl_);
    Fail("dds_create_participant(" + std::to_string(config.domain) + ")", rc);
  }
}

Participant::~Participant() {
  if (impl_) Release(*impl_);
}

int Participant::domain() const { return impl_->domain; }

// ---- Writer and Reader --------------------------------------------------------------------------

namespace {

// A topic and its writer or reader, deleted with it.
struct Endpoint {
  std::string topic_name;
  dds_entity_t topic = 0, entity = 0;
  ~Endpoint() {
    DeleteEntity(entity);
    DeleteEntity(topic);
  }
  // Creates topic `topic` of `type` in `participant` and then a writer or (`writer` false) a
  // reader on it with `qos`; throws DdsError naming the call that failed.
  void Open(Participant& participant, const dds_topic_descriptor_t* type, const std::string& topic,
            const TopicQos& qos, bool writer) {
    t_last_cyclone_error.clear();
    topic_name = topic;
    const QosPtr q = TopicEndpointQos(qos, writer, topic);
    const dds_entity_t pp = participant.impl().participant;
    this->topic = Check(dds_create_topic(pp, type, topic.c_str(), nullptr, nullptr),
                        "dds_create_topic(" + topic + ")");
    entity = writer ? Check(dds_create_writer(pp, this->topic, q.get(), nullptr),
                            "dds_create_writer(" + topic + ")")
                    : Check(dds_create_reader(pp, this->topic, q.get(), nullptr),
                            "dds_create_reader(" + topic + ")");
  }
};

// The count `count` of `entity`'s status read by `get`; 0 when the entity is gone.
template <class Status>
int StatusCount(dds_entity_t entity, dds_return_t (*get)(dds_entity_t, Status*),
                std::uint32_t Status::*count) {
  Status status;
  if (get(entity, &status) < 0) return 0;
  return static_cast<int>(status.*count);
}

}  // namespace

template <class Msg>
struct Writer<Msg>::Impl {
  typename wire::Wire<Msg>::Encoder encoder;
  std::string last_error;
  Endpoint endpoint;  // deleted first
};

template <class Msg>
Writer<Msg>::Writer(Participant& participant, const std::string& topic, const TopicQos& qos)
    : impl_(std::make_unique<Impl>()) {
  impl_->endpoint.Open(participant, wire::Wire<Msg>::Descriptor(), topic, qos, /*writer=*/true);
}

template <class Msg>
Writer<Msg>::~Writer() = default;

template <class Msg>
bool Writer<Msg>::Write(const Msg& msg) {
  try {
    const auto& sample = impl_->encoder.Encode(msg);
    const dds_return_t rc = dds_write(impl_->endpoint.entity, &sample);
    if (rc < 0) {
      impl_->last_error = "dds_write(" + impl_->endpoint.topic_name + "): " + dds_strretcode(rc);
      return false;
    }
    return true;
  } catch (const std::exception& e) {  // out of memory in the encoder's buffers
    impl_->last_error = "Write(" + impl_->endpoint.topic_name + "): " + e.what();
    return false;
  }
}

template <class Msg>
int Writer<Msg>::matched_readers() const {
  return StatusCount(impl_->endpoint.entity, &dds_get_publication_matched_status,
                     &dds_publication_matched_status_t::current_count);
}

template <class Msg>
const std::string& Writer<Msg>::topic() const {
  return impl_->endpoint.topic_name;
}

template <class Msg>
const std::string& Writer<Msg>::last_error() const {
  return impl_->last_error;
}

template <class Msg>
struct Reader<Msg>::Impl {
  std::string expected_name;
  long rejected = 0;
  std::string last_rejection;
  Endpoint endpoint;  // deleted first
};

template <class Msg>
Reader<Msg>::Reader(Participant& participant, const std::string& topic, std::string expected_name,
                    const TopicQos& qos)
    : impl_(std::make_unique<Impl>()) {
  impl_->expected_name = std::move(expected_name);
  impl_->endpoint.Open(participant, wire::Wire<Msg>::Descriptor(), topic, qos, /*writer=*/false);
}

template <class Msg>
Reader<Msg>::~Reader() = default;

template <class Msg>
int Reader<Msg>::Take(std::vector<Msg>* out) {
  using Wire = wire::Wire<Msg>;
  if (out == nullptr) return 0;
  constexpr int kBatch = 32;
  void* samples[kBatch];
  dds_sample_info_t infos[kBatch];
  int taken = 0;
  for (;;) {
    samples[0] = nullptr;  // loan the samples from Cyclone
    const dds_return_t n = dds_take(impl_->endpoint.entity, samples, infos, kBatch, kBatch);
    if (n <= 0) break;  // nothing more (or the reader is gone: Take never throws)
    for (int i = 0; i < n; ++i) {
      if (!infos[i].valid_data) continue;  // dispose / unregister: no sample
      try {
        Msg msg;
        std::string why;
        const auto& sample = *static_cast<const typename Wire::Sample*>(samples[i]);
        if (!wire::Decode(sample, &msg, &why)) {
          ++impl_->rejected;
          impl_->last_rejection = impl_->endpoint.topic_name + ": " + why;
          continue;
        }
        const std::string& name = Wire::Name(msg);
        if (!impl_->expected_name.empty() && *Wire::kNameKind != '\0' &&
            name != impl_->expected_name) {
          ++impl_->rejected;
          impl_->last_rejection = impl_->endpoint.topic_name + ": " + Wire::kNameKind + " '" +
                                  name + "' on the topic of '" + impl_->expected_name + "'";
          continue;
        }
        out->push_back(std::move(msg));
        ++taken;
      } catch (const std::exception& e) {  // out of memory converting: the sample is lost
        ++impl_->rejected;
        impl_->last_rejection = impl_->endpoint.topic_name + ": " + e.what();
      }
    }
    (void)dds_return_loan(impl_->endpoint.entity, samples, n);
    if (n < kBatch) break;
  }
  return taken;
}

template <class Msg>
const std::string& Reader<Msg>::topic() const {
  return impl_->endpoint.topic_name;
}

template <class Msg>
long Reader<Msg>::rejected() const {
  return impl_->rejected;
}

template <class Msg>
const std::string& Reader<Msg>::last_rejection() const {
  return impl_->last_rejection;
}

template <class Msg>
int Reader<Msg>::matched_writers() const {
  return StatusCount(impl_->endpoint.entity, &dds_get_subscription_matched_status,
                     &dds_subscription_matched_status_t::current_count);
}

template <class Msg>
int Reader<Msg>::alive_writers() const {
  return StatusCount(impl_->endpoint.entity, &dds_get_liveliness_changed_status,
                     &dds_liveliness_changed_status_t::alive_count);
}

// ---- WaitSet ------------------------------------------------------------------------------------

struct WaitSet::Impl {
  dds_entity_t waitset = 0, guard = 0;
  std::vector<dds_entity_t> conditions;  // read conditions (children of their readers)
  ~Impl() {
    DeleteEntity(waitset);
    DeleteEntity(guard);
    for (const dds_entity_t c : conditions) DeleteEntity(c);
  }
};

WaitSet::WaitSet(Participant& participant) : impl_(std::make_unique<Impl>()) {
  t_last_cyclone_error.clear();
  const dds_entity_t pp = participant.impl().participant;
  impl_->waitset = Check(dds_create_waitset(pp), "dds_create_waitset");
  impl_->guard = Check(dds_create_guardcondition(pp), "dds_create_guardcondition");
  Check(dds_waitset_attach(impl_->waitset, impl_->guard, impl_->guard), "dds_waitset_attach",
        "guard condition");
}

WaitSet::~WaitSet() = default;

template <class Msg>
void WaitSet::Attach(Reader<Msg>& reader) {
  t_last_cyclone_error.clear();
  const dds_entity_t condition =
      Check(dds_create_readcondition(reader.impl().endpoint.entity, DDS_ANY_STATE),
            "dds_create_readcondition(" + reader.topic() + ")");
  impl_->conditions.push_back(condition);
  Check(dds_waitset_attach(impl_->waitset, condition, condition), "dds_waitset_attach",
        reader.topic());
}

bool WaitSet::Wait(double timeout_s) {
  dds_duration_t timeout = 0;
  if (timeout_s >= 1e9) {
    timeout = DDS_INFINITY;
  } else if (timeout_s > 0.0) {
    timeout = static_cast<dds_duration_t>(std::llround(timeout_s * 1e9));
  }
  const dds_return_t n = dds_waitset_wait(impl_->waitset, nullptr, 0, timeout);
  bool triggered = false;
  (void)dds_take_guardcondition(impl_->guard, &triggered);  // re-arm Trigger
  return n > 0;
}

void WaitSet::Trigger() { (void)dds_set_guardcondition(impl_->guard, true); }

// ---- the seven messages -------------------------------------------------------------------------

namespace wire {

template <class Msg>
dds_entity_t ReaderEntity(Reader<Msg>& reader) {
  return reader.impl().endpoint.entity;
}

dds_entity_t ParticipantEntity(Participant& participant) { return participant.impl().participant; }

}  // namespace wire

#define SWARMPC_DDS_INSTANTIATE(Msg)                \
  template class Writer<Msg>;                       \
  template class Reader<Msg>;                       \
  template void WaitSet::Attach<Msg>(Reader<Msg>&); \
  template dds_entity_t wire::ReaderEntity<Msg>(Reader<Msg>&);

SWARMPC_DDS_INSTANTIATE(DroneStateMsg)
SWARMPC_DDS_INSTANTIATE(OdometryMsg)
SWARMPC_DDS_INSTANTIATE(CommandMsg)
SWARMPC_DDS_INSTANTIATE(PlanMsg)
SWARMPC_DDS_INSTANTIATE(ObstacleMsg)
SWARMPC_DDS_INSTANTIATE(ClockMsg)
SWARMPC_DDS_INSTANTIATE(StatusMsg)

#undef SWARMPC_DDS_INSTANTIATE

}  // namespace swarmpc::dds
