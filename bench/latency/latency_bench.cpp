// h2r-bench-latency: how long a person's reminder takes to become a correction at the arm.
//
// Starts the three services of the correction path (h2r-language-encoder, h2r-attention-fusion,
// h2r-corrector) as real processes on a DDS domain of its own, and plays the rest of the
// system itself: for each alert it publishes the world state and the camera frame of a real
// simulated kitchen or factory episode at its alert moment (rendered by the project's
// renderer), waits as a study would between frames and words, then publishes the Reminder and
// measures Reminder published -> CorrectionCommand taken, the study's latency_ms. In the same
// run it measures ddsperf's round trip (ping/pong) at the CDR sizes of the four messages on
// that path, which is what the middleware alone costs: the path is four one-way hops
// (Reminder, ReminderEncoding, AttentionMap, CorrectionCommand).
//
//   h2r-bench-latency [--alerts N] [--domain D] [--ddsperf-seconds S]
//
// Prints a table and one JSON line. The figures depend on what else the machine is doing; the
// issue's targets (p50 <= 2 ms, p99 <= 10 ms) are for a machine where the rest of the study
// also runs, so --load K adds K busy-looping processes standing in for the simulator and the
// renderer.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <optional>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "bus/cyclone_bus.h"
#include "bus/topics.h"
#include "messages.h"
#include "renderer_core.h"
#include "sim/assets.h"
#include "sim/episode.h"
#include "sim/offline.h"
#include "sim/render/camera.h"
#include "sim/render/renderer.h"
#include "supervisor.h"

namespace {

using namespace h2r;
using Clock = std::chrono::steady_clock;

struct Percentiles {
  double p50 = 0, p90 = 0, p99 = 0, max = 0, mean = 0;
  size_t n = 0;
};

Percentiles Summarize(std::vector<double> v) {
  Percentiles p;
  p.n = v.size();
  if (v.empty()) return p;
  std::sort(v.begin(), v.end());
  auto at = [&](double q) {
    const size_t i = static_cast<size_t>(std::ceil(q * static_cast<double>(v.size()))) - 1;
    return v[std::min(v.size() - 1, i)];
  };
  p.p50 = at(0.50);
  p.p90 = at(0.90);
  p.p99 = at(0.99);
  p.max = v.back();
  for (double x : v) p.mean += x / static_cast<double>(v.size());
  return p;
}

// One alert moment of a simulated episode: the world and the robot camera's frame of it.
struct Scene {
  WorldState world;
  CameraImage image;
  std::string text;
};

std::optional<Scene> MakeScene(Scenario scenario, Mistake mistake, uint64_t seed,
                               render::Renderer& renderer, const std::string& text,
                               std::string* error) {
  sim::EpisodeConfig cfg;
  cfg.scenario = scenario;
  cfg.mistake = mistake;
  cfg.seed = seed;
  const auto w = sim::StateAfterMistake(cfg, 0.5);
  if (!w) {
    *error = "the mistake never showed in episode seed " + std::to_string(seed);
    return std::nullopt;
  }
  Scene s;
  s.world = *w;
  s.text = text;
  const render::Frame frame = renderer.Render(*w, render::RobotCamera(scenario, seed));
  s.image = renderer::RendererCore(renderer::Config{}).MakeImage(*w, frame, "robot");
  return s;
}

// Runs `ddsperf ping` against `ddsperf pong` for `seconds` at `size` bytes; the round-trip
// percentiles (us) of its last full report line, or nullopt when ddsperf is missing or fails.
std::optional<Percentiles> DdsperfRoundTrip(int domain, size_t size, int seconds) {
  const std::string d = std::to_string(domain);
  const pid_t pong = fork();
  if (pong == 0) {
    setpgid(0, 0);
    const int null = ::open("/dev/null", O_WRONLY);
    dup2(null, 1);
    dup2(null, 2);
    execlp("ddsperf", "ddsperf", "-i", d.c_str(), "-D", std::to_string(seconds + 4).c_str(),
           "pong", "waitset", static_cast<char*>(nullptr));
    _exit(127);
  }
  const std::string cmd = "ddsperf -i " + d + " -D " + std::to_string(seconds + 1) +
                          " ping 200Hz size " + std::to_string(std::max<size_t>(size, 12)) +
                          " waitset 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::optional<Percentiles> best;
  if (p != nullptr) {
    // "... size 1024 mean 273.630us min 81.609us 50% 144.379us 90% 178.849us 99% 2666.587us
    //  max 2666.587us cnt 97": keep the line with the most round trips per second.
    static const std::regex line(
        R"(mean ([0-9.]+)us min [0-9.]+us 50% ([0-9.]+)us 90% ([0-9.]+)us 99% ([0-9.]+)us max ([0-9.]+)us cnt ([0-9]+))");
    std::vector<Percentiles> lines;
    char buf[1024];
    while (fgets(buf, sizeof buf, p) != nullptr) {
      std::cmatch m;
      if (std::regex_search(buf, m, line)) {
        Percentiles q;
        q.mean = std::stod(m[1]);
        q.p50 = std::stod(m[2]);
        q.p90 = std::stod(m[3]);
        q.p99 = std::stod(m[4]);
        q.max = std::stod(m[5]);
        q.n = std::stoul(m[6]);
        lines.push_back(q);
      }
    }
    pclose(p);
    // Merge the per-second lines: median of medians, worst p99 and max, total count.
    if (!lines.empty()) {
      Percentiles q;
      std::vector<double> p50s;
      for (const auto& l : lines) {
        p50s.push_back(l.p50);
        q.p99 = std::max(q.p99, l.p99);
        q.max = std::max(q.max, l.max);
        q.n += l.n;
        q.mean += l.mean / static_cast<double>(lines.size());
      }
      std::sort(p50s.begin(), p50s.end());
      q.p50 = p50s[p50s.size() / 2];
      best = q;
    }
  }
  kill(pong, SIGTERM);
  waitpid(pong, nullptr, 0);
  return best;
}

// `--load` busy-looping child processes, standing in for the simulator and the renderer.
class Burners {
 public:
  explicit Burners(int n) { Start(n); }
  ~Burners() { Stop(); }
  void Start(int n) {
    for (int i = 0; i < n; ++i) {
      const pid_t pid = fork();
      if (pid == 0) {
        volatile uint64_t x = 0;
        for (;;) x = x + 1;
      }
      if (pid > 0) pids_.push_back(pid);
    }
  }
  void Stop() {
    for (pid_t pid : pids_) kill(pid, SIGKILL);
    for (pid_t pid : pids_) waitpid(pid, nullptr, 0);
    pids_.clear();
  }

