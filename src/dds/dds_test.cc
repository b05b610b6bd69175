#include <dds/dds.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <iostream>
#include <limits>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "swarmpc/dds/bus.h"
#include "swarmpc/dds/loopback_probe.h"
#include "swarmpc/dds/messages.h"
#include "swarmpc/dynamics/multirotor_model.h"
#include "wire.h"

namespace swarmpc::dds {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// A DDS domain of this test alone. Starts at 1 + (pid·7 + k) mod 200 and holds an exclusive
// flock on /tmp/swarmpc-dds-test-domains/<id>.lock for the life of the process, so two dds_test
// processes (ctest -j2) never share a domain even when their pids collide modulo 200.
int TestDomain(int k) {
  static const std::string kLockDir = "/tmp/swarmpc-dds-test-domains/";
  mkdir(kLockDir.c_str(), 0777);  // exists already: fine
  for (int attempt = 0; attempt < 200; ++attempt) {
    const int domain = 1 + (static_cast<int>(getpid()) * 7 + k + attempt) % 200;
    const std::string lock = kLockDir + std::to_string(domain) + ".lock";
    const int fd = open(lock.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0666);
    if (fd < 0) continue;
    if (flock(fd, LOCK_EX | LOCK_NB) == 0) return domain;  // fd stays open: the lock is held
    close(fd);
  }
  ADD_FAILURE() << "no free test domain";
  return 230;
}

// Loopback only, whatever the environment says.
DdsConfig TestConfig(int k) {
  unsetenv("CYCLONEDDS_URI");
  return DdsConfig{TestDomain(k), DdsConfig::LoopbackXml()};
}

bool WaitFor(const std::function<bool()>& condition, double timeout_s) {
  const auto t0 = Clock::now();
  while (!condition()) {
    if (SecondsSince(t0) > timeout_s) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

// Takes from `reader` until `count` samples arrived or `timeout_s` passed.
template <class Msg>
std::vector<Msg> TakeAtLeast(Reader<Msg>& reader, std::size_t count, double timeout_s = 5.0) {
  std::vector<Msg> out;
  WaitFor(
      [&] {
        reader.Take(&out);
        return out.size() >= count;
      },
      timeout_s);
  return out;
}

template <class Msg>
bool Matched(Writer<Msg>& writer, Reader<Msg>& reader, double timeout_s = 5.0) {
  return WaitFor([&] { return writer.matched_readers() >= 1 && reader.matched_writers() >= 1; },
                 timeout_s);
}

bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

template <class Vector>
bool SameBits(const Vector& a, const Vector& b) {
  if (a.size() != b.size()) return false;
  for (Eigen::Index i = 0; i < a.size(); ++i) {
    if (!SameBits(a[i], b[i])) return false;
  }
  return true;
}

// Random doubles over the whole range: tiny, huge, subnormal, negative zero, ordinary.
class Doubles {
 public:
  explicit Doubles(unsigned seed) : rng_(seed) {}
  double Next() {
    static const double kSpecial[] = {
        0.0,  -0.0,      4.9e-324, -2.2250738585072014e-308, 1e-300, -1e300, 1.7976931348623157e308,
        M_PI, -1.0 / 3.0};
    const int pick = static_cast<int>(rng_() % 3);
    if (pick == 0) return kSpecial[rng_() % std::size(kSpecial)];
    if (pick == 1) return std::uniform_real_distribution<double>(-10.0, 10.0)(rng_);
    const double mantissa = std::uniform_real_distribution<double>(-1.0, 1.0)(rng_);
    return std::ldexp(mantissa, static_cast<int>(rng_() % 2000) - 1000);
  }
  Vec3 Next3() { return Vec3(Next(), Next(), Next()); }

 private:
  std::mt19937_64 rng_;
};

// A plain ddsc reader of the ROS 2 type `descriptor` on `topic`: what a ROS 2 node sees.
class RawReader {
 public:
  RawReader(Participant& participant, const dds_topic_descriptor_t* descriptor,
            const std::string& topic) {
    const dds_entity_t pp = wire::ParticipantEntity(participant);
    topic_ = dds_create_topic(pp, descriptor, topic.c_str(), nullptr, nullptr);
    dds_qos_t* qos = dds_create_qos();
    dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
    dds_qset_history(qos, DDS_HISTORY_KEEP_ALL, 0);
    reader_ = dds_create_reader(pp, topic_, qos, nullptr);
    dds_delete_qos(qos);
  }
  ~RawReader() {
    dds_delete(reader_);
    dds_delete(topic_);
  }
  bool ok() const { return topic_ > 0 && reader_ > 0; }
  int matched() const {
    dds_subscription_matched_status_t status{};
    dds_get_subscription_matched_status(reader_, &status);
    return static_cast<int>(status.current_count);
  }
  // Calls `f(sample)` on the first sample arriving within `timeout_s`; false if none did.
  template <class Sample>
  bool TakeOne(const std::function<void(const Sample&)>& f, double timeout_s = 5.0) {
    void* samples[1] = {nullptr};
    dds_sample_info_t info;
    const auto t0 = Clock::now();
    while (SecondsSince(t0) < timeout_s) {
      const dds_return_t n = dds_take(reader_, samples, &info, 1, 1);
      if (n > 0) {
        const bool valid = info.valid_data;
        if (valid) f(*static_cast<const Sample*>(samples[0]));
        dds_return_loan(reader_, samples, n);
        if (valid) return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    return false;
  }

 private:
  dds_entity_t topic_ = 0, reader_ = 0;
};

// ---- messages and their wire types --------------------------------------------------------------

TEST(DdsTypesTest, RegisteredTypeNamesAreRos2s) {
  const std::pair<const dds_topic_descriptor_t*, std::string> expected[] = {
      {wire::Wire<DroneStateMsg>::Descriptor(), "swarmpc_msgs::msg::dds_::DroneState_"},
      {wire::Wire<OdometryMsg>::Descriptor(), "nav_msgs::msg::dds_::Odometry_"},
      {wire::Wire<CommandMsg>::Descriptor(), "geometry_msgs::msg::dds_::WrenchStamped_"},
      {wire::Wire<PlanMsg>::Descriptor(), "trajectory_msgs::msg::dds_::MultiDOFJointTrajectory_"},
      {wire::Wire<ObstacleMsg>::Descriptor(), "nav_msgs::msg::dds_::Odometry_"},
      {wire::Wire<ClockMsg>::Descriptor(), "rosgraph_msgs::msg::dds_::Clock_"},
      {wire::Wire<StatusMsg>::Descriptor(), "diagnostic_msgs::msg::dds_::DiagnosticStatus_"},
  };
  for (const auto& [descriptor, name] : expected) {
    std::cout << "descriptor type name: " << descriptor->m_typename << "\n";
    EXPECT_EQ(std::string(descriptor->m_typename), name);
  }
  // And as registered on a live topic of a participant.
  Participant participant(TestConfig(0));
  Reader<CommandMsg> cmd(participant, "rt/d3/cmd", "d3");
  Reader<PlanMsg> plan(participant, "rt/d3/plan", "d3");
  char type[128], topic[128];
  const dds_entity_t cmd_topic = dds_get_topic(wire::ReaderEntity(cmd));
  ASSERT_GT(dds_get_type_name(cmd_topic, type, sizeof type), 0);
  ASSERT_GT(dds_get_name(cmd_topic, topic, sizeof topic), 0);
  std::cout << "topic " << topic << " has type " << type << "\n";
  EXPECT_STREQ(type, "geometry_msgs::msg::dds_::WrenchStamped_");
  EXPECT_STREQ(topic, "rt/d3/cmd");
  ASSERT_GT(dds_get_type_name(dds_get_topic(wire::ReaderEntity(plan)), type, sizeof type), 0);
  EXPECT_STREQ(type, "trajectory_msgs::msg::dds_::MultiDOFJointTrajectory_");
}

TEST(DdsTypesTest, QosIsReliableVolatileKeepLastAndXcdr1) {
  const DdsConfig config = TestConfig(1);
  Participant participant(config);
  Reader<DroneStateMsg> reader(participant, "rt/d1/state", "d1", TopicQos{7, 1.0});
  dds_qos_t* qos = dds_create_qos();
  ASSERT_EQ(dds_get_qos(wire::ReaderEntity(reader), qos), DDS_RETCODE_OK);
  dds_reliability_kind_t reliability;
  dds_duration_t blocking;
  ASSERT_TRUE(dds_qget_reliability(qos, &reliability, &blocking));
  EXPECT_EQ(reliability, DDS_RELIABILITY_RELIABLE);
  dds_durability_kind_t durability;
  ASSERT_TRUE(dds_qget_durability(qos, &durability));
  EXPECT_EQ(durability, DDS_DURABILITY_VOLATILE);
  dds_history_kind_t history;
  int32_t depth;
  ASSERT_TRUE(dds_qget_history(qos, &history, &depth));
  EXPECT_EQ(history, DDS_HISTORY_KEEP_LAST);
  EXPECT_EQ(depth, 7);
  dds_liveliness_kind_t liveliness;
  dds_duration_t lease;
  ASSERT_TRUE(dds_qget_liveliness(qos, &liveliness, &lease));
  EXPECT_EQ(liveliness, DDS_LIVELINESS_AUTOMATIC);
  EXPECT_EQ(lease, DDS_INFINITY);  // the reader asks nothing of writers (ROS 2 writers match)
  uint32_t n = 0;
  dds_data_representation_id_t* representations = nullptr;
  ASSERT_TRUE(dds_qget_data_representation(qos, &n, &representations));
  ASSERT_GE(n, 1u);
  EXPECT_EQ(representations[0], DDS_DATA_REPRESENTATION_XCDR1);
  dds_free(representations);
  dds_delete_qos(qos);

  // The writer's QoS as the reader's side discovered it.
  Participant other(config);
  Writer<DroneStateMsg> writer(other, "rt/d1/state", TopicQos{7, 0.75});
  ASSERT_TRUE(Matched(writer, reader));
  dds_instance_handle_t handle = 0;
  ASSERT_EQ(dds_get_matched_publications(wire::ReaderEntity(reader), &handle, 1), 1);
  dds_builtintopic_endpoint_t* endpoint =
      dds_get_matched_publication_data(wire::ReaderEntity(reader), handle);
  ASSERT_NE(endpoint, nullptr);
  EXPECT_STREQ(endpoint->type_name, "swarmpc_msgs::msg::dds_::DroneState_");
  EXPECT_STREQ(endpoint->topic_name, "rt/d1/state");
  ASSERT_TRUE(dds_qget_reliability(endpoint->qos, &reliability, &blocking));
  EXPECT_EQ(reliability, DDS_RELIABILITY_RELIABLE);
  EXPECT_EQ(blocking, DDS_MSECS(100));
  ASSERT_TRUE(dds_qget_durability(endpoint->qos, &durability));
  EXPECT_EQ(durability, DDS_DURABILITY_VOLATILE);
  ASSERT_TRUE(dds_qget_liveliness(endpoint->qos, &liveliness, &lease));
  EXPECT_EQ(liveliness, DDS_LIVELINESS_AUTOMATIC);
  EXPECT_EQ(lease, DDS_MSECS(750));
  ASSERT_TRUE(dds_qget_data_representation(endpoint->qos, &n, &representations));
  ASSERT_EQ(n, 1u);
  EXPECT_EQ(representations[0], DDS_DATA_REPRESENTATION_XCDR1);
  dds_free(representations);
  dds_builtintopic_free_endpoint(endpoint);

  EXPECT_THROW(Reader<DroneStateMsg>(participant, "rt/d1/state", "", TopicQos{0, 1.0}), DdsError);
  EXPECT_THROW(Writer<DroneStateMsg>(participant, "rt/d1/state", TopicQos{1, -1.0}), DdsError);
}

TEST(DdsTimeStampTest, RoundsToWholeNanoseconds) {
  const TimeStamp t = TimeStamp::FromSeconds(12.345678901);
  EXPECT_EQ(t.sec, 12);
  EXPECT_EQ(t.nanosec, 345678901u);
  EXPECT_EQ(t.Nanoseconds(), 12'345'678'901);
  const TimeStamp almost = TimeStamp::FromSeconds(2.9999999996);  // rounds up to 3 s
  EXPECT_EQ(almost.sec, 3);
  EXPECT_EQ(almost.nanosec, 0u);
  // A control period of whole nanoseconds below 1 s comes back as the same double.
  EXPECT_TRUE(SameBits(TimeStamp::FromSeconds(0.05).Seconds(), 0.05));
  EXPECT_TRUE(SameBits(TimeStamp::FromSeconds(0.1).Seconds(), 0.1));
  // 1234 ticks of 0.05 s: round(t / dt) recovers the tick.
  const TimeStamp tick = TimeStamp::FromSeconds(1234 * 0.05);
  EXPECT_EQ(std::lround(tick.Seconds() / 0.05), 1234);
  EXPECT_EQ(TimeStamp::FromSeconds(-1.0).Nanoseconds(), 0);
  EXPECT_EQ(TimeStamp::FromSeconds(std::nan("")).Nanoseconds(), 0);
  EXPECT_EQ(TimeStamp::FromSeconds(1e12).sec, std::numeric_limits<std::int32_t>::max());
}

TEST(DdsStatusMsgTest, ValueFindsKeyOrEmpty) {
  StatusMsg status;
  status.values = {{"phase", "ready"}, {"tick", "42"}};
  EXPECT_EQ(status.Value("phase"), "ready");
  EXPECT_EQ(status.Value("tick"), "42");
  EXPECT_EQ(status.Value("missing"), "");
}

TEST(DdsConfigTest, LoopbackXmlNamesLoAndBoundsParticipantIndices) {
  const std::string xml = DdsConfig::LoopbackXml(64);
  EXPECT_NE(xml.find("<NetworkInterface name=\"lo\"/>"), std::string::npos);
  EXPECT_NE(xml.find("<AllowMulticast>false</AllowMulticast>"), std::string::npos);
  EXPECT_NE(xml.find("<MaxAutoParticipantIndex>63</MaxAutoParticipantIndex>"), std::string::npos);
  EXPECT_NE(xml.find("<Peer address=\"127.0.0.1\"/>"), std::string::npos);
  EXPECT_NE(DdsConfig::LoopbackXml(8).find("<MaxAutoParticipantIndex>7<"), std::string::npos);
}

// ---- participants -------------------------------------------------------------------------------

TEST(DdsParticipantTest, SeveralParticipantsShareADomainAndItGoesWithTheLast) {
  const DdsConfig config = TestConfig(2);
  {
    auto a = std::make_unique<Participant>(config);
    Participant b(config);
    EXPECT_EQ(a->domain(), config.domain);
    a.reset();  // b keeps the domain alive
    Writer<ClockMsg> writer(b, "rt/clock");
    Participant c(config);
    Reader<ClockMsg> reader(c, "rt/clock");
    ASSERT_TRUE(Matched(writer, reader));
  }
  // The domain was deleted with its last participant: it can be created again.
  Participant again(config);
  EXPECT_EQ(again.domain(), config.domain);
}

TEST(DdsParticipantTest, EmptyXmlUsesLoopbackOrCycloneddsUri) {
  const int domain = TestDomain(3);
  unsetenv("CYCLONEDDS_URI");
  {
    Participant a(DdsConfig{domain, ""});
    Participant b(DdsConfig{domain, ""});
    Writer<ClockMsg> writer(a, "rt/clock");
    Reader<ClockMsg> reader(b, "rt/clock");
    EXPECT_TRUE(Matched(writer, reader));
  }
  setenv("CYCLONEDDS_URI", DdsConfig::LoopbackXml(8).c_str(), 1);
  {
    Participant a(DdsConfig{domain, ""});
    Writer<ClockMsg> writer(a, "rt/clock");
    Reader<ClockMsg> reader(a, "rt/clock");
    EXPECT_TRUE(Matched(writer, reader));
    ASSERT_TRUE(writer.Write(ClockMsg{TimeStamp{5, 6}}));
    const auto clocks = TakeAtLeast(reader, 1);
    ASSERT_EQ(clocks.size(), 1u);
    EXPECT_EQ(clocks[0].clock.Nanoseconds(), 5'000'000'006);
    // A domain made from $CYCLONEDDS_URI takes a participant with explicit XML too (which then
    // runs on the existing domain's configuration).
    Participant explicit_xml(DdsConfig{domain, DdsConfig::LoopbackXml()});
    Reader<ClockMsg> other(explicit_xml, "rt/clock");
    EXPECT_TRUE(WaitFor([&] { return writer.matched_readers() == 2; }, 5.0));
  }
  {
    // The other way round: the explicit participant goes first, the domain stays for the one
    // from $CYCLONEDDS_URI.
    auto explicit_xml = std::make_unique<Participant>(DdsConfig{domain, DdsConfig::LoopbackXml()});
    Participant from_env(DdsConfig{domain, ""});
    explicit_xml.reset();
    Writer<ClockMsg> writer(from_env, "rt/clock");
    Reader<ClockMsg> reader(from_env, "rt/clock");
    EXPECT_TRUE(Matched(writer, reader));
    ASSERT_TRUE(writer.Write(ClockMsg{TimeStamp{7, 0}}));
    EXPECT_EQ(TakeAtLeast(reader, 1).size(), 1u);
  }
  unsetenv("CYCLONEDDS_URI");
}

TEST(DdsParticipantTest, BadConfigurationThrowsWithCallAndReason) {
  try {
    Participant p(DdsConfig{231, ""});
    ADD_FAILURE() << "domain 231 accepted";
  } catch (const DdsError& e) {
    EXPECT_NE(std::string(e.what()).find("0..230"), std::string::npos) << e.what();
  }
  const int domain = TestDomain(4);
  try {
    Participant p(DdsConfig{domain,
                            "<CycloneDDS><Domain id=\"any\"><General><Interfaces>"
                            "<NetworkInterface name=\"nonexistent0\"/></Interfaces></General>"
                            "</Domain></CycloneDDS>"});
    ADD_FAILURE() << "a non-existent interface accepted";
  } catch (const DdsError& e) {
    const std::string what = e.what();
    std::cout << "DdsError: " << what << "\n";
    EXPECT_NE(what.find("dds_create_domain(" + std::to_string(domain) + ")"), std::string::npos)
        << what;
    EXPECT_NE(what.find("nonexistent0"), std::string::npos) << what;
  }
  // The failed domain left nothing behind.
  Participant ok(DdsConfig{domain, DdsConfig::LoopbackXml()});
}

// ---- round trips --------------------------------------------------------------------------------

TEST(DdsRoundTripTest, DroneStateIsBitExact) {
  const DdsConfig config = TestConfig(10);
  Participant a(config), b(config);
  Writer<DroneStateMsg> writer(a, "rt/d7/state");
  Reader<DroneStateMsg> reader(b, "rt/d7/state", "d7");
  ASSERT_TRUE(Matched(writer, reader));
  Doubles doubles(1);
  std::vector<DroneStateMsg> sent(10);
  for (std::size_t k = 0; k < sent.size(); ++k) {
    sent[k].drone = "d7";
    sent[k].stamp =
        TimeStamp{static_cast<std::int32_t>(k), static_cast<std::uint32_t>(999999999 - 7 * k)};
    for (int i = 0; i < kNx; ++i) sent[k].x[i] = doubles.Next();
    ASSERT_TRUE(writer.Write(sent[k])) << writer.last_error();
  }
  const auto received = TakeAtLeast(reader, sent.size());
  ASSERT_EQ(received.size(), sent.size());
  for (std::size_t k = 0; k < sent.size(); ++k) {
    EXPECT_EQ(received[k].drone, "d7");
    EXPECT_EQ(received[k].stamp.Nanoseconds(), sent[k].stamp.Nanoseconds());
    EXPECT_TRUE(SameBits(received[k].x, sent[k].x)) << received[k].x.transpose();
  }
  EXPECT_EQ(reader.rejected(), 0);
}

TEST(DdsRoundTripTest, CommandIsBitExactAndAWrenchInTheBodyFrame) {
  const DdsConfig config = TestConfig(11);
  Participant a(config), b(config);
  Writer<CommandMsg> writer(a, "rt/d3/cmd");
  Reader<CommandMsg> reader(b, "rt/d3/cmd", "d3");
  RawReader ros(b, wire::Wire<CommandMsg>::Descriptor(), "rt/d3/cmd");
  ASSERT_TRUE(ros.ok());
  ASSERT_TRUE(Matched(writer, reader));
  ASSERT_TRUE(WaitFor([&] { return ros.matched() == 1 && writer.matched_readers() == 2; }, 5.0));
  Doubles doubles(2);
  CommandMsg cmd;
  cmd.drone = "d3";
  cmd.stamp = TimeStamp::FromSeconds(17.25);
  cmd.u = Input(doubles.Next(), 1e-310, -1e300, -0.0);
  ASSERT_TRUE(writer.Write(cmd));
  const auto received = TakeAtLeast(reader, 1);
  ASSERT_EQ(received.size(), 1u);
  EXPECT_EQ(received[0].drone, "d3");
  EXPECT_EQ(received[0].stamp.sec, 17);
  EXPECT_EQ(received[0].stamp.nanosec, 250'000'000u);
  EXPECT_TRUE(SameBits(received[0].u, cmd.u)) << received[0].u.transpose();
  // What a ROS 2 node sees: a WrenchStamped in d3/base_link, thrust along z.
  EXPECT_TRUE(ros.TakeOne<geometry_msgs_msg_dds__WrenchStamped_>([&](const auto& s) {
    EXPECT_STREQ(s.header.frame_id, "d3/base_link");
    EXPECT_EQ(s.header.stamp.sec, 17);
    EXPECT_EQ(s.wrench.force.x, 0.0);
    EXPECT_EQ(s.wrench.force.y, 0.0);
    EXPECT_TRUE(SameBits(s.wrench.force.z, cmd.u[0]));
    EXPECT_TRUE(SameBits(s.wrench.torque.y, -1e300));
  }));
}

TEST(DdsRoundTripTest, PlanIsBitExactWithDtAndDroneName) {
  const DdsConfig config = TestConfig(12);
  Participant a(config), b(config);
  Writer<PlanMsg> writer(a, "rt/d3/plan");
  Reader<PlanMsg> reader(b, "rt/d3/plan", "d3");
  RawReader ros(b, wire::Wire<PlanMsg>::Descriptor(), "rt/d3/plan");
  ASSERT_TRUE(Matched(writer, reader));
  ASSERT_TRUE(WaitFor([&] { return ros.matched() == 1; }, 5.0));
  Doubles doubles(3);
  PlanMsg plan;
  plan.drone = "d3";
  plan.stamp = TimeStamp{100, 50'000'000};
  plan.dt = 0.05;
  for (int k = 0; k <= 20; ++k) {
    plan.pos.push_back(doubles.Next3());
    plan.vel.push_back(doubles.Next3());
  }
  PlanMsg empty;  // no valid plan this tick
  empty.drone = "d3";
  empty.stamp = TimeStamp{100, 100'000'000};
  empty.dt = 0.05;
  PlanMsg single = empty;  // one point: no spacing on the wire, dt comes back 0
  single.pos = {Vec3(1, 2, 3)};
  single.vel = {Vec3(-1, -2, -3)};
  ASSERT_TRUE(writer.Write(plan));
  ASSERT_TRUE(writer.Write(empty));
  ASSERT_TRUE(writer.Write(single));
  const auto received = TakeAtLeast(reader, 3);
  ASSERT_EQ(received.size(), 3u) << reader.last_rejection();
  const PlanMsg& got = received[0];
  EXPECT_EQ(got.drone, "d3");
  EXPECT_EQ(got.stamp.Nanoseconds(), plan.stamp.Nanoseconds());
  EXPECT_TRUE(SameBits(got.dt, 0.05)) << got.dt;
  ASSERT_EQ(got.pos.size(), 21u);
  ASSERT_EQ(got.vel.size(), 21u);
  for (int k = 0; k <= 20; ++k) {
    EXPECT_TRUE(SameBits(got.pos[k], plan.pos[k])) << k;
    EXPECT_TRUE(SameBits(got.vel[k], plan.vel[k])) << k;
  }
  EXPECT_TRUE(received[1].pos.empty());
  EXPECT_TRUE(received[1].vel.empty());
  EXPECT_EQ(received[1].drone, "d3");
  ASSERT_EQ(received[2].pos.size(), 1u);
  EXPECT_EQ(received[2].pos[0], Vec3(1, 2, 3));
  EXPECT_EQ(received[2].vel[0], Vec3(-1, -2, -3));
  EXPECT_EQ(received[2].dt, 0.0);
  // The ROS 2 view: joint_names = {d3}, point k at k·dt with identity rotation.
  EXPECT_TRUE(ros.TakeOne<trajectory_msgs_msg_dds__MultiDOFJointTrajectory_>([&](const auto& s) {
    EXPECT_STREQ(s.header.frame_id, "world");
    ASSERT_EQ(s.joint_names._length, 1u);
    EXPECT_STREQ(s.joint_names._buffer[0], "d3");
    ASSERT_EQ(s.points._length, 21u);
    const auto& p20 = s.points._buffer[20];
    EXPECT_EQ(p20.time_from_start.sec, 1);
    EXPECT_EQ(p20.time_from_start.nanosec, 0u);
    ASSERT_EQ(p20.transforms._length, 1u);
    EXPECT_EQ(p20.transforms._buffer[0].rotation.w, 1.0);
    EXPECT_EQ(p20.accelerations._length, 0u);
  }));
}

TEST(DdsRoundTripTest, ObstacleIsBitExact) {
  const DdsConfig config = TestConfig(13);
  Participant a(config), b(config);
  Writer<ObstacleMsg> writer(a, "rt/obstacles/ball/odom");
  Reader<ObstacleMsg> reader(b, "rt/obstacles/ball/odom", "ball");
  ASSERT_TRUE(Matched(writer, reader));
  Doubles doubles(4);
  ObstacleMsg obstacle;
  obstacle.name = "ball";
  obstacle.stamp = TimeStamp{3, 141'592'653};
  obstacle.position = doubles.Next3();
  obstacle.velocity = Vec3(-0.0, 5e-324, doubles.Next());
  ASSERT_TRUE(writer.Write(obstacle));
  const auto received = TakeAtLeast(reader, 1);
  ASSERT_EQ(received.size(), 1u);
  EXPECT_EQ(received[0].name, "ball");
  EXPECT_EQ(received[0].stamp.Nanoseconds(), obstacle.stamp.Nanoseconds());
  EXPECT_TRUE(SameBits(received[0].position, obstacle.position));
  EXPECT_TRUE(SameBits(received[0].velocity, obstacle.velocity));
}

TEST(DdsRoundTripTest, ClockAndStatusArriveWhole) {
  const DdsConfig config = TestConfig(14);
  Participant a(config), b(config);
  Writer<ClockMsg> clock_writer(a, "rt/clock");
  Reader<ClockMsg> clock_reader(b, "rt/clock");
  Writer<StatusMsg> status_writer(a, "rt/swarmpc/status");
  Reader<StatusMsg> status_reader(b, "rt/swarmpc/status");
  ASSERT_TRUE(Matched(clock_writer, clock_reader));
  ASSERT_TRUE(Matched(status_writer, status_reader));
  ASSERT_TRUE(clock_writer.Write(ClockMsg{TimeStamp{2'000'000'000, 999'999'999}}));
  StatusMsg status;
  status.level = 1;
  status.name = "agent/d3";
  status.message = "solver fell back to hover";
  status.hardware_id = "d3";
  status.values = {{"phase", "ready"}, {"tick", "1234"}, {"", ""}};
  ASSERT_TRUE(status_writer.Write(status));
  const auto clocks = TakeAtLeast(clock_reader, 1);
  ASSERT_EQ(clocks.size(), 1u);
  EXPECT_EQ(clocks[0].clock.sec, 2'000'000'000);
  EXPECT_EQ(clocks[0].clock.nanosec, 999'999'999u);
  const auto statuses = TakeAtLeast(status_reader, 1);
  ASSERT_EQ(statuses.size(), 1u);
  EXPECT_EQ(statuses[0].level, 1);
  EXPECT_EQ(statuses[0].name, "agent/d3");
  EXPECT_EQ(statuses[0].message, status.message);
  EXPECT_EQ(statuses[0].hardware_id, "d3");
  EXPECT_EQ(statuses[0].values, status.values);
  EXPECT_EQ(statuses[0].Value("tick"), "1234");
}

TEST(DdsRoundTripTest, OdometryIsTheZxyQuaternionAndBodyTwist) {
  const DdsConfig config = TestConfig(15);
  Participant a(config), b(config);
  Writer<OdometryMsg> writer(a, "rt/d2/odom");
  Reader<OdometryMsg> reader(b, "rt/d2/odom", "d2");
  RawReader ros(b, wire::Wire<OdometryMsg>::Descriptor(), "rt/d2/odom");
  ASSERT_TRUE(Matched(writer, reader));
  ASSERT_TRUE(WaitFor([&] { return ros.matched() == 1; }, 5.0));
  OdometryMsg odom;
  odom.drone = "d2";
  odom.stamp = TimeStamp{9, 5};
  odom.x << 1.0, -2.0, 3.5,  // position [m]
      0.4, -0.3, 0.2,        // velocity [m/s], world
      0.25, -0.15, 2.7,      // roll, pitch, yaw [rad]
      0.3, -0.2, 0.45;       // p q r [rad/s]
  ASSERT_TRUE(writer.Write(odom));
  const Mat3 r = RotationZXY(0.25, -0.15, 2.7);
  EXPECT_TRUE(ros.TakeOne<nav_msgs_msg_dds__Odometry_>([&](const auto& s) {
    EXPECT_STREQ(s.header.frame_id, "world");
    EXPECT_STREQ(s.child_frame_id, "d2/base_link");
    const auto& q = s.pose.pose.orientation;
    EXPECT_NEAR(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z, 1.0, 1e-15);
    EXPECT_GE(q.w, 0.0);
    const Mat3 from_q = Eigen::Quaterniond(q.w, q.x, q.y, q.z).toRotationMatrix();
    EXPECT_LT((from_q - r).cwiseAbs().maxCoeff(), 1e-15) << from_q << "\n\n" << r;
    const Vec3 v_body(s.twist.twist.linear.x, s.twist.twist.linear.y, s.twist.twist.linear.z);
    EXPECT_LT((v_body - r.transpose() * Vec3(0.4, -0.3, 0.2)).norm(), 1e-15);
    EXPECT_LT((r * v_body - Vec3(0.4, -0.3, 0.2)).norm(), 1e-15);
    EXPECT_EQ(s.twist.twist.angular.x, 0.3);
    EXPECT_EQ(s.twist.twist.angular.y, -0.2);
    EXPECT_EQ(s.twist.twist.angular.z, 0.45);
    EXPECT_EQ(s.pose.pose.position.z, 3.5);
  }));
  const auto received = TakeAtLeast(reader, 1);
  ASSERT_EQ(received.size(), 1u);
  EXPECT_EQ(received[0].drone, "d2");
  EXPECT_LT((received[0].x - odom.x).cwiseAbs().maxCoeff(), 1e-14) << received[0].x.transpose();
}

// ---- validation ---------------------------------------------------------------------------------

TEST(DdsValidationTest, NanCommandIsRejectedAndTheNextOneComesThrough) {
  const DdsConfig config = TestConfig(20);
  Participant a(config), b(config);
  Writer<CommandMsg> writer(a, "rt/d3/cmd");
  Reader<CommandMsg> reader(b, "rt/d3/cmd", "d3");
  ASSERT_TRUE(Matched(writer, reader));
  CommandMsg bad;
  bad.drone = "d3";
  bad.stamp = TimeStamp{1, 0};
  bad.u = Input(9.81, std::nan(""), 0.0, 0.0);
  CommandMsg good = bad;
  good.stamp = TimeStamp{1, 50'000'000};
  good.u = Input(9.81, 0.01, -0.02, 0.003);
  ASSERT_TRUE(writer.Write(bad));
  ASSERT_TRUE(writer.Write(good));
  const auto received = TakeAtLeast(reader, 1);
  ASSERT_EQ(received.size(), 1u);
  EXPECT_EQ(received[0].stamp.nanosec, 50'000'000u);
  EXPECT_EQ(received[0].u, good.u);
  EXPECT_EQ(reader.rejected(), 1);
  EXPECT_EQ(reader.last_rejection(), "rt/d3/cmd: wrench.torque.x is NaN");
  CommandMsg infinite = good;
  infinite.u[0] = -std::numeric_limits<double>::infinity();
  ASSERT_TRUE(writer.Write(infinite));
  EXPECT_TRUE(WaitFor(
      [&] {
        std::vector<CommandMsg> none;
        reader.Take(&none);
        return reader.rejected() == 2;
      },
      5.0));
  EXPECT_EQ(reader.last_rejection(), "rt/d3/cmd: wrench.force.z is -inf");
}

TEST(DdsValidationTest, PlanWithThreePositionsAndTwoVelocitiesIsRejected) {
  const DdsConfig config = TestConfig(21);
  Participant a(config), b(config);
  Writer<PlanMsg> writer(a, "rt/d3/plan");
  Reader<PlanMsg> reader(b, "rt/d3/plan", "d3");
  ASSERT_TRUE(Matched(writer, reader));
  PlanMsg bad;
  bad.drone = "d3";
  bad.stamp = TimeStamp{1, 0};
  bad.dt = 0.05;
  bad.pos = {Vec3(0, 0, 1), Vec3(0.1, 0, 1), Vec3(0.2, 0, 1)};
  bad.vel = {Vec3(2, 0, 0), Vec3(2, 0, 0)};
  PlanMsg other = bad;  // valid, but d4's
  other.drone = "d4";
  other.vel.push_back(Vec3(2, 0, 0));
  PlanMsg good = other;
  good.drone = "d3";
  ASSERT_TRUE(writer.Write(bad));
  ASSERT_TRUE(writer.Write(other));
  ASSERT_TRUE(writer.Write(good));
  const auto received = TakeAtLeast(reader, 1);
  ASSERT_EQ(received.size(), 1u);
  EXPECT_EQ(received[0].pos.size(), 3u);
  EXPECT_EQ(received[0].drone, "d3");
  EXPECT_EQ(reader.rejected(), 2);
  EXPECT_EQ(reader.last_rejection(), "rt/d3/plan: drone 'd4' on the topic of 'd3'");
  // The first rejection, seen alone.
  Reader<PlanMsg> fresh(b, "rt/d3/plan", "d3");
  ASSERT_TRUE(WaitFor([&] { return fresh.matched_writers() == 1; }, 5.0));
  ASSERT_TRUE(WaitFor([&] { return writer.matched_readers() == 2; }, 5.0));
  ASSERT_TRUE(writer.Write(bad));
  EXPECT_TRUE(WaitFor(
      [&] {
        std::vector<PlanMsg> none;
        fresh.Take(&none);
        return fresh.rejected() == 1;
      },
      5.0));
  EXPECT_EQ(fresh.last_rejection(),
            "rt/d3/plan: points[2].velocities is empty (3 positions, 2 velocities)");
  PlanMsg zero_dt = good;
  zero_dt.dt = 0.0;
  ASSERT_TRUE(writer.Write(zero_dt));
  EXPECT_TRUE(WaitFor(
      [&] {
        std::vector<PlanMsg> none;
        fresh.Take(&none);
        return fresh.rejected() == 2;
      },
      5.0));
  EXPECT_EQ(fresh.last_rejection(), "rt/d3/plan: points[1].time_from_start is 0 (dt must be > 0)");
}

TEST(DdsValidationTest, StateClaimingAnotherDroneAndNegativeStampsAreRejected) {
  const DdsConfig config = TestConfig(22);
  Participant a(config), b(config);
  Writer<DroneStateMsg> writer(a, "rt/d1/state");
  Reader<DroneStateMsg> reader(b, "rt/d1/state", "d1");
  Reader<DroneStateMsg> anyone(b, "rt/d1/state");  // no expected name: takes d2's state too
  ASSERT_TRUE(Matched(writer, reader));
  ASSERT_TRUE(WaitFor([&] { return writer.matched_readers() == 2; }, 5.0));
  DroneStateMsg impostor;
  impostor.drone = "d2";
  impostor.stamp = TimeStamp{4, 0};
  impostor.x[kZ] = 1.0;
  DroneStateMsg early = impostor;
  early.drone = "d1";
  early.stamp = TimeStamp{-1, 0};
  DroneStateMsg genuine = impostor;
  genuine.drone = "d1";
  genuine.x[kZ] = 2.0;
  ASSERT_TRUE(writer.Write(impostor));
  ASSERT_TRUE(writer.Write(early));
  ASSERT_TRUE(writer.Write(genuine));
  const auto received = TakeAtLeast(reader, 1);
  ASSERT_EQ(received.size(), 1u);
  EXPECT_EQ(received[0].x[kZ], 2.0);
  EXPECT_EQ(reader.rejected(), 2);
  EXPECT_EQ(reader.last_rejection(), "rt/d1/state: header.stamp.sec is negative (-1)");
  const auto all = TakeAtLeast(anyone, 2);
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].drone, "d2");
  EXPECT_EQ(all[1].drone, "d1");
  EXPECT_EQ(anyone.rejected(), 1);

  // The name check alone.
  Reader<DroneStateMsg> fresh(b, "rt/d1/state", "d1");
  ASSERT_TRUE(WaitFor([&] { return writer.matched_readers() == 3; }, 5.0));
  ASSERT_TRUE(writer.Write(impostor));
  EXPECT_TRUE(WaitFor(
      [&] {
        std::vector<DroneStateMsg> none;
        fresh.Take(&none);
        return fresh.rejected() == 1;
      },
      5.0));
  EXPECT_EQ(fresh.last_rejection(), "rt/d1/state: drone 'd2' on the topic of 'd1'");
}

// A Clock_ writer on rt/d1/cmd (where WrenchStamped_ belongs). Cyclone 0.10.2 matches a reader
// and a writer only when their types agree (type name, and XTypes assignability when both sides
// carry type information): whether the foreign writer is in another participant, in the reader's
// own participant (a second topic of the same name and another type is accepted there), or in
// another process (DdsProcessTest below), nothing matches and nothing is delivered.
TEST(DdsForeignTypeTest, WriterOfAnotherTypeOnTheTopicDeliversNothing) {
  const DdsConfig config = TestConfig(23);
  Participant a(config), b(config);
  Reader<CommandMsg> reader(b, "rt/d1/cmd", "d1");
  Writer<ClockMsg> foreign(a, "rt/d1/cmd");
  Writer<CommandMsg> proper(a, "rt/d1/cmd2");  // control: same participants, right type, matches
  Reader<CommandMsg> control(b, "rt/d1/cmd2", "d1");
  ASSERT_TRUE(Matched(proper, control));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(reader.matched_writers(), 0);
  EXPECT_EQ(foreign.matched_readers(), 0);
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(foreign.Write(ClockMsg{TimeStamp{i, 0}}));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  std::vector<CommandMsg> received;
  EXPECT_EQ(reader.Take(&received), 0);
  EXPECT_EQ(reader.rejected(), 0);

  {
    Writer<ClockMsg> same_participant(b, "rt/d1/cmd");  // accepted by Cyclone 0.10.2
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    EXPECT_EQ(same_participant.matched_readers(), 0);
    EXPECT_EQ(reader.matched_writers(), 0);
    EXPECT_TRUE(same_participant.Write(ClockMsg{TimeStamp{1, 0}}));
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    EXPECT_EQ(reader.Take(&received), 0);
    EXPECT_EQ(reader.rejected(), 0);
  }
  // The reader still works.
  Writer<CommandMsg> writer(a, "rt/d1/cmd");
  ASSERT_TRUE(Matched(writer, reader));
  CommandMsg cmd;
  cmd.drone = "d1";
  cmd.u = Input(1, 2, 3, 4);
  ASSERT_TRUE(writer.Write(cmd));
  const auto got = TakeAtLeast(reader, 1);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].u, cmd.u);
}

// ---- other processes ----------------------------------------------------------------------------

int ThreadsOfThisProcess() {
  int n = 0;
  for ([[maybe_unused]] const auto& entry :
       std::filesystem::directory_iterator("/proc/self/task")) {
    ++n;
  }
  return n;
}

// A child process running `body` (which writes until killed). Forked while this process has no
// DDS entity (and so no Cyclone thread): the child starts Cyclone afresh.
class ChildProcess {
 public:
  explicit ChildProcess(const std::function<void()>& body) {
    pid_ = fork();
    if (pid_ == 0) {
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      try {
        body();
      } catch (...) {
      }
      _exit(3);
    }
  }
  ~ChildProcess() { Kill(); }
  bool started() const { return pid_ > 0; }
  void Kill() {
    if (pid_ <= 0) return;
    kill(pid_, SIGKILL);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
  }

 private:
  pid_t pid_ = -1;
};

// Writes DroneStateMsg of `drone` on rt/<drone>/state every 20 ms, forever.
void WriteStates(int domain, const std::string& drone, double lease_s) {
  Participant participant(DdsConfig{domain, DdsConfig::LoopbackXml()});
  Writer<DroneStateMsg> writer(participant, "rt/" + drone + "/state", TopicQos{16, lease_s});
  DroneStateMsg msg;
  msg.drone = drone;
  msg.x[kZ] = 1.5;
  for (std::int32_t k = 0;; ++k) {
    msg.stamp = TimeStamp{k, 0};
    writer.Write(msg);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

TEST(DdsProcessTest, DiscoversAnotherProcessOverLoopbackWithinASecond) {
  const int domain = TestDomain(30);
  unsetenv("CYCLONEDDS_URI");
  ASSERT_EQ(ThreadsOfThisProcess(), 1) << "fork needs a process without Cyclone threads";
  const auto t0 = Clock::now();
  ChildProcess child([&] { WriteStates(domain, "d5", 1.0); });
  ASSERT_TRUE(child.started());
  Participant participant(DdsConfig{domain, DdsConfig::LoopbackXml()});
  Reader<DroneStateMsg> reader(participant, "rt/d5/state", "d5");
  ASSERT_TRUE(WaitFor([&] { return reader.matched_writers() == 1; }, 5.0));
  const double matched_s = SecondsSince(t0);
  const auto received = TakeAtLeast(reader, 1);
  const double first_sample_s = SecondsSince(t0);
  std::cout << "other process: matched after " << matched_s * 1e3 << " ms, first sample after "
            << first_sample_s * 1e3 << " ms (from fork)\n";
  ASSERT_GE(received.size(), 1u);
  EXPECT_EQ(received[0].drone, "d5");
  EXPECT_EQ(received[0].x[kZ], 1.5);
  EXPECT_LT(matched_s, 1.0);
  EXPECT_LT(first_sample_s, 1.0);
}

TEST(DdsProcessTest, WriterOfAnotherTypeInAnotherProcessDeliversNothing) {
  const int domain = TestDomain(33);
  unsetenv("CYCLONEDDS_URI");
  ASSERT_EQ(ThreadsOfThisProcess(), 1) << "fork needs a process without Cyclone threads";
  ChildProcess child([&] {
    Participant participant(DdsConfig{domain, DdsConfig::LoopbackXml()});
    Writer<ClockMsg> foreign(participant, "rt/d8/state");
    Writer<DroneStateMsg> proper(participant, "rt/d8/state2");
    DroneStateMsg msg;
    msg.drone = "d8";
    for (std::int32_t k = 0;; ++k) {
      foreign.Write(ClockMsg{TimeStamp{k, 0}});
      proper.Write(msg);
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  ASSERT_TRUE(child.started());
  Participant participant(DdsConfig{domain, DdsConfig::LoopbackXml()});
  Reader<DroneStateMsg> reader(participant, "rt/d8/state", "d8");
  Reader<DroneStateMsg> control(participant, "rt/d8/state2", "d8");
  ASSERT_GE(TakeAtLeast(control, 1).size(), 1u);  // the other process is there
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  std::vector<DroneStateMsg> received;
  EXPECT_EQ(reader.Take(&received), 0);
  EXPECT_EQ(reader.matched_writers(), 0);
  EXPECT_EQ(reader.rejected(), 0);
}

TEST(DdsLivelinessTest, KilledWriterProcessDropsOutWithinTwoLeases) {
  const int domain = TestDomain(31);
  unsetenv("CYCLONEDDS_URI");
  ASSERT_EQ(ThreadsOfThisProcess(), 1) << "fork needs a process without Cyclone threads";
  constexpr double kLease = 0.5;
  ChildProcess child([&] { WriteStates(domain, "d6", kLease); });
  ASSERT_TRUE(child.started());
  Participant participant(DdsConfig{domain, DdsConfig::LoopbackXml()});
  Reader<DroneStateMsg> reader(participant, "rt/d6/state", "d6");
  ASSERT_TRUE(WaitFor([&] { return reader.alive_writers() == 1; }, 5.0));
  ASSERT_GE(TakeAtLeast(reader, 1).size(), 1u);
  // Alive while it writes, over several leases.
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  EXPECT_EQ(reader.alive_writers(), 1);
  child.Kill();
  const auto killed = Clock::now();
  ASSERT_TRUE(WaitFor([&] { return reader.alive_writers() == 0; }, 5.0));
  const double lapse_s = SecondsSince(killed);
  std::cout << "killed writer process: not alive after " << lapse_s * 1e3 << " ms (lease "
            << kLease * 1e3 << " ms); still matched: " << reader.matched_writers() << "\n";
  EXPECT_LT(lapse_s, 2.0 * kLease + 0.1);
}

TEST(DdsLivelinessTest, DestroyedWriterDropsOutAtOnce) {
  const DdsConfig config = TestConfig(32);
  Participant b(config);
  Reader<DroneStateMsg> reader(b, "rt/d1/state", "d1");
  {
    Participant a(config);
    Writer<DroneStateMsg> writer(a, "rt/d1/state", TopicQos{16, 0.5});
    ASSERT_TRUE(Matched(writer, reader));
    ASSERT_TRUE(WaitFor([&] { return reader.alive_writers() == 1; }, 5.0));
  }
  const auto t0 = Clock::now();
  ASSERT_TRUE(
      WaitFor([&] { return reader.alive_writers() == 0 && reader.matched_writers() == 0; }, 5.0));
  EXPECT_LT(SecondsSince(t0), 0.1);
}

// ---- wait set -----------------------------------------------------------------------------------

TEST(DdsWaitSetTest, TimesOutAfterTheTimeoutWhenNothingArrives) {
  Participant participant(TestConfig(40));
  Reader<ClockMsg> reader(participant, "rt/clock");
  WaitSet wait(participant);
  wait.Attach(reader);
  const auto t0 = Clock::now();
  EXPECT_FALSE(wait.Wait(0.2));
  const double waited = SecondsSince(t0);
  EXPECT_GE(waited, 0.19);
  EXPECT_LT(waited, 0.5);
  const auto t1 = Clock::now();
  EXPECT_FALSE(wait.Wait(0.0));
  EXPECT_LT(SecondsSince(t1), 0.05);
}

TEST(DdsWaitSetTest, WakesPromptlyWhenDataArrives) {
  const DdsConfig config = TestConfig(41);
  Participant a(config), b(config);
  Writer<ClockMsg> writer(a, "rt/clock");
  Reader<ClockMsg> reader(b, "rt/clock");
  WaitSet wait(b);
  wait.Attach(reader);
  ASSERT_TRUE(Matched(writer, reader));
  Clock::time_point written;
  std::thread later([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    written = Clock::now();
    writer.Write(ClockMsg{TimeStamp{1, 0}});
  });
  const auto t0 = Clock::now();
  const bool woke = wait.Wait(5.0);
  const auto woken = Clock::now();
  later.join();
  EXPECT_TRUE(woke);
  const double after_write_ms = std::chrono::duration<double, std::milli>(woken - written).count();
  std::cout << "woke " << after_write_ms << " ms after the write\n";
  EXPECT_GE(SecondsSince(t0), 0.09);
  EXPECT_LT(after_write_ms, 50.0);
  std::vector<ClockMsg> clocks;
  EXPECT_EQ(reader.Take(&clocks), 1);
  EXPECT_FALSE(wait.Wait(0.05));  // taken: nothing pending any more
}

TEST(DdsWaitSetTest, TriggerWakesAWaitFromAnotherThread) {
  Participant participant(TestConfig(42));
  Reader<ClockMsg> reader(participant, "rt/clock");
  WaitSet wait(participant);
  wait.Attach(reader);
  std::thread trigger([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    wait.Trigger();
  });
  const auto t0 = Clock::now();
  EXPECT_TRUE(wait.Wait(5.0));
  const double waited = SecondsSince(t0);
  trigger.join();
  EXPECT_GE(waited, 0.09);
  EXPECT_LT(waited, 1.0);
  EXPECT_FALSE(wait.Wait(0.05));  // the trigger was consumed
}

// ---- probe --------------------------------------------------------------------------------------

TEST(DdsLoopbackProbeTest, ReportsFinitePositiveFigures) {
  const int domain = TestDomain(50);
  unsetenv("CYCLONEDDS_URI");
  const LoopbackProbeResult result = ProbeLoopback(domain, 50, 21);
  std::cout << "probe (50 plans of 21 points): " << result.messages_per_s
            << " msg/s, latency median " << result.latency_median_us << " us, p95 "
            << result.latency_p95_us << " us\n";
  EXPECT_EQ(result.messages, 50);
  EXPECT_TRUE(std::isfinite(result.messages_per_s));
  EXPECT_GT(result.messages_per_s, 0.0);
  EXPECT_GT(result.latency_median_us, 0.0);
  EXPECT_GE(result.latency_p95_us, result.latency_median_us);
  EXPECT_LT(result.latency_p95_us, 1e6);
}

}  // namespace
}  // namespace swarmpc::dds
