// `h2r bridge` against Foxglove's own WebSocket client (npm @foxglove/ws-protocol, in
// tests/foxglove/js): real processes on a private DDS domain. This test publishes a camera at
// 30 frames a second; the client lists the channels, subscribes to the camera (raw and its
// Foxglove view) and must receive at least 15 frames a second of each, and a Reminder it
// publishes must reach the bus and be recorded by h2r-recorder.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <string>

#include "tests/recorder/reference_readers.h"
#include "bus/cyclone_bus.h"
#include "bus/topics.h"
#include "mcap/reader.h"

namespace h2r {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using recorder::testing::Slurp;

const fs::path kJs = fs::path(H2R_SOURCE_DIR) / "tests/foxglove/js";

CameraImage Frame(const std::string& episode, uint64_t seq) {
  CameraImage img;
  img.episode_id = episode;
  img.sim_time_ns = static_cast<int64_t>(seq) * 33'333'333;
  img.world_seq = seq;
  img.camera = "robot";
  img.width = 320;
  img.height = 240;
  img.step = 320 * 3;
  img.data.assign(320 * 240 * 3, static_cast<uint8_t>(seq * 7));
  return img;
}

TEST(Bridge, FoxgloveClientListsSubscribesAtCameraRateAndPublishesAReminder) {
  if (!fs::exists(kJs / "node_modules/@foxglove/ws-protocol")) {
    GTEST_SKIP() << "run npm ci in " << kJs;
  }
  // The recorder tests' band (201-230), at an offset of this binary's own.
  const int domain = recorder::testing::PrivateDomain(17);
  const fs::path dir = recorder::testing::FreshTempDir("bridge");
  setenv("CYCLONEDDS_URI",
         ("file://" + std::string(H2R_SOURCE_DIR) + "/deploy/cyclonedds/loopback.xml").c_str(), 1);
  std::ofstream(dir / "recorder.yaml") << "close_after_s: 600\n";
  const pid_t rec = recorder::testing::Spawn(
      {std::string(H2R_BIN_DIR) + "/h2r-recorder", "--domain", std::to_string(domain), "--out",
       (dir / "rec").string(), "--config", (dir / "recorder.yaml").string()},
      dir / "recorder.log");
  const pid_t bridge = recorder::testing::Spawn({std::string(H2R_BIN_DIR) + "/h2r", "bridge",
                                                 "--domain", std::to_string(domain), "--port", "0"},
                                                dir / "bridge.log");
  ASSERT_TRUE(recorder::testing::WaitForText(dir / "recorder.log", "h2r-recorder: recording", 60s))
      << Slurp(dir / "recorder.log");
  ASSERT_TRUE(recorder::testing::WaitForText(dir / "bridge.log", "serving domain", 60s))
      << Slurp(dir / "bridge.log");
  std::smatch port;
  const std::string log = Slurp(dir / "bridge.log");
  ASSERT_TRUE(std::regex_search(log, port, std::regex("ws://127\\.0\\.0\\.1:([0-9]+)"))) << log;
  const std::string url = "ws://127.0.0.1:" + port[1].str();

  std::string error;
  auto bus = bus::CycloneBus::Create(static_cast<uint32_t>(domain), &error);
  ASSERT_NE(bus, nullptr) << error;
  std::vector<Reminder> reminders;
  bus->Subscribe<Reminder>([&](const Reminder& r) { reminders.push_back(r); });
  bus->Advertise<CameraImage>();
  bus->Advertise<EpisodeRequest>();

  // The client runs beside this loop, which publishes the camera at 30 Hz and spins the bus.
  const std::string episode = "bridge-test-" + std::to_string(getpid());
  const pid_t client = recorder::testing::Spawn(
      {"/bin/sh", "-c",
       "exec node '" + (kJs / "bridge_client.mjs").string() + "' " + url +
           " --subscribe h2r/CameraImage --subscribe foxglove/camera/robot --seconds 4"
           " --reminder " +
           episode + " 'the cup on the left' > '" + (dir / "client.json").string() + "'"},
      dir / "client.log");
  // The recorder keeps a file only for a requested episode.
  EpisodeRequest request;
  request.episode_id = episode;
  request.study_id = "bridge-test";
  request.simulator_id = "nobody";
  for (int i = 0; i < 25; ++i) bus->Spin(20ms);  // discovery
  bus->Publish(request);
  const auto end = std::chrono::steady_clock::now() + 25s;
  auto next = std::chrono::steady_clock::now();
  uint64_t seq = 0;
  int client_rc = -2;
  while (std::chrono::steady_clock::now() < end) {
    if (std::chrono::steady_clock::now() >= next) {
      bus->Publish(Frame(episode, ++seq));
      next += 33ms;
    }
    bus->Spin(2ms);
    int status = 0;
    if (client_rc == -2 && waitpid(client, &status, WNOHANG) == client) {
      client_rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    }
    if (client_rc != -2 && !reminders.empty()) break;
  }
  if (client_rc == -2) client_rc = recorder::testing::Wait(client, 1s);
  for (int i = 0; i < 50 && reminders.empty(); ++i) bus->Spin(20ms);
  ASSERT_EQ(client_rc, 0) << Slurp(dir / "client.log") << Slurp(dir / "bridge.log");

  const auto result = nlohmann::json::parse(Slurp(dir / "client.json"));
  std::set<std::string> topics;
  for (const auto& c : result["channels"]) topics.insert(c["topic"]);
  for (const bus::TopicInfo* t : bus::AllTopics())
    EXPECT_TRUE(topics.contains(std::string(t->name)));
  for (const char* view : {"foxglove/camera/robot", "foxglove/scene", "foxglove/attention/second",
                           "foxglove/attention/target"}) {
    EXPECT_TRUE(topics.contains(view)) << view;
  }
  for (const char* topic : {"h2r/CameraImage", "foxglove/camera/robot"}) {
    const double fps = result["received"][topic]["per_second"].get<double>();
    EXPECT_GE(fps, 15.0) << topic << ": " << result.dump();
    std::printf("%s: %.1f frames/s through the bridge\n", topic, fps);
  }
  EXPECT_TRUE(result["reminder_sent"].get<bool>());
  ASSERT_FALSE(reminders.empty()) << Slurp(dir / "bridge.log");
  EXPECT_EQ(reminders[0].episode_id, episode);
  EXPECT_EQ(reminders[0].text, "the cup on the left");
  EXPECT_GT(reminders[0].published_wall_ns, 0);

  // The recorder has it in the episode's file.
  kill(rec, SIGTERM);
  EXPECT_EQ(recorder::testing::Wait(rec, 30s), 0) << Slurp(dir / "recorder.log");
  kill(bridge, SIGTERM);
  EXPECT_EQ(recorder::testing::Wait(bridge, 30s), 0) << Slurp(dir / "bridge.log");
  auto reader = mcap::Reader::Open((dir / "rec" / (episode + ".mcap")).string());
  ASSERT_TRUE(reader.ok()) << reader.status().message();
  int recorded = 0;
  ASSERT_TRUE(reader.value()
                  ->ForEachMessage([&](const mcap::MessageView& v) {
                    if (v.channel.topic != "h2r/Reminder") return;
                    Reminder r;
                    std::string why;
                    if (bus::DeserializeCdr(v.message.data, &r, &why) &&
                        r.text == "the cup on the left") {
                      ++recorded;
                    }
                  })
                  .ok());
  EXPECT_EQ(recorded, 1);
  if (!HasFailure()) fs::remove_all(dir);
}

}  // namespace
}  // namespace h2r