 private:
  std::vector<pid_t> pids_;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"h2r-bench-latency: Reminder -> CorrectionCommand through the encoder, fusion "
               "and corrector processes, beside ddsperf's round trip"};
  int alerts = 200, domain = 87, ddsperf_s = 5, load = 0;
  double gap_s = 0.05;
  app.add_option("--alerts", alerts, "reminders to time")->check(CLI::Range(1, 100000));
  app.add_option("--domain", domain, "DDS domain of its own")->check(CLI::Range(0, 230));
  app.add_option("--ddsperf-seconds", ddsperf_s, "seconds of ddsperf per size (0: skip)")
      ->check(CLI::Range(0, 600));
  app.add_option("--gap", gap_s, "seconds between a frame and its reminder")
      ->check(CLI::Range(0.0, 10.0));
  app.add_option("--load", load, "busy-looping processes beside the services")
      ->check(CLI::Range(0, 16));
  CLI11_PARSE(app, argc, argv);

  if (std::getenv("CYCLONEDDS_URI") == nullptr) {
    setenv("CYCLONEDDS_URI",
           ("file://" + std::string(H2R_SOURCE_DIR) + "/deploy/cyclonedds/loopback.xml").c_str(),
           1);
  }
  std::string error;
  auto renderer = render::Renderer::Create(320, 240, sim::AssetDir(), &error);
  if (!renderer) {
    std::fprintf(stderr, "h2r-bench-latency: %s\n", error.c_str());
    return 1;
  }
  // A few real alert moments, one per scenario x mistake, with words a person would type.
  const struct {
    Scenario scenario;
    Mistake mistake;
    const char* text;
  } cases[] = {
      {Scenario::kKitchen, Mistake::kWrongAction, "no, don't push it, pick the cup up"},
      {Scenario::kKitchen, Mistake::kWrongRegion, "not that one, the other cup"},
      {Scenario::kKitchen, Mistake::kWrongPose, "careful, grab the cup from the side"},
      {Scenario::kKitchen, Mistake::kWrongSpatialRelation, "put it on the left of the plate"},
      {Scenario::kFactory, Mistake::kWrongAction, "lift the gear, don't push it"},
      {Scenario::kFactory, Mistake::kWrongRegion, "wrong gear, take the chipped one"},
      {Scenario::kFactory, Mistake::kWrongPose, "hold the gear from above"},
      {Scenario::kFactory, Mistake::kWrongSpatialRelation, "that goes in the reject bin"},
  };
  std::vector<Scene> scenes;
  for (const auto& c : cases) {
    auto s = MakeScene(c.scenario, c.mistake, 11, *renderer, c.text, &error);
    if (!s) {
      std::fprintf(stderr, "h2r-bench-latency: %s\n", error.c_str());
      return 1;
    }
    scenes.push_back(std::move(*s));
  }
  renderer.reset();

