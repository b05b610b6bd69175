// The messages of swarmpc's distributed mode (docs/distributed.md), as plain C++ values. On the
// wire each is a ROS 2 type (IDL under src/dds/idl/, XCDR1, final extensibility) on a ROS 2 DDS
// topic `rt/...`, so a ROS 2 node on the same domain sees them. No Cyclone DDS type appears here.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "swarmpc/common/types.h"

namespace swarmpc::dds {

/// A time stamp [s] ↔ builtin_interfaces/Time (sec, nanosec). Control ticks are multiples of
/// whole nanoseconds, so `Tick(time, dt)` = round(time / dt) recovers the tick exactly.
struct TimeStamp {
  std::int32_t sec = 0;
  std::uint32_t nanosec = 0;
  static TimeStamp FromSeconds(double t);  ///< t ≥ 0, rounded to the nearest nanosecond
  double Seconds() const;
  std::int64_t Nanoseconds() const;
};

/// A drone's full state estimate, exactly (the 12 doubles of `State`, ZXY Euler angles):
/// `swarmpc_msgs::msg::dds_::DroneState_` (header.frame_id = "world", child_frame_id = drone
/// name; `swarmpc_msgs/msg/DroneState.msg` for ROS 2). Topics `rt/<drone>/estimate` (simulator →
/// the drone's agent: its on-board estimator) and `rt/<drone>/state` (agent → all: what it
/// broadcasts of itself).
struct DroneStateMsg {
  std::string drone;
  TimeStamp stamp;
  State x = State::Zero();
};

/// The same state for ROS 2 tools: `nav_msgs::msg::dds_::Odometry_` on `rt/<drone>/odom`
/// (pose in "world", orientation the quaternion of the ZXY Euler angles, twist in the body frame
/// `<drone>/base_link` per REP 105). Published by the simulator; lossy by construction (Euler →
/// quaternion), so swarmpc itself never reads it back.
struct OdometryMsg {
  std::string drone;
  TimeStamp stamp;
  State x = State::Zero();
};

/// A drone's command (absolute thrust [N] and body torques [N m], `Input`):
/// `geometry_msgs::msg::dds_::WrenchStamped_` on `rt/<drone>/cmd` (force = (0, 0, thrust) and
/// torque in the body frame `<drone>/base_link`). Agent → simulator. The stamp is the control
/// tick's time of the state it answers.
struct CommandMsg {
  std::string drone;
  TimeStamp stamp;
  Input u = Input::Zero();
};

/// A drone's broadcast plan x_0..x_N (positions [m] and velocities [m/s], world frame):
/// `trajectory_msgs::msg::dds_::MultiDOFJointTrajectory_` on `rt/<drone>/plan` (joint_names =
/// {drone}; point k: transforms[0].translation = position, rotation identity, velocities[0].linear
/// = velocity, time_from_start = k·dt). No points: the drone has no valid plan this tick.
/// Agent → agents.
struct PlanMsg {
  std::string drone;
  TimeStamp stamp;
  double dt = 0.0;  ///< spacing of the points [s] (from time_from_start of point 1)
  std::vector<Vec3> pos, vel;
};

/// A moving obstacle's motion (rigid, not rotating): `nav_msgs::msg::dds_::Odometry_` on
/// `rt/obstacles/<name>/odom` (position in "world", identity orientation, twist.linear its
/// velocity — body and world axes coincide). Simulator → agents, as the stand-in for their
/// sensors; each agent perceives it through its observation noise.
struct ObstacleMsg {
  std::string name;
  TimeStamp stamp;
  Vec3 position = Vec3::Zero();
  Vec3 velocity = Vec3::Zero();
};

/// The simulation clock: `rosgraph_msgs::msg::dds_::Clock_` on `rt/clock` (as ROS 2's
/// use_sim_time). Simulator → all, once per control tick before that tick's estimates.
struct ClockMsg {
  TimeStamp clock;
};

/// A process's status: `diagnostic_msgs::msg::dds_::DiagnosticStatus_` on `rt/swarmpc/status`
/// (level 0 OK, 1 WARN, 2 ERROR, 3 STALE; name = process, e.g. "agent/d3" or "sim";
/// hardware_id = drone name or ""; values: key/value pairs such as {"phase", "ready"}).
struct StatusMsg {
  std::uint8_t level = 0;
  std::string name, message, hardware_id;
  std::vector<std::pair<std::string, std::string>> values;
  /// The value of `key`, or "" when absent.
  std::string Value(const std::string& key) const;
};

}  // namespace swarmpc::dds
