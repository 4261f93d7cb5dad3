#include "info.h"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <set>
#include <sstream>

#include "mcap/reader.h"

namespace h2r::recorder {

mcap::Result<RecordingSummary> Summarize(const std::string& path) {
  auto opened = mcap::Reader::Open(path);
  if (!opened.ok()) return opened.status();
  mcap::Reader& reader = *opened.value();
  RecordingSummary out;
  out.path = path;
  out.file_size = reader.file_size();
  out.library = reader.header().library;
  out.profile = reader.header().profile;
  if (!reader.summary_status().ok()) {
    out.problems.push_back("summary not usable: " + reader.summary_status().ToString());
  }
  if (!reader.scan_status().ok()) {
    out.problems.push_back("data section: " + reader.scan_status().ToString());
  }

  // Counts: from the file's Statistics when the summary is sound, otherwise by reading.
  std::map<mcap::ChannelId, uint64_t> counts;
  const auto& stats = reader.statistics();
  if (reader.has_summary() && stats.has_value() &&
      (stats->message_count == 0 || !stats->channel_message_counts.empty())) {
    out.indexed = true;
    out.messages = stats->message_count;
    out.start_ns = stats->message_start_time;
    out.end_ns = stats->message_end_time;
    counts = stats->channel_message_counts;
  } else {
    bool first = true;
    mcap::Status s = reader.ForEachMessage(
        [&](const mcap::MessageView& v) {
          ++counts[v.message.channel_id];
          ++out.messages;
          out.start_ns = first ? v.message.log_time : std::min(out.start_ns, v.message.log_time);
          out.end_ns = std::max(out.end_ns, v.message.log_time);
          first = false;
        },
        mcap::ReadOrder::kFile);
    if (!s.ok() && (reader.scan_status().ok() || s.message() != reader.scan_status().message())) {
      out.problems.push_back("reading messages: " + s.ToString());
    }
  }
  for (const auto& [id, channel] : reader.channels()) {
    ChannelSummary c;
    c.id = id;
    c.topic = channel.topic;
    c.message_encoding = channel.message_encoding;
    if (auto it = reader.schemas().find(channel.schema_id); it != reader.schemas().end()) {
      c.schema = it->second.name;
    }
    if (auto it = counts.find(id); it != counts.end()) c.count = it->second;
    out.channels.push_back(std::move(c));
  }

  std::set<std::string> compressions;
  for (const mcap::ChunkIndex& ci : reader.chunk_indexes()) {
    compressions.insert(ci.compression.empty() ? "none" : ci.compression);
  }
  out.compression.assign(compressions.begin(), compressions.end());
  out.chunks = reader.chunk_indexes().size();

  // Drops: every h2r.drops record adds up (a recorder may write one per flush).
  out.metadata = reader.metadata();
  for (const mcap::Metadata& m : out.metadata) {
    if (m.name != kDropsMetadataName) continue;
    for (const auto& [topic, value] : m.metadata) {
      uint64_t n = 0;
      const auto [end, ec] = std::from_chars(value.data(), value.data() + value.size(), n);
      if (ec != std::errc() || end != value.data() + value.size() || value.empty()) {
        out.problems.push_back(std::string(kDropsMetadataName) + "[" + topic + "]: '" + value +
                               "' is not a decimal count");
        continue;
      }
      out.drops[topic] += n;
    }
  }
  return out;
}

namespace {

std::string Seconds(uint64_t ns) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.3f s", static_cast<double>(ns) * 1e-9);
  return buffer;
}

}  // namespace

std::string FormatText(const RecordingSummary& s) {
  std::ostringstream o;
  o << "file:        " << s.path << " (" << s.file_size << " bytes)\n";
  o << "library:     " << s.library << (s.profile.empty() ? "" : "  profile: " + s.profile) << "\n";
  o << "messages:    " << s.messages << (s.indexed ? "" : "  (counted: no usable summary)") << "\n";
  o << "start:       " << s.start_ns << " ns\n";
  o << "end:         " << s.end_ns << " ns\n";
  o << "duration:    " << Seconds(s.end_ns >= s.start_ns ? s.end_ns - s.start_ns : 0) << "\n";
  o << "chunks:      " << s.chunks;
  if (!s.compression.empty()) {
    o << "  compression:";
    for (const auto& c : s.compression) o << " " << c;
  }
  o << "\n";
  size_t topic_width = 5;
  size_t schema_width = 6;
  for (const auto& c : s.channels) {
    topic_width = std::max(topic_width, c.topic.size());
    schema_width = std::max(schema_width, c.schema.size());
  }
  char line[1024];
  std::snprintf(line, sizeof(line), "channels:\n  %4s  %-*s  %-*s  %-8s  %10s\n", "id",
                static_cast<int>(topic_width), "topic", static_cast<int>(schema_width), "schema",
                "encoding", "messages");
  o << line;
  for (const auto& c : s.channels) {
    std::snprintf(line, sizeof(line), "  %4u  %-*s  %-*s  %-8s  %10llu\n", c.id,
                  static_cast<int>(topic_width), c.topic.c_str(), static_cast<int>(schema_width),
                  c.schema.c_str(), c.message_encoding.c_str(),
                  static_cast<unsigned long long>(c.count));
    o << line;
  }
  uint64_t dropped = 0;
  for (const auto& [topic, n] : s.drops) dropped += n;
  o << "drops:       " << dropped << (s.drops.empty() ? " (no h2r.drops record)" : "") << "\n";
  for (const auto& [topic, n] : s.drops) o << "  " << topic << ": " << n << "\n";
  if (!s.metadata.empty()) o << "metadata:\n";
  for (const auto& m : s.metadata) {
    o << "  " << m.name << ":";
    for (const auto& [k, v] : m.metadata) o << " " << k << "=" << v;
    o << "\n";
  }
  for (const auto& p : s.problems) o << "PROBLEM:     " << p << "\n";
  return o.str();
}

nlohmann::json ToJson(const RecordingSummary& s) {
  nlohmann::json channels = nlohmann::json::array();
  for (const auto& c : s.channels) {
    channels.push_back({{"id", c.id},
                        {"topic", c.topic},
                        {"schema", c.schema},
                        {"message_encoding", c.message_encoding},
                        {"count", c.count}});
  }
  nlohmann::json metadata = nlohmann::json::array();
  for (const auto& m : s.metadata) metadata.push_back({{"name", m.name}, {"metadata", m.metadata}});
  return {{"file", s.path},
          {"file_size", s.file_size},
          {"library", s.library},
          {"profile", s.profile},
          {"messages", s.messages},
          {"start_ns", s.start_ns},
          {"end_ns", s.end_ns},
          {"duration_s",
           s.end_ns >= s.start_ns ? static_cast<double>(s.end_ns - s.start_ns) * 1e-9 : 0.0},
          {"compression", s.compression},
          {"chunks", s.chunks},
          {"indexed", s.indexed},
          {"channels", channels},
          {"drops", s.drops},
          {"metadata", metadata},
          {"problems", s.problems}};
}

}  // namespace h2r::recorder
