// Private to swarmpc_dds: how each message of swarmpc/dds/messages.h maps onto its ROS 2 wire
// type (the C structs idlc generates from src/dds/idl/). messages.cc defines the conversions,
// bus.cc uses them.
#pragma once

#include <dds/dds.h>

#include <string>
#include <vector>

#include "builtin_interfaces/msg/Time.h"
#include "diagnostic_msgs/msg/DiagnosticStatus.h"
#include "geometry_msgs/msg/WrenchStamped.h"
#include "nav_msgs/msg/Odometry.h"
#include "rosgraph_msgs/msg/Clock.h"
#include "swarmpc/dds/bus.h"
#include "swarmpc/dds/messages.h"
#include "swarmpc_msgs/msg/DroneState.h"
#include "trajectory_msgs/msg/MultiDOFJointTrajectory.h"

namespace swarmpc::dds::wire {

/// What an encoder keeps besides its sample for the parts of the sample that the message does
/// not hold itself (the sample points into them): nothing for most messages.
struct NoBuffers {};
/// A body frame name "<drone>/base_link".
struct FrameBuffer {
  std::string frame;
};
/// The points of a plan and the transform and twist each point refers to.
struct PlanBuffers {
  std::vector<trajectory_msgs_msg_dds__MultiDOFJointTrajectoryPoint_> points;
  std::vector<geometry_msgs_msg_dds__Transform_> transforms;
  std::vector<geometry_msgs_msg_dds__Twist_> velocities;
  char* joint_name = nullptr;
};
/// The key/value pairs of a status.
struct StatusBuffers {
  std::vector<diagnostic_msgs_msg_dds__KeyValue_> values;
};

/// The conversions of messages.cc, one overload per message. `Encode` fills `sample` for `msg`,
/// pointing into `msg` and `buffers` (valid until the next Encode or until `msg` changes);
/// `Decode` is false with `why` (the wire field and what is wrong with it) when the sample is not
/// a valid message.
void Encode(const DroneStateMsg& msg, NoBuffers*, swarmpc_msgs_msg_dds__DroneState_* sample);
void Encode(const OdometryMsg& msg, FrameBuffer* buffers, nav_msgs_msg_dds__Odometry_* sample);
void Encode(const CommandMsg& msg, FrameBuffer* buffers,
            geometry_msgs_msg_dds__WrenchStamped_* sample);
void Encode(const PlanMsg& msg, PlanBuffers* buffers,
            trajectory_msgs_msg_dds__MultiDOFJointTrajectory_* sample);
void Encode(const ObstacleMsg& msg, NoBuffers*, nav_msgs_msg_dds__Odometry_* sample);
void Encode(const ClockMsg& msg, NoBuffers*, rosgraph_msgs_msg_dds__Clock_* sample);
void Encode(const StatusMsg& msg, StatusBuffers* buffers,
            diagnostic_msgs_msg_dds__DiagnosticStatus_* sample);
bool Decode(const swarmpc_msgs_msg_dds__DroneState_& sample, DroneStateMsg* msg, std::string* why);
bool Decode(const nav_msgs_msg_dds__Odometry_& sample, OdometryMsg* msg, std::string* why);
bool Decode(const geometry_msgs_msg_dds__WrenchStamped_& sample, CommandMsg* msg, std::string* why);
bool Decode(const trajectory_msgs_msg_dds__MultiDOFJointTrajectory_& sample, PlanMsg* msg,
            std::string* why);
bool Decode(const nav_msgs_msg_dds__Odometry_& sample, ObstacleMsg* msg, std::string* why);
bool Decode(const rosgraph_msgs_msg_dds__Clock_& sample, ClockMsg* msg, std::string* why);
bool Decode(const diagnostic_msgs_msg_dds__DiagnosticStatus_& sample, StatusMsg* msg,
            std::string* why);

/// What a reader checks a message's name against: "drone", "obstacle", "process"; "" = no name.
inline constexpr char kDrone[] = "drone";
inline constexpr char kObstacle[] = "obstacle";
inline constexpr char kProcess[] = "process";
inline constexpr char kNoName[] = "";

/// The wire form of `Msg`:
///   `Sample`                the generated C struct;
///   `Descriptor()`          its topic descriptor (the ROS 2 type name is `m_typename`);
///   `kNameKind`             what `Name()` is;
///   `Name(msg)`             the member `kName` of `msg`: the drone/obstacle/process the message
///                           claims to be from ("" for a message without a name);
///   `Encoder::Encode(msg)`  the sample for `msg`, pointing into `msg` and the encoder's own
///                           buffers (valid until the next Encode or until `msg` changes).
template <class Msg, class SampleT, const dds_topic_descriptor_t* kDescriptor,
          const char* kNameKindT, std::string Msg::*kName, class Buffers = NoBuffers>
struct WireOf {
  using Sample = SampleT;
  static const dds_topic_descriptor_t* Descriptor() { return kDescriptor; }
  static constexpr const char* kNameKind = kNameKindT;
  static const std::string& Name([[maybe_unused]] const Msg& msg) {
    if constexpr (kName == nullptr) {
      static const std::string kNone;
      return kNone;
    } else {
      return msg.*kName;
    }
  }
  class Encoder {
   public:
    const Sample& Encode(const Msg& msg) {
      wire::Encode(msg, &buffers_, &sample_);
      return sample_;
    }

