#include "reader.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <queue>
#include <set>

#include "codec.h"
#include "compression.h"
#include "crc32.h"

namespace h2r::mcap {

// ---- byte sources -----------------------------------------------------------------------------

class Reader::Source {
 public:
  virtual ~Source() = default;
  virtual uint64_t size() const = 0;
  /// Reads exactly `n` bytes at `offset` (the caller has checked offset + n <= size()).
  virtual Status Read(ByteOffset offset, uint64_t n, uint8_t* out) const = 0;
};

namespace {

class FileSource final : public Reader::Source {
 public:
  FileSource(int fd, uint64_t size, std::string path) : fd_(fd), size_(size), path_(path) {}
  ~FileSource() override { ::close(fd_); }
  uint64_t size() const override { return size_; }
  Status Read(ByteOffset offset, uint64_t n, uint8_t* out) const override {
    uint64_t done = 0;
    while (done < n) {
      const ssize_t r = ::pread(fd_, out + done, n - done, static_cast<off_t>(offset + done));
      if (r < 0 && errno == EINTR) continue;
      if (r < 0) {
        return Status(StatusCode::kIoError, AtOffset(offset + done) + "cannot read " + path_ +
                                                ": " + std::strerror(errno));
      }
      if (r == 0) {
        return Status(StatusCode::kTruncated,
                      AtOffset(offset + done) + path_ + " shrank while being read");
      }
      done += static_cast<uint64_t>(r);
    }
    return Status::Ok();
  }

 private:
  int fd_;
  uint64_t size_;
  std::string path_;
};

class BufferSource final : public Reader::Source {
 public:
  explicit BufferSource(std::span<const uint8_t> bytes) : bytes_(bytes) {}
  uint64_t size() const override { return bytes_.size(); }
  Status Read(ByteOffset offset, uint64_t n, uint8_t* out) const override {
    if (n > 0) std::memcpy(out, bytes_.data() + offset, n);
    return Status::Ok();
  }

 private:
  std::span<const uint8_t> bytes_;
};

struct RecordView {
  Opcode opcode;
  std::span<const uint8_t> content;
  ByteOffset offset;  // of the record's opcode byte
};

// Walks the records of an in-memory region (a chunk's records or the summary) with bounds
// checks; `base` is the region's offset, for errors. `where` names the region.
template <typename F>
Status ForEachRecordIn(std::span<const uint8_t> bytes, ByteOffset base, const char* where, F&& f) {
  uint64_t pos = 0;
  while (pos < bytes.size()) {
    if (bytes.size() - pos < kRecordPrefixSize) {
      return Status(StatusCode::kTruncated, AtOffset(base + pos) + where + ": " +
                                                std::to_string(bytes.size() - pos) +
                                                " trailing bytes are too few for a record prefix");
    }
    const auto opcode = static_cast<Opcode>(bytes[pos]);
    uint64_t length;
    std::memcpy(&length, bytes.data() + pos + 1, 8);
    if (length > bytes.size() - pos - kRecordPrefixSize) {
      return Status(StatusCode::kTruncated,
                    AtOffset(base + pos) + where + ": " + Name(opcode) + " record claims " +
                        std::to_string(length) + " content bytes but only " +
                        std::to_string(bytes.size() - pos - kRecordPrefixSize) + " remain");
    }
    Status s = f(RecordView{opcode, bytes.subspan(pos + kRecordPrefixSize, length), base + pos});
    if (!s.ok()) return s;
    pos += kRecordPrefixSize + length;
  }
  return Status::Ok();
}

std::string Hex(uint32_t v) {
  char buffer[16];
  std::snprintf(buffer, sizeof(buffer), "0x%08x", v);
  return buffer;
}

}  // namespace

// ---- opening ----------------------------------------------------------------------------------

Reader::Reader(std::unique_ptr<Source> source, const ReaderOptions& options)
    : source_(std::move(source)), options_(options) {}

Reader::~Reader() = default;

uint64_t Reader::file_size() const { return source_->size(); }

Result<std::unique_ptr<Reader>> Reader::Open(const std::string& path,
                                             const ReaderOptions& options) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    return Status(StatusCode::kIoError, "cannot open " + path + ": " + std::strerror(errno));
  }
  struct stat st;
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    return Status(StatusCode::kIoError, path + " is not a regular file");
  }
  std::unique_ptr<Reader> reader(new Reader(
      std::make_unique<FileSource>(fd, static_cast<uint64_t>(st.st_size), path), options));
  Status s = reader->Init();
  if (!s.ok()) return Status(s.code(), path + ": " + s.message());
  return reader;
}

