// h2r-bench-recorder: sustained recording of 320x240 RGB8 CameraImages (230 KB) by the real
// h2r-recorder process over DDS, beside what the transport and the disk can do, all measured in
// the same run:
//   disk     write(2) + fsync of --disk-mb MiB into --out (MB/s);
//   ddsperf  Cyclone's own pub/sub throughput for the same sample size on the same loopback
//            configuration (ddsperf pub/sub as two processes, median of its per-second rates);
//   recorder this process publishes images (as the renderer does, but with keep-all writers:
//            a slow recorder slows the publisher down) at increasing rates, each step a fresh
//            episode of --seconds; a step is zero-loss when the file holds every image
//            published and the recorder counted no drop; it kept up when, besides, the file was
//            complete (closed) within 5 % (+ 0.1 s) of the sending time: the queue did not grow.
//            The
//            ramp ends at the first step that did not keep up or when the publisher cannot
//            reach 90 % of the step's rate. The figure is the highest step that kept up, its
//            achieved rate in MB/s (of CDR bytes recorded); beside it the rate at which the
//            recorder wrote the last step (its capacity when behind).
// Prints one JSON line, then a human table. MB = 1e6 bytes.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "bus/cyclone_bus.h"
#include "mcap/reader.h"
#include "mcap/types.h"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

// Whether `file` ends with the MCAP magic, i.e. the recorder has closed it. Eight bytes read, so
// polling a file still being written costs nothing (opening it would scan gigabytes of it).
bool EndsWithMagic(const fs::path& file) {
  const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  uint8_t tail[sizeof(h2r::mcap::kMagic)];
  const off_t size = ::lseek(fd, 0, SEEK_END);
  const bool ends = size >= static_cast<off_t>(2 * sizeof tail) &&
                    ::pread(fd, tail, sizeof tail, size - static_cast<off_t>(sizeof tail)) ==
                        static_cast<ssize_t>(sizeof tail) &&
                    std::equal(std::begin(tail), std::end(tail), std::begin(h2r::mcap::kMagic));
  ::close(fd);
  return ends;
}

// The recorder closes an episode's file this long after its outcome.
constexpr double kCloseAfterS = 0.3;

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

