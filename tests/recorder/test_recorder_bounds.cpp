// The recorder core against floods (defence in depth): a file only for a requested episode
// (what comes before its request waits for it; what never gets one is counted and dropped), at
// most max_open_files open, a request-only file of a simulator that is not on the bus making
// room first, and a real episode amid a flood recorded whole.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <thread>

#include "mcap/reader.h"
#include "recorder.h"

namespace h2r::recorder {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

template <typename T>
bus::CdrSample Sample(const T& msg) {
  bus::CdrSample s;
  s.topic = &bus::Topic<T>();
  s.bytes = bus::SerializeCdr(msg);
  s.source_wall_ns = s.received_wall_ns = WallNowNs();
  return s;
}

bus::CdrSample Request(const std::string& episode, const std::string& simulator) {
  EpisodeRequest r;
  r.episode_id = episode;
  r.simulator_id = simulator;
  return Sample(r);
}

bus::CdrSample Status(const std::string& episode) {
  EpisodeStatus s;
  s.episode_id = episode;
  return Sample(s);
}

bus::CdrSample Beat(const std::string& instance) {
  ServiceHeartbeat hb;
  hb.instance = instance;
  hb.service = "h2r-simulator";
  return Sample(hb);
}

bus::CdrSample Outcome(const std::string& episode) {
  EpisodeOutcome o;
  o.episode_id = episode;
  return Sample(o);
}

size_t FilesIn(const fs::path& dir) {
  size_t n = 0;
  for (const auto& f : fs::directory_iterator(dir)) n += f.is_regular_file();
  return n;
}

size_t MessagesIn(const fs::path& file) {
  auto reader = mcap::Reader::Open(file.string());
  EXPECT_TRUE(reader.ok()) << file;
  if (!reader.ok() || !reader.value()->statistics()) return 0;
  return reader.value()->statistics()->message_count;
}

struct TempDir {
  fs::path path = fs::temp_directory_path() / ("h2r-bounds-" + std::to_string(getpid()));
  TempDir() {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
};

TEST(RecorderBounds, NoFileWithoutARequestAndWhatCameBeforeItIsKept) {
  TempDir dir;
  Config config;
  config.out_dir = dir.path.string();
  config.hold_unrequested_s = 0.3;
  config.foxglove_views = false;
  Totals totals;
  {
    Recorder rec(config);
    for (int i = 0; i < 500; ++i) rec.Push(Status("flood-" + std::to_string(i)));
    rec.Push(Status("real"));  // before its request: held, then written
    rec.Push(Request("real", ""));
    rec.Push(Outcome("real"));
    std::this_thread::sleep_for(800ms);  // past the hold: the flood is dropped
    EXPECT_LE(rec.open_files(), 1u);
    rec.Stop();
    totals = rec.totals();
  }
  EXPECT_EQ(totals.unrequested, 500u);
  EXPECT_EQ(FilesIn(dir.path), 1u);
  EXPECT_EQ(MessagesIn(dir.path / "real.mcap"), 3u);  // status, request, outcome
}

TEST(RecorderBounds, AtMostMaxOpenFilesAndARealEpisodeAmidAFloodIsRecordedWhole) {
  TempDir dir;
  Config config;
  config.out_dir = dir.path.string();
  config.max_open_files = 8;
  config.foxglove_views = false;
  Totals totals;
  {
    Recorder rec(config);
    rec.Push(Beat("h2r-simulator@host:1"));
    rec.Push(Request("real", "h2r-simulator@host:1"));
    for (int i = 0; i < 2000; ++i) {
      rec.Push(Request("flood-" + std::to_string(i), "nobody"));
      if (i == 1000) rec.Push(Status("real"));
    }
    rec.Push(Outcome("real"));
    for (int i = 0; i < 100 && rec.totals().evicted < 1993; ++i) std::this_thread::sleep_for(20ms);
    EXPECT_LE(rec.open_files(), 8u);
    rec.Stop();
    totals = rec.totals();
  }
  EXPECT_EQ(totals.refused, 0u);
  EXPECT_GE(totals.evicted, 1993u);
  EXPECT_EQ(totals.errors, 0u);
  ASSERT_TRUE(fs::exists(dir.path / "real.mcap"));
  EXPECT_EQ(MessagesIn(dir.path / "real.mcap"), 3u);  // request, status, outcome
}

TEST(RecorderBounds, FullOfEpisodesInProgressANewOneIsRefusedAndReported) {
  TempDir dir;
  Config config;
  config.out_dir = dir.path.string();
  config.max_open_files = 2;
  config.foxglove_views = false;
  Recorder rec(config);
  rec.Push(Beat("sim"));
  for (const char* id : {"a", "b", "c"}) {
    rec.Push(Request(id, "sim"));
    rec.Push(Status(id));
  }
  for (int i = 0; i < 100 && rec.totals().refused == 0; ++i) std::this_thread::sleep_for(20ms);
  EXPECT_EQ(rec.totals().refused, 1u);
  bool reported = false;
  for (const RecordingStatus& s : rec.TakeStatuses()) reported |= s.episode_id == "c" && !s.ok;
  EXPECT_TRUE(reported);
  rec.Stop();
}

}  // namespace
}  // namespace h2r::recorder