Result<std::unique_ptr<Reader>> Reader::OpenBuffer(std::span<const uint8_t> bytes,
                                                   const ReaderOptions& options) {
  std::unique_ptr<Reader> reader(new Reader(std::make_unique<BufferSource>(bytes), options));
  Status s = reader->Init();
  if (!s.ok()) return s;
  return reader;
}

Status Reader::ReadRecordAt(ByteOffset offset, Opcode* opcode, std::vector<uint8_t>* content) {
  const uint64_t size = source_->size();
  if (offset > size || size - offset < kRecordPrefixSize) {
    return Status(StatusCode::kTruncated,
                  AtOffset(offset) + "a record prefix needs 9 bytes but the file ends at " +
                      std::to_string(size));
  }
  uint8_t prefix[kRecordPrefixSize];
  if (Status s = source_->Read(offset, kRecordPrefixSize, prefix); !s.ok()) return s;
  *opcode = static_cast<Opcode>(prefix[0]);
  uint64_t length;
  std::memcpy(&length, prefix + 1, 8);
  const uint64_t left = size - offset - kRecordPrefixSize;
  if (length > left) {
    return Status(StatusCode::kTruncated, AtOffset(offset) + Name(*opcode) + " record (opcode " +
                                              std::to_string(prefix[0]) + ") claims " +
                                              std::to_string(length) + " content bytes but only " +
                                              std::to_string(left) +
                                              " remain in the file (truncated?)");
  }
  content->resize(length);
  return source_->Read(offset + kRecordPrefixSize, length, content->data());
}

Status Reader::Init() {
  const uint64_t size = source_->size();
  if (size < sizeof(kMagic)) {
    return Status(StatusCode::kTruncated, AtOffset(0) + "the file has " + std::to_string(size) +
                                              " bytes, fewer than the 8-byte MCAP magic");
  }
  uint8_t magic[sizeof(kMagic)];
  if (Status s = source_->Read(0, sizeof(magic), magic); !s.ok()) return s;
  if (std::memcmp(magic, kMagic, sizeof(kMagic)) != 0) {
    return Status(StatusCode::kBadMagic, AtOffset(0) + "not an MCAP file (bad leading magic)");
  }
  Opcode opcode;
  std::vector<uint8_t> content;
  if (Status s = ReadRecordAt(sizeof(kMagic), &opcode, &content); !s.ok()) return s;
  if (opcode != Opcode::kHeader) {
    return Status(
        StatusCode::kMalformed,
        AtOffset(sizeof(kMagic)) + "the first record must be a Header, found " + Name(opcode));
  }
  if (Status s = Parse(content, sizeof(kMagic) + kRecordPrefixSize, &header_); !s.ok()) return s;
  data_start_ = sizeof(kMagic) + kRecordPrefixSize + content.size();

  summary_status_ = ReadSummary();
  // The scan finds messages outside chunks. Without a summary, or with one that does not repeat
  // everything (the spec lets a writer leave out any group), it also opens the chunks and takes
  // from the data section whatever the summary left out.
  scan_status_ = Scan(/*open_chunks=*/!SummaryIsComplete());
  return Status::Ok();
}

bool Reader::SummaryIsComplete() const {
  // Only Statistics say how much there is; without them nothing proves the groups are whole.
  if (!has_summary_ || !statistics_.has_value()) return false;
  const Statistics& st = *statistics_;
  return schemas_.size() >= st.schema_count && channels_.size() >= st.channel_count &&
         chunk_indexes_.size() >= st.chunk_count && metadata_.size() >= st.metadata_count &&
         attachment_indexes_.size() >= st.attachment_count;
}

