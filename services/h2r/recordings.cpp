#include "recordings.h"

#include <pthread.h>
#include <sys/stat.h>
#include <sched.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <condition_variable>
#include <deque>
#include <functional>
#include <filesystem>
#include <iostream>
#include <mutex>
#include <regex>
#include <thread>

#include "bus/cli.h"
#include "bus/cyclone_bus.h"
#include "bus/service_host.h"
#include "durable_file.h"
#include "info.h"
#include "mcap/reader.h"
#include "recover.h"
#include "secure_env.h"

namespace h2r::front {
namespace fs = std::filesystem;

int RunInfo(const std::string& path, bool json) {
  auto summary = recorder::Summarize(path);
  if (!summary.ok()) {
    std::cerr << "h2r info: " << summary.status().message() << "\n";
    return bus::kExitUsage;
  }
  if (json) {
    std::cout << recorder::ToJson(summary.value()).dump() << "\n";
  } else {
    std::cout << recorder::FormatText(summary.value());
  }
  // A damaged file is bad input: the summary above says what was readable, the exit code that
  // it is not whole.
  if (!summary.value().problems.empty()) {
    std::cerr << "h2r info: " << path << " is damaged (" << summary.value().problems.size()
              << " problems; h2r recover restores what can be saved)\n";
    return bus::kExitUsage;
  }
  return bus::kExitOk;
}

int RunRecover(const std::string& in, const std::string& out) {
  // The output must not be the input under any name (the same path, a symlink, a hard link):
  // writing it would destroy what it is meant to save.
  struct stat in_st {}, out_st {};
  if (::stat(in.c_str(), &in_st) != 0) {
    std::cerr << "h2r recover: " << in << ": " << std::strerror(errno) << "\n";
    return bus::kExitUsage;
  }
  if (::stat(out.c_str(), &out_st) == 0 && in_st.st_dev == out_st.st_dev &&
      in_st.st_ino == out_st.st_ino) {
    std::cerr << "h2r recover: " << out << " is the input " << in
              << " (the same file); write the repaired recording elsewhere\n";
    return bus::kExitUsage;
  }
  // Written under a temporary name and renamed when whole, so a failed recovery never leaves
  // a half-written file under OUT.
  const std::string temp = durable::TempPathFor(out);
  const recorder::RecoverResult r = recorder::Recover(in, temp);
  if (!r.status.ok()) {
    std::remove(temp.c_str());
    std::cerr << "h2r recover: " << r.status.message() << "\n";
    return bus::kExitUsage;
  }
  std::string error;
  if (!durable::Commit(temp, out, &error)) {
    std::cerr << "h2r recover: " << error << "\n";
    return bus::kExitFailure;
  }
  std::cout << "h2r recover: kept " << r.messages_kept << " messages in " << r.chunks_kept
            << " chunks; lost " << (r.lost_exact ? "" : "about ") << r.messages_lost_estimate
            << " (" << r.chunks_bad << " bad chunks, " << r.bytes_discarded
            << " bytes discarded); input "
            << (r.input_was_complete ? "was complete (" + r.tail + ")" : "was cut: " + r.tail)
            << "\n  wrote " << out << "\n";
  return bus::kExitOk;
}

std::vector<std::string> McapFilesIn(const std::string& dir) {
  std::vector<std::string> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (e.is_regular_file(ec) && e.path().extension() == ".mcap") {
      files.push_back(e.path().string());
    }
  }
  std::sort(files.begin(), files.end());
  return files;
}

namespace {

std::vector<std::string> ExpandPaths(const std::vector<std::string>& paths, std::string* error) {
  std::vector<std::string> files;
  for (const std::string& p : paths) {
    std::error_code ec;
    if (fs::is_directory(p, ec)) {
      const std::vector<std::string> here = McapFilesIn(p);
      files.insert(files.end(), here.begin(), here.end());
    } else if (fs::exists(p, ec)) {
      files.push_back(p);
    } else {
      *error = p + ": no such file or directory";
      return {};
    }
  }
  if (files.empty() && error->empty()) *error = "no .mcap files found";
  return files;
}

template <typename T>
bool AddAs(const bus::TopicInfo* topic, std::span<const uint8_t> bytes, EpisodeCollector& c,
           std::string* error) {
  if (topic != &bus::Topic<T>()) return false;
  T msg;
  if (!bus::DeserializeCdr(bytes, &msg, error)) return true;
  c.Add(msg);
  return true;
}

}  // namespace

bool LoadRecords(const std::vector<std::string>& paths, std::vector<EpisodeRecord>* records,
                 std::string* error) {
  std::vector<SkippedFile> skipped;
  if (!LoadRecords(paths, records, &skipped, error)) return false;
  if (!skipped.empty()) {
    *error = skipped.front().file + ": " + skipped.front().error;
    return false;
  }
  return true;
}

