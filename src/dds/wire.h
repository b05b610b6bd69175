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

/// `Wire<Msg>` for each of the seven messages:
///   `Sample`                the generated C struct;
///   `Descriptor()`          its topic descriptor (the ROS 2 type name is `m_typename`);
///   `kNameKind`             what `Name()` is ("drone", "obstacle", "process"; "" = no name);
///   `Encoder::Encode(msg)`  the sample for `msg`, pointing into `msg` and the encoder's own
///                           buffers (valid until the next Encode or until `msg` changes);
///   `Decode(sample, &msg, &why)`  false with `why` (the wire field and what is wrong with it)
///                           when the sample is not a valid message;
///   `Name(msg)`             the drone/obstacle/process the message claims to be from.
template <class Msg>
struct Wire;

template <>
struct Wire<DroneStateMsg> {
  using Sample = swarmpc_msgs_msg_dds__DroneState_;
  static const dds_topic_descriptor_t* Descriptor();
  static constexpr const char* kNameKind = "drone";
  class Encoder {
   public:
    const Sample& Encode(const DroneStateMsg& msg);

   private:
    Sample sample_{};
  };
  static bool Decode(const Sample& sample, DroneStateMsg* msg, std::string* why);
  static const std::string& Name(const DroneStateMsg& msg) { return msg.drone; }
};

template <>
struct Wire<OdometryMsg> {
  using Sample = nav_msgs_msg_dds__Odometry_;
  static const dds_topic_descriptor_t* Descriptor();
  static constexpr const char* kNameKind = "drone";
  class Encoder {
   public:
    const Sample& Encode(const OdometryMsg& msg);

   private:
    std::string child_frame_;
    Sample sample_{};
  };
  static bool Decode(const Sample& sample, OdometryMsg* msg, std::string* why);
  static const std::string& Name(const OdometryMsg& msg) { return msg.drone; }
};

template <>
struct Wire<CommandMsg> {
  using Sample = geometry_msgs_msg_dds__WrenchStamped_;
  static const dds_topic_descriptor_t* Descriptor();
  static constexpr const char* kNameKind = "drone";
  class Encoder {
   public:
    const Sample& Encode(const CommandMsg& msg);

   private:
    std::string frame_;
    Sample sample_{};
  };
  static bool Decode(const Sample& sample, CommandMsg* msg, std::string* why);
  static const std::string& Name(const CommandMsg& msg) { return msg.drone; }
};

template <>
struct Wire<PlanMsg> {
  using Sample = trajectory_msgs_msg_dds__MultiDOFJointTrajectory_;
  static const dds_topic_descriptor_t* Descriptor();
  static constexpr const char* kNameKind = "drone";
  class Encoder {
   public:
    const Sample& Encode(const PlanMsg& msg);

   private:
    std::vector<trajectory_msgs_msg_dds__MultiDOFJointTrajectoryPoint_> points_;
    std::vector<geometry_msgs_msg_dds__Transform_> transforms_;
    std::vector<geometry_msgs_msg_dds__Twist_> velocities_;
    char* joint_name_ = nullptr;
    Sample sample_{};
  };
  static bool Decode(const Sample& sample, PlanMsg* msg, std::string* why);
  static const std::string& Name(const PlanMsg& msg) { return msg.drone; }
};

template <>
struct Wire<ObstacleMsg> {
  using Sample = nav_msgs_msg_dds__Odometry_;
  static const dds_topic_descriptor_t* Descriptor();
  static constexpr const char* kNameKind = "obstacle";
  class Encoder {
   public:
    const Sample& Encode(const ObstacleMsg& msg);

   private:
    Sample sample_{};
  };
  static bool Decode(const Sample& sample, ObstacleMsg* msg, std::string* why);
  static const std::string& Name(const ObstacleMsg& msg) { return msg.name; }
};

template <>
struct Wire<ClockMsg> {
  using Sample = rosgraph_msgs_msg_dds__Clock_;
  static const dds_topic_descriptor_t* Descriptor();
  static constexpr const char* kNameKind = "";
  class Encoder {
   public:
    const Sample& Encode(const ClockMsg& msg);

   private:
    Sample sample_{};
  };
  static bool Decode(const Sample& sample, ClockMsg* msg, std::string* why);
  static const std::string& Name(const ClockMsg&);
};

template <>
struct Wire<StatusMsg> {
  using Sample = diagnostic_msgs_msg_dds__DiagnosticStatus_;
  static const dds_topic_descriptor_t* Descriptor();
  static constexpr const char* kNameKind = "process";
  class Encoder {
   public:
    const Sample& Encode(const StatusMsg& msg);

   private:
    std::vector<diagnostic_msgs_msg_dds__KeyValue_> values_;
    Sample sample_{};
  };
  static bool Decode(const Sample& sample, StatusMsg* msg, std::string* why);
  static const std::string& Name(const StatusMsg& msg) { return msg.name; }
};

/// The DDS reader entity behind `reader` (tests inspect its topic and QoS).
template <class Msg>
dds_entity_t ReaderEntity(Reader<Msg>& reader);
/// The DDS participant entity behind `participant`.
dds_entity_t ParticipantEntity(Participant& participant);

}  // namespace swarmpc::dds::wire