Status Reader::ReadSummary() {
  // Footer (1 + 8 + 20 bytes) and the trailing magic close the file.
  constexpr uint64_t kFooterRecord = kRecordPrefixSize + 20;
  const uint64_t size = source_->size();
  if (size < data_start_ + kFooterRecord + sizeof(kMagic)) {
    return Status(StatusCode::kTruncated, AtOffset(size) + "no room for a Footer: no summary");
  }
  const ByteOffset footer_at = size - sizeof(kMagic) - kFooterRecord;
  uint8_t tail[kFooterRecord + sizeof(kMagic)];
  if (Status s = source_->Read(footer_at, sizeof(tail), tail); !s.ok()) return s;
  if (std::memcmp(tail + kFooterRecord, kMagic, sizeof(kMagic)) != 0) {
    return Status(StatusCode::kBadMagic,
                  AtOffset(footer_at + kFooterRecord) + "no trailing magic (file not closed?)");
  }
  uint64_t length;
  std::memcpy(&length, tail + 1, 8);
  if (tail[0] != static_cast<uint8_t>(Opcode::kFooter) || length != 20) {
    return Status(StatusCode::kMalformed, AtOffset(footer_at) +
                                              "no Footer record before the "
                                              "trailing magic");
  }
  Footer footer;
  if (Status s = Parse({tail + kRecordPrefixSize, 20}, footer_at + kRecordPrefixSize, &footer);
      !s.ok()) {
    return s;
  }
  if (footer.summary_start == 0) return Status::Ok();  // a valid file without a summary
  if (footer.summary_start < data_start_ || footer.summary_start > footer_at ||
      (footer.summary_offset_start != 0 && (footer.summary_offset_start < footer.summary_start ||
                                            footer.summary_offset_start > footer_at))) {
    return Status(StatusCode::kMalformed,
                  AtOffset(footer_at) + "Footer points outside the file (summary_start " +
                      std::to_string(footer.summary_start) + ", summary_offset_start " +
                      std::to_string(footer.summary_offset_start) + ")");
  }
  std::vector<uint8_t> summary(footer_at - footer.summary_start);
  if (Status s = source_->Read(footer.summary_start, summary.size(), summary.data()); !s.ok()) {
    return s;
  }
  if (options_.verify_crcs && footer.summary_crc != 0) {
    Crc32 crc;
    crc.Update(summary);
    crc.Update(tail, kRecordPrefixSize + 16);
    if (crc.Final() != footer.summary_crc) {
      return Status(StatusCode::kCrcMismatch,
                    AtOffset(footer.summary_start) + "summary CRC " + Hex(crc.Final()) +
                        " does not match the Footer's " + Hex(footer.summary_crc));
    }
  }
  // Parse the groups into temporaries; commit only when all of it is sound.
  std::map<SchemaId, Schema> schemas;
  std::map<ChannelId, Channel> channels;
  std::optional<Statistics> statistics;
  std::vector<ChunkIndex> chunks;
  std::vector<AttachmentIndex> attachments;
  std::vector<MetadataIndex> metadata_indexes;
  const uint64_t groups_end =
      (footer.summary_offset_start != 0 ? footer.summary_offset_start : footer_at) -
      footer.summary_start;
  Status s = ForEachRecordIn(
      std::span<const uint8_t>(summary).first(groups_end), footer.summary_start, "summary",
      [&](const RecordView& r) -> Status {
        const ByteOffset at = r.offset + kRecordPrefixSize;
        switch (r.opcode) {
          case Opcode::kSchema: {
            Schema x;
            if (Status e = Parse(r.content, at, &x); !e.ok()) return e;
            if (x.id != 0) schemas[x.id] = std::move(x);
            return Status::Ok();
          }
          case Opcode::kChannel: {
            Channel x;
            if (Status e = Parse(r.content, at, &x); !e.ok()) return e;
            channels[x.id] = std::move(x);
            return Status::Ok();
          }
          case Opcode::kStatistics: {
            Statistics x;
            if (Status e = Parse(r.content, at, &x); !e.ok()) return e;
            statistics = std::move(x);
            return Status::Ok();
          }
          case Opcode::kChunkIndex: {
            ChunkIndex x;
            if (Status e = Parse(r.content, at, &x); !e.ok()) return e;
            if (x.chunk_start_offset < data_start_ || x.chunk_length > size ||
                x.chunk_start_offset > footer.summary_start - x.chunk_length) {
              return Status(StatusCode::kMalformed,
                            AtOffset(r.offset) + "ChunkIndex points outside the data section");
            }
            chunks.push_back(std::move(x));
            return Status::Ok();
          }
          case Opcode::kAttachmentIndex: {
            AttachmentIndex x;
            if (Status e = Parse(r.content, at, &x); !e.ok()) return e;
            attachments.push_back(std::move(x));
            return Status::Ok();
          }
          case Opcode::kMetadataIndex: {
            MetadataIndex x;
            if (Status e = Parse(r.content, at, &x); !e.ok()) return e;
            metadata_indexes.push_back(std::move(x));
            return Status::Ok();
          }
          default:
            return Status::Ok();  // other records are allowed and ignored
        }
      });
  if (!s.ok()) return s;
  std::vector<Metadata> metadata;
  std::vector<ByteOffset> metadata_offsets;
  for (const MetadataIndex& index : metadata_indexes) {
    Opcode opcode;
    std::vector<uint8_t> content;
    if (Status e = ReadRecordAt(index.offset, &opcode, &content); !e.ok()) return e;
    if (opcode != Opcode::kMetadata) {
      return Status(StatusCode::kMalformed,
                    AtOffset(index.offset) + "MetadataIndex points at a " + Name(opcode));
    }
    Metadata m;
    if (Status e = Parse(content, index.offset + kRecordPrefixSize, &m); !e.ok()) return e;
    metadata.push_back(std::move(m));
    metadata_offsets.push_back(index.offset);
  }
  schemas_ = std::move(schemas);
  channels_ = std::move(channels);
  statistics_ = std::move(statistics);
  std::stable_sort(chunks.begin(), chunks.end(), [](const ChunkIndex& a, const ChunkIndex& b) {
    return a.chunk_start_offset < b.chunk_start_offset;
  });
  chunk_indexes_ = std::move(chunks);
  attachment_indexes_ = std::move(attachments);
  metadata_ = std::move(metadata);
  metadata_offsets_ = std::move(metadata_offsets);
  has_summary_ = true;
  return Status::Ok();
}