bool LoadRecords(const std::vector<std::string>& paths, std::vector<EpisodeRecord>* records,
                 std::vector<SkippedFile>* skipped, std::string* error) {
  error->clear();
  const std::vector<std::string> files = ExpandPaths(paths, error);
  if (files.empty()) return false;
  EpisodeCollector all;
  std::vector<std::string> order;
  for (const std::string& file : files) {
    // Each file into a collector of its own first: a damaged file adds nothing.
    EpisodeCollector collector;
    std::vector<std::string> file_order;
    auto reader = mcap::Reader::Open(file);
    if (!reader.ok()) {
      skipped->push_back({file, reader.status().message()});
      continue;
    }
    std::string bad;
    const mcap::Status st = reader.value()->ForEachMessage([&](const mcap::MessageView& v) {
      const bus::TopicInfo* topic = bus::FindTopic(v.channel.topic);
      if (!topic) return;
      std::string why;
      if (topic == &bus::Topic<EpisodeRequest>()) {
        EpisodeRequest r;
        if (bus::DeserializeCdr(v.message.data, &r, &why)) {
          if (!collector.Find(r.episode_id)) file_order.push_back(r.episode_id);
          collector.Add(r);
        }
      } else {
        AddAs<EpisodeOutcome>(topic, v.message.data, collector, &why) ||
            AddAs<Reminder>(topic, v.message.data, collector, &why) ||
            AddAs<HumanAnnotation>(topic, v.message.data, collector, &why) ||
            AddAs<ReminderEncoding>(topic, v.message.data, collector, &why) ||
            AddAs<AttentionMap>(topic, v.message.data, collector, &why) ||
            AddAs<CorrectionCommand>(topic, v.message.data, collector, &why) ||
            AddAs<TrustReport>(topic, v.message.data, collector, &why);
      }
      if (!why.empty() && bad.empty()) bad = why;
    }, mcap::ReadOrder::kLogTime);
    if (!st.ok()) {
      skipped->push_back({file, st.message()});
      continue;
    }
    if (!bad.empty()) {
      skipped->push_back({file, bad});
      continue;
    }
    for (EpisodeRecord& r : collector.Records(file_order)) {
      if (!r.request) continue;
      const std::string id = r.request->episode_id;
      if (!all.Find(id)) order.push_back(id);
      all.Get(id) = std::move(r);
    }
  }
  *records = all.Records(order);
  return true;
}

int RunScore(const std::vector<std::string>& paths, bool json) {
  std::vector<EpisodeRecord> records;
  std::vector<SkippedFile> skipped;
  std::string error;
  if (!LoadRecords(paths, &records, &skipped, &error)) {
    std::cerr << "h2r score: " << error << "\n";
    return bus::kExitUsage;
  }
  // What could not be read is scored as nothing and named, never silently.
  for (const SkippedFile& s : skipped) {
    std::cerr << "h2r score: skipped " << s.file << ": " << s.error << "\n";
  }
  // Nothing readable is an error; readable files without an h2r episode in them score as none.
  if (records.empty() && !skipped.empty()) {
    std::cerr << "h2r score: no readable episodes\n";
    return bus::kExitUsage;
  }
  nlohmann::json scored = Score(records);
  if (!skipped.empty()) {
    nlohmann::json list = nlohmann::json::array();
    for (const SkippedFile& s : skipped) list.push_back({{"file", s.file}, {"error", s.error}});
    scored["skipped"] = list;
  }
  if (json) {
    std::cout << scored.dump() << "\n";
  } else {
    const auto& m = scored["metrics"];
    std::cout << records.size() << " episodes\n" << m.dump(2) << "\n";
    if (!skipped.empty()) std::cout << skipped.size() << " files skipped (damaged)\n";
  }
  return skipped.empty() ? bus::kExitOk : bus::kExitFailure;
}

