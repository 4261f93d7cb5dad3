// Round trips through h2r::mcap::Writer and Reader, CRC checks, and truncation at every offset.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "mcap/reader.h"
#include "mcap/writer.h"
#include "tests/support/process.h"

namespace h2r::mcap {
namespace {

namespace fs = std::filesystem;

struct Written {
  ChannelId channel;
  uint32_t sequence;
  Timestamp log_time;
  std::vector<uint8_t> data;
};

std::string TempPath(const std::string& name) {
  return h2r::testing::TempPath("mcap-test", name + ".mcap").string();
}

std::vector<uint8_t> ReadAll(const std::string& path) {
  const std::string bytes = h2r::testing::Slurp(path);
  return {bytes.begin(), bytes.end()};
}

// Writes `count` messages on three channels with seeded sizes, contents and (slightly
// out-of-order) log times.
std::vector<Written> WriteFile(const std::string& path, const WriterOptions& options, int count,
                               uint64_t seed) {
  std::mt19937_64 rng(seed);
  auto opened = Writer::Open(path, options);
  EXPECT_TRUE(opened.ok()) << opened.status().ToString();
  Writer& w = *opened.value();
  auto schema = w.AddSchema("h2r::WorldState", "omgidl", std::string_view("module h2r {};"));
  EXPECT_TRUE(schema.ok());
  std::vector<ChannelId> channels;
  for (const char* topic : {"h2r/WorldState", "h2r/CameraImage", "h2r/Reminder"}) {
    auto c = w.AddChannel(schema.value(), topic, "cdr", {{"qos", "reliable"}});
    EXPECT_TRUE(c.ok());
    channels.push_back(c.value());
  }
  auto no_schema = w.AddChannel(0, "raw", "x-bytes", {});
  EXPECT_TRUE(no_schema.ok());
  channels.push_back(no_schema.value());
  std::vector<Written> out;
  for (int i = 0; i < count; ++i) {
    Written m;
    m.channel = channels[rng() % channels.size()];
    m.sequence = static_cast<uint32_t>(i);
    m.log_time = 1000 + 10 * static_cast<uint64_t>(i) + rng() % 25;  // overlaps neighbours
    m.data.resize(rng() % 300);
    for (auto& b : m.data) b = static_cast<uint8_t>(rng());
    EXPECT_TRUE(w.Write({m.channel, m.sequence, m.log_time, m.log_time + 1, m.data}).ok());
    out.push_back(std::move(m));
  }
  EXPECT_TRUE(w.WriteMetadata("h2r.drops", {{"h2r/CameraImage", "2"}}).ok());
  EXPECT_TRUE(w.WriteMetadata("episode", {{"episode_id", "ep-1"}, {"seed", "7"}}).ok());
  const std::vector<uint8_t> blob = {1, 2, 3};
  EXPECT_TRUE(w.WriteAttachment("notes.txt", "text/plain", 5, 6, blob).ok());
  EXPECT_TRUE(w.Close().ok());
  EXPECT_FALSE(w.Write({channels[0], 0, 0, 0, {}}).ok());  // closed
  return out;
}

std::vector<Written> ReadMessages(Reader& reader, ReadOrder order, Status* status) {
  std::vector<Written> got;
  *status = reader.ForEachMessage(
      [&](const MessageView& v) {
        got.push_back({v.message.channel_id, v.message.sequence, v.message.log_time,
                       std::vector<uint8_t>(v.message.data.begin(), v.message.data.end())});
        EXPECT_EQ(v.message.publish_time, v.message.log_time + 1);
        EXPECT_EQ(v.channel.id, v.message.channel_id);
        EXPECT_EQ(v.schema == nullptr, v.channel.schema_id == 0);
      },
      order);
  return got;
}

void ExpectSame(const std::vector<Written>& a, const std::vector<Written>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].channel, b[i].channel) << i;
    EXPECT_EQ(a[i].sequence, b[i].sequence) << i;
    EXPECT_EQ(a[i].log_time, b[i].log_time) << i;
    EXPECT_EQ(a[i].data, b[i].data) << i;
  }
}

struct Case {
  const char* name;
  Compression compression;
  bool chunked;
  uint64_t chunk_size;
};

class RoundTrip : public ::testing::TestWithParam<Case> {};

