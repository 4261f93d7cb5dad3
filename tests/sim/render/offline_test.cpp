#include "sim/render/offline.h"

#include <filesystem>
#include <random>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "sim/assets.h"
#include "sim/episode.h"
#include "tests/support/process.h"

namespace h2r::render {
namespace {

std::filesystem::path TempDir() {
  static int count = 0;
  return h2r::testing::FreshTempDir("render-offline", std::to_string(++count));
}

TEST(OfflineTest, SnapshotWritesTheRobotAndObserverViews) {
  const auto dir = TempDir();
  SnapshotOptions options;
  options.scenario = Scenario::kKitchen;
  options.seed = 3;
  options.time_s = 0.5;
  options.out_png = (dir / "robot.png").string();
  options.labels_png = (dir / "robot_labels.png").string();
  const SnapshotResult robot = Snapshot(options);
  ASSERT_TRUE(robot.ok) << robot.error;
  EXPECT_TRUE(robot.problems.empty()) << robot.problems.front();
  EXPECT_NEAR(robot.sim_time_s, 0.5, 0.002);
  const cv::Mat image = cv::imread(options.out_png);
  EXPECT_EQ(image.cols, 320);
  EXPECT_EQ(image.rows, 240);
  EXPECT_FALSE(cv::imread(options.labels_png).empty());

  options.camera = "observer";
  options.width = 640;
  options.height = 480;
  options.out_png = (dir / "observer.png").string();
  options.labels_png.clear();
  const SnapshotResult observer = Snapshot(options);
  ASSERT_TRUE(observer.ok) << observer.error;
  EXPECT_EQ(cv::imread(options.out_png).cols, 640);
  std::filesystem::remove_all(dir);
}

TEST(OfflineTest, SnapshotReportsBadOptions) {
  SnapshotOptions options;
  options.out_png = "/tmp/never-written.png";
  options.camera = "ceiling";
  SnapshotResult r = Snapshot(options);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("ceiling"), std::string::npos) << r.error;
  options.camera = "robot";
  options.time_s = -1;
  r = Snapshot(options);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("time_s"), std::string::npos) << r.error;
  options.time_s = 0.1;
  options.width = 0;
  r = Snapshot(options);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("0x240"), std::string::npos) << r.error;
  options.width = 320;
  options.out_png = "/nonexistent-dir/x.png";
  r = Snapshot(options);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("/nonexistent-dir/x.png"), std::string::npos) << r.error;
}

// Every mesh the simulator draws can be read, and each perceived object (ObjectInfo, with its
// extents) lands in the robot's 320 x 240 image where the renderer draws its label: nearly all
// of its label pixels lie in the projected box, the mask covers a good part of the box, and the
// box is at least 12 x 12 pixels. (The simulator's extents cover a cup's body, not its handle:
// up to about 10% of a mug's pixels fall outside.)
TEST(OfflineTest, SimulatedObjectsAreLabelledWhereTheyProject) {
  for (Scenario scenario : {Scenario::kKitchen, Scenario::kFactory}) {
    for (uint64_t seed : {1, 2, 3}) {
      sim::EpisodeConfig config;
      config.scenario = scenario;
      config.seed = seed;
      sim::Episode episode(config);
      for (int i = 0; i < 200; ++i) episode.Step();  // objects settle; the arm has not moved
      const WorldState world = episode.State();
      std::string error;
      auto renderer = Renderer::Create(320, 240, sim::AssetDir(), &error);
      ASSERT_NE(renderer, nullptr) << error;
      ASSERT_FALSE(world.objects.empty());
      const Camera camera = RobotCamera(scenario, seed);
      const Frame frame = renderer->Render(world, camera);
      ASSERT_FALSE(frame.empty());
      EXPECT_TRUE(frame.problems.empty()) << frame.problems.front();
      for (const ObjectInfo& object : world.objects) {
        const auto box = ProjectedBox(camera, object.pose, object.extents);
        ASSERT_TRUE(box.has_value()) << object.id;
        EXPECT_GE(box->width(), 12.0) << object.id;
        EXPECT_GE(box->height(), 12.0) << object.id;
        int in_box = 0, total = 0;
        for (int v = 0; v < frame.height; ++v) {
          for (int u = 0; u < frame.width; ++u) {
            if (frame.labels[static_cast<size_t>(v) * frame.width + u] != object.label) continue;
            ++total;
            in_box += u + 0.5 >= box->u_min && u + 0.5 <= box->u_max && v + 0.5 >= box->v_min &&
                      v + 0.5 <= box->v_max;
          }
        }
        ASSERT_GT(total, 0) << object.id << " not drawn (label " << object.label << ")";
        EXPECT_GE(static_cast<double>(in_box) / total, 0.88) << object.id;
        EXPECT_GE(static_cast<double>(total), 0.3 * box->area()) << object.id;
      }
    }
  }
}

TEST(OfflineTest, BenchRendersTheMovingArmAndPrintsJson) {
  BenchOptions options;
  options.frames = 8;
  options.warmup_frames = 2;
  options.frame_period_s = 0.25;
  const BenchResult result = Bench(options);
  ASSERT_TRUE(result.ok) << result.error;
  EXPECT_EQ(result.frames, 8);
  EXPECT_GT(result.bodies, 5);
  EXPECT_GT(result.ms_per_frame, 0);
  EXPECT_NEAR(result.fps, 1000.0 / result.ms_per_frame, 1e-9);
  EXPECT_LE(result.min_ms, result.ms_per_frame);
  EXPECT_LE(result.ms_per_frame, result.max_ms);
  EXPECT_NEAR(result.sim_span_s, 2.5, 0.01);
  const nlohmann::json j = nlohmann::json::parse(ToJson(result));
  EXPECT_EQ(j.at("width"), 320);
  EXPECT_EQ(j.at("frames"), 8);
  EXPECT_TRUE(j.contains("fps"));
  EXPECT_TRUE(j.contains("ms_per_frame"));
  BenchOptions bad = options;
  bad.frames = 0;
  EXPECT_FALSE(Bench(bad).ok);
}

}  // namespace
}  // namespace h2r::render