Status Reader::RegisterSchema(Schema schema, ByteOffset at) {
  if (schema.id == 0) return Status::Ok();  // invalid id: ignored, as the spec says
  auto [it, inserted] = schemas_.try_emplace(schema.id, schema);
  if (!inserted && (it->second.name != schema.name || it->second.encoding != schema.encoding ||
                    it->second.data != schema.data)) {
    return Status(StatusCode::kMalformed, AtOffset(at) + "Schema " + std::to_string(schema.id) +
                                              " differs from an earlier Schema with that id");
  }
  return Status::Ok();
}

Status Reader::RegisterChannel(Channel channel, ByteOffset at) {
  auto [it, inserted] = channels_.try_emplace(channel.id, channel);
  if (!inserted &&
      (it->second.topic != channel.topic || it->second.schema_id != channel.schema_id ||
       it->second.message_encoding != channel.message_encoding)) {
    return Status(StatusCode::kMalformed, AtOffset(at) + "Channel " + std::to_string(channel.id) +
                                              " differs from an earlier Channel with that id");
  }
  return Status::Ok();
}

Status Reader::DecodeChunk(const Chunk& chunk, ByteOffset at, std::vector<uint8_t>* out) {
  if (chunk.uncompressed_size > options_.max_chunk_size) {
    return Status(StatusCode::kTooLarge, AtOffset(at) + "chunk uncompressed_size " +
                                             std::to_string(chunk.uncompressed_size) +
                                             " exceeds the limit of " +
                                             std::to_string(options_.max_chunk_size) + " bytes");
  }
  if (chunk.compression.empty() && chunk.uncompressed_size != chunk.records.size()) {
    return Status(StatusCode::kMalformed, AtOffset(at) + "uncompressed chunk holds " +
                                              std::to_string(chunk.records.size()) +
                                              " bytes but uncompressed_size says " +
                                              std::to_string(chunk.uncompressed_size));
  }
  if (Status s =
          CheckUncompressedSize(chunk.compression, chunk.records, chunk.uncompressed_size, at);
      !s.ok()) {
    return s;
  }
  out->resize(chunk.uncompressed_size);
  if (Status s = Decompress(chunk.compression, chunk.records, *out, at); !s.ok()) return s;
  if (options_.verify_crcs && chunk.uncompressed_crc != 0) {
    const uint32_t crc = Crc32::Of(*out);
    if (crc != chunk.uncompressed_crc) {
      return Status(StatusCode::kCrcMismatch, AtOffset(at) + "chunk CRC " + Hex(crc) +
                                                  " does not match the stored " +
                                                  Hex(chunk.uncompressed_crc));
    }
  }
  return Status::Ok();
}