TEST_P(RoundTrip, WriterAndReaderAgree) {
  const Case c = GetParam();
  WriterOptions options;
  options.compression = c.compression;
  options.chunked = c.chunked;
  options.chunk_size = c.chunk_size;
  const std::string path = TempPath(c.name);
  const std::vector<Written> written = WriteFile(path, options, 500, 42);

  auto opened = Reader::Open(path);
  ASSERT_TRUE(opened.ok()) << opened.status().ToString();
  Reader& r = *opened.value();
  EXPECT_TRUE(r.has_summary()) << r.summary_status().ToString();
  EXPECT_TRUE(r.scan_status().ok()) << r.scan_status().ToString();
  EXPECT_EQ(r.header().library, "h2r-mcap 0.1");
  ASSERT_EQ(r.channels().size(), 4u);
  EXPECT_EQ(r.channels().at(1).topic, "h2r/CameraImage");
  EXPECT_EQ(r.channels().at(1).metadata.at("qos"), "reliable");
  ASSERT_EQ(r.schemas().size(), 1u);
  EXPECT_EQ(r.schemas().at(1).name, "h2r::WorldState");
  ASSERT_TRUE(r.statistics().has_value());
  EXPECT_EQ(r.statistics()->message_count, 500u);
  EXPECT_EQ(r.statistics()->channel_count, 4u);
  EXPECT_EQ(r.statistics()->metadata_count, 2u);
  EXPECT_EQ(r.statistics()->attachment_count, 1u);
  ASSERT_EQ(r.metadata().size(), 2u);
  EXPECT_EQ(r.metadata()[0].name, "h2r.drops");
  EXPECT_EQ(r.metadata()[0].metadata.at("h2r/CameraImage"), "2");
  EXPECT_EQ(r.attachment_indexes().size(), 1u);
  if (c.chunked) {
    EXPECT_GT(r.chunk_indexes().size(), c.chunk_size < 10000 ? 5u : 0u);
    for (const ChunkIndex& ci : r.chunk_indexes()) {
      EXPECT_EQ(ci.compression, CompressionString(c.compression));
    }
  } else {
    EXPECT_TRUE(r.chunk_indexes().empty());
  }

  // File order gives the written order; log-time order is the stable sort by log_time.
  Status s;
  ExpectSame(ReadMessages(r, ReadOrder::kFile, &s), written);
  EXPECT_TRUE(s.ok()) << s.ToString();
  std::vector<Written> by_time = written;
  std::stable_sort(by_time.begin(), by_time.end(),
                   [](const Written& a, const Written& b) { return a.log_time < b.log_time; });
  ExpectSame(ReadMessages(r, ReadOrder::kLogTime, &s), by_time);
  EXPECT_TRUE(s.ok()) << s.ToString();

  // The same file read through the buffer interface.
  const std::vector<uint8_t> bytes = ReadAll(path);
  auto from_buffer = Reader::OpenBuffer(bytes);
  ASSERT_TRUE(from_buffer.ok());
  ExpectSame(ReadMessages(*from_buffer.value(), ReadOrder::kLogTime, &s), by_time);
  fs::remove(path);
}

INSTANTIATE_TEST_SUITE_P(Compressions, RoundTrip,
                         ::testing::Values(Case{"zstd", Compression::kZstd, true, 4u << 20},
                                           Case{"zstd_small", Compression::kZstd, true, 2000},
                                           Case{"lz4", Compression::kLz4, true, 4u << 20},
                                           Case{"lz4_small", Compression::kLz4, true, 2000},
                                           Case{"none", Compression::kNone, true, 4u << 20},
                                           Case{"none_small", Compression::kNone, true, 2000},
                                           Case{"unchunked", Compression::kNone, false, 4u << 20}),
                         [](const ::testing::TestParamInfo<Case>& info) {
                           return std::string(info.param.name);
                         });

TEST(Crc32, MatchesTheStandardCheckValueAndAppendsAKnownCrc) {
  const std::string check = "123456789";
  EXPECT_EQ(Crc32::Of(check.data(), check.size()), 0xCBF43926u);
  std::vector<uint8_t> a(1000), b(230572);
  std::mt19937 rng(3);
  for (auto& x : a) x = static_cast<uint8_t>(rng());
  for (auto& x : b) x = static_cast<uint8_t>(rng());
  Crc32 whole, appended;
  whole.Update(a);
  whole.Update(b);
  appended.Update(a);
  appended.Append(Crc32::Of(b), b.size());
  EXPECT_EQ(appended.Final(), whole.Final());
  Crc32 empty;
  empty.Append(Crc32::Of(b), b.size());
  EXPECT_EQ(empty.Final(), Crc32::Of(b));
}

