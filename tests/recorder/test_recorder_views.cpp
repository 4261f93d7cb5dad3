// The recorder writes Foxglove's views (foxglove/views.h) beside the messages they come from:
// a JPEG CompressedImage per camera frame, the scene, the two attention images, each on its own
// channel with foxglove::... as schema name and interfaces/foxglove.idl as schema, and with a
// zero drop count; with foxglove_views off, none of them.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <map>

#include "info.h"
#include "mcap/reader.h"
#include "recorder.h"

namespace h2r::recorder {
namespace {

namespace fs = std::filesystem;

template <typename T>
bus::CdrSample Sample(const T& msg, int64_t wall_ns) {
  bus::CdrSample s;
  s.topic = &bus::Topic<T>();
  s.bytes = bus::SerializeCdr(msg);
  s.source_wall_ns = s.received_wall_ns = wall_ns;
  return s;
}

std::map<std::string, std::pair<uint64_t, std::string>> RecordEpisode(bool views,
                                                                      const fs::path& dir) {
  fs::remove_all(dir);
  fs::create_directories(dir);
  Config config;
  config.out_dir = dir.string();
  config.foxglove_views = views;
  {
    Recorder rec(config);
    EpisodeRequest r;
    r.episode_id = "ep";
    rec.Push(Sample(r, 1000));
    WorldState w;
    w.episode_id = "ep";
    w.seq = 5;
    w.objects.push_back({"cup_1", "cup", "red", "round", "small", {}, {0.1, 0.1, 0.1}, 1});
    rec.Push(Sample(w, 2000));
    CameraImage c;
    c.episode_id = "ep";
    c.world_seq = 5;
    c.camera = "robot";
    c.width = 16;
    c.height = 12;
    c.step = 48;
    c.data.assign(16 * 12 * 3, 90);
    rec.Push(Sample(c, 3000));
    AttentionMap a;
    a.episode_id = "ep";
    a.image_world_seq = 5;
    a.grid_cols = a.grid_rows = 2;
    a.attention2 = {0.7f, 0.1f, 0.1f, 0.1f};
    a.target_attention = {0.1f, 0.1f, 0.1f, 0.7f};
    rec.Push(Sample(a, 4000));
    rec.Stop();
  }
  auto reader = mcap::Reader::Open((dir / "ep.mcap").string());
  EXPECT_TRUE(reader.ok());
  std::map<std::string, std::pair<uint64_t, std::string>> out;  // topic -> (count, schema)
  if (!reader.ok()) return out;
  EXPECT_TRUE(reader.value()
                  ->ForEachMessage([&](const mcap::MessageView& v) {
                    ++out[v.channel.topic].first;
                    out[v.channel.topic].second = v.schema ? v.schema->name : "";
                    if (v.channel.topic.rfind("foxglove/", 0) == 0) {
                      const std::string idl(v.schema->data.begin(), v.schema->data.end());
                      EXPECT_NE(idl.find("module foxglove"), std::string::npos);
                      EXPECT_EQ(v.message.log_time,
                                v.channel.topic == "foxglove/scene"                      ? 2000u
                                : v.channel.topic.find("attention") != std::string::npos ? 4000u
                                                                                         : 3000u);
                    }
                  })
                  .ok());
  auto summary = Summarize((dir / "ep.mcap").string());
  EXPECT_TRUE(summary.ok());
  if (summary.ok()) {
    EXPECT_TRUE(summary.value().problems.empty());
    // Every channel of the file has its drop count, views included.
    EXPECT_EQ(summary.value().drops.size(), summary.value().channels.size());
  }
  fs::remove_all(dir);
  return out;
}

TEST(RecorderViews, WritesFoxgloveViewsBesideTheirSources) {
  const fs::path dir = fs::temp_directory_path() / ("h2r-views-" + std::to_string(getpid()));
  const auto got = RecordEpisode(true, dir);
  using P = std::pair<uint64_t, std::string>;
  EXPECT_EQ(got.at("foxglove/camera/robot"), P(1, "foxglove::CompressedImage"));
  EXPECT_EQ(got.at("foxglove/scene"), P(1, "foxglove::SceneUpdate"));
  EXPECT_EQ(got.at("foxglove/attention/second"), P(1, "foxglove::CompressedImage"));
  EXPECT_EQ(got.at("foxglove/attention/target"), P(1, "foxglove::CompressedImage"));
  EXPECT_EQ(got.at("h2r/CameraImage"), P(1, "h2r::CameraImage"));
  EXPECT_EQ(got.size(), 8u);  // request, world, camera, attention and the four views
}

TEST(RecorderViews, NoneWhenTurnedOff) {
  const fs::path dir = fs::temp_directory_path() / ("h2r-noviews-" + std::to_string(getpid()));
  const auto got = RecordEpisode(false, dir);
  EXPECT_EQ(got.size(), 4u);
  for (const auto& [topic, n] : got) EXPECT_EQ(topic.rfind("foxglove/", 0), std::string::npos);
}

}  // namespace
}  // namespace h2r::recorder