  front::Supervisor sup;
  const std::string bin = front::BinDir();
  for (const char* name : {"h2r-language-encoder", "h2r-attention-fusion", "h2r-corrector"}) {
    front::ChildSpec spec;
    spec.name = name;
    spec.argv = {bin + "/" + name, "--domain", std::to_string(domain)};
    if (!sup.Start(spec, &error)) {
      std::fprintf(stderr, "h2r-bench-latency: %s\n", error.c_str());
      return 1;
    }
  }
  Burners burners(load);
  auto bus = bus::CycloneBus::Create(static_cast<uint32_t>(domain), &error);
  if (!bus) {
    std::fprintf(stderr, "h2r-bench-latency: %s\n", error.c_str());
    return 1;
  }
  std::map<std::string, int64_t> arrived;  // episode id -> wall ns the command was taken
  std::map<std::string, Status> status;
  std::map<std::string, bool> alive;
  bus->Subscribe<CorrectionCommand>([&](const CorrectionCommand& c) {
    if (!arrived.contains(c.episode_id)) arrived[c.episode_id] = WallNowNs();
    status[c.episode_id] = c.status;
  });
  bus->Subscribe<ServiceHeartbeat>([&](const ServiceHeartbeat& h) { alive[h.service] = true; });
  bus->Advertise<WorldState>();
  bus->Advertise<CameraImage>();
  bus->Advertise<Reminder>();
  bus->Advertise<EpisodeOutcome>();
  // The services announce themselves once a second; wait for all three, then let discovery
  // of every writer and reader settle.
  const auto start = Clock::now();
  while (alive.size() < 3 && Clock::now() - start < std::chrono::seconds(30)) {
    bus->Spin(std::chrono::milliseconds(100));
    if (!sup.Reap().empty()) break;
  }
  if (alive.size() < 3) {
    std::fprintf(stderr, "h2r-bench-latency: the services did not come up within 30 s\n");
    return 1;
  }
  for (int i = 0; i < 10; ++i) bus->Spin(std::chrono::milliseconds(100));

  std::vector<double> latency_ms;
  int failed = 0, not_ok = 0;
  std::fprintf(stderr, "timing %d alerts", alerts);
  for (int i = 0; i < alerts; ++i) {
    Scene s = scenes[static_cast<size_t>(i) % scenes.size()];
    const std::string id = "lat-" + std::to_string(i);
    s.world.episode_id = id;
    s.image.episode_id = id;
    bus->Publish(s.world);
    bus->Publish(s.image);
    const auto until = Clock::now() + std::chrono::duration<double>(gap_s);
    while (Clock::now() < until) bus->Spin(std::chrono::milliseconds(5));
    Reminder r;
    r.episode_id = id;
    r.sim_time_ns = s.world.sim_time_ns;
    r.participant = "bench";
    r.text = s.text;
    r.published_wall_ns = WallNowNs();
    bus->Publish(r);
    const auto deadline = Clock::now() + std::chrono::seconds(2);
    while (!arrived.contains(id) && Clock::now() < deadline) {
      bus->Spin(std::chrono::milliseconds(2));
    }
    if (!arrived.contains(id)) {
      ++failed;
    } else {
      latency_ms.push_back(static_cast<double>(arrived[id] - r.published_wall_ns) * 1e-6);
      if (status[id] != Status::kOk) ++not_ok;
    }
    EpisodeOutcome o;
    o.episode_id = id;
    o.success = true;
    o.reason = "bench";
    bus->Publish(o);
    if (i % 20 == 0) std::fprintf(stderr, ".");
  }
  std::fprintf(stderr, "\n");
  burners.Stop();
  sup.StopAll();
  bus.reset();

