// A thin C++ layer over Eclipse Cyclone DDS (its C API, `ddsc`) for the messages of
// `swarmpc/dds/messages.h`: one participant per process, typed writers and readers with the
// ROS 2 QoS swarmpc uses (reliable, volatile, keep-last), validation of every sample taken, and
// a wait set. docs/distributed.md lists the topics.
#pragma once

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "swarmpc/dds/messages.h"

namespace swarmpc::dds {

/// A DDS call failed (the message names the call and Cyclone's error text).
class DdsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Where and how a process joins the DDS domain.
struct DdsConfig {
  int domain = 0;  ///< DDS domain id, 0..230
  /// Cyclone DDS XML configuration. Empty: $CYCLONEDDS_URI when that is set, else
  /// `LoopbackXml()` — so nothing leaves this machine unless the user asks for it.
  std::string xml;
  /// Loopback only: interface `lo`, multicast off, unicast discovery with peer 127.0.0.1, room for
  /// `max_participants` processes on the domain.
  static std::string LoopbackXml(int max_participants = 64);
};

/// One DDS domain participant (one per process). Not copyable; not thread-safe for creating
/// readers and writers concurrently.
class Participant {
 public:
  explicit Participant(const DdsConfig& config);  ///< throws DdsError
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;
  int domain() const;
  struct Impl;
  Impl& impl() { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

/// QoS of a topic's readers and writers: reliable, volatile, keep last `depth` (ROS 2's default
/// profile), and writers offer automatic liveliness with `liveliness_lease_s` so a reader notices
/// a writer whose process died (`Reader::alive_writers`).
struct TopicQos {
  int depth = 16;
  double liveliness_lease_s = 1.0;
};

/// A typed writer of `Msg` (one of the structs of messages.h) on `topic` (e.g. "rt/d3/cmd").
template <class Msg>
class Writer {
 public:
  Writer(Participant& participant, const std::string& topic, const TopicQos& qos = {});
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;
  /// Publishes `msg`; false (and `last_error()`) when DDS refuses it. Never throws.
  bool Write(const Msg& msg);
  int matched_readers() const;
  const std::string& topic() const;
  const std::string& last_error() const;
  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

/// A typed reader of `Msg` on `topic`. Every sample taken is validated: non-finite numbers, a
/// name other than `expected_name` (when not empty: the drone or obstacle the topic belongs to),
/// plans whose positions and velocities differ in length or have a non-positive dt, negative
/// stamps — such a sample is dropped and counted (`rejected`, `last_rejection`), never passed
/// on.
template <class Msg>
class Reader {
 public:
  Reader(Participant& participant, const std::string& topic, std::string expected_name = "",
         const TopicQos& qos = {});
  ~Reader();
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;
  /// Appends every valid sample that arrived since the last call to `out` (arrival order) and
  /// returns how many. Never throws on bad data.
  int Take(std::vector<Msg>* out);
  long rejected() const;
  const std::string& last_rejection() const;
  int matched_writers() const;
  /// Matched writers whose liveliness has not lapsed (a killed process drops out after its
  /// lease).
  int alive_writers() const;
  const std::string& topic() const;
  struct Impl;
  Impl& impl() { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

/// Blocks until one of the attached readers has data (or a `Trigger`), with a timeout.
class WaitSet {
 public:
  explicit WaitSet(Participant& participant);
  ~WaitSet();
  WaitSet(const WaitSet&) = delete;
  WaitSet& operator=(const WaitSet&) = delete;
  template <class Msg>
  void Attach(Reader<Msg>& reader);
  /// true when an attached reader has unread data or Trigger() was called; false on timeout.
  bool Wait(double timeout_s);
  /// Wakes a Wait() from another thread.
  void Trigger();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace swarmpc::dds
