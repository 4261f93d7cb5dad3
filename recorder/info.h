// `h2r info`: what a recording holds, from its summary when it has one, otherwise by reading it.
#pragma once

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "mcap/status.h"
#include "mcap/types.h"

namespace h2r::recorder {

/// Name of the Metadata record in which the recorder stores its drop counts: topic -> count
/// (decimal string) of messages it received but could not write.
inline constexpr const char* kDropsMetadataName = "h2r.drops";

struct ChannelSummary {
  uint16_t id = 0;
  std::string topic;
  std::string schema;            ///< schema name, "" when the channel has none
  std::string message_encoding;  ///< e.g. "cdr"
  uint64_t count = 0;            ///< messages on the channel
};

struct RecordingSummary {
  std::string path;
  uint64_t file_size = 0;
  std::string library;  ///< Header.library of the writer
  std::string profile;
  std::vector<ChannelSummary> channels;  ///< by channel id
  uint64_t messages = 0;
  uint64_t start_ns = 0;                 ///< earliest log time (0 when there are no messages)
  uint64_t end_ns = 0;                   ///< latest log time
  std::vector<std::string> compression;  ///< distinct chunk compressions: "zstd", "lz4", "none"
  uint64_t chunks = 0;
  std::vector<mcap::Metadata> metadata;   ///< every Metadata record, h2r.drops included
  std::map<std::string, uint64_t> drops;  ///< from h2r.drops: topic -> dropped messages
  bool indexed = false;  ///< the counts come from the file's summary (else from reading it)
  /// Problems found (damaged summary, truncated tail, malformed drop counts); empty when clean.
  std::vector<std::string> problems;
};

/// Summarizes the recording at `path`. Fails only when the file cannot be opened as MCAP at
/// all; damage after the Header is listed in `problems` and the counts cover what was readable.
mcap::Result<RecordingSummary> Summarize(const std::string& path);

/// A human-readable table: file facts, then one row per channel, then drops and metadata.
std::string FormatText(const RecordingSummary& summary);

/// {"file", "file_size", "library", "profile", "messages", "start_ns", "end_ns",
///  "duration_s", "compression": [...], "chunks", "indexed",
///  "channels": [{"id", "topic", "schema", "message_encoding", "count"}],
///  "drops": {topic: n}, "metadata": [{"name", "metadata": {k: v}}], "problems": [...]}
nlohmann::json ToJson(const RecordingSummary& summary);

}  // namespace h2r::recorder
