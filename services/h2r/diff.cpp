#include "diff.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <span>
#include <vector>

#include <nlohmann/json.hpp>

#include "bus/cli.h"
#include "bus/topics.h"
#include "interruption.h"
#include "mcap/reader.h"
#include "messages.h"
#include "recordings.h"
#include "watch_progress.h"

namespace h2r::front {
namespace {

namespace fs = std::filesystem;

// Report fields measured on the wall clock: they differ from run to run by nature.
bool WallClockField(const std::string& key) { return key == "latency_ms"; }

// One message's bytes with what is run-specific cleared: wall-clock stamps (`*_wall_ns`, the
// latency, the episode's wall duration) and the names of the instances that served (host and
// pid). Empty when the topic needs nothing cleared (then the stored bytes are compared).
using Canonical = std::function<bool(std::span<const uint8_t>, std::vector<uint8_t>*,
                                     std::string*)>;

template <typename T, typename F>
Canonical Clear(F clear) {
  return [clear](std::span<const uint8_t> cdr, std::vector<uint8_t>* out, std::string* why) {
    T m;
    if (!bus::DeserializeCdr(cdr, &m, why)) return false;
    clear(m);
    *out = bus::SerializeCdr(m);
    return true;
  };
}

const std::map<std::string, Canonical>& CanonicalByTopic() {
  static const std::map<std::string, Canonical> table = {
      {"h2r/EpisodeRequest", Clear<EpisodeRequest>([](auto& m) { m.simulator_id.clear(); })},
      {"h2r/EpisodeStatus", Clear<EpisodeStatus>([](auto& m) { m.simulator_id.clear(); })},
      {"h2r/EpisodeOutcome", Clear<EpisodeOutcome>([](auto& m) {
         m.simulator_id.clear();
         m.latency_ms = 0;
         m.wall_duration_s = 0;
       })},
      {"h2r/Reminder", Clear<Reminder>([](auto& m) { m.published_wall_ns = 0; })},
      {"h2r/ReminderEncoding", Clear<ReminderEncoding>([](auto& m) { m.reminder_wall_ns = 0; })},
      {"h2r/AttentionMap", Clear<AttentionMap>([](auto& m) { m.reminder_wall_ns = 0; })},
      {"h2r/CorrectionCommand",
       Clear<CorrectionCommand>([](auto& m) { m.reminder_wall_ns = 0; })},
      {"h2r/Interruption", Clear<Interruption>([](auto& m) { m.published_wall_ns = 0; })},
      {"h2r/WatchProgress", Clear<WatchProgress>([](auto& m) { m.watcher.clear(); })},
  };
  return table;
}

// Topics that are wall-clock by nature (liveness), left out of the comparison.
bool WallClockTopic(const std::string& topic) { return topic == "h2r/ServiceHeartbeat"; }

uint64_t Fnv1a(std::span<const uint8_t> bytes) {
  uint64_t h = 1469598103934665603ull;
  for (uint8_t b : bytes) h = (h ^ b) * 1099511628211ull;
  return h;
}

struct Differences {
  size_t count = 0;
  size_t shown = 0;
  size_t limit = 10;
  std::ostream* out = nullptr;
  void Add(const std::string& what) {
    ++count;
    if (shown < limit) {
      *out << "  " << what << "\n";
      ++shown;
    }
  }
};

std::string Brief(const nlohmann::json& j) {
  std::string s = j.dump();
  return s.size() > 120 ? s.substr(0, 117) + "..." : s;
}

void CompareJson(const nlohmann::json& x, const nlohmann::json& y, const std::string& where,
                 double tolerance, Differences& d) {
  if (x.is_number() && y.is_number()) {
    const double a = x.get<double>(), b = y.get<double>();
    const double scale = std::max({1.0, std::fabs(a), std::fabs(b)});
    if (!(std::fabs(a - b) <= tolerance * scale)) d.Add(where + ": " + Brief(x) + " | " + Brief(y));
    return;
  }
  if (x.type() != y.type()) {
    d.Add(where + ": " + Brief(x) + " | " + Brief(y));
    return;
  }
  if (x.is_object()) {
    for (const auto& [key, value] : x.items()) {
      if (WallClockField(key)) continue;
      if (!y.contains(key)) {
        d.Add(where + "." + key + ": only in A");
      } else {
        CompareJson(value, y[key], where + "." + key, tolerance, d);
      }
    }
    for (const auto& [key, value] : y.items()) {
      if (!WallClockField(key) && !x.contains(key)) d.Add(where + "." + key + ": only in B");
    }
    return;
  }
  if (x.is_array()) {
    if (x.size() != y.size()) {
      d.Add(where + ": " + std::to_string(x.size()) + " | " + std::to_string(y.size()) +
            " elements");
      return;
    }
    for (size_t i = 0; i < x.size(); ++i) {
      CompareJson(x[i], y[i], where + "[" + std::to_string(i) + "]", tolerance, d);
    }
    return;
  }
  if (x != y) d.Add(where + ": " + Brief(x) + " | " + Brief(y));
}

bool LoadReport(const fs::path& dir, nlohmann::json* report, std::string* error) {
  std::ifstream in(dir / "report.json");
  if (!in) return false;
  try {
    *report = nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    *error = (dir / "report.json").string() + ": " + e.what();
    return false;
  }
  if (!report->contains("episodes") || !(*report)["episodes"].is_array()) {
    *error = (dir / "report.json").string() + ": no \"episodes\" array";
    return false;
  }
  return true;
}

// Each topic's messages of one file, in file order, as hashes of their canonical bytes.
bool ReadRecording(const fs::path& file, std::map<std::string, std::vector<uint64_t>>* topics,
                   std::string* error) {
  auto reader = mcap::Reader::Open(file.string());
  if (!reader.ok()) {
    *error = file.string() + ": " + reader.status().message();
    return false;
  }
  std::string bad;
  std::vector<uint8_t> canonical;
  const mcap::Status st = reader.value()->ForEachMessage(
      [&](const mcap::MessageView& v) {
        if (WallClockTopic(v.channel.topic)) return;
        const auto& table = CanonicalByTopic();
        const auto it = table.find(v.channel.topic);
        uint64_t h = 0;
        std::string why;
        if (it == table.end()) {
          h = Fnv1a(v.message.data);
        } else if (it->second(v.message.data, &canonical, &why)) {
          h = Fnv1a(canonical);
        } else {
          if (bad.empty()) bad = v.channel.topic + ": " + why;
          h = Fnv1a(v.message.data);
        }
        (*topics)[v.channel.topic].push_back(h);
      },
      mcap::ReadOrder::kFile);
  if (!st.ok()) {
    *error = file.string() + ": " + st.message();
    return false;
  }
  if (!bad.empty()) {
    *error = file.string() + ": a message does not decode: " + bad;
    return false;
  }
  return true;
}

std::vector<std::string> McapNames(const fs::path& dir) {
  std::vector<std::string> names;
  for (const std::string& f : McapFilesIn(dir.string())) {
    names.push_back(fs::path(f).filename().string());
  }
  return names;  // sorted, as the paths are
}

}  // namespace

int RunDiff(const DiffOptions& o, std::ostream& out, std::ostream& err) {
  const fs::path a = o.a, b = o.b;
  for (const fs::path& p : {a, b}) {
    if (!fs::is_directory(p)) {
      err << "h2r diff: " << p.string() << " is not a folder (a study's --out, or recordings)\n";
      return bus::kExitUsage;
    }
  }
  Differences d;
  d.limit = o.shown;
  d.out = &out;

  // report.json: the episodes, by id.
  nlohmann::json ra, rb;
  std::string error;
  const bool has_a = LoadReport(a, &ra, &error), has_b = LoadReport(b, &rb, &error);
  if (!error.empty()) {
    err << "h2r diff: " << error << "\n";
    return bus::kExitUsage;
  }
  if (has_a != has_b) {
    err << "h2r diff: only " << (has_a ? a : b).string() << " has a report.json\n";
    return bus::kExitUsage;
  }
  size_t episodes = 0;
  if (has_a) {
    std::map<std::string, const nlohmann::json*> by_id;
    for (const auto& e : rb["episodes"]) by_id[e.value("episode_id", "")] = &e;
    out << "report.json episodes:\n";
    const size_t before = d.count;
    for (const auto& e : ra["episodes"]) {
      const std::string id = e.value("episode_id", "");
      auto it = by_id.find(id);
      if (it == by_id.end()) {
        d.Add(id + ": only in A");
        continue;
      }
      CompareJson(e, *it->second, id, o.tolerance, d);
      by_id.erase(it);
      ++episodes;
    }
    for (const auto& [id, e] : by_id) d.Add(id + ": only in B");
    out << "  " << episodes << " episodes compared, " << d.count - before << " differences\n";
  }

  // The recordings, file by file and topic by topic.
  const fs::path da = fs::is_directory(a / "recordings") ? a / "recordings" : a;
  const fs::path db = fs::is_directory(b / "recordings") ? b / "recordings" : b;
  const std::vector<std::string> na = McapNames(da), nb = McapNames(db);
  out << "recordings (" << da.string() << " | " << db.string() << "):\n";
  const size_t before = d.count;
  size_t files = 0, messages = 0;
  for (const std::string& name : nb) {
    if (!std::binary_search(na.begin(), na.end(), name)) d.Add(name + ": only in B");
  }
  for (const std::string& name : na) {
    if (!std::binary_search(nb.begin(), nb.end(), name)) {
      d.Add(name + ": only in A");
      continue;
    }
    std::map<std::string, std::vector<uint64_t>> ta, tb;
    if (!ReadRecording(da / name, &ta, &error) || !ReadRecording(db / name, &tb, &error)) {
      d.Add(error);
      continue;
    }
    ++files;
    for (const auto& [topic, hashes] : tb) {
      if (!ta.contains(topic)) d.Add(name + " " + topic + ": only in B");
    }
    for (const auto& [topic, hashes] : ta) {
      auto it = tb.find(topic);
      if (it == tb.end()) {
        d.Add(name + " " + topic + ": only in A");
        continue;
      }
      const std::vector<uint64_t>& other = it->second;
      messages += hashes.size();
      if (hashes.size() != other.size()) {
        d.Add(name + " " + topic + ": " + std::to_string(hashes.size()) + " | " +
              std::to_string(other.size()) + " messages");
        continue;
      }
      const auto [x, y] = std::mismatch(hashes.begin(), hashes.end(), other.begin());
      if (x != hashes.end()) {
        d.Add(name + " " + topic + ": message " + std::to_string(x - hashes.begin()) + " of " +
              std::to_string(hashes.size()) + " differs (the first)");
      }
    }
  }
  out << "  " << files << " files, " << messages << " messages compared (heartbeats left out), "
      << d.count - before << " differences\n";
  if (d.count > d.shown) out << "(" << d.count - d.shown << " more differences not shown)\n";
  out << (d.count == 0 ? "the same apart from the wall clock\n" : "they differ\n");
  return d.count == 0 ? bus::kExitOk : bus::kExitFailure;
}

}  // namespace h2r::front