pid_t Spawn(const std::vector<std::string>& args, const fs::path& out_log, bool to_stdout) {
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = open(out_log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0) _exit(126);
    dup2(fd, 2);
    if (to_stdout) dup2(fd, 1);
    std::vector<char*> argv;
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execvp(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

int Reap(pid_t pid, std::chrono::seconds limit) {
  const auto end = Clock::now() + limit;
  while (Clock::now() < end) {
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    std::this_thread::sleep_for(20ms);
  }
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  return -1;
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// write(2) + fsync of `mib` MiB in 4 MiB blocks; MB/s, or a negative value on error.
double DiskWriteMBps(const fs::path& dir, int mib, std::string* error) {
  const fs::path path = dir / "disk-write-test.bin";
  std::vector<uint8_t> block(4u << 20);
  for (size_t i = 0; i < block.size(); ++i) block[i] = static_cast<uint8_t>(i * 2654435761u >> 13);
  const int fd = open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) {
    *error = "cannot create " + path.string();
    return -1;
  }
  const auto t0 = Clock::now();
  uint64_t written = 0;
  for (int i = 0; i < mib / 4; ++i) {
    size_t done = 0;
    while (done < block.size()) {
      const ssize_t n = write(fd, block.data() + done, block.size() - done);
      if (n <= 0) {
        *error = "write failed on " + path.string();
        close(fd);
        return -1;
      }
      done += static_cast<size_t>(n);
    }
    written += block.size();
  }
  fsync(fd);
  const double s = Seconds(Clock::now() - t0);
  close(fd);
  fs::remove(path);
  return static_cast<double>(written) / s / 1e6;
}

// ddsperf pub -> sub on `domain` with samples of `size` bytes for `seconds`; the median of the
// subscriber's per-second rates in MB/s (negative when ddsperf printed none).
double DdsperfMBps(uint32_t domain, size_t size, int seconds, const fs::path& dir,
                   std::string* error) {
  const fs::path sub_log = dir / "ddsperf-sub.txt", pub_log = dir / "ddsperf-pub.txt";
  const std::string d = std::to_string(domain);
  const pid_t sub = Spawn({"ddsperf", "-D", std::to_string(seconds + 2), "-i", d, "sub"},
                          sub_log, true);
  std::this_thread::sleep_for(300ms);
  const pid_t pub = Spawn({"ddsperf", "-D", std::to_string(seconds), "-i", d, "pub", "size",
                           std::to_string(size)},
                          pub_log, true);
  Reap(pub, std::chrono::seconds(seconds + 10));
  Reap(sub, std::chrono::seconds(seconds + 10));
  // "[pid] 2.004  size 230400 total 4431 lost 0 delta 2612 lost 0 rate 2.62 kS/s 4833.03 Mb/s"
  const std::regex line(R"(size (\d+) total \d+ lost \d+ delta \d+ lost (\d+) rate ([0-9.]+) kS/s ([0-9.]+) Mb/s)");
  std::vector<double> rates;
  std::istringstream in(Slurp(sub_log));
  std::string text;
  while (std::getline(in, text)) {
    std::smatch m;
    if (std::regex_search(text, m, line) && std::stoul(m[1]) == size) {
      rates.push_back(std::stod(m[4]) / 8.0);  // Mb/s -> MB/s
    }
  }
  // Drop the first second (discovery, ramp-up) and the last (the publisher stops in it).
  if (rates.size() > 3) rates = std::vector<double>(rates.begin() + 1, rates.end() - 1);
  if (rates.empty()) {
    *error = "ddsperf printed no rates (see " + sub_log.string() + ")";
    return -1;
  }
  std::sort(rates.begin(), rates.end());
  return rates[rates.size() / 2];
}

// A 320x240 RGB8 frame that compresses like a rendered one: smooth shading plus sensor noise.
h2r::CameraImage MakeImage(const std::string& episode, uint64_t n) {
  h2r::CameraImage c;
  c.episode_id = episode;
  c.world_seq = n;
  c.sim_time_ns = static_cast<int64_t>(n) * 33'000'000;
  c.camera = "scene";
  c.width = 320;
  c.height = 240;
  c.step = 320 * 3;
  c.data.resize(320 * 240 * 3);
  uint32_t noise = static_cast<uint32_t>(n) * 2654435761u + 1;
  for (uint32_t y = 0; y < 240; ++y) {
    for (uint32_t x = 0; x < 320; ++x) {
      noise = noise * 1664525u + 1013904223u;
      const uint8_t jitter = static_cast<uint8_t>((noise >> 28) & 3);
      uint8_t* p = &c.data[(y * 320 + x) * 3];
      p[0] = static_cast<uint8_t>(x * 255 / 320 + jitter);
      p[1] = static_cast<uint8_t>(y * 255 / 240 + jitter);
      p[2] = static_cast<uint8_t>((x + y + n) / 3 + jitter);
    }
  }
  return c;
}

struct Step {
  double target_hz = 0;
  double achieved_hz = 0;
  uint64_t published = 0;
  uint64_t recorded = 0;
  uint64_t dropped = 0;  // the recorder's own count (h2r.drops)
  double mbps = 0;       // recorded CDR bytes per second of publishing
  double recorder_seconds = 0;  // first image sent -> last one in the closed file
  double recorder_mbps = 0;     // recorded CDR bytes per recorder_seconds
  bool zero_loss() const { return recorded == published && dropped == 0; }
  // Kept up: nothing lost, and the file was complete within 5 % (+ 0.1 s) of the time the
  // images took to send: the recorder's queue did not grow through the step.
  bool keeps_up() const {
    const double sending = achieved_hz > 0 ? static_cast<double>(published) / achieved_hz : 0;
    return zero_loss() && recorder_seconds <= 1.05 * sending + 0.1;
  }
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"h2r-bench-recorder: sustained recording of 230 KB CameraImages by h2r-recorder "
               "over DDS, beside ddsperf's throughput and the disk's write speed"};
  std::string out = (fs::temp_directory_path() / "h2r-bench-recorder").string();
  std::string compression = "zstd";
  std::vector<double> rates = {25, 50, 100, 200, 400, 800, 1600};
  double seconds = 3;
  int disk_mib = 512, ddsperf_seconds = 5;
  uint32_t domain = 227;
  app.add_option("--out", out, "scratch directory (recordings, disk test; removed after)");
  app.add_option("--compression", compression, "the recorder's chunk compression")
      ->check(CLI::IsMember({"zstd", "lz4", "none"}));
  app.add_option("--rates", rates, "image rates to try, Hz, in increasing order")->delimiter(',');
  app.add_option("--seconds", seconds, "seconds per rate step")->check(CLI::Range(0.5, 60.0));
  app.add_option("--disk-mb", disk_mib, "MiB written for the disk test")->check(CLI::Range(16, 8192));
  app.add_option("--ddsperf-seconds", ddsperf_seconds, "ddsperf duration")->check(CLI::Range(2, 60));
  app.add_option("--domain", domain, "DDS domain for both tests")->check(CLI::Range(0, 230));
  CLI11_PARSE(app, argc, argv);

  setenv("CYCLONEDDS_URI", ("file://" + std::string(H2R_SOURCE_DIR) +
                            "/deploy/cyclonedds/loopback.xml").c_str(), 0);
  fs::remove_all(out);
  fs::create_directories(out);
  std::string error;
  const double disk = DiskWriteMBps(out, disk_mib, &error);
  if (disk < 0) {
    std::cerr << "h2r-bench-recorder: " << error << "\n";
    return 1;
  }
  const size_t sample_bytes = h2r::bus::SerializeCdr(MakeImage("bench-size", 0)).size();
  const double ddsperf = DdsperfMBps(domain, sample_bytes, ddsperf_seconds, out, &error);
  if (ddsperf < 0) std::cerr << "h2r-bench-recorder: " << error << "\n";

  // The recorder, as a study runs it.
  const fs::path rec_dir = fs::path(out) / "recordings";
  const fs::path config = fs::path(out) / "recorder.yaml";
  std::ofstream(config) << "close_after_s: " << kCloseAfterS << "\n";
  const fs::path rec_log = fs::path(out) / "recorder.log";
  const pid_t recorder = Spawn({std::string(H2R_BIN_DIR) + "/h2r-recorder", "--domain",
                                std::to_string(domain), "--out", rec_dir.string(),
                                "--compression", compression, "--config", config.string()},
                               rec_log, false);
  // Keep-all writers, as replay publishes: a recorder that falls behind throttles this
  // publisher (the achieved rate drops) instead of losing frames in a keep-last history, so the
  // figure is the recorder's own sustained rate, not the depth of a DDS history under jitter.
  auto bus = h2r::bus::CycloneBus::Create(domain, &error,
                                          h2r::bus::CycloneBus::Writers::kKeepAll);
  if (!bus) {
    std::cerr << "h2r-bench-recorder: " << error << "\n";
    kill(recorder, SIGKILL);
    Reap(recorder, 5s);
    return 1;
  }
  const auto& image_topic = h2r::bus::Topic<h2r::CameraImage>();
  const auto& request_topic = h2r::bus::Topic<h2r::EpisodeRequest>();
  const auto& outcome_topic = h2r::bus::Topic<h2r::EpisodeOutcome>();
  for (const auto* t : {&image_topic, &request_topic, &outcome_topic}) bus->Advertise(*t);
  const auto discovery_end = Clock::now() + 20s;
  while (Clock::now() < discovery_end &&
         (bus->MatchedReaders(image_topic) == 0 || bus->MatchedReaders(request_topic) == 0 ||
          bus->MatchedReaders(outcome_topic) == 0)) {
    std::this_thread::sleep_for(20ms);
  }
  std::this_thread::sleep_for(300ms);

  // Frames are made before the clock starts: the renderer's cost is not the recorder's.
  std::vector<h2r::CameraImage> frames;
  for (uint64_t i = 0; i < 16; ++i) frames.push_back(MakeImage("", i));
  std::vector<Step> steps;
  for (double hz : rates) {
    Step step;
    step.target_hz = hz;
    const std::string episode = "bench-" + std::to_string(static_cast<int>(hz)) + "hz";
    h2r::EpisodeRequest request;
    request.episode_id = episode;
    bus->Publish(request);
    const auto period = std::chrono::duration_cast<Clock::duration>(
        std::chrono::duration<double>(1.0 / hz));
    const auto t0 = Clock::now();
    auto next = t0;
    const auto n = static_cast<uint64_t>(hz * seconds);
    for (uint64_t i = 0; i < n; ++i) {
      h2r::CameraImage& frame = frames[i % frames.size()];
      frame.episode_id = episode;
      frame.world_seq = i;
      bus->Publish(frame);
      ++step.published;
      next += period;
      std::this_thread::sleep_until(next);  // behind schedule: flat out
    }
    const double took = Seconds(Clock::now() - t0);
    step.achieved_hz = static_cast<double>(step.published) / took;
    h2r::EpisodeOutcome outcome;
    outcome.episode_id = episode;
    bus->Publish(outcome);
    // Wait for the recorder to close the file (0.3 s after it has written the outcome, which
    // follows every image): the step ends when the last image is on disk, not when it was sent.
    const fs::path file = rec_dir / (episode + ".mcap");
    std::unique_ptr<h2r::mcap::Reader> reader;
    const auto wait_end = Clock::now() + 120s;
    while (Clock::now() < wait_end) {
      if (EndsWithMagic(file)) {
        auto r = h2r::mcap::Reader::Open(file.string());
        if (r.ok() && r.value()->has_summary()) {
          reader = std::move(r.value());
          break;
        }
      }
      std::this_thread::sleep_for(10ms);
    }
    step.recorder_seconds = Seconds(Clock::now() - t0) - kCloseAfterS;
    uint64_t image_bytes = 0;
    if (reader) {
      (void)reader->ForEachMessage([&](const h2r::mcap::MessageView& v) {
        if (v.channel.topic == image_topic.name) {
          ++step.recorded;
          image_bytes += v.message.data.size();
        }
      });
      for (const auto& m : reader->metadata()) {
        if (m.name != "h2r.drops") continue;
        for (const auto& [topic, count] : m.metadata) step.dropped += std::stoull(count);
      }
    }
    step.mbps = static_cast<double>(image_bytes) / took / 1e6;
    step.recorder_mbps = static_cast<double>(image_bytes) / step.recorder_seconds / 1e6;
    steps.push_back(step);
    std::cerr << "  " << hz << " Hz: published " << step.published << " at "
              << step.achieved_hz << " Hz, recorded " << step.recorded << ", dropped "
              << step.dropped << ", on disk " << step.recorder_seconds << " s after the first\n";
    fs::remove(file);
    if (!step.keeps_up()) break;  // the first loss or lag ends the ramp
    if (step.achieved_hz < 0.9 * hz) break;  // the publisher is already flat out
  }
  kill(recorder, SIGTERM);
  const int recorder_rc = Reap(recorder, 30s);
  std::string recorder_said = Slurp(rec_log);
  if (const auto nl = recorder_said.rfind("h2r-recorder:"); nl != std::string::npos) {
    recorder_said = recorder_said.substr(nl);
    while (!recorder_said.empty() && recorder_said.back() == '\n') recorder_said.pop_back();
  }
  fs::remove_all(out);

  double best_mbps = 0, best_hz = 0;
  nlohmann::json step_json = nlohmann::json::array();
  for (const Step& s : steps) {
    step_json.push_back({{"target_hz", s.target_hz}, {"achieved_hz", s.achieved_hz},
                         {"published", s.published}, {"recorded", s.recorded},
                         {"dropped", s.dropped}, {"MBps", s.mbps}, {"zero_loss", s.zero_loss()},
                         {"recorder_seconds", s.recorder_seconds},
                         {"recorder_MBps", s.recorder_mbps}, {"keeps_up", s.keeps_up()}});
    if (s.keeps_up() && s.mbps > best_mbps) {
      best_mbps = s.mbps;
      best_hz = s.achieved_hz;
    }
  }
  // What the recorder wrote per second at the last step, when it kept up or fell behind.
  const double top_mbps = steps.empty() ? 0 : steps.back().recorder_mbps;
  const double slower = ddsperf > 0 ? std::min(disk, ddsperf) : disk;
  // The ramp ended because the publisher could not go faster, not because the recorder fell
  // behind: the recorder's own limit lies above its zero-loss figure.
  const bool publisher_bound = !steps.empty() && steps.back().keeps_up() &&
                               steps.back().achieved_hz < 0.9 * steps.back().target_hz;
  nlohmann::json j = {{"bench", "recorder"},
                      {"image", "320x240 rgb8"},
                      {"sample_bytes", sample_bytes},
                      {"compression", compression},
                      {"cores", std::thread::hardware_concurrency()},
                      {"disk_write_MBps", disk},
                      {"ddsperf_MBps", ddsperf},
                      {"recorder_zero_loss_MBps", best_mbps},
                      {"recorder_zero_loss_hz", best_hz},
                      {"recorder_top_MBps", top_mbps},
                      {"keeps_up_with_slower", best_mbps >= slower},
                      {"publisher_bound", publisher_bound},
                      {"recorder_exit", recorder_rc},
                      {"recorder_said", recorder_said},
                      {"steps", step_json}};
  std::cout << j.dump() << "\n\n";
  std::printf("sustained recording of %zu-byte CameraImages (%s chunks)\n", sample_bytes,
              compression.c_str());
  std::printf("  disk write+fsync        %9.1f MB/s\n", disk);
  std::printf("  ddsperf pub/sub         %9.1f MB/s\n", ddsperf);
  std::printf("  h2r-recorder zero loss  %9.1f MB/s  (%.0f images/s, kept up)\n", best_mbps,
              best_hz);
  std::printf("  h2r-recorder last step %9.1f MB/s  written\n", top_mbps);
  std::printf("  %-9s %-9s %-9s %-9s %-7s %-8s %-10s %-12s %s\n", "target_hz", "achieved",
              "published", "recorded", "dropped", "MB/s", "on disk s", "recorder MB/s",
              "kept up");
  for (const Step& s : steps) {
    std::printf("  %-9.0f %-9.1f %-9llu %-9llu %-7llu %-8.1f %-10.2f %-12.1f %s\n",
                s.target_hz, s.achieved_hz, static_cast<unsigned long long>(s.published),
                static_cast<unsigned long long>(s.recorded),
                static_cast<unsigned long long>(s.dropped), s.mbps, s.recorder_seconds,
                s.recorder_mbps, s.keeps_up() ? "yes" : "NO");
  }
  std::printf("  recorder keeps up with the slower of disk and ddsperf (%.1f MB/s): %s\n", slower,
              best_mbps >= slower ? "yes" : "no");
  if (publisher_bound) {
    std::printf("  the last step was the publisher's maximum (%.0f images/s) and the recorder "
                "kept up with it: its own limit is higher\n",
                steps.back().achieved_hz);
  }
  return recorder_rc == 0 ? 0 : 1;
}
