#include "recover.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <map>
#include <memory>
#include <set>
#include <vector>

#include "mcap/codec.h"
#include "mcap/compression.h"
#include "mcap/crc32.h"
#include "mcap/writer.h"

namespace h2r::recorder {
namespace {

using mcap::AtOffset;
using mcap::ByteOffset;
using mcap::kRecordPrefixSize;
using mcap::Opcode;
using mcap::Status;
using mcap::StatusCode;

// Largest chunk decoded, and largest prefix decoded to estimate a truncated chunk.
constexpr uint64_t kMaxChunk = 1ull << 30;
constexpr uint64_t kMaxEstimateDecode = 64ull << 20;

class InputFile {
 public:
  ~InputFile() {
    if (fd_ >= 0) ::close(fd_);
  }
  Status Open(const std::string& path) {
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    struct stat st;
    if (fd_ < 0 || ::fstat(fd_, &st) != 0) {
      return Status(StatusCode::kIoError, "cannot open " + path + ": " + std::strerror(errno));
    }
    size_ = static_cast<uint64_t>(st.st_size);
    return Status::Ok();
  }
  uint64_t size() const { return size_; }
  // Reads [offset, offset + n) clipped to the file; returns the bytes read.
  Status Read(ByteOffset offset, uint64_t n, std::vector<uint8_t>* out) const {
    n = offset >= size_ ? 0 : std::min(n, size_ - offset);
    out->resize(n);
    uint64_t done = 0;
    while (done < n) {
      const ssize_t r =
          ::pread(fd_, out->data() + done, n - done, static_cast<off_t>(offset + done));
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0) {
        return Status(StatusCode::kIoError, AtOffset(offset + done) + "read failed");
      }
      done += static_cast<uint64_t>(r);
    }
    return Status::Ok();
  }

 private:
  int fd_ = -1;
  uint64_t size_ = 0;
};

// Counts complete Message records at the start of a decoded chunk prefix; sets *bytes to the
// bytes those complete records span.
uint64_t CountCompleteMessages(std::span<const uint8_t> records, uint64_t* bytes) {
  uint64_t pos = 0;
  uint64_t n = 0;
  while (records.size() - pos >= kRecordPrefixSize) {
    uint64_t length;
    std::memcpy(&length, records.data() + pos + 1, 8);
    if (length > records.size() - pos - kRecordPrefixSize) break;
    if (records[pos] == static_cast<uint8_t>(Opcode::kMessage)) ++n;
    pos += kRecordPrefixSize + length;
  }
  *bytes = pos;
  return n;
}

class Recovery {
 public:
  Recovery(const RecoverOptions& options, RecoverResult* result)
      : options_(options), result_(result) {}

  void Run(const std::string& in_path, const std::string& out_path);

 private:
  Status EnsureWriter();
  Status AddSchema(const mcap::Schema& schema);
  Status AddChannel(const mcap::Channel& channel);
  Status WriteMessage(const mcap::Message& message, bool in_chunk);
  // Decodes a complete chunk and, if it is sound, copies its records; false if it is bad.
  bool CopyChunk(const mcap::Chunk& chunk, ByteOffset at, Status* fatal);
  uint64_t EstimateMessages(uint64_t uncompressed_size) const;
  void SettleBadChunk();  // books the loss of the last bad chunk once its indexes are seen

  RecoverOptions options_;
  RecoverResult* result_;
  std::string out_path_;
  mcap::Header header_;
  std::unique_ptr<mcap::Writer> writer_;
  std::map<mcap::SchemaId, mcap::Schema> schemas_;       // input id -> record
  std::map<mcap::SchemaId, mcap::SchemaId> schema_map_;  // input id -> output id
  std::map<mcap::ChannelId, mcap::ChannelId> channel_map_;
  uint64_t kept_record_bytes_ = 0;  // message record bytes kept, for estimates

