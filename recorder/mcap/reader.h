// MCAP reader. Opens a file (or an in-memory buffer), reads the summary through the footer when
// there is a valid one, and otherwise falls back to a linear scan of the data section. The spec
// lets a writer leave any group out of the summary (schemas, channels, statistics, chunk,
// metadata or attachment indexes): unless the summary's Statistics show it complete, the scan
// also opens the chunks and adds from the data section whatever the summary left out. Iterates
// all messages in log-time or file order with CRC checks.
//
// Robustness: every error is a Status naming the byte offset and what was wrong; corrupt input
// never crashes the reader and never makes it allocate more than the file holds (record lengths
// are checked against the file size, uncompressed chunk sizes against
// ReaderOptions::max_chunk_size). A truncated or damaged file still opens when its magic and
// Header are intact: ForEachMessage then delivers every message before the damage and returns
// the error (a partial read).
//
//   auto opened = h2r::mcap::Reader::Open("episode.mcap");
//   if (!opened.ok()) ...;
//   Status s = opened.value()->ForEachMessage([](const MessageView& m) { ... });
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "status.h"
#include "types.h"

namespace h2r::mcap {

struct ReaderOptions {
  /// Check chunk CRCs, the data section CRC (file order) and the summary CRC. Default on.
  bool verify_crcs = true;
  /// Largest uncompressed chunk accepted (default 1 GiB): bounds memory on a corrupt length.
  uint64_t max_chunk_size = 1ull << 30;
};

enum class ReadOrder {
  kLogTime,  ///< by log_time; equal times in file order
  kFile,     ///< as stored; also checks the data section CRC when Data End is reached
};

/// A message handed to a ForEachMessage callback; valid only during the callback.
struct MessageView {
  const Message& message;
  const Channel& channel;
  const Schema* schema;  ///< nullptr when the channel has no schema
};

class Reader final {
 public:
  /// Opens `path`. Fails only when the file cannot be read or its magic or Header is bad.
  static Result<std::unique_ptr<Reader>> Open(const std::string& path,
                                              const ReaderOptions& options = {});
  /// Reads an in-memory file; `bytes` must outlive the Reader.
  static Result<std::unique_ptr<Reader>> OpenBuffer(std::span<const uint8_t> bytes,
                                                    const ReaderOptions& options = {});
  ~Reader();
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  /// Calls `callback` for every message in `order`. Returns the first error met (messages before
  /// it have been delivered), or the error that stopped the linear scan at Open, if any.
  Status ForEachMessage(const std::function<void(const MessageView&)>& callback,
                        ReadOrder order = ReadOrder::kLogTime);

  const Header& header() const { return header_; }
  /// True when the summary was found through the footer and passed its checks.
  bool has_summary() const { return has_summary_; }
  /// Why the summary was not used (ok when it was, or when the file has none).
  const Status& summary_status() const { return summary_status_; }
  /// Ok, or why the linear scan of the data section stopped early (truncation, corruption).
  const Status& scan_status() const { return scan_status_; }
  const std::map<SchemaId, Schema>& schemas() const { return schemas_; }
  const std::map<ChannelId, Channel>& channels() const { return channels_; }
  /// From the summary; without Statistics there, computed by the linear scan (of what it read).
  const std::optional<Statistics>& statistics() const { return statistics_; }
  /// From the summary, and the chunks the scan found that it does not index (those without
  /// message index offsets), in file order.
  const std::vector<ChunkIndex>& chunk_indexes() const { return chunk_indexes_; }
  const std::vector<Metadata>& metadata() const { return metadata_; }
  const std::vector<AttachmentIndex>& attachment_indexes() const { return attachment_indexes_; }
  uint64_t file_size() const;

  /// Reads and decompresses the chunk at `index`, checking its CRC; `out` gets its records.
  Status ReadChunk(const ChunkIndex& index, std::vector<uint8_t>* out);

  class Source;  // where the bytes come from (a file or a buffer)

 private:
  Reader(std::unique_ptr<Source> source, const ReaderOptions& options);
  Status Init();
  Status ReadSummary();
  bool SummaryIsComplete() const;  // its Statistics' counts are all matched by its groups
  Status Scan(bool open_chunks);
  Status ReadRecordAt(ByteOffset offset, Opcode* opcode, std::vector<uint8_t>* content);
  Status DecodeChunk(const Chunk& chunk, ByteOffset at, std::vector<uint8_t>* out);
  Status RegisterSchema(Schema schema, ByteOffset at);
  Status RegisterChannel(Channel channel, ByteOffset at);
  Status ForEachInFileOrder(const std::function<void(const MessageView&)>& callback);
  Status ForEachInLogTimeOrder(const std::function<void(const MessageView&)>& callback);
  Status Deliver(const Message& message, ByteOffset at,
                 const std::function<void(const MessageView&)>& callback);

  std::unique_ptr<Source> source_;
  ReaderOptions options_;
  Header header_;
  ByteOffset data_start_ = 0;  // first record after the Header
  bool has_summary_ = false;
  Status summary_status_;
  Status scan_status_;
  std::map<SchemaId, Schema> schemas_;
  std::map<ChannelId, Channel> channels_;
  std::optional<Statistics> statistics_;
  std::vector<ChunkIndex> chunk_indexes_;
  std::vector<Metadata> metadata_;
  std::vector<ByteOffset> metadata_offsets_;  // of each Metadata record, parallel to metadata_
  std::vector<AttachmentIndex> attachment_indexes_;
  struct LooseMessage {
    Timestamp log_time;
    ByteOffset offset;
  };
  std::vector<LooseMessage> loose_messages_;  // Message records outside chunks
};

}  // namespace h2r::mcap
