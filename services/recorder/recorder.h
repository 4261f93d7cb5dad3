// h2r-recorder's core: every message of an episode into DIR/<episode_id>.mcap.
//
// The DDS side only moves samples into a bounded queue (Push); one writer thread owns the
// files. Drop policy: when the queue holds `queue_bytes`, a new message is dropped and counted
// against its episode and topic; each file gets its own episode's counts (Metadata "h2r.drops":
// one entry per topic of the file, zeros included, plus drops of messages without an episode,
// i.e. heartbeats, while the file was open), and the totals are reported on exit.
// A file closes `close_after_s` after its episode's outcome (the last trust report and the
// estimate come after it), or at Stop(). A message of an episode whose file is already closed
// is counted `late` and not written (reopening would truncate the file).
//
// Files are written as DIR/<episode_id>.mcap.part and renamed to <episode_id>.mcap only once
// closed cleanly and synced, so a file under its final name is always whole: a killed recorder
// or a full disk leaves a .part (for `h2r recover`), never a half-written .mcap. A file already
// there for an episode that starts again (a rerun, a resumed study) is moved to
// DIR/aborted/<episode_id>.<n>.mcap first, never truncated. Every file's fate is reported
// (TakeStatuses, published as RecordingStatus): kept, or lost with the error, the first time a
// write fails.
//
// Crash safety: the open chunk of a file is written out (Writer::Flush) once its oldest message
// is `flush_after_s` old, so a SIGKILL loses at most the messages of the last `flush_after_s`
// (plus what was still in the queue); `h2r recover` restores everything before.
//
// Reads:  every h2r topic, as raw CDR (no decode-encode round trip).
// Writes: MCAP files: schema encoding omgidl (the IDL text), message encoding cdr, log time
//         = reception, publish time = the writer's source timestamp. Heartbeats of services
//         go into every open episode's file. With Config::foxglove_views (the default), also
//         Foxglove's views of the cameras, the scene and the attention (foxglove/views.h) on
//         foxglove/... channels, with interfaces/foxglove.idl as their schema.
#pragma once

#include <chrono>
#include <condition_variable>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "bus/bus.h"
#include "recording_status.h"
#include "mcap/writer.h"
#include "views.h"

namespace h2r::recorder {

struct Config {
  std::string out_dir;                 // files go to out_dir/<episode_id>.mcap
  size_t queue_bytes = 512ull << 20;   // bound of the DDS -> writer queue
  double close_after_s = 3.0;          // wall seconds after the outcome
  double flush_after_s = 0.05;         // longest a message waits in memory for its chunk
  // The writer thread's nice increment (0: as the process). At 0 it shares the CPU fairly with
  // the other services; the DDS side, at SCHED_FIFO, comes first anyway (without FIFO main.cpp
  // sets 5, so that the DDS side still does). 5 -> 0, h2r-bench-recorder in the same hour:
  // zero-loss rate 184.5 -> 230.6 MB/s (README, "Recording and replay").
  int writer_nice = 0;
  // A writer this far behind (bytes waiting in the queue) stores chunks uncompressed until the
  // backlog is below a quarter of it: compressing is a luxury, losing messages is not. 0: always
  // compress.
  size_t store_when_behind_bytes = 16ull << 20;
  mcap::WriterOptions writer;          // zstd chunks by default
  // Foxglove views (foxglove/views.h) written beside the messages they come from: a JPEG per
  // camera frame, a scene update at 10 Hz of sim time, two images per attention map. They are
  // made even while the writer is behind, so that a file's views never depend on the load
  // (the same messages always give the same views, live or replayed).
  bool foxglove_views = true;
  foxglove::ViewsConfig views;
  std::string software_version;
  // Bounds against floods (defence in depth): files open at once; messages of an episode not
  // (yet) requested are held at most hold_unrequested_s for its request, within held_bytes and
  // max_held_episodes, then counted `unrequested` and not recorded.
  size_t max_open_files = 64;
  double hold_unrequested_s = 2.0;
  size_t held_bytes = 16ull << 20;
  size_t max_held_episodes = 1024;
};

struct Totals {
  uint64_t messages = 0;
  uint64_t files = 0;
  uint64_t dropped = 0;  // queue full
  uint64_t unroutable = 0;  // no episode id could be read from the bytes
  uint64_t late = 0;     // arrived after their episode's file was closed (not written)
  uint64_t errors = 0;   // file write errors
  uint64_t stored_chunks = 0;  // chunks stored uncompressed because the writer was behind
  uint64_t views = 0;          // foxglove view messages written
  uint64_t lost_files = 0;     // files that could not be kept whole (write errors)
  uint64_t moved_aside = 0;    // earlier files of a restarted episode moved to aborted/
  uint64_t unrequested = 0;    // messages of episodes never requested (not recorded)
  uint64_t evicted = 0;        // files with only a request, removed to stay within max_open_files
  uint64_t refused = 0;        // requests refused: max_open_files of episodes in progress
  std::map<std::string, uint64_t> dropped_by_topic;
};

// The key `episode_id` of an episode-scoped message, read from its CDR without decoding the
// rest (it is the first member of every such type). Empty when the bytes do not hold one.
std::string EpisodeIdOf(std::span<const uint8_t> cdr);

class Recorder final {
 public:
  explicit Recorder(Config config);
  ~Recorder();  // Stop()s
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  // From the DDS thread: into the queue (moved, not copied), or count the drop.
  void Push(bus::CdrSample sample);
  // Drains the queue, closes every file properly and joins the writer thread.
  void Stop();
  Totals totals() const;
  // Files still open.
  size_t open_files() const;
  // What became of files since the last call: kept (closed) or lost (with the error), in order.
  std::vector<RecordingStatus> TakeStatuses();