Status Reader::ReadChunk(const ChunkIndex& index, std::vector<uint8_t>* out) {
  Opcode opcode;
  std::vector<uint8_t> content;
  if (Status s = ReadRecordAt(index.chunk_start_offset, &opcode, &content); !s.ok()) return s;
  if (opcode != Opcode::kChunk) {
    return Status(StatusCode::kMalformed,
                  AtOffset(index.chunk_start_offset) + "ChunkIndex points at a " + Name(opcode));
  }
  Chunk chunk;
  const ByteOffset at = index.chunk_start_offset;
  if (Status s = Parse(content, at + kRecordPrefixSize, &chunk); !s.ok()) return s;
  return DecodeChunk(chunk, at, out);
}

Status Reader::Scan(bool open_chunks) {
  // Walks the data section record by record. With open_chunks (no summary, or one that leaves
  // groups out) it rebuilds schemas, channels, chunk indexes, statistics, metadata and
  // attachment indexes, adding to what the summary gave (what the summary has is kept, what it
  // repeats is not added twice); otherwise it only notes loose messages.
  Statistics stats;
  std::set<ByteOffset> known_chunks, known_metadata, known_attachments;
  for (const ChunkIndex& c : chunk_indexes_) known_chunks.insert(c.chunk_start_offset);
  for (ByteOffset o : metadata_offsets_) known_metadata.insert(o);
  for (const AttachmentIndex& a : attachment_indexes_) known_attachments.insert(a.offset);
  const uint64_t size = source_->size();
  ByteOffset pos = data_start_;
  std::vector<uint8_t> content;
  std::vector<uint8_t> records;
  auto count_message = [&](const Message& m) {
    if (stats.message_count == 0 || m.log_time < stats.message_start_time) {
      stats.message_start_time = m.log_time;
    }
    stats.message_end_time = std::max(stats.message_end_time, m.log_time);
    ++stats.message_count;
    ++stats.channel_message_counts[m.channel_id];
  };
  auto finish = [&](Status s) {
    if (open_chunks) {
      // File order for what was merged in; the summary's Statistics, when it has them, stand.
      std::stable_sort(chunk_indexes_.begin(), chunk_indexes_.end(),
                       [](const ChunkIndex& a, const ChunkIndex& b) {
                         return a.chunk_start_offset < b.chunk_start_offset;
                       });
      std::vector<size_t> order(metadata_.size());
      for (size_t i = 0; i < order.size(); ++i) order[i] = i;
      std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
        return metadata_offsets_[a] < metadata_offsets_[b];
      });
      std::vector<Metadata> metadata;
      std::vector<ByteOffset> offsets;
      for (size_t i : order) {
        metadata.push_back(std::move(metadata_[i]));
        offsets.push_back(metadata_offsets_[i]);
      }
      metadata_ = std::move(metadata);
      metadata_offsets_ = std::move(offsets);
      std::stable_sort(attachment_indexes_.begin(), attachment_indexes_.end(),
                       [](const AttachmentIndex& a, const AttachmentIndex& b) {
                         return a.offset < b.offset;
                       });
      if (!statistics_.has_value()) {
        stats.schema_count = static_cast<uint16_t>(std::min<size_t>(schemas_.size(), 0xFFFF));
        stats.channel_count = static_cast<uint32_t>(channels_.size());
        stats.chunk_count = static_cast<uint32_t>(chunk_indexes_.size());
        stats.metadata_count = static_cast<uint32_t>(metadata_.size());
        stats.attachment_count = static_cast<uint32_t>(attachment_indexes_.size());
        statistics_ = stats;
      }
    }
    return s;
  };
  while (pos < size) {
    if (size - pos < kRecordPrefixSize) {
      return finish(Status(StatusCode::kTruncated,
                           AtOffset(pos) + "the file ends inside a record prefix (truncated?)"));
    }
    uint8_t prefix[kRecordPrefixSize];
    if (Status s = source_->Read(pos, kRecordPrefixSize, prefix); !s.ok()) return finish(s);
    const auto opcode = static_cast<Opcode>(prefix[0]);
    uint64_t length;
    std::memcpy(&length, prefix + 1, 8);
    if (length > size - pos - kRecordPrefixSize) {
      return finish(
          Status(StatusCode::kTruncated, AtOffset(pos) + Name(opcode) + " record claims " +
                                             std::to_string(length) + " content bytes but only " +
                                             std::to_string(size - pos - kRecordPrefixSize) +
                                             " remain in the file (truncated?)"));
    }
    const ByteOffset at = pos + kRecordPrefixSize;
    const ByteOffset next = at + length;
    if (opcode == Opcode::kDataEnd || opcode == Opcode::kFooter) return finish(Status::Ok());
    const bool needed = opcode == Opcode::kSchema || opcode == Opcode::kChannel ||
                        opcode == Opcode::kMessage ||
                        (open_chunks && (opcode == Opcode::kChunk || opcode == Opcode::kMetadata ||
                                         opcode == Opcode::kAttachment));
    if (!needed) {
      pos = next;
      continue;
    }
    // A loose message is only noted here: its fixed fields are enough.
    constexpr uint64_t kMessageFixed = 2 + 4 + 8 + 8;
    const uint64_t take = opcode == Opcode::kMessage ? std::min(length, kMessageFixed) : length;
    content.resize(take);
    if (Status s = source_->Read(at, take, content.data()); !s.ok()) return finish(s);
    Status s;
    switch (opcode) {
      case Opcode::kSchema: {
        Schema x;
        if (s = Parse(content, at, &x); s.ok()) s = RegisterSchema(std::move(x), pos);
        break;
      }
      case Opcode::kChannel: {
        Channel x;
        if (s = Parse(content, at, &x); s.ok()) s = RegisterChannel(std::move(x), pos);
        break;
      }
      case Opcode::kMessage: {
        Message x;
        if (s = Parse(content, at, &x); s.ok()) {
          loose_messages_.push_back({x.log_time, pos});
          count_message(x);
        }
        break;
      }
      case Opcode::kMetadata: {
        Metadata x;
        if (known_metadata.contains(pos)) break;
        if (s = Parse(content, at, &x); s.ok()) {
          metadata_.push_back(std::move(x));
          metadata_offsets_.push_back(pos);
        }
        break;
      }
      case Opcode::kAttachment: {
        Attachment x;
        if (known_attachments.contains(pos)) break;
        if (s = Parse(content, at, &x); s.ok()) {
          attachment_indexes_.push_back({pos, kRecordPrefixSize + length, x.log_time, x.create_time,
                                         x.data.size(), x.name, x.media_type});
        }
        break;
      }
      case Opcode::kChunk: {
        Chunk chunk;
        if (s = Parse(content, at, &chunk); !s.ok()) break;
        if (s = DecodeChunk(chunk, pos, &records); !s.ok()) break;
        s = ForEachRecordIn(records, 0, "chunk", [&](const RecordView& r) -> Status {
          const std::string where = "chunk at " + std::to_string(pos) + ", record ";
          Status e;
          if (r.opcode == Opcode::kSchema) {
            Schema x;
            if (e = Parse(r.content, r.offset, &x); e.ok()) e = RegisterSchema(std::move(x), pos);
          } else if (r.opcode == Opcode::kChannel) {
            Channel x;
            if (e = Parse(r.content, r.offset, &x); e.ok()) e = RegisterChannel(std::move(x), pos);
          } else if (r.opcode == Opcode::kMessage) {
            Message x;
            if (e = Parse(r.content, r.offset, &x); e.ok()) count_message(x);
          }
          if (!e.ok()) return Status(e.code(), where + e.message());
          return e;
        });
        if (!s.ok() || known_chunks.contains(pos)) break;
        ChunkIndex index;
        index.message_start_time = chunk.message_start_time;
        index.message_end_time = chunk.message_end_time;
        index.chunk_start_offset = pos;
        index.chunk_length = kRecordPrefixSize + length;
        index.compression = chunk.compression;
        index.compressed_size = chunk.records.size();
        index.uncompressed_size = chunk.uncompressed_size;
        chunk_indexes_.push_back(std::move(index));
        break;
      }
      default:
        break;
    }
    if (!s.ok()) return finish(s);
    pos = next;
  }
  return finish(Status(StatusCode::kTruncated,
                       AtOffset(pos) + "the data section ends without a Data End record "
                                       "(file not closed?)"));
}