// SetCompressChunks(false) stores the chunks that follow as they are, true compresses again;
// the index names each chunk's compression and every message reads back.
TEST(Writer, StoresChunksUncompressedOnRequest) {
  const std::string path = TempPath("mixed");
  WriterOptions options;
  options.chunk_size = 100;  // a chunk per message
  auto opened = Writer::Open(path, options);
  ASSERT_TRUE(opened.ok());
  Writer& w = *opened.value();
  auto channel = w.AddChannel(0, "raw", "x-bytes", {});
  ASSERT_TRUE(channel.ok());
  const std::vector<uint8_t> data(200, 9);
  for (uint32_t i = 0; i < 6; ++i) {
    w.SetCompressChunks(i < 2 || i >= 4);  // zstd, zstd, stored, stored, zstd, zstd
    ASSERT_TRUE(w.Write({channel.value(), i, i, i, data}).ok());
  }
  EXPECT_EQ(w.stats().stored_chunks, 2u);
  ASSERT_TRUE(w.Close().ok());
  auto r = Reader::Open(path);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  std::vector<std::string> compressions;
  for (const ChunkIndex& ci : r.value()->chunk_indexes()) compressions.push_back(ci.compression);
  EXPECT_EQ(compressions, (std::vector<std::string>{"zstd", "zstd", "", "", "zstd", "zstd"}));
  uint32_t n = 0;
  // File order reads the whole data section: its CRC (a stored chunk's part taken from the
  // chunk's own CRC) is checked against Data End's.
  const Status s = r.value()->ForEachMessage(
      [&](const MessageView& v) {
        EXPECT_EQ(v.message.sequence, n++);
        EXPECT_EQ(std::vector<uint8_t>(v.message.data.begin(), v.message.data.end()), data);
      },
      ReadOrder::kFile);
  EXPECT_TRUE(s.ok()) << s.ToString();
  EXPECT_EQ(n, 6u);
  fs::remove(path);
}

TEST(Writer, RejectsUnknownIdsAndReusesSchemas) {
  const std::string path = TempPath("ids");
  auto opened = Writer::Open(path, {});
  ASSERT_TRUE(opened.ok());
  Writer& w = *opened.value();
  auto a = w.AddSchema("A", "omgidl", std::string_view("x"));
  auto b = w.AddSchema("A", "omgidl", std::string_view("x"));
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a.value(), b.value());
  EXPECT_EQ(w.AddChannel(7, "t", "cdr", {}).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(w.Write({3, 0, 0, 0, {}}).code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(w.Close().ok());
  EXPECT_EQ(w.Close().code(), StatusCode::kNotOpen);
  EXPECT_FALSE(Writer::Open("/nonexistent-dir/x.mcap", {}).ok());
  fs::remove(path);
}

TEST(Writer, EmptyFileIsValid) {
  const std::string path = TempPath("empty");
  {
    auto opened = Writer::Open(path, {});
    ASSERT_TRUE(opened.ok());
    ASSERT_TRUE(opened.value()->Close().ok());
  }
  auto r = Reader::Open(path);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_TRUE(r.value()->has_summary());
  Status s;
  EXPECT_TRUE(ReadMessages(*r.value(), ReadOrder::kFile, &s).empty());
  EXPECT_TRUE(s.ok()) << s.ToString();
  fs::remove(path);
}

// Byte offset of the first occurrence of `needle` in `hay`.
size_t Find(const std::vector<uint8_t>& hay, const std::vector<uint8_t>& needle) {
  auto it = std::search(hay.begin(), hay.end(), needle.begin(), needle.end());
  return it == hay.end() ? std::string::npos : static_cast<size_t>(it - hay.begin());
}

TEST(Reader, DetectsChunkCrcMismatch) {
  WriterOptions options;
  options.compression = Compression::kNone;  // so a payload byte can be found and flipped
  const std::string path = TempPath("crc_chunk");
  const auto written = WriteFile(path, options, 50, 3);
  std::vector<uint8_t> bytes = ReadAll(path);
  const size_t at = Find(bytes, written[10].data);
  ASSERT_NE(at, std::string::npos);
  bytes[at] ^= 0x40;
  auto r = Reader::OpenBuffer(bytes);
  ASSERT_TRUE(r.ok());
  for (ReadOrder order : {ReadOrder::kLogTime, ReadOrder::kFile}) {
    Status s;
    ReadMessages(*r.value(), order, &s);
    EXPECT_EQ(s.code(), StatusCode::kCrcMismatch) << s.ToString();
    EXPECT_NE(s.message().find("chunk CRC"), std::string::npos) << s.message();
    EXPECT_NE(s.message().find("offset "), std::string::npos) << s.message();
  }
  // With CRC checks off the damaged payload is delivered as is.
  ReaderOptions lax;
  lax.verify_crcs = false;
  auto r2 = Reader::OpenBuffer(bytes, lax);
  ASSERT_TRUE(r2.ok());
  Status s;
  EXPECT_EQ(ReadMessages(*r2.value(), ReadOrder::kLogTime, &s).size(), 50u);
  EXPECT_TRUE(s.ok()) << s.ToString();
  fs::remove(path);
}

TEST(Reader, DetectsDataSectionAndSummaryCrcMismatch) {
  WriterOptions options;
  options.chunked = false;  // loose messages: only the data section CRC covers them
  const std::string path = TempPath("crc_data");
  const auto written = WriteFile(path, options, 20, 4);
  const std::vector<uint8_t> original = ReadAll(path);

  std::vector<uint8_t> bytes = original;
  const size_t at = Find(bytes, written[5].data);
  ASSERT_NE(at, std::string::npos);
  bytes[at] ^= 0x01;
  auto r = Reader::OpenBuffer(bytes);
  ASSERT_TRUE(r.ok());
  Status s;
  ReadMessages(*r.value(), ReadOrder::kFile, &s);
  EXPECT_EQ(s.code(), StatusCode::kCrcMismatch) << s.ToString();
  EXPECT_NE(s.message().find("data section CRC"), std::string::npos) << s.message();

  // A flipped byte in the summary (the Statistics record) voids the summary; the scan takes over.
  bytes = original;
  bytes[bytes.size() - 8 - 29 - 30] ^= 0x01;  // inside the Summary Offset records
  auto r2 = Reader::OpenBuffer(bytes);
  ASSERT_TRUE(r2.ok());
  EXPECT_FALSE(r2.value()->has_summary());
  EXPECT_EQ(r2.value()->summary_status().code(), StatusCode::kCrcMismatch)
      << r2.value()->summary_status().ToString();
  EXPECT_EQ(ReadMessages(*r2.value(), ReadOrder::kLogTime, &s).size(), 20u);
  EXPECT_TRUE(s.ok()) << s.ToString();
  fs::remove(path);
}

TEST(Reader, RejectsNonMcap) {
  const std::vector<uint8_t> junk = {'h', 'e', 'l', 'l', 'o', ' ', 'w', 'o', 'r', 'l', 'd', '!'};
  auto r = Reader::OpenBuffer(junk);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kBadMagic);
  EXPECT_FALSE(Reader::Open("/nonexistent.mcap").ok());
}

