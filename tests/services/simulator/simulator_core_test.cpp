// SimulatorCore's flow control with the renderer: an episode runs no further than one camera
// period (plus one world-state period) beyond the newest frame delivered, waits only while a
// renderer is alive, and goes on after frame_wait_s of wall time without a frame.
#include "simulator_core.h"

#include <gtest/gtest.h>

namespace h2r::simulator {
namespace {

constexpr int64_t kMs = 1'000'000;

Config TestConfig() {
  Config c;
  c.simulator_id = "sim-test";
  c.camera_rate_hz = 15.0;  // 66.667 ms
  c.world_rate_hz = 100.0;  // 10 ms
  c.frame_wait_s = 0.5;
  c.camera_frames_ahead = 1;
  return c;
}

EpisodeRequest Request(const std::string& id) {
  EpisodeRequest r;
  r.episode_id = id;
  r.scenario = Scenario::kKitchen;
  r.mistake = Mistake::kNone;
  r.seed = 3;
  return r;
}

// Sim time (ns) of the newest world state published so far.
int64_t Newest(const Outputs& out, int64_t previous) {
  return out.world.empty() ? previous : out.world.back().sim_time_ns;
}

TEST(SimulatorFlowControl, StopsOneCameraPeriodBeyondTheNewestFrame) {
  SimulatorCore core(TestConfig());
  core.SetRendererAlive(true);
  Outputs out;
  core.OnRequest(Request("e1"), 0, out);
  ASSERT_EQ(out.world.size(), 1u);  // the state at sim time 0
  int64_t newest = Newest(out, 0);
  // No frame yet: at most 66.7 + 10 ms from the start, however large the budget.
  out = {};
  core.Advance(1.0, 1 * kMs, out);
  newest = Newest(out, newest);
  EXPECT_LE(newest, 77 * kMs);
  EXPECT_GE(newest, 70 * kMs);  // the state the second frame (due at 66.7 ms) shows is out
  out = {};
  core.Advance(1.0, 2 * kMs, out);
  EXPECT_TRUE(out.world.empty()) << "advanced without a frame";
  EXPECT_TRUE(core.WaitingForFrame("e1"));
  // The frame of sim time 0 and then of 70 ms arrive: the episode moves on, frame by frame.
  core.OnFrame("e1", 0);
  core.OnFrame("e1", 70 * kMs);
  out = {};
  core.Advance(1.0, 3 * kMs, out);
  newest = Newest(out, newest);
  EXPECT_LE(newest, (70 + 77) * kMs);
  EXPECT_GE(newest, 140 * kMs);
  EXPECT_FALSE(core.WaitingForFrame("e1"));
  // An old frame again changes nothing.
  core.OnFrame("e1", 0);
  out = {};
  core.Advance(1.0, 4 * kMs, out);
  EXPECT_TRUE(out.world.empty());
  EXPECT_EQ(core.frames_waited_out(), 0u);
}

TEST(SimulatorFlowControl, RunsAheadByTheConfiguredFrames) {
  Config config = TestConfig();
  config.camera_frames_ahead = 3;
  SimulatorCore core(config);
  core.SetRendererAlive(true);
  Outputs out;
  core.OnRequest(Request("e7"), 0, out);
  core.OnFrame("e7", 0);
  out = {};
  core.Advance(1.0, 1 * kMs, out);
  EXPECT_LE(Newest(out, 0), 211 * kMs);  // 3 x 66.7 + 10 ms
  EXPECT_GE(Newest(out, 0), 200 * kMs);
  core.OnFrame("e7", 140 * kMs);
  out = {};
  core.Advance(1.0, 2 * kMs, out);
  EXPECT_LE(Newest(out, 0), (140 + 211) * kMs);
  EXPECT_GE(Newest(out, 0), 340 * kMs);
}

TEST(SimulatorFlowControl, DoesNotWaitWithoutALiveRenderer) {
  SimulatorCore core(TestConfig());
  Outputs out;
  core.OnRequest(Request("e2"), 0, out);
  out = {};
  core.Advance(0.5, 1 * kMs, out);
  EXPECT_GE(Newest(out, 0), 490 * kMs);
  EXPECT_FALSE(core.WaitingForFrame("e2"));
  EXPECT_EQ(core.frames_waited_out(), 0u);
}

TEST(SimulatorFlowControl, GoesOnAfterTheWallWaitAndCountsIt) {
  SimulatorCore core(TestConfig());
  core.SetRendererAlive(true);
  Outputs out;
  core.OnRequest(Request("e3"), 0, out);
  core.Advance(1.0, 0, out);  // to the limit
  out = {};
  core.Advance(1.0, 100 * kMs, out);  // starts waiting
  EXPECT_TRUE(out.world.empty());
  core.Advance(1.0, 400 * kMs, out);  // 0.3 s: still waiting
  EXPECT_TRUE(out.world.empty());
  EXPECT_EQ(core.frames_waited_out(), 0u);
  core.Advance(0.2, 600 * kMs, out);  // 0.5 s: goes on without the frame
  EXPECT_EQ(core.frames_waited_out(), 1u);
  const int64_t after = Newest(out, 0);
  EXPECT_GE(after, 270 * kMs);
  EXPECT_NEAR(core.frame_wait_total_s(), 0.5, 1e-9);
  // Ungated until the renderer delivers again; then in step with it once more.
  out = {};
  core.Advance(0.2, 700 * kMs, out);
  EXPECT_GE(Newest(out, 0), after + 190 * kMs);
  const int64_t now = Newest(out, 0);
  core.OnFrame("e3", now);
  out = {};
  core.Advance(1.0, 800 * kMs, out);
  EXPECT_LE(Newest(out, now), now + 77 * kMs);
  out = {};
  core.Advance(1.0, 900 * kMs, out);
  EXPECT_TRUE(out.world.empty());
  EXPECT_EQ(core.frames_waited_out(), 1u);
}

TEST(SimulatorFlowControl, ARendererThatGoesAwayIsNotWaitedFor) {
  SimulatorCore core(TestConfig());
  core.SetRendererAlive(true);
  Outputs out;
  core.OnRequest(Request("e6"), 0, out);
  core.Advance(1.0, 1 * kMs, out);
  core.Advance(1.0, 2 * kMs, out);
  EXPECT_TRUE(core.WaitingForFrame("e6"));
  core.SetRendererAlive(false);  // its heartbeats stopped
  out = {};
  core.Advance(0.3, 3 * kMs, out);
  EXPECT_GE(Newest(out, 0), 370 * kMs);
  EXPECT_FALSE(core.WaitingForFrame("e6"));
  EXPECT_EQ(core.frames_waited_out(), 1u);
}

TEST(SimulatorFlowControl, OffByConfigurationNeverWaits) {
  Config config = TestConfig();
  config.sync_with_renderer = false;
  SimulatorCore core(config);
  core.SetRendererAlive(true);
  Outputs out;
  core.OnRequest(Request("e4"), 0, out);
  out = {};
  core.Advance(0.5, 1 * kMs, out);
  EXPECT_GE(Newest(out, 0), 490 * kMs);
}

TEST(SimulatorFlowControl, FramesOfOtherEpisodesAreIgnored) {
  SimulatorCore core(TestConfig());
  core.SetRendererAlive(true);
  Outputs out;
  core.OnRequest(Request("e5"), 0, out);
  core.OnFrame("unknown", 5'000 * kMs);
  out = {};
  core.Advance(1.0, 1 * kMs, out);
  EXPECT_LE(Newest(out, 0), 77 * kMs);
}

}  // namespace
}  // namespace h2r::simulator
