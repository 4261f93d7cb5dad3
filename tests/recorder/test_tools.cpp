// h2r info (Summarize, FormatText, ToJson) and h2r recover on damaged and unfinished files.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>

#include "info.h"
#include "mcap/codec.h"
#include "mcap/reader.h"
#include "mcap/writer.h"
#include "recover.h"
#include "tests/support/process.h"

namespace h2r::recorder {
namespace {

namespace fs = std::filesystem;

std::string TempPath(const std::string& name) {
  return h2r::testing::TempPath("tools-test", name + ".mcap").string();
}

std::vector<uint8_t> ReadAll(const std::string& path) {
  const std::string bytes = h2r::testing::Slurp(path);
  return {bytes.begin(), bytes.end()};
}

void WriteAll(const std::string& path, std::span<const uint8_t> bytes) {
  std::ofstream(path, std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()),
             static_cast<std::streamsize>(bytes.size()));
}

// Writes `n` messages round-robin on two channels (sizes seeded), optionally without Close.
void Write(mcap::Writer& w, int n, uint64_t seed, int first_sequence = 0) {
  std::mt19937_64 rng(seed);
  for (int i = 0; i < n; ++i) {
    std::vector<uint8_t> data(50 + rng() % 200, static_cast<uint8_t>(i));
    const auto channel = static_cast<mcap::ChannelId>(i % 2);
    const uint64_t t = 5000 + 100 * static_cast<uint64_t>(first_sequence + i);
    ASSERT_TRUE(w.Write({channel, static_cast<uint32_t>(first_sequence + i), t, t, data}).ok());
  }
}

std::unique_ptr<mcap::Writer> OpenWriter(const std::string& path, mcap::WriterOptions options) {
  auto opened = mcap::Writer::Open(path, options);
  EXPECT_TRUE(opened.ok()) << opened.status().ToString();
  auto w = std::move(opened).value();
  auto schema = w->AddSchema("h2r::WorldState", "omgidl", std::string_view("module h2r {};"));
  EXPECT_TRUE(w->AddChannel(schema.value(), "h2r/WorldState", "cdr", {}).ok());
  EXPECT_TRUE(w->AddChannel(schema.value(), "h2r/CameraImage", "cdr", {}).ok());
  return w;
}

// Messages in one chunk of a file.
uint64_t MessagesInChunk(mcap::Reader& r, const mcap::ChunkIndex& ci) {
  std::vector<uint8_t> records;
  EXPECT_TRUE(r.ReadChunk(ci, &records).ok());
  uint64_t n = 0;
  for (uint64_t pos = 0; pos + 9 <= records.size();) {
    uint64_t length;
    std::memcpy(&length, records.data() + pos + 1, 8);
    n += records[pos] == static_cast<uint8_t>(mcap::Opcode::kMessage);
    pos += 9 + length;
  }
  return n;
}

std::vector<uint32_t> Sequences(const std::string& path, mcap::Status* status) {
  std::vector<uint32_t> out;
  auto r = mcap::Reader::Open(path);
  if (!r.ok()) {
    *status = r.status();
    return out;
  }
  *status = r.value()->ForEachMessage(
      [&](const mcap::MessageView& v) { out.push_back(v.message.sequence); },
      mcap::ReadOrder::kFile);
  return out;
}

TEST(Info, CountsChannelsDropsAndMetadata) {
  const std::string path = TempPath("info");
  {
    auto w = OpenWriter(path, {});
    Write(*w, 41, 1);
    ASSERT_TRUE(
        w->WriteMetadata(kDropsMetadataName, {{"h2r/CameraImage", "5"}, {"h2r/WorldState", "0"}})
            .ok());
    ASSERT_TRUE(w->WriteMetadata("episode", {{"episode_id", "ep-9"}}).ok());
    ASSERT_TRUE(w->Close().ok());
  }
  auto s = Summarize(path);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  const RecordingSummary& sum = s.value();
  EXPECT_TRUE(sum.indexed);
  EXPECT_TRUE(sum.problems.empty()) << sum.problems.front();
  EXPECT_EQ(sum.messages, 41u);
  ASSERT_EQ(sum.channels.size(), 2u);
  EXPECT_EQ(sum.channels[0].topic, "h2r/WorldState");
  EXPECT_EQ(sum.channels[0].schema, "h2r::WorldState");
  EXPECT_EQ(sum.channels[0].count, 21u);
  EXPECT_EQ(sum.channels[1].count, 20u);
  EXPECT_EQ(sum.start_ns, 5000u);
  EXPECT_EQ(sum.end_ns, 5000u + 100 * 40);
  EXPECT_EQ(sum.compression, std::vector<std::string>{"zstd"});
  EXPECT_EQ(sum.chunks, 1u);
  EXPECT_EQ(sum.drops.at("h2r/CameraImage"), 5u);
  EXPECT_EQ(sum.metadata.size(), 2u);

  const nlohmann::json j = ToJson(sum);
  EXPECT_EQ(j["messages"], 41);
  EXPECT_EQ(j["channels"][1]["topic"], "h2r/CameraImage");
  EXPECT_EQ(j["channels"][1]["schema"], "h2r::WorldState");
  EXPECT_EQ(j["channels"][1]["count"], 20);
  EXPECT_EQ(j["drops"]["h2r/CameraImage"], 5);
  EXPECT_EQ(j["start_ns"], 5000);
  EXPECT_EQ(j["compression"][0], "zstd");
  EXPECT_EQ(j["metadata"][1]["metadata"]["episode_id"], "ep-9");
  const std::string text = FormatText(sum);
  EXPECT_NE(text.find("h2r/CameraImage"), std::string::npos) << text;
  EXPECT_NE(text.find("drops:       5"), std::string::npos) << text;
  fs::remove(path);
}

TEST(Info, UnfinishedFileIsCountedAndFlagged) {
  const std::string path = TempPath("info_unfinished");
  mcap::WriterOptions options;
  options.compression = mcap::Compression::kLz4;
  options.chunk_size = 1000;
  auto w = OpenWriter(path, options);
  Write(*w, 30, 2);
  ASSERT_TRUE(w->WriteMetadata(kDropsMetadataName, {{"h2r/WorldState", "x1"}}).ok());
  ASSERT_TRUE(w->Flush().ok());
  const std::vector<uint8_t> bytes = ReadAll(path);  // what a SIGKILL now would leave
  ASSERT_TRUE(w->Close().ok());
  WriteAll(path, bytes);
  auto s = Summarize(path);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_FALSE(s.value().indexed);
  EXPECT_EQ(s.value().messages, 30u);
  EXPECT_EQ(s.value().compression, std::vector<std::string>{"lz4"});
  EXPECT_GE(s.value().problems.size(), 2u);  // no summary, no Data End, bad drop count
  bool saw_bad_count = false;
  for (const auto& p : s.value().problems) saw_bad_count |= p.find("'x1'") != std::string::npos;
  EXPECT_TRUE(saw_bad_count);
  EXPECT_FALSE(Summarize("/nonexistent.mcap").ok());
  fs::remove(path);
}

TEST(Recover, TruncatedMidChunkKeepsEveryCompleteChunk) {
  const std::string path = TempPath("rec_trunc");
  const std::string out = TempPath("rec_trunc_out");
  mcap::WriterOptions options;
  options.chunk_size = 1500;
  {
    auto w = OpenWriter(path, options);
    Write(*w, 200, 3);
    ASSERT_TRUE(w->Close().ok());
  }
  auto r = mcap::Reader::Open(path);
  ASSERT_TRUE(r.ok());
  const auto chunks = r.value()->chunk_indexes();
  ASSERT_GT(chunks.size(), 8u);
  const size_t k = 6;
  uint64_t before = 0;
  for (size_t i = 0; i < k; ++i) before += MessagesInChunk(*r.value(), chunks[i]);
  const uint64_t in_chunk_k = MessagesInChunk(*r.value(), chunks[k]);
  std::vector<uint8_t> bytes = ReadAll(path);
  bytes.resize(chunks[k].chunk_start_offset + chunks[k].chunk_length / 2);
  WriteAll(path, bytes);

  const RecoverResult res = Recover(path, out);
  ASSERT_TRUE(res.status.ok()) << res.status.ToString();
  EXPECT_EQ(res.messages_kept, before);
  EXPECT_EQ(res.chunks_kept, k);
  EXPECT_EQ(res.chunks_bad, 0u);
  EXPECT_FALSE(res.lost_exact);
  EXPECT_FALSE(res.input_was_complete);
  EXPECT_GE(res.messages_lost_estimate, in_chunk_k / 2) << res.tail;
  EXPECT_LE(res.messages_lost_estimate, in_chunk_k * 2) << res.tail;
  EXPECT_NE(res.tail.find("truncated Chunk"), std::string::npos) << res.tail;

  // The output is complete and holds exactly the kept messages, in order.
  auto rec = mcap::Reader::Open(out);
  ASSERT_TRUE(rec.ok());
  EXPECT_TRUE(rec.value()->has_summary()) << rec.value()->summary_status().ToString();
  EXPECT_EQ(rec.value()->statistics()->message_count, before);
  mcap::Status s;
  const auto seqs = Sequences(out, &s);
  EXPECT_TRUE(s.ok()) << s.ToString();
  ASSERT_EQ(seqs.size(), before);
  for (size_t i = 0; i < seqs.size(); ++i) EXPECT_EQ(seqs[i], i);
  fs::remove(path);
  fs::remove(out);
}

TEST(Recover, WriterKilledWithSigkill) {
  const std::string path = TempPath("rec_kill");
  const std::string out = TempPath("rec_kill_out");
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    // The recorder: 120 messages reach the file (Flush), 9 more stay in the open chunk.
    mcap::WriterOptions options;
    options.chunk_size = 4000;
    auto opened = mcap::Writer::Open(path, options);
    if (!opened.ok()) ::_exit(2);
    auto& w = *opened.value();
    auto schema = w.AddSchema("h2r::WorldState", "omgidl", std::string_view("module h2r {};"));
    (void)w.AddChannel(schema.value(), "h2r/WorldState", "cdr", {});
    (void)w.AddChannel(schema.value(), "h2r/CameraImage", "cdr", {});
    for (uint32_t i = 0; i < 129; ++i) {
      std::vector<uint8_t> data(100, static_cast<uint8_t>(i));
      if (!w.Write({static_cast<mcap::ChannelId>(i % 2), i, 10 * i, 10 * i, data}).ok()) {
        ::_exit(3);
      }
      if (i == 119 && !w.Flush().ok()) ::_exit(4);
    }
    ::raise(SIGKILL);
    ::_exit(5);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << status;

  auto broken = mcap::Reader::Open(path);
  ASSERT_TRUE(broken.ok());
  EXPECT_FALSE(broken.value()->has_summary());

  const RecoverResult res = Recover(path, out);
  ASSERT_TRUE(res.status.ok()) << res.status.ToString();
  EXPECT_EQ(res.messages_kept, 120u);
  EXPECT_EQ(res.messages_lost_estimate, 0u);  // the open chunk never reached the file
  EXPECT_GT(res.chunks_kept, 1u);
  EXPECT_FALSE(res.input_was_complete);
  auto sum = Summarize(out);
  ASSERT_TRUE(sum.ok());
  EXPECT_TRUE(sum.value().indexed);
  EXPECT_EQ(sum.value().messages, 120u);
  EXPECT_TRUE(sum.value().problems.empty());
  fs::remove(path);
  fs::remove(out);
}

TEST(Recover, BadChunkCrcIsDroppedAndCountedExactly) {
  const std::string path = TempPath("rec_crc");
  const std::string out = TempPath("rec_crc_out");
  mcap::WriterOptions options;
  options.compression = mcap::Compression::kNone;
  options.chunk_size = 1500;
  {
    auto w = OpenWriter(path, options);
    Write(*w, 100, 4);
    ASSERT_TRUE(w->WriteMetadata("episode", {{"id", "x"}}).ok());
    ASSERT_TRUE(w->Close().ok());
  }
  auto r = mcap::Reader::Open(path);
  ASSERT_TRUE(r.ok());
  const auto chunks = r.value()->chunk_indexes();
  ASSERT_GT(chunks.size(), 3u);
  const uint64_t in_bad = MessagesInChunk(*r.value(), chunks[2]);
  std::vector<uint8_t> bytes = ReadAll(path);
  bytes[chunks[2].chunk_start_offset + chunks[2].chunk_length - 3] ^= 0xFF;  // a payload byte
  WriteAll(path, bytes);

  const RecoverResult res = Recover(path, out);
  ASSERT_TRUE(res.status.ok()) << res.status.ToString();
  EXPECT_EQ(res.chunks_bad, 1u);
  EXPECT_EQ(res.chunks_kept, chunks.size() - 1);
  EXPECT_EQ(res.messages_kept, 100u - in_bad);
  EXPECT_EQ(res.messages_lost_estimate, in_bad);
  EXPECT_TRUE(res.lost_exact);
  EXPECT_TRUE(res.input_was_complete);
  auto sum = Summarize(out);
  ASSERT_TRUE(sum.ok());
  EXPECT_EQ(sum.value().messages, 100u - in_bad);
  EXPECT_EQ(sum.value().compression, std::vector<std::string>{"none"});
  ASSERT_EQ(sum.value().metadata.size(), 1u);
  fs::remove(path);
  fs::remove(out);
}

TEST(Recover, CompleteFileIsCopiedWhole) {
  const std::string path = TempPath("rec_whole");
  const std::string out = TempPath("rec_whole_out");
  {
    auto w = OpenWriter(path, {});
    Write(*w, 57, 5);
    ASSERT_TRUE(w->Close().ok());
  }
  const RecoverResult res = Recover(path, out);
  ASSERT_TRUE(res.status.ok()) << res.status.ToString();
  EXPECT_EQ(res.messages_kept, 57u);
  EXPECT_EQ(res.messages_lost_estimate, 0u);
  EXPECT_TRUE(res.lost_exact);
  EXPECT_TRUE(res.input_was_complete);
  EXPECT_EQ(Recover(path, path).status.code(), mcap::StatusCode::kInvalidArgument);
  const std::vector<uint8_t> junk = {1, 2, 3};
  WriteAll(path, junk);
  EXPECT_EQ(Recover(path, out).status.code(), mcap::StatusCode::kBadMagic);
  fs::remove(path);
  fs::remove(out);
}

}  // namespace
}  // namespace h2r::recorder