 private:
  struct Episode;
  void WriterLoop();
  struct Held {
    bus::CdrSample sample;
    int64_t since_ns;  // steady time it was held
  };
  void Write(const bus::CdrSample& s);
  void WriteTo(Episode* ep, const bus::CdrSample& s);
  void Hold(const std::string& episode_id, const bus::CdrSample& s);
  void ExpireHeld(int64_t now_ns);
  void Evict(const std::string& episode_id);
  void WriteViews(Episode* ep, const bus::CdrSample& s);
  Episode* Open(const std::string& episode_id);
  void Close(const std::string& episode_id);
  // Reports the episode's file lost (once per episode), with `error`.
  void Lost(Episode& ep, const std::string& error);
  // Moves an earlier file of `episode_id` (final or .part) to aborted/; false with *error.
  bool MoveAside(const std::string& path, const std::string& episode_id, std::string* error);
  // Closes every file whose outcome is close_after_s old; returns the time until the next one
  // is due (at most `idle`).
  std::chrono::nanoseconds CloseDue(int64_t now_wall_ns, std::chrono::nanoseconds idle);
  // Flushes every file whose open chunk holds a message older than flush_after_s; returns the
  // time until the next such deadline (at most `idle`).
  std::chrono::nanoseconds FlushDue(int64_t now_ns, std::chrono::nanoseconds idle);

  Config config_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<bus::CdrSample> queue_;
  size_t queued_bytes_ = 0;
  bool stopping_ = false;
  Totals totals_;
  // Drops by episode id, then topic (under mu_); taken into the file when it closes.
  std::map<std::string, std::map<std::string, uint64_t>> episode_drops_;
  // Drops of messages that belong to no episode (heartbeats), by topic, since the start.
  std::map<std::string, uint64_t> shared_drops_;
  std::map<std::string, std::unique_ptr<Episode>> episodes_;  // writer thread only
  std::set<std::string> closed_;                              // writer thread only
  std::map<std::string, std::deque<Held>> held_;  // writer thread only: awaiting a request
  size_t held_bytes_ = 0;                         // writer thread only
  std::map<std::string, int64_t> simulators_;     // writer thread only: instance -> last heard
  std::vector<RecordingStatus> statuses_;  // under mu_
  bool compress_ = true;  // writer thread only: false while behind (store_when_behind_bytes)
  foxglove::Views views_;  // writer thread only
  std::thread writer_;
};

}  // namespace h2r::recorder
