// h2r-recorder: every h2r topic, as raw CDR, into one MCAP file per episode.
#include <malloc.h>
#include <sched.h>
#include <signal.h>

#include <cstring>
#include <filesystem>
#include <iostream>

#include "bus/cli.h"
#include "bus/service_host.h"
#include "recorder.h"

namespace {

// The receive threads' memory, ready before the first message. A heap page used for the first
// time costs a page fault and a zeroing on the thread that touches it, here DDS's receive thread
// building a 230 KB frame and the copy the recorder takes of it. Before this, the first ~25
// frames of a recording arrived about 1 ms late, until the heap had grown to its working set
// (measured by replaying a recorded episode onto a fresh recorder and onto one that had just
// recorded another). So: one heap for every thread (glibc's per-thread arenas would leave the
// receive thread a fresh one), no separate mapping per large block (mapped and unmapped for
// every frame), no trimming below 1 GiB (twice the queue's default bound, so in practice
// nothing is handed back to the kernel), and kPrefaultBytes touched now. The price is
// resident memory: 64 MiB from the start, and the queue's high-water mark once it has been
// reached.
constexpr size_t kPrefaultBytes = 64u << 20;

void PrefaultHeap() {
  mallopt(M_ARENA_MAX, 1);
  mallopt(M_MMAP_MAX, 0);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  auto* block = static_cast<volatile char*>(malloc(kPrefaultBytes));
  if (block == nullptr) return;
  for (size_t i = 0; i < kPrefaultBytes; i += 4096) block[i] = 1;
  free(const_cast<char*>(block));
}

}  // namespace

int main(int argc, char** argv) {
  using namespace h2r;
  CLI::App app{"h2r-recorder: records every message of every episode to OUT/<episode_id>.mcap.\n"
               "Reads every h2r topic; writes files."};
  bus::CommonFlags flags;
  bus::AddCommonFlags(app, flags);
  recorder::Config config;
  config.out_dir = "recordings";
  std::string compression = "zstd";
  app.add_option("--out", config.out_dir, "directory for the recordings (created if missing)");
  app.add_option("--compression", compression, "chunk compression: zstd|lz4|none")
      ->check(CLI::IsMember({"zstd", "lz4", "none"}));
  app.add_option("--max-open-files", config.max_open_files,
                 "files open at once (default 64); past it a file that holds only its request "
                 "is removed, else a new episode is refused")
      ->check(CLI::Range(size_t{1}, size_t{100000}));
  bool no_views = false;
  app.add_flag("--no-foxglove-views", no_views,
               "do not write Foxglove's views (foxglove/camera/*, foxglove/scene, "
               "foxglove/attention/*) beside the messages");
  if (auto code = bus::ParseCommandLine(app, argc, argv)) return *code;
  std::string error;
  auto file = bus::ConfigFile::Load(flags.config, &error);
  if (!file || !file->Get("out", &config.out_dir, &error) ||
      !file->Get("compression", &compression, &error) ||
      !file->Get("close_after_s", &config.close_after_s, &error) ||
      !file->Get("flush_after_s", &config.flush_after_s, &error) ||
      !file->Get("queue_bytes", &config.queue_bytes, &error) ||
      !file->Get("store_when_behind_bytes", &config.store_when_behind_bytes, &error) ||
      !file->Get("foxglove_views", &config.foxglove_views, &error) ||
      !file->Get("max_open_files", &config.max_open_files, &error) ||
      !file->Finish(&error)) {
    std::cerr << "h2r-recorder: " << error << "\n";
    return bus::kExitUsage;
  }
  if (no_views) config.foxglove_views = false;
  config.writer.compression = compression == "lz4"    ? mcap::Compression::kLz4
                              : compression == "none" ? mcap::Compression::kNone
                                                      : mcap::Compression::kZstd;
  std::error_code ec;
  std::filesystem::create_directories(config.out_dir, ec);
  if (ec || !std::filesystem::is_directory(config.out_dir)) {
    std::cerr << "h2r-recorder: cannot create " << config.out_dir << ": " << ec.message() << "\n";
    return bus::kExitUsage;
  }
  // A file size limit (RLIMIT_FSIZE) must fail the write (EFBIG), reported like a full disk,
  // not kill the recorder.
  signal(SIGXFSZ, SIG_IGN);
  PrefaultHeap();  // before DDS starts its threads
  // Log times are stamped on DDS's receive threads. At real-time priority (SCHED_FIFO 1, set
  // before DDS starts them, so they inherit it) a message is stamped when it arrives, not
  // when the scheduler next gets round to the recorder; the writer thread goes back to
  // normal scheduling (Recorder::WriterLoop), so compressing never holds a CPU at that priority.
  sched_param fifo{};
  fifo.sched_priority = 1;
  if (sched_setscheduler(0, SCHED_FIFO, &fifo) != 0) {
    std::cerr << "h2r-recorder: SCHED_FIFO not permitted (" << std::strerror(errno)
              << "); log times are stamped at normal priority, the writer runs at nice 5\n";
    config.writer_nice = 5;  // without FIFO, the DDS side comes first by niceness instead
  }
  auto host = bus::ServiceHost::Create("h2r-recorder", flags.domain, &error);
  if (!host) {
    std::cerr << "h2r-recorder: " << error << "\n";
    return bus::kExitFailure;
  }
  config.software_version = bus::SoftwareVersion();
  recorder::Recorder rec(config);
  host->bus().Advertise<RecordingStatus>();
  const std::string instance = host->instance();
  auto publish_statuses = [&] {
    for (RecordingStatus& st : rec.TakeStatuses()) {
      st.recorder = instance;
      host->bus().Publish(st);
    }
  };
  for (const bus::TopicInfo* topic : bus::AllTopics()) {
    if (topic == &bus::Topic<RecordingStatus>()) continue;  // our own reports are not recorded
    host->bus().SubscribeCdr(*topic, [&](bus::CdrSample s) { rec.Push(std::move(s)); });
  }
  std::cerr << "h2r-recorder: recording " << bus::AllTopics().size() << " topics of domain "
            << flags.domain << " into " << config.out_dir << "\n";
  uint64_t reported = 0;
  const int code = host->Run(std::chrono::milliseconds(20), [&] {
    publish_statuses();
    const uint64_t dropped = rec.totals().dropped;
    if (dropped > reported) {
      host->CountDropped(dropped - reported);
      reported = dropped;
    }
  });
  // What DDS received (and acknowledged) before the signal is still to be delivered.
  while (host->bus().Spin(std::chrono::milliseconds(0)) > 0) {
  }
  rec.Stop();
  publish_statuses();
  host->cyclone().WaitForAcks(std::chrono::seconds(2));
  const recorder::Totals t = rec.totals();
  std::cerr << "h2r-recorder: " << t.messages << " messages in " << t.files << " files; "
            << t.dropped << " dropped";
  for (const auto& [topic, n] : t.dropped_by_topic) std::cerr << " " << topic << "=" << n;
  std::cerr << "; " << t.unroutable << " unroutable; " << t.late << " late; " << t.errors
            << " write errors; " << t.lost_files << " files lost; " << t.moved_aside
            << " earlier files moved to aborted/; " << t.stored_chunks
            << " chunks stored uncompressed (behind); " << t.views << " foxglove views written; "
            << t.unrequested << " messages of episodes never requested; " << t.evicted
            << " request-only files removed; " << t.refused << " episodes refused (files full)\n";
  return t.errors == 0 ? code : bus::kExitFailure;
}
