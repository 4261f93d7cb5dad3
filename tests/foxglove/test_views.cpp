// foxglove/views: what Foxglove's panels get from the h2r topics. The views' bytes are checked
// by the reference decoder (@foxglove/omgidl-serialization, from the schema interfaces/
// foxglove.idl that the file carries) field by field, and the JPEGs by decoding them back.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <set>

#include "tests/recorder/reference_readers.h"
#include "bus/topics.h"
#include "mcap/writer.h"
#include "views.h"

namespace h2r::foxglove {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

CameraImage Frame(const std::string& episode, uint64_t seq, uint8_t r, uint8_t g, uint8_t b) {
  CameraImage img;
  img.episode_id = episode;
  img.sim_time_ns = 1'500'000'000 + static_cast<int64_t>(seq) * 66'000'000;
  img.world_seq = seq;
  img.camera = "robot";
  img.width = 32;
  img.height = 24;
  img.step = 32 * 3;
  img.data.resize(32 * 24 * 3);
  for (size_t i = 0; i < img.data.size(); i += 3) {
    img.data[i] = r;
    img.data[i + 1] = g;
    img.data[i + 2] = b;
  }
  return img;
}

// The JPEG inside an encoded CompressedImage: after the header (4), Time (8) and frame_id.
std::vector<uint8_t> JpegOf(const std::vector<uint8_t>& cdr) {
  uint32_t n;
  std::memcpy(&n, cdr.data() + 12, 4);
  size_t at = 16 + n;
  at = (at - 4 + 3) / 4 * 4 + 4;
  uint32_t size;
  std::memcpy(&size, cdr.data() + at, 4);
  return {cdr.begin() + static_cast<long>(at) + 4, cdr.begin() + static_cast<long>(at + 4 + size)};
}

WorldState World(const std::string& episode, int64_t t) {
  WorldState w;
  w.episode_id = episode;
  w.sim_time_ns = t;
  w.objects.push_back({"cup_1",
                       "cup",
                       "red",
                       "round",
                       "small",
                       Pose{{0.5, 0.1, 0.8}, {1, 0, 0, 0}},
                       {0.08, 0.08, 0.1},
                       3});
  w.places.push_back(
      {"table_left", "table_area", Pose{{0.4, 0.3, 0.75}, {1, 0, 0, 0}}, {0.3, 0.3, 0.01}});
  BodyState cup;
  cup.name = "cup_1";
  cup.mesh = "cup_mug.obj";
  cup.color = {0.9f, 0.1f, 0.1f, 1};
  w.bodies.push_back(cup);
  for (int i = 1; i <= 3; ++i) {
    BodyState link;
    link.name = "link_" + std::to_string(i);
    link.mesh = "jaco_link_" + std::to_string(i) + ".obj";
    link.pose.position = {0, 0, 0.2 * i};
    w.bodies.push_back(link);
  }
  w.end_effector.position = {0.1, 0.2, 0.9};
  return w;
}

TEST(Views, CameraFramesBecomeJpegCompressedImagesOnTheirOwnTopics) {
  Views views;
  auto out = views.OnCameraImage(Frame("ep", 1, 200, 40, 30));
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].topic, "foxglove/camera/robot");
  EXPECT_STREQ(out[0].schema, kCompressedImage);
  EXPECT_EQ(out[0].cdr[1], 0x01);  // XCDR1 little endian
  const cv::Mat bgr = cv::imdecode(JpegOf(out[0].cdr), cv::IMREAD_COLOR);
  ASSERT_EQ(bgr.cols, 32);
  ASSERT_EQ(bgr.rows, 24);
  const cv::Vec3b px = bgr.at<cv::Vec3b>(12, 16);
  EXPECT_NEAR(px[2], 200, 6);  // R
  EXPECT_NEAR(px[1], 40, 6);
  EXPECT_NEAR(px[0], 30, 6);
  CameraImage observer = Frame("ep", 1, 0, 0, 0);
  observer.camera = "observer";
  EXPECT_EQ(views.OnCameraImage(observer).at(0).topic, "foxglove/camera/observer");
  // A frame whose bytes do not match its size gives nothing, and no crash.
  CameraImage bad = Frame("ep", 2, 0, 0, 0);
  bad.data.resize(10);
  EXPECT_TRUE(views.OnCameraImage(bad).empty());
  bad.encoding = "bayer";
  EXPECT_TRUE(views.OnCameraImage(bad).empty());
}