  bool bad_chunk_pending_ = false;
  uint64_t bad_chunk_uncompressed_ = 0;
  uint64_t bad_chunk_indexed_ = 0;
  bool bad_chunk_has_index_ = false;
};

Status Recovery::EnsureWriter() {
  if (writer_) return Status::Ok();
  mcap::WriterOptions w;
  w.compression = options_.compression.value_or(mcap::Compression::kZstd);
  w.chunk_size = options_.chunk_size;
  w.profile = header_.profile;
  w.library = "h2r-mcap 0.1 (recovered from: " + header_.library + ")";
  auto opened = mcap::Writer::Open(out_path_, w);
  if (!opened.ok()) return opened.status();
  writer_ = std::move(opened).value();
  return Status::Ok();
}

Status Recovery::AddSchema(const mcap::Schema& schema) {
  if (schema.id == 0 || schema_map_.contains(schema.id)) return Status::Ok();
  if (Status s = EnsureWriter(); !s.ok()) return s;
  // Ids are kept: tools and notes that name a channel or schema by id still hold.
  auto id = writer_->AddSchema(schema.id, schema.name, schema.encoding, schema.data);
  if (!id.ok()) return id.status();
  schema_map_[schema.id] = id.value();
  return Status::Ok();
}

Status Recovery::AddChannel(const mcap::Channel& channel) {
  if (channel_map_.contains(channel.id)) return Status::Ok();
  if (Status s = EnsureWriter(); !s.ok()) return s;
  const auto schema = schema_map_.find(channel.schema_id);
  auto id = writer_->AddChannel(channel.id, schema == schema_map_.end() ? 0 : schema->second,
                                channel.topic, channel.message_encoding, channel.metadata);
  if (!id.ok()) return id.status();
  channel_map_[channel.id] = id.value();
  return Status::Ok();
}

Status Recovery::WriteMessage(const mcap::Message& message, bool in_chunk) {
  mcap::Message m = message;
  m.channel_id = channel_map_.at(message.channel_id);
  // What was chunked stays chunked; a loose message stays loose.
  if (Status s = in_chunk ? writer_->Write(m) : writer_->WriteUnchunked(m); !s.ok()) return s;
  ++result_->messages_kept;
  kept_record_bytes_ += kRecordPrefixSize + 22 + message.data.size();
  return Status::Ok();
}

uint64_t Recovery::EstimateMessages(uint64_t uncompressed_size) const {
  if (uncompressed_size == 0) return 0;
  if (result_->messages_kept == 0) return 1;  // nothing to scale by: at least one
  const double mean =
      static_cast<double>(kept_record_bytes_) / static_cast<double>(result_->messages_kept);
  return std::max<uint64_t>(1, static_cast<uint64_t>(std::llround(uncompressed_size / mean)));
}

void Recovery::SettleBadChunk() {
  if (!bad_chunk_pending_) return;
  if (bad_chunk_has_index_) {
    result_->messages_lost_estimate += bad_chunk_indexed_;
  } else {
    result_->messages_lost_estimate += EstimateMessages(bad_chunk_uncompressed_);
    result_->lost_exact = false;
  }
  bad_chunk_pending_ = false;
}

bool Recovery::CopyChunk(const mcap::Chunk& chunk, ByteOffset at, Status* fatal) {
  auto bad = [&](const Status& why) {
    result_->notes.push_back("dropped chunk: " + why.message());
    ++result_->chunks_bad;
    bad_chunk_pending_ = true;
    bad_chunk_uncompressed_ = std::min({chunk.uncompressed_size, kMaxChunk,
                                        mcap::MaxDecodedSize(chunk.compression, chunk.records)});
    bad_chunk_indexed_ = 0;
    bad_chunk_has_index_ = false;
    return false;
  };
  if (chunk.uncompressed_size > kMaxChunk) {
    return bad(Status(StatusCode::kTooLarge, AtOffset(at) + "uncompressed_size " +
                                                 std::to_string(chunk.uncompressed_size) +
                                                 " is implausible"));
  }
  if (Status s = mcap::CheckUncompressedSize(chunk.compression, chunk.records,
                                             chunk.uncompressed_size, at);
      !s.ok()) {
    return bad(s);
  }
  std::vector<uint8_t> records(chunk.uncompressed_size);
  if (Status s = mcap::Decompress(chunk.compression, chunk.records, records, at); !s.ok()) {
    return bad(s);
  }
  if (chunk.uncompressed_crc != 0 && mcap::Crc32::Of(records) != chunk.uncompressed_crc) {
    return bad(Status(StatusCode::kCrcMismatch, AtOffset(at) + "chunk CRC mismatch"));
  }
  // Parse everything first, so a malformed chunk contributes nothing.
  std::vector<mcap::Schema> schemas;
  std::vector<mcap::Channel> channels;
  std::vector<std::pair<size_t, mcap::Message>> messages;  // (position among records, message)
  std::vector<int> order;  // 0 schema, 1 channel, 2 message, in record order
  uint64_t pos = 0;
  while (pos < records.size()) {
    if (records.size() - pos < kRecordPrefixSize) {
      return bad(Status(StatusCode::kMalformed, AtOffset(at) + "chunk records end mid-prefix"));
    }
    uint64_t length;
    std::memcpy(&length, records.data() + pos + 1, 8);
    if (length > records.size() - pos - kRecordPrefixSize) {
      return bad(Status(StatusCode::kMalformed, AtOffset(at) + "chunk record overruns the chunk"));
    }
    const auto opcode = static_cast<Opcode>(records[pos]);
    auto content = std::span<const uint8_t>(records).subspan(pos + kRecordPrefixSize, length);
    Status s;
    if (opcode == Opcode::kSchema) {
      schemas.emplace_back();
      s = mcap::Parse(content, pos, &schemas.back());
      order.push_back(0);
    } else if (opcode == Opcode::kChannel) {
      channels.emplace_back();
      s = mcap::Parse(content, pos, &channels.back());
      order.push_back(1);
    } else if (opcode == Opcode::kMessage) {
      mcap::Message m;
      s = mcap::Parse(content, pos, &m);
      messages.emplace_back(order.size(), m);
      order.push_back(2);
    }
    if (!s.ok()) return bad(Status(s.code(), AtOffset(at) + "in chunk: " + s.message()));
    pos += kRecordPrefixSize + length;
  }
  // Every message needs a known channel (defined earlier in the file or in this chunk).
  std::set<mcap::ChannelId> known;
  for (const auto& [id, out] : channel_map_) known.insert(id);
  for (const auto& c : channels) known.insert(c.id);
  for (const auto& [index, m] : messages) {
    if (!known.contains(m.channel_id)) {
      return bad(Status(StatusCode::kMalformed, AtOffset(at) +
                                                    "chunk has a message on undefined channel " +
                                                    std::to_string(m.channel_id)));
    }
  }
  // Emit in record order; a chunk stored uncompressed stays so.
  writer_->SetCompressChunks(!chunk.compression.empty());
  size_t si = 0, ci = 0, mi = 0;
  for (int kind : order) {
    Status s;
    if (kind == 0) {
      s = AddSchema(schemas[si++]);
    } else if (kind == 1) {
      s = AddChannel(channels[ci++]);
    } else {
      s = WriteMessage(messages[mi++].second, /*in_chunk=*/true);
    }
    if (!s.ok()) {
      *fatal = s;
      return false;
    }
  }
  // One input chunk, one output chunk (a larger one than RecoverOptions::chunk_size is split).
  if (Status s = writer_->Flush(); !s.ok()) {
    *fatal = s;
    return false;
  }
  ++result_->chunks_kept;
  return true;
}

void Recovery::Run(const std::string& in_path, const std::string& out_path) {
  out_path_ = out_path;
  RecoverResult& r = *result_;
  InputFile in;
  if (r.status = in.Open(in_path); !r.status.ok()) return;
  const uint64_t size = in.size();
  std::vector<uint8_t> buf;

  // Magic and Header must be intact: without them this is not an MCAP file.
  if (r.status = in.Read(0, 8 + kRecordPrefixSize, &buf); !r.status.ok()) return;
  if (buf.size() < 8 || std::memcmp(buf.data(), mcap::kMagic, 8) != 0) {
    r.status = Status(StatusCode::kBadMagic, in_path + ": " + AtOffset(0) + "not an MCAP file");
    return;
  }
  if (buf.size() < 8 + kRecordPrefixSize || buf[8] != static_cast<uint8_t>(Opcode::kHeader)) {
    r.status = Status(StatusCode::kMalformed, in_path + ": " + AtOffset(8) + "no Header record");
    return;
  }
  uint64_t header_length;
  std::memcpy(&header_length, buf.data() + 9, 8);
  if (header_length > size - 8 - kRecordPrefixSize) {
    r.status = Status(StatusCode::kTruncated, in_path + ": " + AtOffset(8) + "Header is cut off");
    return;
  }
  if (r.status = in.Read(8 + kRecordPrefixSize, header_length, &buf); !r.status.ok()) return;
  if (r.status = mcap::Parse(buf, 8 + kRecordPrefixSize, &header_); !r.status.ok()) return;

  // Choose the output compression from the first chunk's, unless told.
  ByteOffset pos = 8 + kRecordPrefixSize + header_length;
  if (!options_.compression.has_value()) {
    std::vector<uint8_t> probe;
    for (ByteOffset p = pos; p + kRecordPrefixSize <= size;) {
      if (!in.Read(p, kRecordPrefixSize + mcap::kChunkFixedPrefix + 8, &probe).ok()) break;
      if (probe.size() < kRecordPrefixSize) break;
      uint64_t length;
      std::memcpy(&length, probe.data() + 1, 8);
      if (probe[0] == static_cast<uint8_t>(Opcode::kChunk) &&
          probe.size() >= kRecordPrefixSize + mcap::kChunkFixedPrefix + 4) {
        uint32_t n;
        std::memcpy(&n, probe.data() + kRecordPrefixSize + mcap::kChunkFixedPrefix, 4);
        std::vector<uint8_t> name;
        if (n <= 16 &&
            in.Read(p + kRecordPrefixSize + mcap::kChunkFixedPrefix + 4, n, &name).ok()) {
          mcap::Compression c;
          if (mcap::ParseCompression(std::string(name.begin(), name.end()), &c) &&
              c != mcap::Compression::kNone) {
            options_.compression = c;
            break;
          }
        }
      }
      if (length > size) break;
      p += kRecordPrefixSize + length;
    }
  }
  if (r.status = EnsureWriter(); !r.status.ok()) return;

  // Record by record until Data End, the footer, or the first record cut off by the end.
  while (true) {
    if (pos >= size) {
      r.tail = "the file ends after the record before offset " + std::to_string(pos) +
               " (no Data End: not closed)";
      break;
    }
    if (size - pos < kRecordPrefixSize) {
      r.tail = AtOffset(pos) + std::to_string(size - pos) + " bytes of a record prefix";
      r.bytes_discarded += size - pos;
      break;
    }
    if (r.status = in.Read(pos, kRecordPrefixSize, &buf); !r.status.ok()) return;
    const auto opcode = static_cast<Opcode>(buf[0]);
    uint64_t length;
    std::memcpy(&length, buf.data() + 1, 8);
    const ByteOffset at = pos + kRecordPrefixSize;
    const uint64_t available = size - at;
    if (opcode != Opcode::kMessageIndex) SettleBadChunk();

    if (length > available) {
      // The broken tail.
      r.bytes_discarded += size - pos;
      r.tail = AtOffset(pos) + "truncated " + mcap::Name(opcode) + " record (" +
               std::to_string(available) + " of " + std::to_string(length) + " content bytes)";
      if (opcode == Opcode::kMessage) {
        r.messages_lost_estimate += 1;
      } else if (opcode == Opcode::kChunk) {
        // Estimate from the chunk header and the decodable prefix of its records.
        r.lost_exact = false;
        if (r.status = in.Read(at, available, &buf); !r.status.ok()) return;
        mcap::FieldReader f(buf, at, "Chunk");
        f.U64("message_start_time");
        f.U64("message_end_time");
        // A corrupt size cannot be checked against cut-off records: cap what it can claim.
        const uint64_t uncompressed = std::min(f.U64("uncompressed_size"), kMaxChunk);
        f.U32("uncompressed_crc");
        const std::string compression = f.String("compression");
        f.U64("records");
        if (!f.ok()) {
          r.messages_lost_estimate += result_->messages_kept > 0 && result_->chunks_kept > 0
                                          ? result_->messages_kept / result_->chunks_kept
                                          : 1;
        } else {
          const auto records = f.Rest();
          std::vector<uint8_t> decoded(std::min(
              {uncompressed, kMaxEstimateDecode, mcap::MaxDecodedSize(compression, records)}));
          const size_t produced = mcap::DecompressPrefix(compression, records, decoded);
          uint64_t complete_bytes = 0;
          const uint64_t complete = CountCompleteMessages(
              std::span<const uint8_t>(decoded).first(produced), &complete_bytes);
          if (complete > 0 && complete_bytes > 0) {
            const double per_byte =
                static_cast<double>(complete) / static_cast<double>(complete_bytes);
            r.messages_lost_estimate += std::max<uint64_t>(
                complete, static_cast<uint64_t>(std::llround(per_byte * uncompressed)));
          } else {
            r.messages_lost_estimate += EstimateMessages(uncompressed);
          }
        }
      }
      break;
    }

    if (opcode == Opcode::kDataEnd || opcode == Opcode::kFooter) {
      r.input_was_complete = opcode == Opcode::kDataEnd;
      r.tail = AtOffset(pos) + (opcode == Opcode::kDataEnd ? "Data End: the data section is "
                                                             "complete"
                                                           : "Footer");
      break;
    }
    const bool wanted = opcode == Opcode::kSchema || opcode == Opcode::kChannel ||
                        opcode == Opcode::kMessage || opcode == Opcode::kChunk ||
                        opcode == Opcode::kMetadata || opcode == Opcode::kAttachment ||
                        (opcode == Opcode::kMessageIndex && bad_chunk_pending_);
    if (wanted) {
      if (r.status = in.Read(at, length, &buf); !r.status.ok()) return;
    }
    Status s;
    switch (wanted ? opcode : Opcode::kSummaryOffset) {
      case Opcode::kSchema: {
        mcap::Schema x;
        if (s = mcap::Parse(buf, at, &x); s.ok()) r.status = AddSchema(x);
        break;
      }
      case Opcode::kChannel: {
        mcap::Channel x;
        if (s = mcap::Parse(buf, at, &x); s.ok()) r.status = AddChannel(x);
        break;
      }
      case Opcode::kMessage: {
        mcap::Message x;
        if (s = mcap::Parse(buf, at, &x); s.ok()) {
          if (!channel_map_.contains(x.channel_id)) {
            s = Status(StatusCode::kMalformed, AtOffset(pos) + "message on undefined channel " +
                                                   std::to_string(x.channel_id));
            r.messages_lost_estimate += 1;
          } else {
            r.status = WriteMessage(x, /*in_chunk=*/false);
          }
        }
        break;
      }
      case Opcode::kChunk: {
        mcap::Chunk x;
        if (s = mcap::Parse(buf, at, &x); s.ok()) {
          Status fatal;
          if (!CopyChunk(x, pos, &fatal)) r.bytes_discarded += kRecordPrefixSize + length;
          r.status = fatal;
        } else {
          ++r.chunks_bad;
          r.bytes_discarded += kRecordPrefixSize + length;
          bad_chunk_pending_ = true;
          bad_chunk_has_index_ = false;
          bad_chunk_uncompressed_ = 0;
        }
        break;
      }
      case Opcode::kMessageIndex: {
        mcap::MessageIndex x;
        if (mcap::Parse(buf, at, &x).ok()) {
          bad_chunk_has_index_ = true;
          bad_chunk_indexed_ += x.records.size();
        }
        break;
      }
      case Opcode::kMetadata: {
        mcap::Metadata x;
        if (s = mcap::Parse(buf, at, &x); s.ok())
          r.status = writer_->WriteMetadata(x.name, x.metadata);
        break;
      }
      case Opcode::kAttachment: {
        mcap::Attachment x;
        if (s = mcap::Parse(buf, at, &x); s.ok()) {
          r.status =
              writer_->WriteAttachment(x.name, x.media_type, x.log_time, x.create_time, x.data);
        }
        break;
      }
      default:
        break;  // indexes and unknown records are rebuilt or skipped
    }
    if (!r.status.ok()) return;  // the output failed
    if (!s.ok()) {
      r.notes.push_back("dropped " + std::string(mcap::Name(opcode)) + ": " + s.message());
      r.bytes_discarded += kRecordPrefixSize + length;
    }
    pos = at + length;
  }
  SettleBadChunk();
  r.status = writer_->Close();
}

}  // namespace

RecoverResult Recover(const std::string& in_path, const std::string& out_path,
                      const RecoverOptions& options) {
  RecoverResult result;
  if (in_path == out_path) {
    result.status = Status(StatusCode::kInvalidArgument, "recover: output must differ from input");
    return result;
  }
  Recovery(options, &result).Run(in_path, out_path);
  return result;
}

}  // namespace h2r::recorder
