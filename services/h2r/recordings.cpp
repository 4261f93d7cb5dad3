#include "recordings.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <regex>
#include <thread>

#include "bus/cli.h"
#include "bus/cyclone_bus.h"
#include "bus/service_host.h"
#include "info.h"
#include "mcap/reader.h"
#include "recover.h"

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
  return bus::kExitOk;
}

int RunRecover(const std::string& in, const std::string& out) {
  const recorder::RecoverResult r = recorder::Recover(in, out);
  if (!r.status.ok()) {
    std::cerr << "h2r recover: " << r.status.message() << "\n";
    return bus::kExitUsage;
  }
  std::cout << "h2r recover: kept " << r.messages_kept << " messages in " << r.chunks_kept
            << " chunks; lost " << (r.lost_exact ? "" : "about ") << r.messages_lost_estimate
            << " (" << r.chunks_bad << " bad chunks, " << r.bytes_discarded
            << " bytes discarded); input " << (r.input_was_complete ? "was complete" : "was cut: ")
            << r.tail << "\n  wrote " << out << "\n";
  return bus::kExitOk;
}

namespace {

std::vector<std::string> ExpandPaths(const std::vector<std::string>& paths, std::string* error) {
  std::vector<std::string> files;
  for (const std::string& p : paths) {
    std::error_code ec;
    if (fs::is_directory(p, ec)) {
      std::vector<std::string> here;
      for (const auto& e : fs::directory_iterator(p, ec)) {
        if (e.path().extension() == ".mcap") here.push_back(e.path().string());
      }
      std::sort(here.begin(), here.end());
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
  error->clear();
  const std::vector<std::string> files = ExpandPaths(paths, error);
  if (files.empty()) return false;
  EpisodeCollector collector;
  std::vector<std::string> order;
  for (const std::string& file : files) {
    auto reader = mcap::Reader::Open(file);
    if (!reader.ok()) {
      *error = file + ": " + reader.status().message();
      return false;
    }
    std::string bad;
    const mcap::Status st = reader.value()->ForEachMessage([&](const mcap::MessageView& v) {
      const bus::TopicInfo* topic = bus::FindTopic(v.channel.topic);
      if (!topic) return;
      std::string why;
      if (topic == &bus::Topic<EpisodeRequest>()) {
        EpisodeRequest r;
        if (bus::DeserializeCdr(v.message.data, &r, &why)) {
          if (!collector.Find(r.episode_id)) order.push_back(r.episode_id);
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
      *error = file + ": " + st.message();
      return false;
    }
    if (!bad.empty()) {
      *error = file + ": " + bad;
      return false;
    }
  }
  *records = collector.Records(order);
  return true;
}

int RunScore(const std::vector<std::string>& paths, bool json) {
  std::vector<EpisodeRecord> records;
  std::string error;
  if (!LoadRecords(paths, &records, &error)) {
    std::cerr << "h2r score: " << error << "\n";
    return bus::kExitUsage;
  }
  const nlohmann::json scored = Score(records);
  if (json) {
    std::cout << scored.dump() << "\n";
    return bus::kExitOk;
  }
  const auto& m = scored["metrics"];
  std::cout << records.size() << " episodes\n" << m.dump(2) << "\n";
  return bus::kExitOk;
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
  setenv("CYCLONEDDS_URI", ("file://" + std::string(H2R_SOURCE_DIR) +
                            "/deploy/cyclonedds/loopback.xml").c_str(), 0);
  std::string error;
  auto bus = bus::CycloneBus::Create(o.domain, &error);
  if (!bus) {
    std::cerr << "h2r replay: " << error << "\n";
    return bus::kExitFailure;
  }
  for (const bus::TopicInfo* t : bus::AllTopics()) bus->Advertise(*t);
  // Discovery before the first message, so nothing is published into the void.
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  uint64_t published = 0, skipped = 0;
  do {
    for (const std::string& file : o.files) {
      auto reader = mcap::Reader::Open(file);
      if (!reader.ok()) {
        std::cerr << "h2r replay: " << file << ": " << reader.status().message() << "\n";
        return bus::kExitUsage;
      }
      int64_t first = -1;
      auto wall0 = std::chrono::steady_clock::now();
      const mcap::Status st = reader.value()->ForEachMessage([&](const mcap::MessageView& v) {
        if (shutdown.requested()) return;
        const auto t = static_cast<int64_t>(v.message.log_time);
        if (first < 0) first = t;
        const double offset_s = (t - first) * 1e-9;
        if (offset_s < o.start_offset_s) return;
        const bus::TopicInfo* topic = bus::FindTopic(v.channel.topic);
        if (!topic || (!o.topics.empty() && !std::regex_search(v.channel.topic, include)) ||
            (!o.exclude.empty() && std::regex_search(v.channel.topic, exclude))) {
          ++skipped;
          return;
        }
        if (o.rate > 0) {
          // Original relative timing, scaled: wait until this message's moment.
          const auto due = wall0 + std::chrono::nanoseconds(static_cast<int64_t>(
                                       (offset_s - o.start_offset_s) / o.rate * 1e9));
          std::this_thread::sleep_until(due);
        }
        if (bus->PublishCdr(*topic, v.message.data)) ++published;
      }, mcap::ReadOrder::kLogTime);
      if (!st.ok()) {
        std::cerr << "h2r replay: " << file << ": " << st.message() << "\n";
        return bus::kExitUsage;
      }
    }
  } while (o.loop && !shutdown.requested());
  // Let reliable writers deliver before the participant goes.
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  std::cerr << "h2r replay: published " << published << " messages, skipped " << skipped
            << ", malformed " << bus->counters().malformed << "\n";
  return bus::kExitOk;
}

}  // namespace h2r::front