// ---- iteration --------------------------------------------------------------------------------

Status Reader::Deliver(const Message& message, ByteOffset at,
                       const std::function<void(const MessageView&)>& callback) {
  auto channel = channels_.find(message.channel_id);
  if (channel == channels_.end()) {
    return Status(StatusCode::kMalformed, AtOffset(at) + "message on channel " +
                                              std::to_string(message.channel_id) +
                                              ", which no Channel record defines");
  }
  const Schema* schema = nullptr;
  if (auto it = schemas_.find(channel->second.schema_id); it != schemas_.end()) {
    schema = &it->second;
  }
  callback(MessageView{message, channel->second, schema});
  return Status::Ok();
}

Status Reader::ForEachMessage(const std::function<void(const MessageView&)>& callback,
                              ReadOrder order) {
  return order == ReadOrder::kFile ? ForEachInFileOrder(callback) : ForEachInLogTimeOrder(callback);
}

Status Reader::ForEachInFileOrder(const std::function<void(const MessageView&)>& callback) {
  // Reads every byte of the data section once, so the data section CRC is checked too.
  Crc32 crc;
  std::vector<uint8_t> content(data_start_);
  if (Status s = source_->Read(0, data_start_, content.data()); !s.ok()) return s;
  crc.Update(content);
  std::vector<uint8_t> records;
  ByteOffset pos = data_start_;
  while (true) {
    Opcode opcode;
    if (Status s = ReadRecordAt(pos, &opcode, &content); !s.ok()) {
      if (pos == source_->size()) {
        return Status(StatusCode::kTruncated, AtOffset(pos) +
                                                  "the data section ends without a "
                                                  "Data End record (file not closed?)");
      }
      return s;
    }
    const ByteOffset at = pos + kRecordPrefixSize;
    if (opcode == Opcode::kDataEnd) {
      DataEnd end;
      if (Status s = Parse(content, at, &end); !s.ok()) return s;
      if (options_.verify_crcs && end.data_section_crc != 0 &&
          end.data_section_crc != crc.Final()) {
        return Status(StatusCode::kCrcMismatch,
                      AtOffset(pos) + "data section CRC " + Hex(crc.Final()) +
                          " does not match Data End's " + Hex(end.data_section_crc));
      }
      return Status::Ok();
    }
    if (opcode == Opcode::kFooter) return Status::Ok();
    uint8_t prefix[kRecordPrefixSize];
    const uint64_t length = content.size();
    prefix[0] = static_cast<uint8_t>(opcode);
    std::memcpy(prefix + 1, &length, 8);
    crc.Update(prefix, sizeof(prefix));
    crc.Update(content);
    Status s;
    if (opcode == Opcode::kSchema) {
      Schema x;
      if (s = Parse(content, at, &x); s.ok()) s = RegisterSchema(std::move(x), pos);
    } else if (opcode == Opcode::kChannel) {
      Channel x;
      if (s = Parse(content, at, &x); s.ok()) s = RegisterChannel(std::move(x), pos);
    } else if (opcode == Opcode::kMessage) {
      Message x;
      if (s = Parse(content, at, &x); s.ok()) s = Deliver(x, pos, callback);
    } else if (opcode == Opcode::kChunk) {
      Chunk chunk;
      if (s = Parse(content, at, &chunk); s.ok()) s = DecodeChunk(chunk, pos, &records);
      if (s.ok()) {
        s = ForEachRecordIn(records, 0, "chunk", [&](const RecordView& r) -> Status {
          Status e;
          if (r.opcode == Opcode::kSchema) {
            Schema x;
            if (e = Parse(r.content, r.offset, &x); e.ok()) e = RegisterSchema(std::move(x), pos);
          } else if (r.opcode == Opcode::kChannel) {
            Channel x;
            if (e = Parse(r.content, r.offset, &x); e.ok()) e = RegisterChannel(std::move(x), pos);
          } else if (r.opcode == Opcode::kMessage) {
            Message x;
            if (e = Parse(r.content, r.offset, &x); e.ok()) e = Deliver(x, pos, callback);
          }
          if (!e.ok()) {
            return Status(e.code(), "chunk at " + std::to_string(pos) + ", record " + e.message());
          }
          return e;
        });
      }
    }
    if (!s.ok()) return s;
    pos = at + length;
  }
}

