#include "bus/memory_bus.h"

#include <algorithm>
#include <optional>

namespace h2r::bus {

MemoryBus::MemoryBus(MemoryHub& hub) : hub_(hub) {
  std::lock_guard lock(hub_.mu_);
  hub_.members_.push_back(this);
}

MemoryBus::~MemoryBus() {
  std::lock_guard lock(hub_.mu_);
  std::erase(hub_.members_, this);
}

void MemoryBus::PublishErased(const TopicInfo& topic, const void* msg) {
  {
    std::lock_guard lock(mu_);
    ++counters_.published;
  }
  std::lock_guard hub_lock(hub_.mu_);
  for (MemoryBus* member : hub_.members_) member->Enqueue(topic, msg);
}

void MemoryBus::Enqueue(const TopicInfo& topic, const void* msg) {
  std::lock_guard lock(mu_);
  if (!handlers_.contains(&topic) && !owning_handlers_.contains(&topic) &&
      !cdr_handlers_.contains(&topic)) {
    return;
  }
  std::shared_ptr<void> copy(topic.clone_cpp(msg), topic.delete_cpp);
  queue_.push_back({&topic, std::move(copy), WallNowNs()});
  cv_.notify_one();
}

bool MemoryBus::PublishCdr(const TopicInfo& topic, std::span<const uint8_t> cdr) {
  std::shared_ptr<void> msg(topic.new_cpp(), topic.delete_cpp);
  std::string error;
  if (!DeserializeCdr(topic, cdr, msg.get(), &error)) {
    std::lock_guard lock(mu_);
    ++counters_.malformed;
    return false;
  }
  PublishErased(topic, msg.get());
  return true;
}

void MemoryBus::SubscribeErased(const TopicInfo& topic, std::function<void(const void*)> h) {
  std::lock_guard lock(mu_);
  handlers_[&topic].push_back(std::move(h));
}

void MemoryBus::SubscribeOwnedErased(const TopicInfo& topic, std::function<void(void*)> h) {
  std::lock_guard lock(mu_);
  owning_handlers_[&topic].push_back(std::move(h));
}

void MemoryBus::SubscribeCdr(const TopicInfo& topic, CdrHandler handler) {
  SubscribeCdr(topic, std::move(handler), CdrFilter());
}

void MemoryBus::SubscribeCdr(const TopicInfo& topic, CdrHandler handler, CdrFilter accept) {
  std::lock_guard lock(mu_);
  cdr_handlers_[&topic].push_back({std::move(handler), std::move(accept)});
}

int MemoryBus::Spin(std::chrono::milliseconds timeout) {
  std::deque<Pending> batch;
  {
    std::unique_lock lock(mu_);
    cv_.wait_for(lock, timeout, [&] { return !queue_.empty() || woken_; });
    woken_ = false;
    batch.swap(queue_);
  }
  int delivered = 0;
  for (const Pending& p : batch) {
    std::vector<std::function<void(const void*)>> typed;
    std::vector<RawSubscriber> raw;
    std::vector<std::function<void(void*)>> owners;
    {
      std::lock_guard lock(mu_);
      if (auto it = handlers_.find(p.topic); it != handlers_.end()) typed = it->second;
      if (auto it = owning_handlers_.find(p.topic); it != owning_handlers_.end()) owners = it->second;
      if (auto it = cdr_handlers_.find(p.topic); it != cdr_handlers_.end()) raw = it->second;
    }
    for (const auto& h : typed) h(p.msg.get());
    // Raw subscribers get the bytes of the message before an owner takes it.
    std::optional<CdrSample> s;
    if (!raw.empty()) s = CdrSample{p.topic, SerializeCdr(*p.topic, p.msg.get()), p.wall_ns, WallNowNs()};
    for (size_t i = 0; i < owners.size(); ++i) {
      if (i + 1 == owners.size()) {
        owners[i](p.msg.get());
      } else {
        std::shared_ptr<void> copy(p.topic->clone_cpp(p.msg.get()), p.topic->delete_cpp);
        owners[i](copy.get());
      }
    }
    if (s) {
      std::erase_if(raw, [&](const RawSubscriber& r) { return r.accept && !r.accept(s->bytes); });
      for (size_t i = 0; i + 1 < raw.size(); ++i) raw[i].handler(*s);
      if (!raw.empty()) raw.back().handler(std::move(*s));
    }
    ++delivered;
  }
  std::lock_guard lock(mu_);
  counters_.delivered += static_cast<uint64_t>(delivered);
  return delivered;
}

void MemoryBus::Wake() {
  std::lock_guard lock(mu_);
  woken_ = true;
  cv_.notify_one();
}

BusCounters MemoryBus::counters() const {
  std::lock_guard lock(mu_);
  return counters_;
}

}  // namespace h2r::bus
