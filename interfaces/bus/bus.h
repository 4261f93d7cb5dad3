// The one seam between service cores and the transport: publish, subscribe, spin.
// Implementations: CycloneBus (DDS, interfaces/bus/cyclone_bus.h) and MemoryBus (in-process,
// for tests, interfaces/bus/memory_bus.h). Recordings drive a CycloneBus through PublishCdr.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "bus/topics.h"

namespace h2r::bus {

// A message as raw CDR bytes, the way the recorder stores it.
struct CdrSample {
  const TopicInfo* topic = nullptr;
  std::vector<uint8_t> bytes;     // 4-byte encapsulation header + payload
  int64_t source_wall_ns = 0;     // writer's source timestamp
  int64_t received_wall_ns = 0;
};

// A raw-CDR subscriber. Each handler owns the sample it is given: the bus moves it into the last
// handler of a topic and copies it for the others, so a handler that keeps the bytes (the
// recorder's queue) takes a 230 KB camera frame without copying it.
using CdrHandler = std::function<void(CdrSample)>;
// Which raw samples a CDR subscriber wants, judged from the bytes alone (bus/cdr_peek.h reads a
// message's episode and stamp) where they arrive: in CycloneBus on the DDS thread that received
// the sample, before it is copied or the spinning thread is woken, so a sample turned away costs
// neither. It may run concurrently with the spinning thread, so what it reads must be
// thread-safe.
using CdrFilter = std::function<bool(std::span<const uint8_t> cdr)>;

// Loss and delivery counters of one bus, for heartbeats and exit reports.
struct BusCounters {
  uint64_t published = 0;
  uint64_t delivered = 0;
  uint64_t lost = 0;       // samples the middleware reports lost or rejected
  uint64_t malformed = 0;  // CDR input that failed validation
};

class Bus {
 public:
  virtual ~Bus() = default;

  template <typename T>
  void Publish(const T& msg) {
    PublishErased(Topic<T>(), &msg);
  }
  // Handlers run inside Spin(), on the spinning thread, in arrival order per topic.
  template <typename T>
  void Subscribe(std::function<void(const T&)> handler) {
    SubscribeErased(Topic<T>(), [h = std::move(handler)](const void* m) {
      h(*static_cast<const T*>(m));
    });
  }
  // Like Subscribe, for a handler that keeps what it is given (a history of states or frames):
  // the message is moved into it, not copied. Such handlers run after the topic's others; if a
  // topic has several, each but the last gets a copy.
  template <typename T>
  void SubscribeOwned(std::function<void(T)> handler) {
    SubscribeOwnedErased(Topic<T>(), [h = std::move(handler)](void* m) {
      h(std::move(*static_cast<T*>(m)));
    });
  }
  // Creates the writer for T now, so that discovery completes before the first Publish.
  template <typename T>
  void Advertise() {
    AdvertiseErased(Topic<T>());
  }
  void Advertise(const TopicInfo& topic) { AdvertiseErased(topic); }

  // Raw CDR: replay publishes recorded bytes; the recorder takes bytes without decoding.
  // PublishCdr returns false (and counts it malformed) for bytes that are not a valid sample.
  // SubscribeCdr's handlers also run inside Spin(); a sample's received_wall_ns is when it
  // reached this process, not when Spin got to it.
  virtual bool PublishCdr(const TopicInfo& topic, std::span<const uint8_t> cdr) = 0;
  virtual void SubscribeCdr(const TopicInfo& topic, CdrHandler handler) = 0;
  // The same for only the samples `accept` returns true for (see CdrFilter).
  virtual void SubscribeCdr(const TopicInfo& topic, CdrHandler handler, CdrFilter accept) = 0;

  // Sends the samples a bus made to batch some topics holds back (CycloneBus::Create's
  // `batched`); a no-op for every other bus. Thread-safe.
  virtual void Flush() {}

  // Waits up to `timeout` for incoming messages and delivers them. Returns the number
  // delivered. Returns early when Wake() is called.
  virtual int Spin(std::chrono::milliseconds timeout) = 0;
  // Makes a blocked Spin() return. Thread-safe.
  virtual void Wake() = 0;

  virtual BusCounters counters() const = 0;

 protected:
  virtual void PublishErased(const TopicInfo& topic, const void* msg) = 0;
  virtual void SubscribeErased(const TopicInfo& topic, std::function<void(const void*)> h) = 0;
  virtual void SubscribeOwnedErased(const TopicInfo& topic, std::function<void(void*)> h) = 0;
  virtual void AdvertiseErased(const TopicInfo& topic) = 0;
};

}  // namespace h2r::bus