  // ddsperf at the sizes of the path's four messages, on another domain, same load.
  struct Hop {
    const char* topic;
    size_t bytes;
  };
  ReminderEncoding enc;
  enc.question.assign(64, 0.1f);
  enc.tokens = {"no", "don't", "push", "it", "pick", "the", "cup", "up"};
  AttentionMap map;
  map.attention1.assign(64, 0.01f);
  map.attention2.assign(64, 0.01f);
  map.mistake_probs.assign(5, 0.2f);
  map.correction_probs.assign(6, 0.1f);
  map.argument_probs.assign(12, 0.1f);
  CorrectionCommand cmd;
  cmd.alternatives.resize(5);
  cmd.served_by = {"h2r-language-encoder@0.1.0", "h2r-attention-fusion@0.1.0",
                   "h2r-corrector@0.1.0"};
  Reminder rem;
  rem.text = scenes[0].text;
  const Hop hops[] = {{"Reminder", bus::SerializeCdr(rem).size()},
                      {"ReminderEncoding", bus::SerializeCdr(enc).size()},
                      {"AttentionMap", bus::SerializeCdr(map).size()},
                      {"CorrectionCommand", bus::SerializeCdr(cmd).size()}};
  std::vector<std::optional<Percentiles>> rtt;
  double one_way_p50_sum_ms = 0;
  if (ddsperf_s > 0) {
    burners.Start(load);
    for (const Hop& h : hops) {
      rtt.push_back(DdsperfRoundTrip(domain + 1, h.bytes, ddsperf_s));
      if (rtt.back()) one_way_p50_sum_ms += rtt.back()->p50 / 2 * 1e-3;
    }
    burners.Stop();
  }

  const Percentiles l = Summarize(latency_ms);
  std::printf("Reminder -> CorrectionCommand through 3 service processes (%zu alerts, %d lost, "
              "%d not ok, load %d)\n",
              l.n, failed, not_ok, load);
  std::printf("  p50 %.3f ms   p90 %.3f ms   p99 %.3f ms   max %.3f ms   mean %.3f ms\n", l.p50,
              l.p90, l.p99, l.max, l.mean);
  if (ddsperf_s > 0) {
    std::printf("ddsperf ping/pong round trip at the same sizes (%d s each):\n", ddsperf_s);
    for (size_t i = 0; i < rtt.size(); ++i) {
      if (rtt[i]) {
        std::printf("  %-18s %5zu B   p50 %.3f ms   p99 %.3f ms   max %.3f ms\n", hops[i].topic,
                    hops[i].bytes, rtt[i]->p50 * 1e-3, rtt[i]->p99 * 1e-3, rtt[i]->max * 1e-3);
      } else {
        std::printf("  %-18s %5zu B   ddsperf gave no figures (is cyclonedds-tools installed?)\n",
                    hops[i].topic, hops[i].bytes);
      }
    }
    std::printf("  four one-way hops at half the p50 round trip each: %.3f ms\n",
                one_way_p50_sum_ms);
  }
  std::printf("{\"alerts\":%zu,\"lost\":%d,\"not_ok\":%d,\"load\":%d,\"latency_ms\":{\"p50\":%.4f,"
              "\"p90\":%.4f,\"p99\":%.4f,\"max\":%.4f,\"mean\":%.4f},\"ddsperf_rtt_ms\":{",
              l.n, failed, not_ok, load, l.p50, l.p90, l.p99, l.max, l.mean);
  for (size_t i = 0; i < rtt.size(); ++i) {
    std::printf("%s\"%s\":", i ? "," : "", hops[i].topic);
    if (rtt[i]) {
      std::printf("{\"bytes\":%zu,\"p50\":%.4f,\"p99\":%.4f,\"max\":%.4f}", hops[i].bytes,
                  rtt[i]->p50 * 1e-3, rtt[i]->p99 * 1e-3, rtt[i]->max * 1e-3);
    } else {
      std::printf("null");
    }
  }
  std::printf("},\"ddsperf_four_hops_p50_ms\":%.4f}\n", one_way_p50_sum_ms);
  return failed == 0 ? 0 : 1;
}