   private:
    Buffers buffers_;
    Sample sample_{};
  };
};

/// `Wire<Msg>` for each of the seven messages.
template <class Msg>
struct Wire;
template <>
struct Wire<DroneStateMsg>
    : WireOf<DroneStateMsg, swarmpc_msgs_msg_dds__DroneState_,
             &swarmpc_msgs_msg_dds__DroneState__desc, kDrone, &DroneStateMsg::drone> {};
template <>
struct Wire<OdometryMsg>
    : WireOf<OdometryMsg, nav_msgs_msg_dds__Odometry_, &nav_msgs_msg_dds__Odometry__desc, kDrone,
             &OdometryMsg::drone, FrameBuffer> {};
template <>
struct Wire<CommandMsg>
    : WireOf<CommandMsg, geometry_msgs_msg_dds__WrenchStamped_,
             &geometry_msgs_msg_dds__WrenchStamped__desc, kDrone, &CommandMsg::drone, FrameBuffer> {
};
template <>
struct Wire<PlanMsg> : WireOf<PlanMsg, trajectory_msgs_msg_dds__MultiDOFJointTrajectory_,
                              &trajectory_msgs_msg_dds__MultiDOFJointTrajectory__desc, kDrone,
                              &PlanMsg::drone, PlanBuffers> {};
template <>
struct Wire<ObstacleMsg>
    : WireOf<ObstacleMsg, nav_msgs_msg_dds__Odometry_, &nav_msgs_msg_dds__Odometry__desc, kObstacle,
             &ObstacleMsg::name> {};
template <>
struct Wire<ClockMsg> : WireOf<ClockMsg, rosgraph_msgs_msg_dds__Clock_,
                               &rosgraph_msgs_msg_dds__Clock__desc, kNoName, nullptr> {};
template <>
struct Wire<StatusMsg> : WireOf<StatusMsg, diagnostic_msgs_msg_dds__DiagnosticStatus_,
                                &diagnostic_msgs_msg_dds__DiagnosticStatus__desc, kProcess,
                                &StatusMsg::name, StatusBuffers> {};

/// The DDS reader entity behind `reader` (tests inspect its topic and QoS).
template <class Msg>
dds_entity_t ReaderEntity(Reader<Msg>& reader);
/// The DDS participant entity behind `participant`.
dds_entity_t ParticipantEntity(Participant& participant);

}  // namespace swarmpc::dds::wire