// Every prefix of a small file either fails to open with a clear error or reads a prefix of
// the messages (in file order) and reports why it stopped; only the whole file reads clean.
TEST(Reader, TruncationAtEveryOffset) {
  for (const Case c : {Case{"trunc_zstd", Compression::kZstd, true, 700},
                       Case{"trunc_lz4", Compression::kLz4, true, 700},
                       Case{"trunc_loose", Compression::kNone, false, 700}}) {
    WriterOptions options;
    options.compression = c.compression;
    options.chunked = c.chunked;
    options.chunk_size = c.chunk_size;
    const std::string path = TempPath(c.name);
    const auto written = WriteFile(path, options, 30, 9);
    const std::vector<uint8_t> bytes = ReadAll(path);
    size_t partial_reads = 0;
    for (size_t n = 0; n <= bytes.size(); ++n) {
      std::vector<uint8_t> prefix(bytes.begin(), bytes.begin() + static_cast<long>(n));
      auto r = Reader::OpenBuffer(prefix);
      if (!r.ok()) {
        EXPECT_FALSE(r.status().message().empty());
        EXPECT_LT(n, 40u) << "only a damaged magic or Header may fail Open: "
                          << r.status().ToString();
        continue;
      }
      for (ReadOrder order : {ReadOrder::kFile, ReadOrder::kLogTime}) {
        Status s;
        const auto got = ReadMessages(*r.value(), order, &s);
        if (n == bytes.size()) {
          EXPECT_TRUE(s.ok()) << s.ToString();
          EXPECT_EQ(got.size(), written.size());
          continue;
        }
        if (order == ReadOrder::kFile) {
          // A prefix of what was written, and a clear reason to stop unless the data section is
          // complete (the summary is only an index).
          ASSERT_LE(got.size(), written.size());
          for (size_t i = 0; i < got.size(); ++i) {
            ASSERT_EQ(got[i].sequence, written[i].sequence) << c.name << " n=" << n;
            ASSERT_EQ(got[i].data, written[i].data) << c.name << " n=" << n;
          }
          if (!s.ok()) {
            EXPECT_NE(s.message().find("offset"), std::string::npos) << s.message();
            if (!got.empty()) ++partial_reads;
          } else {
            EXPECT_EQ(got.size(), written.size()) << c.name << " n=" << n;
          }
        }
      }
    }
    EXPECT_GT(partial_reads, 0u) << c.name;
    fs::remove(path);
  }
}

}  // namespace
}  // namespace h2r::mcap
