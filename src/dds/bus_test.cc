// The bus: QoS, participants and domains, type matching, other processes, liveliness, wait sets
// and the loopback probe.
#include "swarmpc/dds/bus.h"

#include <dds/dds.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <iostream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "dds_test_util.h"
#include "swarmpc/dds/loopback_probe.h"
#include "swarmpc/dds/messages.h"
#include "wire.h"

namespace swarmpc::dds::testing {
namespace {

// ---- QoS ----------------------------------------------------------------------------------------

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

// ---- configuration and participants -------------------------------------------------------------

TEST(DdsConfigTest, LoopbackXmlNamesLoAndBoundsParticipantIndices) {
  const std::string xml = DdsConfig::LoopbackXml(64);
  EXPECT_NE(xml.find("<NetworkInterface name=\"lo\"/>"), std::string::npos);
  EXPECT_NE(xml.find("<AllowMulticast>false</AllowMulticast>"), std::string::npos);
  EXPECT_NE(xml.find("<MaxAutoParticipantIndex>63</MaxAutoParticipantIndex>"), std::string::npos);
  EXPECT_NE(xml.find("<Peer address=\"127.0.0.1\"/>"), std::string::npos);
  EXPECT_NE(DdsConfig::LoopbackXml(8).find("<MaxAutoParticipantIndex>7<"), std::string::npos);
}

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

// ---- foreign types ------------------------------------------------------------------------------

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
  Link<ClockMsg> link(41, "rt/clock");
  WaitSet wait(link.b);
  wait.Attach(link.reader);
  ASSERT_TRUE(Matched(link.writer, link.reader));
  Clock::time_point written;
  std::thread later([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    written = Clock::now();
    link.writer.Write(ClockMsg{TimeStamp{1, 0}});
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
  EXPECT_EQ(link.reader.Take(&clocks), 1);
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
}  // namespace swarmpc::dds::testing
