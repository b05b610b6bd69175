// The messages and their ROS 2 wire types: type names, time stamps, bit-exact round trips
// through DDS (and what a ROS 2 node sees of them), and the validation of every sample taken.
#include "swarmpc/dds/messages.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "dds_test_util.h"
#include "swarmpc/dds/bus.h"
#include "swarmpc/dynamics/multirotor_model.h"
#include "wire.h"

namespace swarmpc::dds::testing {
namespace {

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

// ---- round trips --------------------------------------------------------------------------------

TEST(DdsRoundTripTest, DroneStateIsBitExact) {
  Link<DroneStateMsg> link(10, "rt/d7/state", "d7");
  ASSERT_TRUE(Matched(link.writer, link.reader));
  Doubles doubles(1);
  std::vector<DroneStateMsg> sent(10);
  for (std::size_t k = 0; k < sent.size(); ++k) {
    sent[k].drone = "d7";
    sent[k].stamp =
        TimeStamp{static_cast<std::int32_t>(k), static_cast<std::uint32_t>(999999999 - 7 * k)};
    for (int i = 0; i < kNx; ++i) sent[k].x[i] = doubles.Next();
    ASSERT_TRUE(link.writer.Write(sent[k])) << link.writer.last_error();
  }
  const auto received = TakeAtLeast(link.reader, sent.size());
  ASSERT_EQ(received.size(), sent.size());
  for (std::size_t k = 0; k < sent.size(); ++k) {
    EXPECT_EQ(received[k].drone, "d7");
    EXPECT_EQ(received[k].stamp.Nanoseconds(), sent[k].stamp.Nanoseconds());
    EXPECT_TRUE(SameBits(received[k].x, sent[k].x)) << received[k].x.transpose();
  }
  EXPECT_EQ(link.reader.rejected(), 0);
}

TEST(DdsRoundTripTest, CommandIsBitExactAndAWrenchInTheBodyFrame) {
  Link<CommandMsg> link(11, "rt/d3/cmd", "d3");
  RawReader ros(link.b, wire::Wire<CommandMsg>::Descriptor(), "rt/d3/cmd");
  ASSERT_TRUE(ros.ok());
  ASSERT_TRUE(Matched(link.writer, link.reader));
  ASSERT_TRUE(
      WaitFor([&] { return ros.matched() == 1 && link.writer.matched_readers() == 2; }, 5.0));
  Doubles doubles(2);
  CommandMsg cmd;
  cmd.drone = "d3";
  cmd.stamp = TimeStamp::FromSeconds(17.25);
  cmd.u = Input(doubles.Next(), 1e-310, -1e300, -0.0);
  ASSERT_TRUE(link.writer.Write(cmd));
  const auto received = TakeAtLeast(link.reader, 1);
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
  Link<PlanMsg> link(12, "rt/d3/plan", "d3");
  RawReader ros(link.b, wire::Wire<PlanMsg>::Descriptor(), "rt/d3/plan");
  ASSERT_TRUE(Matched(link.writer, link.reader));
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
  ASSERT_TRUE(link.writer.Write(plan));
  ASSERT_TRUE(link.writer.Write(empty));
  ASSERT_TRUE(link.writer.Write(single));
  const auto received = TakeAtLeast(link.reader, 3);
  ASSERT_EQ(received.size(), 3u) << link.reader.last_rejection();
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
  Link<ObstacleMsg> link(13, "rt/obstacles/ball/odom", "ball");
  ASSERT_TRUE(Matched(link.writer, link.reader));
  Doubles doubles(4);
  ObstacleMsg obstacle;
  obstacle.name = "ball";
  obstacle.stamp = TimeStamp{3, 141'592'653};
  obstacle.position = doubles.Next3();
  obstacle.velocity = Vec3(-0.0, 5e-324, doubles.Next());
  ASSERT_TRUE(link.writer.Write(obstacle));
  const auto received = TakeAtLeast(link.reader, 1);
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
  Link<OdometryMsg> link(15, "rt/d2/odom", "d2");
  RawReader ros(link.b, wire::Wire<OdometryMsg>::Descriptor(), "rt/d2/odom");
  ASSERT_TRUE(Matched(link.writer, link.reader));
  ASSERT_TRUE(WaitFor([&] { return ros.matched() == 1; }, 5.0));
  OdometryMsg odom;
  odom.drone = "d2";
  odom.stamp = TimeStamp{9, 5};
  odom.x << 1.0, -2.0, 3.5,  // position [m]
      0.4, -0.3, 0.2,        // velocity [m/s], world
      0.25, -0.15, 2.7,      // roll, pitch, yaw [rad]
      0.3, -0.2, 0.45;       // p q r [rad/s]
  ASSERT_TRUE(link.writer.Write(odom));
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
  const auto received = TakeAtLeast(link.reader, 1);
  ASSERT_EQ(received.size(), 1u);
  EXPECT_EQ(received[0].drone, "d2");
  EXPECT_LT((received[0].x - odom.x).cwiseAbs().maxCoeff(), 1e-14) << received[0].x.transpose();
}

// ---- validation ---------------------------------------------------------------------------------

TEST(DdsValidationTest, NanCommandIsRejectedAndTheNextOneComesThrough) {
  Link<CommandMsg> link(20, "rt/d3/cmd", "d3");
  ASSERT_TRUE(Matched(link.writer, link.reader));
  CommandMsg bad;
  bad.drone = "d3";
  bad.stamp = TimeStamp{1, 0};
  bad.u = Input(9.81, std::nan(""), 0.0, 0.0);
  CommandMsg good = bad;
  good.stamp = TimeStamp{1, 50'000'000};
  good.u = Input(9.81, 0.01, -0.02, 0.003);
  ASSERT_TRUE(link.writer.Write(bad));
  ASSERT_TRUE(link.writer.Write(good));
  const auto received = TakeAtLeast(link.reader, 1);
  ASSERT_EQ(received.size(), 1u);
  EXPECT_EQ(received[0].stamp.nanosec, 50'000'000u);
  EXPECT_EQ(received[0].u, good.u);
  EXPECT_EQ(link.reader.rejected(), 1);
  EXPECT_EQ(link.reader.last_rejection(), "rt/d3/cmd: wrench.torque.x is NaN");
  CommandMsg infinite = good;
  infinite.u[0] = -std::numeric_limits<double>::infinity();
  ASSERT_TRUE(link.writer.Write(infinite));
  EXPECT_EQ(NthRejection(link.reader, 2), "rt/d3/cmd: wrench.force.z is -inf");
}

TEST(DdsValidationTest, PlanWithThreePositionsAndTwoVelocitiesIsRejected) {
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
  Link<PlanMsg> link(21, "rt/d3/plan", "d3");
  ASSERT_TRUE(Matched(link.writer, link.reader));
  ASSERT_TRUE(link.writer.Write(bad));
  ASSERT_TRUE(link.writer.Write(other));
  ASSERT_TRUE(link.writer.Write(good));
  const auto received = TakeAtLeast(link.reader, 1);
  ASSERT_EQ(received.size(), 1u);
  EXPECT_EQ(received[0].pos.size(), 3u);
  EXPECT_EQ(received[0].drone, "d3");
  EXPECT_EQ(link.reader.rejected(), 2);
  EXPECT_EQ(link.reader.last_rejection(), "rt/d3/plan: drone 'd4' on the topic of 'd3'");
  // The first rejection, seen alone.
  Reader<PlanMsg> fresh(link.b, "rt/d3/plan", "d3");
  ASSERT_TRUE(WaitFor([&] { return fresh.matched_writers() == 1; }, 5.0));
  ASSERT_TRUE(WaitFor([&] { return link.writer.matched_readers() == 2; }, 5.0));
  ASSERT_TRUE(link.writer.Write(bad));
  EXPECT_EQ(NthRejection(fresh, 1),
            "rt/d3/plan: points[2].velocities is empty (3 positions, 2 velocities)");
  PlanMsg zero_dt = good;
  zero_dt.dt = 0.0;
  ASSERT_TRUE(link.writer.Write(zero_dt));
  EXPECT_EQ(NthRejection(fresh, 2), "rt/d3/plan: points[1].time_from_start is 0 (dt must be > 0)");
}

TEST(DdsValidationTest, StateClaimingAnotherDroneAndNegativeStampsAreRejected) {
  Link<DroneStateMsg> link(22, "rt/d1/state", "d1");
  Reader<DroneStateMsg> anyone(link.b, "rt/d1/state");  // no expected name: takes d2's state too
  ASSERT_TRUE(Matched(link.writer, link.reader));
  ASSERT_TRUE(WaitFor([&] { return link.writer.matched_readers() == 2; }, 5.0));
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
  ASSERT_TRUE(link.writer.Write(impostor));
  ASSERT_TRUE(link.writer.Write(early));
  ASSERT_TRUE(link.writer.Write(genuine));
  const auto received = TakeAtLeast(link.reader, 1);
  ASSERT_EQ(received.size(), 1u);
  EXPECT_EQ(received[0].x[kZ], 2.0);
  EXPECT_EQ(link.reader.rejected(), 2);
  EXPECT_EQ(link.reader.last_rejection(), "rt/d1/state: header.stamp.sec is negative (-1)");
  const auto all = TakeAtLeast(anyone, 2);
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].drone, "d2");
  EXPECT_EQ(all[1].drone, "d1");
  EXPECT_EQ(anyone.rejected(), 1);

  // The name check alone.
  Reader<DroneStateMsg> fresh(link.b, "rt/d1/state", "d1");
  ASSERT_TRUE(WaitFor([&] { return link.writer.matched_readers() == 3; }, 5.0));
  ASSERT_TRUE(link.writer.Write(impostor));
  EXPECT_EQ(NthRejection(fresh, 1), "rt/d1/state: drone 'd2' on the topic of 'd1'");
}

}  // namespace
}  // namespace swarmpc::dds::testing
