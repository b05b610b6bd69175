// Helpers of the DDS tests: private test domains, a writer and reader pair, waiting (for samples,
// matches, rejections), bit comparison, random doubles over the whole range, and a plain ddsc
// reader standing in for a ROS 2 node.
#pragma once

#include <dds/dds.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <Eigen/Core>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "swarmpc/dds/bus.h"
#include "swarmpc/dds/messages.h"
#include "wire.h"

namespace swarmpc::dds::testing {

using Clock = std::chrono::steady_clock;

inline double SecondsSince(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// A DDS domain of this test alone. Starts at 1 + (pid·7 + k) mod 200 and holds an exclusive
// flock on /tmp/swarmpc-dds-test-domains/<id>.lock for the life of the process, so two dds_test
// processes (ctest -j2) never share a domain even when their pids collide modulo 200.
inline int TestDomain(int k) {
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
inline DdsConfig TestConfig(int k) {
  unsetenv("CYCLONEDDS_URI");
  return DdsConfig{TestDomain(k), DdsConfig::LoopbackXml()};
}

inline bool WaitFor(const std::function<bool()>& condition, double timeout_s) {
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

inline bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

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

// Two participants of test domain `k`, a writer of `topic` in the first and a reader of it in the
// second (expecting the name `name`).
template <class Msg>
struct Link {
  Link(int k, const std::string& topic, const std::string& name = "")
      : config(TestConfig(k)), a(config), b(config), writer(a, topic), reader(b, topic, name) {}
  DdsConfig config;
  Participant a, b;
  Writer<Msg> writer;
  Reader<Msg> reader;
};

// The n-th rejection of `reader` (counting from 1 over its life): takes and drops what it
// receives until it has rejected `n` samples and returns its last rejection; "" when that did
// not happen within 5 s.
template <class Msg>
std::string NthRejection(Reader<Msg>& reader, long n) {
  const bool reached = WaitFor(
      [&] {
        std::vector<Msg> none;
        reader.Take(&none);
        return reader.rejected() == n;
      },
      5.0);
  return reached ? reader.last_rejection() : "";
}

}  // namespace swarmpc::dds::testing
