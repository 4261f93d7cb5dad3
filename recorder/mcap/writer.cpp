#include "writer.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "codec.h"

namespace h2r::mcap {
namespace {

Status ErrnoStatus(const std::string& what, const std::string& path) {
  return Status(StatusCode::kIoError, what + " " + path + ": " + std::strerror(errno));
}

}  // namespace

Result<std::unique_ptr<Writer>> Writer::Open(const std::string& path,
                                             const WriterOptions& options) {
  if (options.chunked && options.chunk_size == 0) {
    return Status(StatusCode::kInvalidArgument, "WriterOptions.chunk_size must be > 0");
  }
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return ErrnoStatus("cannot create", path);
  std::unique_ptr<Writer> writer(new Writer(fd, path, options));
  // Magic and Header open the data section.
  std::vector<uint8_t> bytes(std::begin(kMagic), std::end(kMagic));
  AppendHeader({options.profile, options.library}, &bytes);
  Status s = writer->WriteBytes(bytes);
  if (!s.ok()) return s;
  return writer;
}

Writer::Writer(int fd, std::string path, const WriterOptions& options)
    : fd_(fd),
      path_(std::move(path)),
      options_(options),
      compressor_(options.chunked ? options.compression : Compression::kNone,
                  options.compression_level) {}

Writer::~Writer() {
  if (fd_ >= 0) Close().IgnoreError();
}

Status Writer::CheckOpen() const {
  if (fd_ < 0) return Status(StatusCode::kNotOpen, "writer for " + path_ + " is closed");
  return Status::Ok();
}

Status Writer::WriteBytes(std::span<const uint8_t> bytes, std::optional<uint32_t> known_crc) {
  if (in_data_section_) {
    if (known_crc) {
      data_crc_.Append(*known_crc, bytes.size());
    } else {
      data_crc_.Update(bytes);
    }
  }
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      return ErrnoStatus("cannot write", path_);
    }
    done += static_cast<size_t>(n);
  }
  file_offset_ += bytes.size();
  stats_.bytes_written += bytes.size();
  return Status::Ok();
}

Result<SchemaId> Writer::AddSchema(std::string_view name, std::string_view encoding,
                                   std::string_view data) {
  return AddSchema(
      name, encoding,
      std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(data.data()), data.size()));
}

Result<SchemaId> Writer::AddSchema(std::string_view name, std::string_view encoding,
                                   std::span<const uint8_t> data) {
  if (Status s = CheckOpen(); !s.ok()) return s;
  for (const auto& [id, existing] : schemas_) {
    if (existing.name == name && existing.encoding == encoding &&
        std::equal(existing.data.begin(), existing.data.end(), data.begin(), data.end())) {
      return id;
    }
  }
  const uint32_t next = schemas_.empty() ? 1u : schemas_.rbegin()->first + 1u;
  if (next > 0xFFFF) {
    return Status(StatusCode::kInvalidArgument, "too many schemas (65535 at most)");
  }
  return AddSchema(static_cast<SchemaId>(next), name, encoding, data);
}

Result<SchemaId> Writer::AddSchema(SchemaId id, std::string_view name, std::string_view encoding,
                                   std::span<const uint8_t> data) {
  if (Status s = CheckOpen(); !s.ok()) return s;
  if (id == 0) return Status(StatusCode::kInvalidArgument, "AddSchema: schema id 0 is reserved");
  if (data.size() > 0xFFFFFFFFull) {
    return Status(StatusCode::kInvalidArgument, "schema data exceeds 4 GiB");
  }
  if (auto it = schemas_.find(id); it != schemas_.end()) {
    const Schema& existing = it->second;
    if (existing.name == name && existing.encoding == encoding &&
        std::equal(existing.data.begin(), existing.data.end(), data.begin(), data.end())) {
      return id;
    }
    return Status(StatusCode::kInvalidArgument,
                  "AddSchema: schema id " + std::to_string(id) + " is taken by another schema");
  }
  Schema schema{id, std::string(name), std::string(encoding),
                std::vector<uint8_t>(data.begin(), data.end())};
  scratch_.clear();
  AppendSchema(schema, &scratch_);
  if (Status s = WriteBytes(scratch_); !s.ok()) return s;
  schemas_.emplace(id, std::move(schema));
  return id;
}

Result<ChannelId> Writer::AddChannel(SchemaId schema_id, std::string_view topic,
                                     std::string_view message_encoding,
                                     const KeyValueMap& metadata) {
  if (Status s = CheckOpen(); !s.ok()) return s;
  const uint32_t next = channels_.empty() ? 0u : channels_.rbegin()->first + 1u;
  if (next > 0xFFFF) {
    return Status(StatusCode::kInvalidArgument, "too many channels (65536 at most)");
  }
  return AddChannel(static_cast<ChannelId>(next), schema_id, topic, message_encoding, metadata);
}

