// MCAP records as plain structs (https://mcap.dev/spec, major version 0).
//
// Field names follow the specification. Byte fields are non-owning spans where a record is only
// passed through (Message, Chunk, Attachment data): they point into a buffer owned by the writer's
// caller or by the reader, valid only for the duration of the call that hands them out.
#pragma once

#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <vector>

namespace h2r::mcap {

using Timestamp = uint64_t;   ///< nanoseconds since a user-understood epoch
using ByteOffset = uint64_t;  ///< bytes from the start of the file
using SchemaId = uint16_t;    ///< 0 means "no schema"
using ChannelId = uint16_t;
using KeyValueMap = std::map<std::string, std::string>;

/// The 8 bytes an MCAP file begins and ends with: 0x89 "MCAP" '0' "\r\n".
inline constexpr uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};
/// opcode (1 byte) + content length (uint64).
inline constexpr uint64_t kRecordPrefixSize = 9;

enum class Opcode : uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

/// Name of an opcode, e.g. "Chunk"; "Unknown" for extension opcodes.
const char* Name(Opcode opcode);

/// Chunk compression. Strings in the file: "" (none), "lz4" (LZ4 frame format), "zstd".
enum class Compression { kNone, kLz4, kZstd };

/// The spec's string for a compression ("", "lz4", "zstd").
const char* CompressionString(Compression compression);

struct Header {
  std::string profile;  ///< "" or a well-known profile; custom ones start with "x-"
  std::string library;  ///< free-form writer name and version
};

struct Footer {
  ByteOffset summary_start = 0;         ///< 0 when there is no summary section
  ByteOffset summary_offset_start = 0;  ///< 0 when there are no Summary Offset records
  uint32_t summary_crc = 0;             ///< 0 when not available
};

struct Schema {
  SchemaId id = 0;       ///< never 0 in a valid file
  std::string name;      ///< e.g. "h2r::WorldState"
  std::string encoding;  ///< e.g. "omgidl"
  std::vector<uint8_t> data;
};

struct Channel {
  ChannelId id = 0;
  SchemaId schema_id = 0;  ///< 0: no schema
  std::string topic;
  std::string message_encoding;  ///< e.g. "cdr"
  KeyValueMap metadata;
};

struct Message {
  ChannelId channel_id = 0;
  uint32_t sequence = 0;
  Timestamp log_time = 0;
  Timestamp publish_time = 0;
  std::span<const uint8_t> data;  ///< not owned
};

/// A chunk record as parsed from a file; `records` holds the compressed bytes (not owned).
struct Chunk {
  Timestamp message_start_time = 0;
  Timestamp message_end_time = 0;
  uint64_t uncompressed_size = 0;
  uint32_t uncompressed_crc = 0;  ///< 0: not available
  std::string compression;        ///< "", "lz4" or "zstd"
  std::span<const uint8_t> records;
};

struct MessageIndexEntry {
  Timestamp log_time = 0;
  uint64_t offset = 0;  ///< from the start of the uncompressed chunk records
};

struct MessageIndex {
  ChannelId channel_id = 0;
  std::vector<MessageIndexEntry> records;
};

struct ChunkIndex {
  Timestamp message_start_time = 0;
  Timestamp message_end_time = 0;
  ByteOffset chunk_start_offset = 0;
  uint64_t chunk_length = 0;  ///< whole record, opcode and length prefix included
  std::map<ChannelId, ByteOffset> message_index_offsets;
  uint64_t message_index_length = 0;
  std::string compression;
  uint64_t compressed_size = 0;
  uint64_t uncompressed_size = 0;
};

struct Attachment {
  Timestamp log_time = 0;
  Timestamp create_time = 0;
  std::string name;
  std::string media_type;
  std::span<const uint8_t> data;  ///< not owned
  uint32_t crc = 0;               ///< over all preceding fields; 0: not available
};

struct AttachmentIndex {
  ByteOffset offset = 0;
  uint64_t length = 0;
  Timestamp log_time = 0;
  Timestamp create_time = 0;
  uint64_t data_size = 0;
  std::string name;
  std::string media_type;
};

struct Statistics {
  uint64_t message_count = 0;
  uint16_t schema_count = 0;
  uint32_t channel_count = 0;
  uint32_t attachment_count = 0;
  uint32_t metadata_count = 0;
  uint32_t chunk_count = 0;
  Timestamp message_start_time = 0;
  Timestamp message_end_time = 0;
  std::map<ChannelId, uint64_t> channel_message_counts;
};

struct Metadata {
  std::string name;
  KeyValueMap metadata;
};

struct MetadataIndex {
  ByteOffset offset = 0;
  uint64_t length = 0;
  std::string name;
};

struct SummaryOffset {
  Opcode group_opcode = Opcode::kSchema;
  ByteOffset group_start = 0;
  uint64_t group_length = 0;
};

struct DataEnd {
  uint32_t data_section_crc = 0;  ///< 0: not available
};

}  // namespace h2r::mcap