TEST(Views, AttentionIsLaidOverTheFrameTheFusionUsed) {
  Views views;
  views.OnCameraImage(Frame("ep", 7, 0, 0, 0));        // black: the frame used
  views.OnCameraImage(Frame("ep", 8, 255, 255, 255));  // white: a later one
  AttentionMap map;
  map.episode_id = "ep";
  map.sim_time_ns = 2'000'000'000;
  map.image_world_seq = 7;
  map.grid_cols = 4;
  map.grid_rows = 3;
  map.attention2.assign(12, 0.0f);
  map.attention2[0] = 1.0f;  // all of it on the top-left cell
  map.target_attention.assign(12, 0.0f);
  map.target_attention[11] = 1.0f;
  auto out = views.OnAttentionMap(map);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].topic, kAttentionSecondTopic);
  EXPECT_EQ(out[1].topic, kAttentionTargetTopic);
  const cv::Mat second = cv::imdecode(JpegOf(out[0].cdr), cv::IMREAD_COLOR);
  ASSERT_EQ(second.cols, 32);
  // Over a black frame: the hot corner is red (JET's top), the cold far corner blue, and
  // neither is white (the later frame was not used).
  const cv::Vec3b hot = second.at<cv::Vec3b>(1, 1), cold = second.at<cv::Vec3b>(22, 30);
  EXPECT_GT(hot[2], 60);
  EXPECT_LT(hot[0], 40);
  EXPECT_GT(cold[0], 40);
  EXPECT_LT(cold[2], 40);
  const cv::Mat target = cv::imdecode(JpegOf(out[1].cdr), cv::IMREAD_COLOR);
  // The target layer's heat is in the opposite corner: red there, blue where the second was hot.
  EXPECT_GT(target.at<cv::Vec3b>(22, 30)[2], target.at<cv::Vec3b>(22, 30)[0]);
  EXPECT_GT(target.at<cv::Vec3b>(1, 1)[0], target.at<cv::Vec3b>(1, 1)[2]);
  // A map whose frame has not come yet waits for it: the frame brings the views along.
  map.image_world_seq = 9;
  EXPECT_TRUE(views.OnAttentionMap(map).empty());
  EXPECT_EQ(views.attention_without_frame(), 0u);
  const auto with_frame = views.OnCameraImage(Frame("ep", 9, 0, 0, 0));
  ASSERT_EQ(with_frame.size(), 3u);  // the camera view, then the two attention views
  EXPECT_EQ(with_frame[1].topic, kAttentionSecondTopic);
  EXPECT_EQ(with_frame[2].topic, kAttentionTargetTopic);
  // A map whose frame is gone (older than the frames kept), or that is unusable, gives nothing.
  map.image_world_seq = 3;
  EXPECT_TRUE(views.OnAttentionMap(map).empty());
  EXPECT_EQ(views.attention_without_frame(), 1u);
  // One still waiting when the episode is forgotten is counted then.
  map.image_world_seq = 99;
  EXPECT_TRUE(views.OnAttentionMap(map).empty());
  views.Forget("ep");
  EXPECT_EQ(views.attention_without_frame(), 2u);
  views.OnCameraImage(Frame("ep", 7, 0, 0, 0));
  map.image_world_seq = 7;
  map.attention2.resize(5);
  EXPECT_TRUE(views.OnAttentionMap(map).empty());
  views.Forget("ep");
  map.attention2.assign(12, 0.1f);
  EXPECT_TRUE(views.OnAttentionMap(map).empty());
}

TEST(Views, TheSceneIsUpdatedAtItsRatePerEpisode) {
  ViewsConfig config;
  config.scene_rate_hz = 10.0;
  Views views(config);
  EXPECT_EQ(views.OnWorldState(World("a", 0)).size(), 1u);
  EXPECT_EQ(views.OnWorldState(World("a", 50'000'000)).size(), 0u);
  EXPECT_EQ(views.OnWorldState(World("b", 50'000'000)).size(), 1u);
  EXPECT_EQ(views.OnWorldState(World("a", 100'000'000)).size(), 1u);
  EXPECT_EQ(views.OnWorldState(World("a", 150'000'000)).size(), 0u);
  // A state after the episode's outcome keeps to the schedule (replays give the same scenes).
  views.Forget("a");
  EXPECT_EQ(views.OnWorldState(World("a", 160'000'000)).size(), 0u);
  EXPECT_EQ(views.OnWorldState(World("a", 200'000'000)).size(), 1u);
}

