// The recorder core's drop accounting: a drop is counted against its episode and topic, each
// file carries its own episode's counts (every topic of the file, zeros included), heartbeats
// dropped while a file is open count in that file, and the totals add up. The queue bound is
// made tiny so that exactly the large messages are dropped: deterministic, no timing.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <map>

#include "info.h"
#include "recorder.h"

namespace h2r::recorder {
namespace {

namespace fs = std::filesystem;

template <typename T>
bus::CdrSample Sample(const T& msg) {
  bus::CdrSample s;
  s.topic = &bus::Topic<T>();
  s.bytes = bus::SerializeCdr(msg);
  s.source_wall_ns = s.received_wall_ns = WallNowNs();
  return s;
}

bus::CdrSample Image(const std::string& episode, size_t bytes) {
  CameraImage c;
  c.episode_id = episode;
  c.data.assign(bytes, 7);
  return Sample(c);
}

bus::CdrSample Request(const std::string& episode) {
  EpisodeRequest r;
  r.episode_id = episode;
  r.participant = "p1";
  return Sample(r);
}

std::map<std::string, uint64_t> DropsIn(const fs::path& file) {
  auto summary = Summarize(file.string());
  EXPECT_TRUE(summary.ok()) << summary.status().ToString();
  if (!summary.ok()) return {};
  EXPECT_TRUE(summary.value().problems.empty());
  return summary.value().drops;
}

TEST(RecorderDrops, CountedPerEpisodeAndTopicAndWrittenIntoEachFile) {
  const fs::path dir = fs::temp_directory_path() / ("h2r-drops-" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  Config config;
  config.out_dir = dir.string();
  config.queue_bytes = 4096;  // small messages fit, 64 KB images never do
  Totals totals;
  {
    Recorder rec(config);
    rec.Push(Request("ep-a"));
    rec.Push(Request("ep-b"));
    // Let the writer open both files before the heartbeat drop below.
    for (int i = 0; i < 500 && rec.open_files() < 2; ++i) usleep(2000);
    ASSERT_EQ(rec.open_files(), 2u);
    for (int i = 0; i < 3; ++i) rec.Push(Image("ep-a", 64 << 10));
    rec.Push(Image("ep-b", 64 << 10));
    rec.Push(Image("ep-b", 100));  // fits: recorded
    ServiceHeartbeat h;
    h.service = "h2r-simulator";
    h.instance = std::string(8000, 'x');  // too big: dropped, belongs to no episode
    rec.Push(Sample(h));
    rec.Stop();
    totals = rec.totals();
  }
  EXPECT_EQ(totals.dropped, 5u);
  EXPECT_EQ(totals.dropped_by_topic["h2r/CameraImage"], 4u);
  EXPECT_EQ(totals.dropped_by_topic["h2r/ServiceHeartbeat"], 1u);
  EXPECT_EQ(totals.errors, 0u);
  const std::map<std::string, uint64_t> a = DropsIn(dir / "ep-a.mcap");
  const std::map<std::string, uint64_t> b = DropsIn(dir / "ep-b.mcap");
  // ep-a: its request (recorded, 0 drops), 3 images dropped, the heartbeat dropped while open.
  EXPECT_EQ(a, (std::map<std::string, uint64_t>{
                   {"h2r/EpisodeRequest", 0}, {"h2r/CameraImage", 3}, {"h2r/ServiceHeartbeat", 1}}));
  // ep-b: one image dropped, one recorded.
  EXPECT_EQ(b, (std::map<std::string, uint64_t>{
                   {"h2r/EpisodeRequest", 0}, {"h2r/CameraImage", 1}, {"h2r/ServiceHeartbeat", 1}}));
  fs::remove_all(dir);
}

TEST(RecorderDrops, LateMessagesNeverReopenAClosedFile) {
  const fs::path dir = fs::temp_directory_path() / ("h2r-late-" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  Config config;
  config.out_dir = dir.string();
  config.close_after_s = 0.0;
  Totals totals;
  {
    Recorder rec(config);
    rec.Push(Request("ep-c"));
    EpisodeOutcome o;
    o.episode_id = "ep-c";
    rec.Push(Sample(o));
    for (int i = 0; i < 1000 && rec.totals().files == 0; ++i) usleep(2000);
    for (int i = 0; i < 1000 && rec.open_files() != 0; ++i) usleep(2000);  // closed
    ASSERT_EQ(rec.open_files(), 0u);
    rec.Push(Image("ep-c", 100));  // after the file closed
    rec.Stop();
    totals = rec.totals();
  }
  EXPECT_EQ(totals.files, 1u);
  EXPECT_EQ(totals.late, 1u);
  auto summary = Summarize((dir / "ep-c.mcap").string());
  ASSERT_TRUE(summary.ok());
  EXPECT_EQ(summary.value().messages, 2u) << "the closed file was reopened or truncated";
  fs::remove_all(dir);
}

// A writer that falls behind stores chunks uncompressed rather than fall further behind; the
// file still reads whole. With a threshold of one byte every batch is "behind"; with 0, never.
TEST(RecorderBehind, StoresChunksUncompressedWhileBehind) {
  for (const size_t behind : {size_t{1}, size_t{0}}) {
    const fs::path dir = fs::temp_directory_path() /
                         ("h2r-behind-" + std::to_string(getpid()) + "-" + std::to_string(behind));
    fs::remove_all(dir);
    fs::create_directories(dir);
    Config config;
    config.out_dir = dir.string();
    config.store_when_behind_bytes = behind;
    config.writer.chunk_size = 1024;  // every image closes its chunk as it is written
    Totals totals;
    {
      Recorder rec(config);
      rec.Push(Request("ep-d"));
      for (int i = 0; i < 4; ++i) rec.Push(Image("ep-d", 64 << 10));
      rec.Stop();
      totals = rec.totals();
    }
    auto summary = Summarize((dir / "ep-d.mcap").string());
    ASSERT_TRUE(summary.ok()) << summary.status().ToString();
    EXPECT_TRUE(summary.value().problems.empty());
    EXPECT_EQ(summary.value().messages, 5u);
    const std::vector<std::string>& c = summary.value().compression;
    if (behind == 1) {
      EXPECT_GE(totals.stored_chunks, 1u);
      EXPECT_NE(std::find(c.begin(), c.end(), "none"), c.end());
    } else {
      EXPECT_EQ(totals.stored_chunks, 0u);
      EXPECT_EQ(c, std::vector<std::string>{"zstd"});
    }
    fs::remove_all(dir);
  }
}

}  // namespace
}  // namespace h2r::recorder
