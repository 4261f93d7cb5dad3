// MCAP writer: chunked (zstd, LZ4 frame, or uncompressed) with message indexes, chunk indexes,
// statistics, a summary section with summary offsets, and CRCs for chunks, the data section and
// the summary.
//
// Durability: every finished chunk (and every Schema, Channel, Metadata and Attachment record) is
// handed to the operating system with write(2) before the call that finished it returns, so a
// process killed with SIGKILL loses at most the messages of the chunk still open in memory
// (bounded by WriterOptions::chunk_size). `h2r recover` turns such a file back into a complete
// one. Set WriterOptions::fsync_chunks to also survive a power loss.
//
// Threading: a Writer is used by one thread at a time (the recorder's writer thread); it has no
// internal locking.
//
//   auto writer = h2r::mcap::Writer::Open("episode.mcap", {});
//   if (!writer.ok()) ...;
//   Writer& w = *writer.value();
//   auto schema = w.AddSchema("h2r::WorldState", "omgidl", idl_text);
//   auto channel = w.AddChannel(schema.value(), "h2r/world_state", "cdr", {});
//   Status s = w.Write({.channel_id = channel.value(), .sequence = 1, .log_time = t,
//                       .publish_time = t, .data = cdr_bytes});
//   s = w.Close();
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "compression.h"
#include "crc32.h"
#include "status.h"
#include "types.h"

namespace h2r::mcap {

struct WriterOptions {
  /// Chunk compression. Default zstd, the MCAP tools' default.
  Compression compression = Compression::kZstd;
  /// zstd: level (default 1, the fastest positive level; negative levels are faster still).
  /// lz4: LZ4 frame level (0 = fast default; 3..12 high compression).
  int compression_level = 1;
  /// Put messages in chunks. false writes every Message record straight into the data section
  /// (no compression, no message indexes; readers then fall back to a linear scan for order).
  bool chunked = true;
  /// A chunk is closed and written once its uncompressed records reach this many bytes
  /// (default 4 MiB). A single message larger than this gets a chunk of its own.
  uint64_t chunk_size = 4ull << 20;
  /// fsync(2) after every chunk and at Close(): survives power loss, costs throughput.
  bool fsync_chunks = false;
  /// Header.profile. "" (no profile) by default; custom profiles start with "x-".
  std::string profile;
  /// Header.library.
  std::string library = "h2r-mcap 0.1";
};

/// Counts of what has been written so far.
struct WriterStats {
  uint64_t messages = 0;
  uint64_t chunks = 0;
  uint64_t bytes_written = 0;       ///< bytes handed to the OS
  uint64_t uncompressed_bytes = 0;  ///< chunk records before compression
  uint64_t stored_chunks = 0;       ///< chunks stored uncompressed by SetCompressChunks(false)
};

class Writer final {
 public:
  /// Creates (truncates) `path` and writes the magic and Header record.
  static Result<std::unique_ptr<Writer>> Open(const std::string& path,
                                              const WriterOptions& options);
  /// Closes the file (as Close()) if still open; errors are lost, so call Close() yourself.
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  /// Registers a schema and writes its record; returns its id (1, 2, ...). Adding the same
  /// (name, encoding, data) again returns the existing id.
  Result<SchemaId> AddSchema(std::string_view name, std::string_view encoding,
                             std::span<const uint8_t> data);
  Result<SchemaId> AddSchema(std::string_view name, std::string_view encoding,
                             std::string_view data);
  /// Registers a schema under the given id (not 0), as a copying tool keeps its input's ids.
  /// The same record again returns `id`; a different one under a taken id fails.
  Result<SchemaId> AddSchema(SchemaId id, std::string_view name, std::string_view encoding,
                             std::span<const uint8_t> data);
  /// Registers a channel and writes its record; returns its id (0, 1, ..., one past the largest
  /// id so far). `schema_id` is 0 or a registered schema id.
  Result<ChannelId> AddChannel(SchemaId schema_id, std::string_view topic,
                               std::string_view message_encoding, const KeyValueMap& metadata);
  /// Registers a channel under the given id. The same channel again returns `id`; a different
  /// one under a taken id fails.
  Result<ChannelId> AddChannel(ChannelId id, SchemaId schema_id, std::string_view topic,
                               std::string_view message_encoding, const KeyValueMap& metadata);
  /// Appends a message; `channel_id` must come from AddChannel. The data is copied.
  Status Write(const Message& message);
  /// Writes a Message record straight into the data section, outside any chunk, whatever the
  /// options say (the open chunk is written first, so the file keeps the order of the calls).
  /// For a copying tool that keeps loose messages loose.
  Status WriteUnchunked(const Message& message);
  /// Writes a Metadata record (outside chunks) and indexes it in the summary.
  Status WriteMetadata(std::string_view name, const KeyValueMap& metadata);
  /// Writes an Attachment record (outside chunks) and indexes it in the summary.
  Status WriteAttachment(std::string_view name, std::string_view media_type, Timestamp log_time,
                         Timestamp create_time, std::span<const uint8_t> data);
  /// Writes the open chunk now (e.g. on an idle timer, to bound what a crash can lose).
  Status Flush();
  /// false: chunks written from now on are stored uncompressed (compression ""), whatever the
  /// options say, until this is called with true. For a writer that falls behind: storing is
  /// cheaper than compressing. Readers need nothing special: every chunk names its compression.
  void SetCompressChunks(bool compress) { compress_chunks_ = compress; }
  /// Writes the open chunk, DataEnd, the summary, summary offsets, the footer and the magic,
  /// then closes the file. Further calls return kNotOpen.
  Status Close();

  const WriterStats& stats() const { return stats_; }
  const std::string& path() const { return path_; }

 private:
  Writer(int fd, std::string path, const WriterOptions& options);

  // To the file; CRC'd while in the data section (`known_crc`: the bytes' CRC, already computed).
  Status WriteBytes(std::span<const uint8_t> bytes, std::optional<uint32_t> known_crc = {});
  Status FlushChunk();
  Status AppendToChunk(const Message& message);
  void CountMessage(const Message& message);  // statistics of every message written
  Status CheckOpen() const;

  int fd_ = -1;
  std::string path_;
  WriterOptions options_;
  Compressor compressor_;
  bool compress_chunks_ = true;
  WriterStats stats_;
  ByteOffset file_offset_ = 0;
  Crc32 data_crc_;
  bool in_data_section_ = true;

  std::map<SchemaId, Schema> schemas_;
  std::map<ChannelId, Channel> channels_;
  Statistics statistics_;
  std::vector<ChunkIndex> chunk_indexes_;
  std::vector<AttachmentIndex> attachment_indexes_;
  std::vector<MetadataIndex> metadata_indexes_;

  // The open chunk: uncompressed records and per-channel index entries.
  std::vector<uint8_t> chunk_;
  std::map<ChannelId, std::vector<MessageIndexEntry>> chunk_index_;
  Timestamp chunk_start_ = 0;
  Timestamp chunk_end_ = 0;
  uint64_t chunk_messages_ = 0;
  std::vector<uint8_t> compressed_;
  std::vector<uint8_t> scratch_;
};

}  // namespace h2r::mcap
