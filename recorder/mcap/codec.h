// Record (de)serialization: the byte layout of every MCAP record, in one place.
//
// Append*() functions append a whole record (opcode, uint64 content length, content) to a byte
// vector. Parse() functions decode a record's content; `content_offset` is where that content sits
// in the file (or in the uncompressed chunk), used only to name the byte offset in errors. Parsing
// never allocates more than the content it is given: every length prefix is checked against the
// bytes that remain before anything is read.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "status.h"
#include "types.h"

namespace h2r::mcap {

/// Appends little-endian fields to a byte vector.
class ByteWriter final {
 public:
  explicit ByteWriter(std::vector<uint8_t>* out) : out_(out) {}

  void U8(uint8_t v) { out_->push_back(v); }
  void U16(uint16_t v) { Raw(&v, 2); }
  void U32(uint32_t v) { Raw(&v, 4); }
  void U64(uint64_t v) { Raw(&v, 8); }
  void String(std::string_view s);
  void Bytes32(std::span<const uint8_t> b);  ///< uint32 length-prefixed
  void Bytes64(std::span<const uint8_t> b);  ///< uint64 length-prefixed
  void StringMap(const KeyValueMap& map);
  void Raw(const void* data, size_t size);

  /// Starts a record: writes the opcode and a length placeholder; returns the placeholder position.
  size_t BeginRecord(Opcode opcode);
  /// Patches the content length of the record begun at `position`.
  void EndRecord(size_t position);

 private:
  std::vector<uint8_t>* out_;
};

/// Reads little-endian fields from a record's content with bounds checks. The first failure is
/// sticky: later reads return zero values and status() names the field and byte offset.
class FieldReader final {
 public:
  FieldReader(std::span<const uint8_t> content, ByteOffset content_offset, const char* record);

  uint8_t U8(const char* field);
  uint16_t U16(const char* field);
  uint32_t U32(const char* field);
  uint64_t U64(const char* field);
  std::string String(const char* field);
  std::vector<uint8_t> Bytes32(const char* field);
  std::span<const uint8_t> Bytes64(const char* field);
  std::span<const uint8_t> Take(uint64_t size, const char* field);
  KeyValueMap StringMap(const char* field);
  /// Whatever is left of the content.
  std::span<const uint8_t> Rest();

  uint64_t remaining() const { return bytes_.size() - pos_; }
  /// File offset of the next byte to be read.
  ByteOffset offset() const { return base_ + pos_; }
  bool ok() const { return status_.ok(); }
  const Status& status() const { return status_; }
  void Fail(StatusCode code, const char* field, const std::string& what);

 private:
  bool Need(uint64_t size, const char* field);

  std::span<const uint8_t> bytes_;
  ByteOffset base_;
  const char* record_;
  uint64_t pos_ = 0;
  Status status_;
};

void AppendHeader(const Header& r, std::vector<uint8_t>* out);
void AppendFooter(const Footer& r, std::vector<uint8_t>* out);
void AppendSchema(const Schema& r, std::vector<uint8_t>* out);
void AppendChannel(const Channel& r, std::vector<uint8_t>* out);
void AppendMessage(const Message& r, std::vector<uint8_t>* out);
/// Appends the chunk record's prefix and fixed fields up to and including the uint64 length of
/// `records`; the caller appends the `compressed_size` record bytes after it.
void AppendChunkPrefix(const Chunk& r, uint64_t compressed_size, std::vector<uint8_t>* out);
void AppendMessageIndex(const MessageIndex& r, std::vector<uint8_t>* out);
void AppendChunkIndex(const ChunkIndex& r, std::vector<uint8_t>* out);
/// Computes and stores the attachment CRC (over all fields before it).
void AppendAttachment(const Attachment& r, std::vector<uint8_t>* out);
void AppendAttachmentIndex(const AttachmentIndex& r, std::vector<uint8_t>* out);
void AppendStatistics(const Statistics& r, std::vector<uint8_t>* out);
void AppendMetadata(const Metadata& r, std::vector<uint8_t>* out);
void AppendMetadataIndex(const MetadataIndex& r, std::vector<uint8_t>* out);
void AppendSummaryOffset(const SummaryOffset& r, std::vector<uint8_t>* out);
void AppendDataEnd(const DataEnd& r, std::vector<uint8_t>* out);

// Content parsers. Unknown trailing fields (a newer minor version) are ignored, as the spec asks.
Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, Header* out);
Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, Footer* out);
Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, Schema* out);
Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, Channel* out);
Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, Message* out);
Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, Chunk* out);
Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, MessageIndex* out);
Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, ChunkIndex* out);
/// Also verifies the attachment CRC when it is not 0.
Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, Attachment* out);
Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, AttachmentIndex* out);
Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, Statistics* out);
Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, Metadata* out);
Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, MetadataIndex* out);
Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, SummaryOffset* out);
Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, DataEnd* out);

/// Size of the fixed part of a Chunk record's content before `compression` (times, size, crc).
inline constexpr uint64_t kChunkFixedPrefix = 8 + 8 + 8 + 4;

/// "offset N: " prefix used by every format error.
std::string AtOffset(ByteOffset offset);

}  // namespace h2r::mcap