Result<ChannelId> Writer::AddChannel(ChannelId id, SchemaId schema_id, std::string_view topic,
                                     std::string_view message_encoding,
                                     const KeyValueMap& metadata) {
  if (Status s = CheckOpen(); !s.ok()) return s;
  if (schema_id != 0 && !schemas_.contains(schema_id)) {
    return Status(
        StatusCode::kInvalidArgument,
        "AddChannel(" + std::string(topic) + "): unknown schema id " + std::to_string(schema_id));
  }
  Channel channel{id, schema_id, std::string(topic), std::string(message_encoding), metadata};
  if (auto it = channels_.find(id); it != channels_.end()) {
    const Channel& e = it->second;
    if (e.schema_id == schema_id && e.topic == topic && e.message_encoding == message_encoding &&
        e.metadata == metadata) {
      return id;
    }
    return Status(StatusCode::kInvalidArgument,
                  "AddChannel(" + std::string(topic) + "): channel id " + std::to_string(id) +
                      " is taken by " + e.topic);
  }
  scratch_.clear();
  AppendChannel(channel, &scratch_);
  if (Status s = WriteBytes(scratch_); !s.ok()) return s;
  channels_.emplace(id, std::move(channel));
  return id;
}

Status Writer::Write(const Message& message) {
  if (Status s = CheckOpen(); !s.ok()) return s;
  if (!channels_.contains(message.channel_id)) {
    return Status(StatusCode::kInvalidArgument,
                  "Write: unknown channel id " + std::to_string(message.channel_id));
  }
  // Statistics cover every message, chunked or not.
  CountMessage(message);

  if (!options_.chunked) {
    scratch_.clear();
    AppendMessage(message, &scratch_);
    return WriteBytes(scratch_);
  }
  return AppendToChunk(message);
}

Status Writer::WriteUnchunked(const Message& message) {
  if (Status s = CheckOpen(); !s.ok()) return s;
  if (!channels_.contains(message.channel_id)) {
    return Status(StatusCode::kInvalidArgument,
                  "WriteUnchunked: unknown channel id " + std::to_string(message.channel_id));
  }
  // The open chunk goes first, so the file keeps the order of the calls.
  if (Status s = FlushChunk(); !s.ok()) return s;
  CountMessage(message);
  scratch_.clear();
  AppendMessage(message, &scratch_);
  return WriteBytes(scratch_);
}

void Writer::CountMessage(const Message& message) {
  if (statistics_.message_count == 0 || message.log_time < statistics_.message_start_time) {
    statistics_.message_start_time = message.log_time;
  }
  statistics_.message_end_time = std::max(statistics_.message_end_time, message.log_time);
  ++statistics_.message_count;
  ++statistics_.channel_message_counts[message.channel_id];
  ++stats_.messages;
}

Status Writer::AppendToChunk(const Message& message) {
  // Chunked: append to the open chunk and index the record's offset inside it.
  if (chunk_messages_ == 0 || message.log_time < chunk_start_) chunk_start_ = message.log_time;
  chunk_end_ = chunk_messages_ == 0 ? message.log_time : std::max(chunk_end_, message.log_time);
  chunk_index_[message.channel_id].push_back({message.log_time, chunk_.size()});
  AppendMessage(message, &chunk_);
  ++chunk_messages_;
  if (chunk_.size() >= options_.chunk_size) return FlushChunk();
  return Status::Ok();
}

Status Writer::FlushChunk() {
  if (chunk_.empty()) return Status::Ok();
  // Compress (uncompressed chunks are written from the buffer as is), then write the Chunk
  // record and its Message Index records back to back.
  Status s;
  std::span<const uint8_t> records = chunk_;
  const Compression compression =
      compress_chunks_ ? compressor_.compression() : Compression::kNone;
  if (compression != Compression::kNone) {
    if (s = compressor_.Compress(chunk_, &compressed_); !s.ok()) return s;
    records = compressed_;
  } else if (compressor_.compression() != Compression::kNone) {
    ++stats_.stored_chunks;
  }
  Chunk chunk;
  chunk.message_start_time = chunk_start_;
  chunk.message_end_time = chunk_end_;
  chunk.uncompressed_size = chunk_.size();
  chunk.uncompressed_crc = Crc32::Of(chunk_);
  chunk.compression = CompressionString(compression);

  ChunkIndex index;
  index.message_start_time = chunk_start_;
  index.message_end_time = chunk_end_;
  index.chunk_start_offset = file_offset_;
  index.compression = chunk.compression;
  index.compressed_size = records.size();
  index.uncompressed_size = chunk_.size();

  scratch_.clear();
  AppendChunkPrefix(chunk, records.size(), &scratch_);
  index.chunk_length = scratch_.size() + records.size();
  if (s = WriteBytes(scratch_); !s.ok()) return s;
  // Stored records are the chunk's own bytes: the data section's CRC takes their CRC instead of
  // reading 230 KB per image a second time.
  const bool stored = compression == Compression::kNone;
  if (s = WriteBytes(records, stored ? std::optional<uint32_t>(chunk.uncompressed_crc)
                                     : std::nullopt);
      !s.ok()) {
    return s;
  }

  scratch_.clear();
  for (auto& [channel, entries] : chunk_index_) {
    index.message_index_offsets[channel] = file_offset_ + scratch_.size();
    AppendMessageIndex({channel, std::move(entries)}, &scratch_);
  }
  index.message_index_length = scratch_.size();
  if (s = WriteBytes(scratch_); !s.ok()) return s;
  if (options_.fsync_chunks && ::fsync(fd_) != 0) return ErrnoStatus("cannot fsync", path_);

  chunk_indexes_.push_back(std::move(index));
  ++statistics_.chunk_count;
  ++stats_.chunks;
  stats_.uncompressed_bytes += chunk_.size();
  chunk_.clear();
  chunk_index_.clear();
  chunk_messages_ = 0;
  return Status::Ok();
}

