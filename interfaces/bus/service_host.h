// What every service process shares at its edge: the command-line flags every service takes,
// SIGINT/SIGTERM handling, the Cyclone bus, a heartbeat once a second, and the spin loop.
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "bus/cyclone_bus.h"

namespace CLI {
class App;
}

namespace h2r::bus {

// The software version every service reports: "<project version>+<git hash>".
std::string SoftwareVersion();

// Flags every service takes: --domain D, --config FILE.
struct CommonFlags {
  uint32_t domain = 0;
  std::string config;
};
// Adds --domain (default: $H2R_DOMAIN or 0) and --config to `app`.
void AddCommonFlags(CLI::App& app, CommonFlags& flags);

// Blocks SIGINT and SIGTERM in the calling thread (so in every thread started after it) and
// waits for them on a thread of its own. Construct it first thing in main().
class ShutdownSignal final {
 public:
  ShutdownSignal();
  ~ShutdownSignal();
  ShutdownSignal(const ShutdownSignal&) = delete;
  ShutdownSignal& operator=(const ShutdownSignal&) = delete;
  bool requested() const { return signal_.load() != 0; }
  int signal() const { return signal_.load(); }
  // Called (from the signal thread) when a signal arrives.
  void OnSignal(std::function<void()> callback);
  // Asks for shutdown as a signal would.
  void Request(int signo);

 private:
  std::atomic<int> signal_{0};
  std::atomic<bool> quit_{false};
  std::function<void()> callback_;
  std::mutex mu_;
  std::thread thread_;
};

class ServiceHost final {
 public:
  // Joins `domain` as `service`, holding the samples of the `batched` topics until
  // bus().Flush() (CycloneBus::Create). Returns nullptr with *error when DDS cannot start.
  static std::unique_ptr<ServiceHost> Create(const std::string& service, uint32_t domain,
                                             std::string* error,
                                             std::vector<const TopicInfo*> batched = {});
  ~ServiceHost();

  Bus& bus() { return *bus_; }
  CycloneBus& cyclone() { return *bus_; }
  const std::string& instance() const { return instance_; }
  // Names this instance in its heartbeats (default "<service>@<host>:<pid>"); call before Run.
  void set_instance(std::string instance) { instance_ = std::move(instance); }
  const std::string& service() const { return service_; }
  bool stopping() const { return shutdown_.requested(); }

  void set_busy_episode(const std::string& episode) {
    std::lock_guard lock(mu_);
    busy_episode_ = episode;
  }
  void CountDropped(uint64_t n = 1) { dropped_ += n; }
  void CountLate(uint64_t n = 1) { late_ += n; }

  // Spins until SIGINT/SIGTERM: delivers messages and calls on_tick at least every `tick`.
  // A thread of its own publishes the heartbeat once a second meanwhile, so that long work
  // in a handler never makes the service look dead. Returns the exit code (0).
  int Run(std::chrono::milliseconds tick, const std::function<void()>& on_tick = {});
  // Sends the final heartbeat (stopping = true).
  void AnnounceStop();

 private:
  ServiceHost(std::string service, std::unique_ptr<CycloneBus> bus);
  // Publishes one heartbeat, with `matched` as its discovery counts (CycloneBus::Matched).
  void Heartbeat(bool stopping, const CycloneBus::Matches& matched);

  ShutdownSignal shutdown_;
  std::string service_;
  std::string instance_;
  std::unique_ptr<CycloneBus> bus_;
  std::string participant_;  // the bus's DDS participant GUID, for the heartbeats
  std::mutex mu_;
  std::string busy_episode_;
  std::atomic<uint64_t> dropped_{0};
  std::atomic<uint64_t> late_{0};
};

}  // namespace h2r::bus
