#include "codec.h"

#include <cstring>

#include "crc32.h"

namespace h2r::mcap {

std::string AtOffset(ByteOffset offset) { return "offset " + std::to_string(offset) + ": "; }

const char* Name(Opcode opcode) {
  switch (opcode) {
    case Opcode::kHeader:
      return "Header";
    case Opcode::kFooter:
      return "Footer";
    case Opcode::kSchema:
      return "Schema";
    case Opcode::kChannel:
      return "Channel";
    case Opcode::kMessage:
      return "Message";
    case Opcode::kChunk:
      return "Chunk";
    case Opcode::kMessageIndex:
      return "MessageIndex";
    case Opcode::kChunkIndex:
      return "ChunkIndex";
    case Opcode::kAttachment:
      return "Attachment";
    case Opcode::kAttachmentIndex:
      return "AttachmentIndex";
    case Opcode::kStatistics:
      return "Statistics";
    case Opcode::kMetadata:
      return "Metadata";
    case Opcode::kMetadataIndex:
      return "MetadataIndex";
    case Opcode::kSummaryOffset:
      return "SummaryOffset";
    case Opcode::kDataEnd:
      return "DataEnd";
  }
  return "Unknown";
}

const char* CompressionString(Compression compression) {
  switch (compression) {
    case Compression::kNone:
      return "";
    case Compression::kLz4:
      return "lz4";
    case Compression::kZstd:
      return "zstd";
  }
  return "";
}

// ---- ByteWriter -------------------------------------------------------------------------------

void ByteWriter::Raw(const void* data, size_t size) {
  const auto* p = static_cast<const uint8_t*>(data);
  out_->insert(out_->end(), p, p + size);
}

void ByteWriter::String(std::string_view s) {
  U32(static_cast<uint32_t>(s.size()));
  Raw(s.data(), s.size());
}

void ByteWriter::Bytes32(std::span<const uint8_t> b) {
  U32(static_cast<uint32_t>(b.size()));
  Raw(b.data(), b.size());
}

void ByteWriter::Bytes64(std::span<const uint8_t> b) {
  U64(b.size());
  Raw(b.data(), b.size());
}

void ByteWriter::StringMap(const KeyValueMap& map) {
  // The byte length prefix is patched once the entries are written.
  const size_t length_at = out_->size();
  U32(0);
  for (const auto& [key, value] : map) {
    String(key);
    String(value);
  }
  const auto length = static_cast<uint32_t>(out_->size() - length_at - 4);
  std::memcpy(out_->data() + length_at, &length, 4);
}

size_t ByteWriter::BeginRecord(Opcode opcode) {
  U8(static_cast<uint8_t>(opcode));
  const size_t position = out_->size();
  U64(0);
  return position;
}

void ByteWriter::EndRecord(size_t position) {
  const uint64_t length = out_->size() - position - 8;
  std::memcpy(out_->data() + position, &length, 8);
}

// ---- FieldReader ------------------------------------------------------------------------------

FieldReader::FieldReader(std::span<const uint8_t> content, ByteOffset content_offset,
                         const char* record)
    : bytes_(content), base_(content_offset), record_(record) {}

void FieldReader::Fail(StatusCode code, const char* field, const std::string& what) {
  if (!status_.ok()) return;
  status_ = Status(code, AtOffset(offset()) + record_ + "." + field + ": " + what);
  pos_ = bytes_.size();
}

bool FieldReader::Need(uint64_t size, const char* field) {
  if (!status_.ok()) return false;
  if (size > remaining()) {
    Fail(StatusCode::kTruncated, field,
         "needs " + std::to_string(size) + " bytes but only " + std::to_string(remaining()) +
             " remain in the record");
    return false;
  }
  return true;
}

uint8_t FieldReader::U8(const char* field) {
  if (!Need(1, field)) return 0;
  return bytes_[pos_++];
}

uint16_t FieldReader::U16(const char* field) {
  uint16_t v = 0;
  if (Need(2, field)) std::memcpy(&v, bytes_.data() + pos_, 2), pos_ += 2;
  return v;
}

uint32_t FieldReader::U32(const char* field) {
  uint32_t v = 0;
  if (Need(4, field)) std::memcpy(&v, bytes_.data() + pos_, 4), pos_ += 4;
  return v;
}

uint64_t FieldReader::U64(const char* field) {
  uint64_t v = 0;
  if (Need(8, field)) std::memcpy(&v, bytes_.data() + pos_, 8), pos_ += 8;
  return v;
}

std::span<const uint8_t> FieldReader::Take(uint64_t size, const char* field) {
  if (!Need(size, field)) return {};
  auto out = bytes_.subspan(pos_, size);
  pos_ += size;
  return out;
}

std::string FieldReader::String(const char* field) {
  const uint32_t size = U32(field);
  auto b = Take(size, field);
  return std::string(reinterpret_cast<const char*>(b.data()), b.size());
}

std::vector<uint8_t> FieldReader::Bytes32(const char* field) {
  const uint32_t size = U32(field);
  auto b = Take(size, field);
  return std::vector<uint8_t>(b.begin(), b.end());
}

std::span<const uint8_t> FieldReader::Bytes64(const char* field) {
  const uint64_t size = U64(field);
  return Take(size, field);
}

KeyValueMap FieldReader::StringMap(const char* field) {
  KeyValueMap map;
  const uint32_t size = U32(field);
  const ByteOffset map_offset = offset();
  auto b = Take(size, field);
  if (!ok()) return map;
  FieldReader entries(b, map_offset, record_);
  while (entries.ok() && entries.remaining() > 0) {
    std::string key = entries.String(field);
    std::string value = entries.String(field);
    if (entries.ok()) map.insert_or_assign(std::move(key), std::move(value));
  }
  if (!entries.ok()) status_ = entries.status();
  return map;
}

std::span<const uint8_t> FieldReader::Rest() { return Take(remaining(), "data"); }

// ---- Append -----------------------------------------------------------------------------------

void AppendHeader(const Header& r, std::vector<uint8_t>* out) {
  ByteWriter w(out);
  const size_t at = w.BeginRecord(Opcode::kHeader);
  w.String(r.profile);
  w.String(r.library);
  w.EndRecord(at);
}

void AppendFooter(const Footer& r, std::vector<uint8_t>* out) {
  ByteWriter w(out);
  const size_t at = w.BeginRecord(Opcode::kFooter);
  w.U64(r.summary_start);
  w.U64(r.summary_offset_start);
  w.U32(r.summary_crc);
  w.EndRecord(at);
}

void AppendSchema(const Schema& r, std::vector<uint8_t>* out) {
  ByteWriter w(out);
  const size_t at = w.BeginRecord(Opcode::kSchema);
  w.U16(r.id);
  w.String(r.name);
  w.String(r.encoding);
  w.Bytes32(r.data);
  w.EndRecord(at);
}

void AppendChannel(const Channel& r, std::vector<uint8_t>* out) {
  ByteWriter w(out);
  const size_t at = w.BeginRecord(Opcode::kChannel);
  w.U16(r.id);
  w.U16(r.schema_id);
  w.String(r.topic);
  w.String(r.message_encoding);
  w.StringMap(r.metadata);
  w.EndRecord(at);
}

void AppendMessage(const Message& r, std::vector<uint8_t>* out) {
  ByteWriter w(out);
  w.U8(static_cast<uint8_t>(Opcode::kMessage));
  w.U64(2 + 4 + 8 + 8 + r.data.size());
  w.U16(r.channel_id);
  w.U32(r.sequence);
  w.U64(r.log_time);
  w.U64(r.publish_time);
  w.Raw(r.data.data(), r.data.size());
}

void AppendChunkPrefix(const Chunk& r, uint64_t compressed_size, std::vector<uint8_t>* out) {
  ByteWriter w(out);
  w.U8(static_cast<uint8_t>(Opcode::kChunk));
  w.U64(kChunkFixedPrefix + 4 + r.compression.size() + 8 + compressed_size);
  w.U64(r.message_start_time);
  w.U64(r.message_end_time);
  w.U64(r.uncompressed_size);
  w.U32(r.uncompressed_crc);
  w.String(r.compression);
  w.U64(compressed_size);
}

void AppendMessageIndex(const MessageIndex& r, std::vector<uint8_t>* out) {
  ByteWriter w(out);
  const size_t at = w.BeginRecord(Opcode::kMessageIndex);
  w.U16(r.channel_id);
  w.U32(static_cast<uint32_t>(r.records.size() * 16));
  for (const auto& e : r.records) {
    w.U64(e.log_time);
    w.U64(e.offset);
  }
  w.EndRecord(at);
}

void AppendChunkIndex(const ChunkIndex& r, std::vector<uint8_t>* out) {
  ByteWriter w(out);
  const size_t at = w.BeginRecord(Opcode::kChunkIndex);
  w.U64(r.message_start_time);
  w.U64(r.message_end_time);
  w.U64(r.chunk_start_offset);
  w.U64(r.chunk_length);
  w.U32(static_cast<uint32_t>(r.message_index_offsets.size() * 10));
  for (const auto& [channel, offset] : r.message_index_offsets) {
    w.U16(channel);
    w.U64(offset);
  }
  w.U64(r.message_index_length);
  w.String(r.compression);
  w.U64(r.compressed_size);
  w.U64(r.uncompressed_size);
  w.EndRecord(at);
}

void AppendAttachment(const Attachment& r, std::vector<uint8_t>* out) {
  ByteWriter w(out);
  const size_t at = w.BeginRecord(Opcode::kAttachment);
  const size_t fields_start = out->size();
  w.U64(r.log_time);
  w.U64(r.create_time);
  w.String(r.name);
  w.String(r.media_type);
  w.Bytes64(r.data);
  w.U32(Crc32::Of(out->data() + fields_start, out->size() - fields_start));
  w.EndRecord(at);
}

void AppendAttachmentIndex(const AttachmentIndex& r, std::vector<uint8_t>* out) {
  ByteWriter w(out);
  const size_t at = w.BeginRecord(Opcode::kAttachmentIndex);
  w.U64(r.offset);
  w.U64(r.length);
  w.U64(r.log_time);
  w.U64(r.create_time);
  w.U64(r.data_size);
  w.String(r.name);
  w.String(r.media_type);
  w.EndRecord(at);
}

void AppendStatistics(const Statistics& r, std::vector<uint8_t>* out) {
  ByteWriter w(out);
  const size_t at = w.BeginRecord(Opcode::kStatistics);
  w.U64(r.message_count);
  w.U16(r.schema_count);
  w.U32(r.channel_count);
  w.U32(r.attachment_count);
  w.U32(r.metadata_count);
  w.U32(r.chunk_count);
  w.U64(r.message_start_time);
  w.U64(r.message_end_time);
  w.U32(static_cast<uint32_t>(r.channel_message_counts.size() * 10));
  for (const auto& [channel, count] : r.channel_message_counts) {
    w.U16(channel);
    w.U64(count);
  }
  w.EndRecord(at);
}

void AppendMetadata(const Metadata& r, std::vector<uint8_t>* out) {
  ByteWriter w(out);
  const size_t at = w.BeginRecord(Opcode::kMetadata);
  w.String(r.name);
  w.StringMap(r.metadata);
  w.EndRecord(at);
}

void AppendMetadataIndex(const MetadataIndex& r, std::vector<uint8_t>* out) {
  ByteWriter w(out);
  const size_t at = w.BeginRecord(Opcode::kMetadataIndex);
  w.U64(r.offset);
  w.U64(r.length);
  w.String(r.name);
  w.EndRecord(at);
}

void AppendSummaryOffset(const SummaryOffset& r, std::vector<uint8_t>* out) {
  ByteWriter w(out);
  const size_t at = w.BeginRecord(Opcode::kSummaryOffset);
  w.U8(static_cast<uint8_t>(r.group_opcode));
  w.U64(r.group_start);
  w.U64(r.group_length);
  w.EndRecord(at);
}

void AppendDataEnd(const DataEnd& r, std::vector<uint8_t>* out) {
  ByteWriter w(out);
  const size_t at = w.BeginRecord(Opcode::kDataEnd);
  w.U32(r.data_section_crc);
  w.EndRecord(at);
}

// ---- Parse ------------------------------------------------------------------------------------

Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, Header* out) {
  FieldReader r(content, content_offset, "Header");
  out->profile = r.String("profile");
  out->library = r.String("library");
  return r.status();
}

Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, Footer* out) {
  FieldReader r(content, content_offset, "Footer");
  out->summary_start = r.U64("summary_start");
  out->summary_offset_start = r.U64("summary_offset_start");
  out->summary_crc = r.U32("summary_crc");
  return r.status();
}

Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, Schema* out) {
  FieldReader r(content, content_offset, "Schema");
  out->id = r.U16("id");
  out->name = r.String("name");
  out->encoding = r.String("encoding");
  out->data = r.Bytes32("data");
  return r.status();
}

Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, Channel* out) {
  FieldReader r(content, content_offset, "Channel");
  out->id = r.U16("id");
  out->schema_id = r.U16("schema_id");
  out->topic = r.String("topic");
  out->message_encoding = r.String("message_encoding");
  out->metadata = r.StringMap("metadata");
  return r.status();
}

Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, Message* out) {
  FieldReader r(content, content_offset, "Message");
  out->channel_id = r.U16("channel_id");
  out->sequence = r.U32("sequence");
  out->log_time = r.U64("log_time");
  out->publish_time = r.U64("publish_time");
  out->data = r.Rest();
  return r.status();
}

Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, Chunk* out) {
  FieldReader r(content, content_offset, "Chunk");
  out->message_start_time = r.U64("message_start_time");
  out->message_end_time = r.U64("message_end_time");
  out->uncompressed_size = r.U64("uncompressed_size");
  out->uncompressed_crc = r.U32("uncompressed_crc");
  out->compression = r.String("compression");
  out->records = r.Bytes64("records");
  return r.status();
}

Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, MessageIndex* out) {
  FieldReader r(content, content_offset, "MessageIndex");
  out->channel_id = r.U16("channel_id");
  const uint32_t size = r.U32("records");
  if (r.ok() && size % 16 != 0) {
    r.Fail(StatusCode::kMalformed, "records",
           "byte length " + std::to_string(size) + " is not a multiple of 16");
  }
  auto b = r.Take(size, "records");
  out->records.clear();
  if (!r.ok()) return r.status();
  out->records.reserve(size / 16);
  for (size_t i = 0; i + 16 <= b.size(); i += 16) {
    MessageIndexEntry e;
    std::memcpy(&e.log_time, b.data() + i, 8);
    std::memcpy(&e.offset, b.data() + i + 8, 8);
    out->records.push_back(e);
  }
  return r.status();
}

Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, ChunkIndex* out) {
  FieldReader r(content, content_offset, "ChunkIndex");
  out->message_start_time = r.U64("message_start_time");
  out->message_end_time = r.U64("message_end_time");
  out->chunk_start_offset = r.U64("chunk_start_offset");
  out->chunk_length = r.U64("chunk_length");
  const uint32_t size = r.U32("message_index_offsets");
  if (r.ok() && size % 10 != 0) {
    r.Fail(StatusCode::kMalformed, "message_index_offsets",
           "byte length " + std::to_string(size) + " is not a multiple of 10");
  }
  auto b = r.Take(size, "message_index_offsets");
  out->message_index_offsets.clear();
  for (size_t i = 0; r.ok() && i + 10 <= b.size(); i += 10) {
    ChannelId channel;
    ByteOffset offset;
    std::memcpy(&channel, b.data() + i, 2);
    std::memcpy(&offset, b.data() + i + 2, 8);
    out->message_index_offsets[channel] = offset;
  }
  out->message_index_length = r.U64("message_index_length");
  out->compression = r.String("compression");
  out->compressed_size = r.U64("compressed_size");
  out->uncompressed_size = r.U64("uncompressed_size");
  return r.status();
}

Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, Attachment* out) {
  FieldReader r(content, content_offset, "Attachment");
  out->log_time = r.U64("log_time");
  out->create_time = r.U64("create_time");
  out->name = r.String("name");
  out->media_type = r.String("media_type");
  out->data = r.Bytes64("data");
  const uint64_t covered = r.offset() - content_offset;
  out->crc = r.U32("crc");
  if (r.ok() && out->crc != 0) {
    const uint32_t computed = Crc32::Of(content.data(), covered);
    if (computed != out->crc) {
      return Status(StatusCode::kCrcMismatch, AtOffset(content_offset) + "Attachment '" +
                                                  out->name + "' CRC " + std::to_string(computed) +
                                                  " does not match stored " +
                                                  std::to_string(out->crc));
    }
  }
  return r.status();
}

Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, AttachmentIndex* out) {
  FieldReader r(content, content_offset, "AttachmentIndex");
  out->offset = r.U64("offset");
  out->length = r.U64("length");
  out->log_time = r.U64("log_time");
  out->create_time = r.U64("create_time");
  out->data_size = r.U64("data_size");
  out->name = r.String("name");
  out->media_type = r.String("media_type");
  return r.status();
}

Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, Statistics* out) {
  FieldReader r(content, content_offset, "Statistics");
  out->message_count = r.U64("message_count");
  out->schema_count = r.U16("schema_count");
  out->channel_count = r.U32("channel_count");
  out->attachment_count = r.U32("attachment_count");
  out->metadata_count = r.U32("metadata_count");
  out->chunk_count = r.U32("chunk_count");
  out->message_start_time = r.U64("message_start_time");
  out->message_end_time = r.U64("message_end_time");
  const uint32_t size = r.U32("channel_message_counts");
  if (r.ok() && size % 10 != 0) {
    r.Fail(StatusCode::kMalformed, "channel_message_counts",
           "byte length " + std::to_string(size) + " is not a multiple of 10");
  }
  auto b = r.Take(size, "channel_message_counts");
  out->channel_message_counts.clear();
  for (size_t i = 0; r.ok() && i + 10 <= b.size(); i += 10) {
    ChannelId channel;
    uint64_t count;
    std::memcpy(&channel, b.data() + i, 2);
    std::memcpy(&count, b.data() + i + 2, 8);
    out->channel_message_counts[channel] = count;
  }
  return r.status();
}

Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, Metadata* out) {
  FieldReader r(content, content_offset, "Metadata");
  out->name = r.String("name");
  out->metadata = r.StringMap("metadata");
  return r.status();
}

Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, MetadataIndex* out) {
  FieldReader r(content, content_offset, "MetadataIndex");
  out->offset = r.U64("offset");
  out->length = r.U64("length");
  out->name = r.String("name");
  return r.status();
}

Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, SummaryOffset* out) {
  FieldReader r(content, content_offset, "SummaryOffset");
  out->group_opcode = static_cast<Opcode>(r.U8("group_opcode"));
  out->group_start = r.U64("group_start");
  out->group_length = r.U64("group_length");
  return r.status();
}

Status Parse(std::span<const uint8_t> content, ByteOffset content_offset, DataEnd* out) {
  FieldReader r(content, content_offset, "DataEnd");
  out->data_section_crc = r.U32("data_section_crc");
  return r.status();
}

}  // namespace h2r::mcap