Status Writer::Flush() {
  if (Status s = CheckOpen(); !s.ok()) return s;
  return FlushChunk();
}

Status Writer::WriteMetadata(std::string_view name, const KeyValueMap& metadata) {
  if (Status s = CheckOpen(); !s.ok()) return s;
  scratch_.clear();
  AppendMetadata({std::string(name), metadata}, &scratch_);
  metadata_indexes_.push_back({file_offset_, scratch_.size(), std::string(name)});
  ++statistics_.metadata_count;
  return WriteBytes(scratch_);
}

Status Writer::WriteAttachment(std::string_view name, std::string_view media_type,
                               Timestamp log_time, Timestamp create_time,
                               std::span<const uint8_t> data) {
  if (Status s = CheckOpen(); !s.ok()) return s;
  Attachment attachment{log_time, create_time, std::string(name), std::string(media_type), data, 0};
  std::vector<uint8_t> bytes;
  AppendAttachment(attachment, &bytes);
  attachment_indexes_.push_back({file_offset_, bytes.size(), log_time, create_time, data.size(),
                                 std::string(name), std::string(media_type)});
  ++statistics_.attachment_count;
  return WriteBytes(bytes);
}

Status Writer::Close() {
  if (Status s = CheckOpen(); !s.ok()) return s;
  Status s = FlushChunk();
  // Data End carries the CRC of every byte before it, leading magic included.
  std::vector<uint8_t> bytes;
  if (s.ok()) {
    AppendDataEnd({data_crc_.Final()}, &bytes);
    s = WriteBytes(bytes);
  }
  in_data_section_ = false;

  // Summary: one group per opcode, then one Summary Offset per group, then the Footer.
  const ByteOffset summary_start = file_offset_;
  std::vector<uint8_t> summary;
  std::vector<SummaryOffset> offsets;
  auto group = [&](Opcode opcode, auto&& append_all) {
    const size_t start = summary.size();
    append_all();
    if (summary.size() > start) {
      offsets.push_back({opcode, summary_start + start, summary.size() - start});
    }
  };
  group(Opcode::kSchema, [&] {
    for (const auto& [id, x] : schemas_) AppendSchema(x, &summary);
  });
  group(Opcode::kChannel, [&] {
    for (const auto& [id, x] : channels_) AppendChannel(x, &summary);
  });
  statistics_.schema_count = static_cast<uint16_t>(schemas_.size());
  statistics_.channel_count = static_cast<uint32_t>(channels_.size());
  group(Opcode::kStatistics, [&] { AppendStatistics(statistics_, &summary); });
  group(Opcode::kChunkIndex, [&] {
    for (const ChunkIndex& x : chunk_indexes_) AppendChunkIndex(x, &summary);
  });
  group(Opcode::kAttachmentIndex, [&] {
    for (const AttachmentIndex& x : attachment_indexes_) AppendAttachmentIndex(x, &summary);
  });
  group(Opcode::kMetadataIndex, [&] {
    for (const MetadataIndex& x : metadata_indexes_) AppendMetadataIndex(x, &summary);
  });
  const ByteOffset summary_offset_start = summary_start + summary.size();
  for (const SummaryOffset& x : offsets) AppendSummaryOffset(x, &summary);

  // The summary CRC covers the summary, the offsets and the footer up to summary_offset_start.
  Footer footer{summary_start, summary_offset_start, 0};
  std::vector<uint8_t> footer_bytes;
  AppendFooter(footer, &footer_bytes);
  Crc32 crc;
  crc.Update(summary);
  crc.Update(footer_bytes.data(), footer_bytes.size() - 4);
  footer.summary_crc = crc.Final();
  footer_bytes.clear();
  AppendFooter(footer, &footer_bytes);
  summary.insert(summary.end(), footer_bytes.begin(), footer_bytes.end());
  summary.insert(summary.end(), std::begin(kMagic), std::end(kMagic));
  if (s.ok()) s = WriteBytes(summary);

  if (s.ok() && options_.fsync_chunks && ::fsync(fd_) != 0) s = ErrnoStatus("cannot fsync", path_);
  if (::close(fd_) != 0 && s.ok()) s = ErrnoStatus("cannot close", path_);
  fd_ = -1;
  return s;
}

}  // namespace h2r::mcap