Status Reader::ForEachInLogTimeOrder(const std::function<void(const MessageView&)>& callback) {
  // Sources (chunks and loose messages) sorted by their earliest log time; a source is loaded
  // only when nothing pending is earlier than its start, so memory holds the overlapping chunks.
  struct SourceRef {
    Timestamp start;
    ByteOffset offset;
    bool is_chunk;
    size_t index;
  };
  std::vector<SourceRef> sources;
  for (size_t i = 0; i < chunk_indexes_.size(); ++i) {
    sources.push_back(
        {chunk_indexes_[i].message_start_time, chunk_indexes_[i].chunk_start_offset, true, i});
  }
  for (size_t i = 0; i < loose_messages_.size(); ++i) {
    sources.push_back({loose_messages_[i].log_time, loose_messages_[i].offset, false, i});
  }
  std::stable_sort(sources.begin(), sources.end(), [](const SourceRef& a, const SourceRef& b) {
    return a.start != b.start ? a.start < b.start : a.offset < b.offset;
  });

  struct Loaded {
    std::vector<uint8_t> bytes;
    size_t pending = 0;
  };
  struct Pending {
    Timestamp log_time;
    ByteOffset source_offset;
    uint64_t ordinal;  // position inside the source
    size_t slot;
    uint64_t record_offset;  // of the message content inside the slot's bytes
    uint64_t record_length;
  };
  auto later = [](const Pending& a, const Pending& b) {
    if (a.log_time != b.log_time) return a.log_time > b.log_time;
    if (a.source_offset != b.source_offset) return a.source_offset > b.source_offset;
    return a.ordinal > b.ordinal;
  };
  std::priority_queue<Pending, std::vector<Pending>, decltype(later)> heap(later);
  std::map<size_t, Loaded> loaded;
  size_t next = 0;

  auto load = [&](const SourceRef& ref) -> Status {
    Loaded& slot = loaded[next];
    if (ref.is_chunk) {
      if (Status s = ReadChunk(chunk_indexes_[ref.index], &slot.bytes); !s.ok()) return s;
      uint64_t ordinal = 0;
      return ForEachRecordIn(slot.bytes, 0, "chunk", [&](const RecordView& r) -> Status {
        Status e;
        if (r.opcode == Opcode::kSchema) {
          Schema x;
          if (e = Parse(r.content, r.offset, &x); e.ok())
            e = RegisterSchema(std::move(x), ref.offset);
        } else if (r.opcode == Opcode::kChannel) {
          Channel x;
          if (e = Parse(r.content, r.offset, &x); e.ok())
            e = RegisterChannel(std::move(x), ref.offset);
        } else if (r.opcode == Opcode::kMessage) {
          Message x;
          if (e = Parse(r.content, r.offset, &x); e.ok()) {
            heap.push({x.log_time, ref.offset, ordinal++, next,
                       static_cast<uint64_t>(r.content.data() - slot.bytes.data()),
                       r.content.size()});
            ++slot.pending;
          }
        }
        if (!e.ok()) {
          return Status(e.code(),
                        "chunk at " + std::to_string(ref.offset) + ", record " + e.message());
        }
        return e;
      });
    }
    Opcode opcode;
    if (Status s = ReadRecordAt(ref.offset, &opcode, &slot.bytes); !s.ok()) return s;
    Message x;
    if (Status s = Parse(slot.bytes, ref.offset + kRecordPrefixSize, &x); !s.ok()) return s;
    heap.push({x.log_time, ref.offset, 0, next, 0, slot.bytes.size()});
    slot.pending = 1;
    return Status::Ok();
  };

  while (next < sources.size() || !heap.empty()) {
    // Load every source that may hold a message earlier than the earliest pending one.
    while (next < sources.size() && (heap.empty() || sources[next].start <= heap.top().log_time)) {
      if (Status s = load(sources[next]); !s.ok()) return s;
      if (loaded[next].pending == 0) loaded.erase(next);
      ++next;
    }
    if (heap.empty()) continue;
    const Pending p = heap.top();
    heap.pop();
    Loaded& slot = loaded[p.slot];
    Message m;
    const auto content =
        std::span<const uint8_t>(slot.bytes).subspan(p.record_offset, p.record_length);
    if (Status s = Parse(content, p.source_offset, &m); !s.ok()) return s;
    if (Status s = Deliver(m, p.source_offset, callback); !s.ok()) return s;
    if (--slot.pending == 0) loaded.erase(p.slot);
  }
  return scan_status_;
}

}  // namespace h2r::mcap