TEST(Views, SceneDueSaysExactlyWhenAStateMakesAScene) {
  // The recorder decodes a world state only when SceneDue says so: it must agree with
  // OnWorldState on every state, over two interleaved episodes at 100 Hz and a restart.
  Views views;
  int scenes = 0;
  for (int i = 0; i < 60; ++i) {
    for (const char* id : {"a", "b"}) {
      const int64_t t = (std::string(id) == "b" ? 3'000'000 : 0) + i * 10'000'000LL;
      const bool due = views.SceneDue(id, t);
      const size_t made = views.OnWorldState(World(id, t)).size();
      EXPECT_EQ(due, made == 1) << id << " " << t;
      scenes += static_cast<int>(made);
    }
  }
  EXPECT_EQ(scenes, 12);  // 0.6 s of each at 10 Hz
  EXPECT_FALSE(views.SceneDue("a", 0)) << "a restarted episode follows its old schedule";
  EXPECT_TRUE(views.SceneDue("new", 0));
}

TEST(Views, TheReferenceDecoderReadsEveryViewFromTheStoredSchema) {
  if (const std::string why = recorder::testing::ReferenceReadersMissing(); !why.empty()) {
    GTEST_SKIP() << why;
  }
  const fs::path dir = recorder::testing::FreshTempDir("foxglove-views");
  const fs::path file = dir / "views.mcap";
  Views views;
  std::vector<ViewMessage> all;
  for (auto& v : views.OnCameraImage(Frame("ep", 7, 10, 20, 30))) all.push_back(std::move(v));
  for (auto& v : views.OnWorldState(World("ep", 1'250'000'000))) all.push_back(std::move(v));
  AttentionMap map;
  map.episode_id = "ep";
  map.sim_time_ns = 3'000'000'001;
  map.image_world_seq = 7;
  map.grid_cols = 2;
  map.grid_rows = 2;
  map.attention2 = {0.1f, 0.2f, 0.3f, 0.4f};
  map.target_attention = {0.4f, 0.3f, 0.2f, 0.1f};
  for (auto& v : views.OnAttentionMap(map)) all.push_back(std::move(v));
  ASSERT_EQ(all.size(), 4u);
  {
    auto w = mcap::Writer::Open(file.string(), {});
    ASSERT_TRUE(w.ok());
    std::map<std::string, mcap::ChannelId> channels;
    for (const ViewMessage& v : all) {
      if (!channels.contains(v.topic)) {
        auto schema = w.value()->AddSchema(v.schema, "omgidl", IdlText());
        ASSERT_TRUE(schema.ok());
        auto ch = w.value()->AddChannel(schema.value(), v.topic, "cdr", {});
        ASSERT_TRUE(ch.ok());
        channels[v.topic] = ch.value();
      }
      mcap::Message m{channels[v.topic], 0, static_cast<uint64_t>(v.sim_time_ns),
                      static_cast<uint64_t>(v.sim_time_ns), v.cdr};
      ASSERT_TRUE(w.value()->Write(m).ok());
    }
    ASSERT_TRUE(w.value()->Close().ok());
  }
  const json image = {{"timestamp", {{"sec", 1}, {"nsec", 962'000'000}}},
                      {"frame_id", "robot_camera"},
                      {"format", "jpeg"}};
  const json scene = {
      {"deletions",
       {{{"timestamp", {{"sec", 1}, {"nsec", 250'000'000}}}, {"type", 1}, {"id", ""}}}},
      {"entities",
       {{{"frame_id", "world"},
         {"id", "object/cup_1"},
         {"lifetime", {{"sec", 0}, {"nsec", 0}}},
         {"frame_locked", false},
         {"metadata",
          {{{"key", "category"}, {"value", "cup"}},
           {{"key", "color"}, {"value", "red"}},
           {{"key", "shape"}, {"value", "round"}},
           {{"key", "size"}, {"value", "small"}}}},
         {"arrows", json::array()},
         {"cubes",
          {{{"pose",
             {{"position", {{"x", 0.5}, {"y", 0.1}, {"z", 0.8}}},
              {"orientation", {{"x", 0}, {"y", 0}, {"z", 0}, {"w", 1}}}}},
            {"size", {{"x", 0.08}, {"y", 0.08}, {"z", 0.1}}},
            {"color",
             {{"r", 0.8999999761581421},
              {"g", 0.10000000149011612},
              {"b", 0.10000000149011612},
              {"a", 1}}}}}},
         {"texts", {{{"text", "cup_1"}, {"billboard", true}}}}},
        {{"id", "place/table_left"}, {"texts", {{{"text", "table_left"}}}}},
        {{"id", "arm"},
         {"spheres", json::array({json::object(), json::object(), json::object()})},
         {"lines", {{{"type", 0}, {"points", {{{"z", 0.2}}, {{"z", 0.4}}, {{"z", 0.6}}}}}}},
         {"arrows", {{{"pose", {{"position", {{"x", 0.1}, {"y", 0.2}, {"z", 0.9}}}}}}}}}}}};
  const json attention = {{"timestamp", {{"sec", 3}, {"nsec", 1}}}, {"format", "jpeg"}};
  const json expect = {{"topics",
                        {{"foxglove/camera/robot", {image}},
                         {"foxglove/scene", {scene}},
                         {"foxglove/attention/second", {attention}},
                         {"foxglove/attention/target", {attention}}}}};
  std::ofstream(dir / "expect.json") << expect.dump();
  std::string command = recorder::testing::ReferenceReaderCommand({file.string()});
  command.insert(command.find(".mjs'") + 5, " --expect '" + (dir / "expect.json").string() + "'");
  const auto [rc, output] = recorder::testing::RunCommand(command);
  EXPECT_EQ(rc, 0) << output;
  EXPECT_NE(output.find("\"decode_errors\":0"), std::string::npos) << output;
  if (!HasFailure()) fs::remove_all(dir);
}

// Every panel of the layout is placed, and every topic it names is one the recordings carry.
void CollectPanels(const json& node, std::vector<std::string>* out) {
  if (node.is_string()) {
    out->push_back(node);
  } else {
    CollectPanels(node.at("first"), out);
    CollectPanels(node.at("second"), out);
  }
}

TEST(FoxgloveLayout, ShowsTheCamerasTheSceneTheAttentionAndTrustFromRecordedTopics) {
  std::ifstream in(fs::path(H2R_SOURCE_DIR) / "deploy/foxglove/h2r-episode.json");
  const json layout = json::parse(in);
  std::vector<std::string> panels;
  CollectPanels(layout.at("layout"), &panels);
  std::set<std::string> placed(panels.begin(), panels.end());
  std::set<std::string> configured;
  for (const auto& [id, config] : layout.at("configById").items()) configured.insert(id);
  EXPECT_EQ(placed, configured);
  const std::set<std::string> views = {CameraTopic("robot"), CameraTopic("observer"), kSceneTopic,
                                       kAttentionSecondTopic, kAttentionTargetTopic};
  std::set<std::string> topics;
  for (const auto& [id, config] : layout.at("configById").items()) {
    if (config.contains("imageMode")) topics.insert(config["imageMode"]["imageTopic"]);
    if (config.contains("topics")) {
      for (const auto& [t, v] : config["topics"].items()) topics.insert(t);
    }
    for (const auto& p : config.value("paths", json::array())) {
      const std::string path = p["value"];
      topics.insert(path.substr(0, path.find('.')));
    }
    if (config.contains("topicPath")) topics.insert(config["topicPath"]);
  }
  for (const std::string& t : topics) {
    EXPECT_TRUE(views.contains(t) || bus::FindTopic(t) != nullptr) << t << " is not recorded";
  }
  for (const char* needed : {"foxglove/camera/robot", "foxglove/scene", "foxglove/attention/second",
                             "foxglove/attention/target", "h2r/TrustEstimate"}) {
    EXPECT_TRUE(topics.contains(needed)) << "the layout does not show " << needed;
  }
}

TEST(FoxgloveIdl, EveryTypeIsAsFoxglovesOwnSchemasDefineIt) {
  if (const std::string why = recorder::testing::ReferenceReadersMissing(); !why.empty()) {
    GTEST_SKIP() << why;
  }
  const fs::path js = fs::path(H2R_SOURCE_DIR) / "tests/recorder/js";
  ASSERT_TRUE(fs::exists(js / "node_modules/@foxglove/schemas")) << "run npm ci in " << js;
  const auto [rc, output] = recorder::testing::RunCommand(
      "node '" + (js / "check_foxglove_idl.mjs").string() + "' 2>&1");
  EXPECT_EQ(rc, 0) << output;
  EXPECT_NE(output.find(" 0 not"), std::string::npos) << output;
  std::printf("%s", output.substr(output.rfind("foxglove idl:")).c_str());
}

}  // namespace
}  // namespace h2r::foxglove
