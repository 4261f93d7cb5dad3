// The in-memory implementation of the bus, for unit tests: buses joined to one MemoryHub see
// each other's messages (and their own), delivered in publication order when they Spin().
#pragma once

#include <deque>
#include <memory>
#include <mutex>
#include <unordered_map>
#include <condition_variable>

#include "bus/bus.h"

namespace h2r::bus {

class MemoryBus;

// The shared medium. Outlives every bus joined to it.
class MemoryHub final {
 public:
  MemoryHub() = default;
  MemoryHub(const MemoryHub&) = delete;
  MemoryHub& operator=(const MemoryHub&) = delete;

 private:
  friend class MemoryBus;
  std::mutex mu_;
  std::vector<MemoryBus*> members_;
};

class MemoryBus final : public Bus {
 public:
  explicit MemoryBus(MemoryHub& hub);
  ~MemoryBus() override;
  MemoryBus(const MemoryBus&) = delete;
  MemoryBus& operator=(const MemoryBus&) = delete;

  bool PublishCdr(const TopicInfo& topic, std::span<const uint8_t> cdr) override;
  void SubscribeCdr(const TopicInfo& topic, CdrHandler handler) override;
  // The filter runs in Spin(), on the spinning thread (there is no other thread here).
  void SubscribeCdr(const TopicInfo& topic, CdrHandler handler, CdrFilter accept) override;
  int Spin(std::chrono::milliseconds timeout) override;
  void Wake() override;
  BusCounters counters() const override;

 protected:
  void PublishErased(const TopicInfo& topic, const void* msg) override;
  void SubscribeErased(const TopicInfo& topic, std::function<void(const void*)> h) override;
  void SubscribeOwnedErased(const TopicInfo& topic, std::function<void(void*)> h) override;
  void AdvertiseErased(const TopicInfo&) override {}

 private:
  struct Pending {
    const TopicInfo* topic;
    std::shared_ptr<void> msg;  // owned C++ message
    int64_t wall_ns;
  };
  void Enqueue(const TopicInfo& topic, const void* msg);

  MemoryHub& hub_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Pending> queue_;
  bool woken_ = false;
  std::unordered_map<const TopicInfo*, std::vector<std::function<void(const void*)>>> handlers_;
  std::unordered_map<const TopicInfo*, std::vector<std::function<void(void*)>>> owning_handlers_;
  struct RawSubscriber {
    CdrHandler handler;
    CdrFilter accept;  // empty: takes everything
  };
  std::unordered_map<const TopicInfo*, std::vector<RawSubscriber>> cdr_handlers_;
  BusCounters counters_;
};

}  // namespace h2r::bus
