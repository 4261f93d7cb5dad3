#include "bus/service_host.h"

#include <CLI/CLI.hpp>
#include <condition_variable>
#include <csignal>
#include <cstdlib>
#include <unistd.h>

extern "C" const char kH2rVersion[];  // generated at every build by cmake/GitVersion.cmake

namespace h2r::bus {

std::string SoftwareVersion() { return kH2rVersion; }

void AddCommonFlags(CLI::App& app, CommonFlags& flags) {
  if (const char* env = std::getenv("H2R_DOMAIN")) flags.domain = std::strtoul(env, nullptr, 10);
  app.add_option("--domain", flags.domain, "DDS domain id (default: $H2R_DOMAIN or 0)")
      ->check(CLI::Range(0, 230));
  app.add_option("--config", flags.config, "YAML configuration file")->check(CLI::ExistingFile);
}

ShutdownSignal::ShutdownSignal() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  thread_ = std::thread([this, set] {
    const timespec poll{0, 100'000'000};
    while (!quit_.load()) {
      const int signo = sigtimedwait(&set, nullptr, &poll);
      if (signo > 0) Request(signo);
    }
  });
}

ShutdownSignal::~ShutdownSignal() {
  quit_ = true;
  thread_.join();
}

void ShutdownSignal::OnSignal(std::function<void()> callback) {
  std::lock_guard lock(mu_);
  callback_ = std::move(callback);
}

void ShutdownSignal::Request(int signo) {
  signal_ = signo;
  std::lock_guard lock(mu_);
  if (callback_) callback_();
}

std::unique_ptr<ServiceHost> ServiceHost::Create(const std::string& service, uint32_t domain,
                                                 std::string* error,
                                                 std::vector<const TopicInfo*> batched) {
  auto bus = CycloneBus::Create(domain, error, CycloneBus::Writers::kTopicHistory,
                                std::move(batched));
  if (!bus) return nullptr;
  return std::unique_ptr<ServiceHost>(new ServiceHost(service, std::move(bus)));
}

ServiceHost::ServiceHost(std::string service, std::unique_ptr<CycloneBus> bus)
    : service_(std::move(service)), bus_(std::move(bus)) {
  char host[256] = {0};
  gethostname(host, sizeof(host) - 1);
  instance_ = service_ + "@" + host + ":" + std::to_string(getpid());
  participant_ = bus_->ParticipantId();
  shutdown_.OnSignal([this] { bus_->Wake(); });
  bus_->Advertise<ServiceHeartbeat>();
}

ServiceHost::~ServiceHost() { shutdown_.OnSignal({}); }

void ServiceHost::Heartbeat(bool stopping, const CycloneBus::Matches& matched) {
  ServiceHeartbeat hb;
  hb.instance = instance_;
  hb.service = service_;
  hb.version = SoftwareVersion();
  char host[256] = {0};
  gethostname(host, sizeof(host) - 1);
  hb.host = host;
  hb.pid = getpid();
  hb.wall_ns = WallNowNs();
  hb.stopping = stopping;
  {
    std::lock_guard lock(mu_);
    hb.busy_episode = busy_episode_;
  }
  const BusCounters c = bus_->counters();
  hb.dropped = dropped_ + c.lost;
  hb.late = late_;
  hb.participant = participant_;
  hb.matched_readers = matched.readers;
  hb.matched_writers = matched.writers;
  bus_->Publish(hb);
}

int ServiceHost::Run(std::chrono::milliseconds tick, const std::function<void()>& on_tick) {
  std::mutex m;
  std::condition_variable cv;
  bool done = false;
  // A beat a second, and one as soon as discovery has matched another endpoint, so that a
  // study waiting for the services to find one another learns it at once.
  std::thread beat([&] {
    std::unique_lock lock(m);
    auto last = std::chrono::steady_clock::now() - std::chrono::seconds(1);
    CycloneBus::Matches reported{~0u, ~0u};
    while (!done) {
      lock.unlock();
      const CycloneBus::Matches now = bus_->Matched();
      if (std::chrono::steady_clock::now() - last >= std::chrono::seconds(1) ||
          now.readers != reported.readers || now.writers != reported.writers) {
        Heartbeat(false, now);
        reported = now;
        last = std::chrono::steady_clock::now();
      }
      lock.lock();
      cv.wait_for(lock, std::chrono::milliseconds(100), [&] { return done; });
    }
  });
  while (!shutdown_.requested()) {
    bus_->Spin(tick);
    if (on_tick) on_tick();
  }
  {
    std::lock_guard lock(m);
    done = true;
  }
  cv.notify_one();
  beat.join();
  AnnounceStop();
  return 0;
}

void ServiceHost::AnnounceStop() { Heartbeat(true, bus_->Matched()); }

}  // namespace h2r::bus