namespace {

int64_t MonotonicNs() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// Sleeps until the CLOCK_MONOTONIC instant `deadline_ns` (absolute, so no drift accumulates
// over a file): in slices of at most 100 ms so that a shutdown request is noticed, and the last
// kSpinNs spinning, since a sleeping thread wakes up to tens of microseconds late (timer slack,
// scheduling) and the replay's target is sub-millisecond. False when shutdown was requested.
bool SleepUntil(int64_t deadline_ns, const bus::ShutdownSignal& shutdown) {
  constexpr int64_t kSpinNs = 200'000;
  for (;;) {
    if (shutdown.requested()) return false;
    const int64_t now = MonotonicNs();
    if (now >= deadline_ns) return true;
    if (deadline_ns - now <= kSpinNs) continue;
    const int64_t until = std::min(deadline_ns - kSpinNs, now + 100'000'000);
    const timespec ts{static_cast<time_t>(until / 1'000'000'000),
                      static_cast<long>(until % 1'000'000'000)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
  }
}

// Paced replay runs its publishing thread at a real-time priority when the system lets it
// (CAP_SYS_NICE): on a busy machine a normal thread's wake-up can be milliseconds late. Says
// which it got.
void RequestRealTimePriority() {
  sched_param param{};
  param.sched_priority = 10;
  if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &param) == 0) {
    std::cerr << "h2r replay: publishing at real-time priority (SCHED_FIFO 10)\n";
  } else {
    std::cerr << "h2r replay: real-time priority not permitted; timing is the scheduler's\n";
  }
}

// One message to publish, read ahead of its moment.
struct Pending {
  const bus::TopicInfo* topic = nullptr;
  int64_t offset_ns = 0;  // log time minus the file's first log time
  std::vector<uint8_t> cdr;
};

// Reads `file` on a thread of its own into a bounded queue, so that reading and decompressing
// chunks never delays a message's moment.
class ReadAhead final {
 public:
  ReadAhead(const std::string& file, const std::function<bool(const std::string&)>& wanted,
            const bus::ShutdownSignal& shutdown)
      : thread_([this, file, wanted, &shutdown] { Run(file, wanted, shutdown); }) {}
  ~ReadAhead() {
    {
      std::lock_guard lock(mu_);
      abandoned_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  ReadAhead(const ReadAhead&) = delete;
  ReadAhead& operator=(const ReadAhead&) = delete;

  // The next message, or false at the end (then status() says whether the file read cleanly).
  bool Next(Pending* out) {
    std::unique_lock lock(mu_);
    cv_.wait(lock, [&] { return !queue_.empty() || done_; });
    if (queue_.empty()) return false;
    *out = std::move(queue_.front());
    queue_.pop_front();
    bytes_ -= out->cdr.size();
    cv_.notify_all();
    return true;
  }
  std::string error() {
    std::lock_guard lock(mu_);
    return error_;
  }
  uint64_t skipped() {
    std::lock_guard lock(mu_);
    return skipped_;
  }

 private:
  static constexpr size_t kMaxBytes = 256u << 20;

  void Run(const std::string& file, const std::function<bool(const std::string&)>& wanted,
           const bus::ShutdownSignal& shutdown) {
    // Reading and decompressing is background work, never at the publisher's real-time
    // priority (a thread inherits its creator's).
    sched_param normal{};
    pthread_setschedparam(pthread_self(), SCHED_OTHER, &normal);
    std::string error;
    auto reader = mcap::Reader::Open(file);
    if (!reader.ok()) {
      error = reader.status().message();
    } else {
      int64_t first = -1;
      const mcap::Status st = reader.value()->ForEachMessage([&](const mcap::MessageView& v) {
        const auto t = static_cast<int64_t>(v.message.log_time);
        if (first < 0) first = t;
        const bus::TopicInfo* topic = bus::FindTopic(v.channel.topic);
        if (!topic || !wanted(v.channel.topic)) {
          std::lock_guard lock(mu_);
          ++skipped_;
          return;
        }
        Pending p{topic, t - first, {v.message.data.begin(), v.message.data.end()}};
        std::unique_lock lock(mu_);
        cv_.wait(lock, [&] { return bytes_ < kMaxBytes || abandoned_ || shutdown.requested(); });
        if (abandoned_) return;
        bytes_ += p.cdr.size();
        queue_.push_back(std::move(p));
        cv_.notify_all();
      }, mcap::ReadOrder::kLogTime);
      if (!st.ok()) error = st.message();
    }
    std::lock_guard lock(mu_);
    error_ = error;
    done_ = true;
    cv_.notify_all();
  }

  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Pending> queue_;
  size_t bytes_ = 0;
  bool done_ = false;
  bool abandoned_ = false;
  std::string error_;
  uint64_t skipped_ = 0;
  std::thread thread_;
};

}  // namespace

int64_t ReplaySchedule::Due(int64_t offset_ns, int64_t now_ns) {
  if (start_ns_ < 0) start_ns_ = now_ns;
  return start_ns_ + static_cast<int64_t>(static_cast<double>(offset_ns) / rate_);
}

void ReplaySchedule::Sent(int64_t due_ns, int64_t sent_ns) {
  if (sent_ns - due_ns > kKeepGapsAfterNs) start_ns_ += sent_ns - due_ns;
}

int RunReplay(const ReplayOptions& o) {
  bus::ShutdownSignal shutdown;
  std::regex include, exclude;
  try {
    if (!o.topics.empty()) include = std::regex(o.topics);
    if (!o.exclude.empty()) exclude = std::regex(o.exclude);
  } catch (const std::regex_error& e) {
    std::cerr << "h2r replay: bad regular expression: " << e.what() << "\n";
    return bus::kExitUsage;
  }
  if (!(o.rate >= 0) || !(o.start_offset_s >= 0)) {
    std::cerr << "h2r replay: --rate and --start-offset must be >= 0\n";
    return bus::kExitUsage;
  }
  const auto wanted = [&](const std::string& topic) {
    return (o.topics.empty() || std::regex_search(topic, include)) &&
           (o.exclude.empty() || !std::regex_search(topic, exclude));
  };
  // Every file must open before anything is published.
  std::vector<const bus::TopicInfo*> topics;
  for (const std::string& file : o.files) {
    auto reader = mcap::Reader::Open(file);
    if (!reader.ok()) {
      std::cerr << "h2r replay: " << file << ": " << reader.status().message() << "\n";
      return bus::kExitUsage;
    }
    for (const auto& [id, channel] : reader.value()->channels()) {
      const bus::TopicInfo* t = bus::FindTopic(channel.topic);
      if (t && wanted(channel.topic) && std::find(topics.begin(), topics.end(), t) == topics.end()) {
        topics.push_back(t);
      }
    }
  }
  setenv("CYCLONEDDS_URI", ("file://" + std::string(H2R_SOURCE_DIR) +
                            "/deploy/cyclonedds/loopback.xml").c_str(), 0);
  std::string error;
  SecureEnv secure;
  if (!secure.Prepare(o.security, o.domain, std::getenv("CYCLONEDDS_URI"), {}, "replay", &error)) {
    std::cerr << "h2r replay: " << error << "\n";
    return bus::kExitUsage;
  }
  secure.ApplySelf();
  // Keep-all writers: a reader that falls behind slows the replay down, it never loses a
  // message of the recording.
  auto bus = bus::CycloneBus::Create(o.domain, &error, bus::CycloneBus::Writers::kKeepAll);
  if (!bus) {
    std::cerr << "h2r replay: " << error << "\n";
    return bus::kExitFailure;
  }
  for (const bus::TopicInfo* t : topics) bus->Advertise(*t);
  // Discovery before the first message, so nothing is published into the void: wait until
  // every topic to publish has a reader (at most 3 s; with nobody listening, go on anyway).
  const int64_t discovery_end = MonotonicNs() + 3'000'000'000;
  for (;;) {
    bool all = true;
    for (const bus::TopicInfo* t : topics) all = all && bus->MatchedReaders(*t) > 0;
    if (all || shutdown.requested()) break;
    if (MonotonicNs() > discovery_end) {
      std::string unread;
      for (const bus::TopicInfo* t : topics) {
        if (bus->MatchedReaders(*t) > 0) continue;
        unread += (unread.empty() ? "" : ", ") + std::string(t->name);
      }
      std::cerr << "h2r replay: warning: after 3 s nobody reads " << unread
                << "; publishing anyway\n";
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  // Give the readers' side a moment to complete the match too.
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const auto offset_ns = static_cast<int64_t>(o.start_offset_s * 1e9);
  if (o.rate > 0) RequestRealTimePriority();
  uint64_t published = 0, skipped = 0, failed = 0;
  do {
    for (const std::string& file : o.files) {
      ReadAhead ahead(file, wanted, shutdown);
      ReplaySchedule schedule(o.rate);
      Pending p;
      while (!shutdown.requested() && ahead.Next(&p)) {
        if (p.offset_ns < offset_ns) {
          ++skipped;
          continue;
        }
        if (o.rate > 0) {
          // Original relative timing, scaled: wait until this message's moment.
          const int64_t due = schedule.Due(p.offset_ns - offset_ns, MonotonicNs());
          if (!SleepUntil(due, shutdown)) break;
          schedule.Sent(due, MonotonicNs());
        }
        if (bus->PublishCdr(*p.topic, p.cdr)) {
          ++published;
        } else {
          ++failed;
        }
      }
      skipped += ahead.skipped();
      if (shutdown.requested()) break;
      if (const std::string e = ahead.error(); !e.empty()) {
        std::cerr << "h2r replay: " << file << ": " << e << "\n";
        return bus::kExitUsage;
      }
    }
  } while (o.loop && !shutdown.requested());
  // Every matched reader has everything before the participant goes.
  if (!bus->WaitForAcks(std::chrono::seconds(10))) {
    std::cerr << "h2r replay: warning: some readers did not acknowledge every message in 10 s\n";
  }
  std::cerr << "h2r replay: published " << published << " messages, skipped " << skipped
            << ", malformed " << failed << "\n";
  return failed == 0 ? bus::kExitOk : bus::kExitFailure;
}

}  // namespace h2r::front
