// SimulatorCore's flow control with the renderer: an episode runs no further than one camera
// period (plus one world-state period) beyond the newest frame delivered, waits only while a
// renderer is alive, and goes on after frame_wait_s of wall time without a frame; a person's
// interruption; and lockstep, where the watcher's promises, the frames and the correction are
// waited for and sim time is the only clock.
#include "simulator_core.h"

#include <gtest/gtest.h>

#include <set>

#include "sim/episode.h"
#include "sim/scenario.h"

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

// Lockstep: the episode steps only as far as the watcher's promise, holds while its reminder is
// on its way, never goes on without the renderer's frames, and fails what waits too long.
Config LockstepConfig() {
  Config c = TestConfig();
  c.lockstep = true;
  c.lockstep_wait_s = 5;
  c.sync_with_renderer = false;  // the watcher alone, unless a test turns frames on
  return c;
}

WatchProgress Promise(const std::string& episode, int64_t quiet_ns, uint32_t sent = 0) {
  WatchProgress p;
  p.episode_id = episode;
  p.quiet_until_sim_ns = quiet_ns;
  p.reminders_sent = sent;
  p.watcher = "panel";
  return p;
}

TEST(SimulatorLockstep, HoldsUntilTheWatchersFirstPromise) {
  SimulatorCore core(LockstepConfig());
  Outputs out;
  core.OnRequest(Request("e1"), 0, out);
  EXPECT_EQ(out.status.front().detail, "started (lockstep)");
  out = {};
  core.Advance(1.0, 1 * kMs, out);
  EXPECT_TRUE(out.world.empty()) << "stepped before anyone watched";
  EXPECT_FALSE(core.stepped());
}

TEST(SimulatorLockstep, StepsUntilAWorldStateAtThePromiseAndNoFurther) {
  SimulatorCore core(LockstepConfig());
  Outputs out;
  core.OnWatch(Promise("e1", 255 * kMs));  // a promise may come before the request
  core.OnRequest(Request("e1"), 0, out);
  for (int i = 0; i < 5; ++i) core.Advance(1.0, (1 + i) * kMs, out);
  ASSERT_FALSE(out.world.empty());
  EXPECT_EQ(out.world.back().sim_time_ns, 260 * kMs);  // the first state at or past 255 ms
  // A promise further on lets it go on, to exactly there again.
  core.OnWatch(Promise("e1", 400 * kMs));
  out = {};
  core.Advance(1.0, 10 * kMs, out);
  core.Advance(1.0, 11 * kMs, out);
  ASSERT_FALSE(out.world.empty());
  EXPECT_EQ(out.world.back().sim_time_ns, 400 * kMs);
}

TEST(SimulatorLockstep, PausesWhereTheReminderWasMeantAndWaitsForTheOneOnItsWay) {
  SimulatorCore core(LockstepConfig());
  Outputs out;
  core.OnWatch(Promise("e1", 300 * kMs));
  core.OnRequest(Request("e1"), 0, out);
  core.Advance(1.0, 1 * kMs, out);
  // The watcher spoke at 300 ms: its promise says so before the Reminder has come.
  core.OnWatch(Promise("e1", -1, 1));
  out = {};
  core.Advance(1.0, 2 * kMs, out);
  EXPECT_TRUE(out.world.empty()) << "went on while the reminder was on its way";
  Reminder words;
  words.episode_id = "e1";
  words.sim_time_ns = 300 * kMs;
  core.OnReminder(words, 3 * kMs, out);
  // Sim time stands still until the correction, however long (within lockstep_wait_s) it takes.
  out = {};
  core.Advance(1.0, 4'000 * kMs, out);
  EXPECT_TRUE(out.world.empty());
  CorrectionCommand none;
  none.episode_id = "e1";
  none.choice.kind = CorrectionKind::kNone;
  core.OnCorrection(none, 4'001 * kMs, out);
  out = {};
  core.Advance(1.0, 4'002 * kMs, out);
  ASSERT_FALSE(out.world.empty());
  EXPECT_GT(out.world.back().sim_time_ns, 300 * kMs);
}

TEST(SimulatorLockstep, AMissingCorrectionFailsTheEpisodeInsteadOfCarryingOn) {
  SimulatorCore core(LockstepConfig());
  Outputs out;
  core.OnWatch(Promise("e1", 100 * kMs));
  core.OnRequest(Request("e1"), 0, out);
  core.Advance(1.0, 1 * kMs, out);
  core.OnWatch(Promise("e1", -1, 1));
  Reminder words;
  words.episode_id = "e1";
  words.sim_time_ns = 100 * kMs;
  core.OnReminder(words, 2 * kMs, out);
  out = {};
  core.Advance(1.0, 6'000 * kMs, out);  // past lockstep_wait_s
  ASSERT_EQ(out.outcomes.size(), 1u);
  EXPECT_FALSE(out.outcomes[0].success);
  EXPECT_EQ(out.outcomes[0].reason, "lockstep_timeout");
  EXPECT_NE(out.outcomes[0].detail.find("CorrectionCommand"), std::string::npos);
}

TEST(SimulatorLockstep, ASilentWatcherFailsTheEpisodeAfterTheWallWait) {
  SimulatorCore core(LockstepConfig());
  Outputs out;
  core.OnRequest(Request("e1"), 0, out);
  core.Advance(1.0, 1 * kMs, out);
  out = {};
  core.Advance(1.0, 5'500 * kMs, out);
  ASSERT_EQ(out.outcomes.size(), 1u);
  EXPECT_EQ(out.outcomes[0].reason, "lockstep_timeout");
  EXPECT_NE(out.outcomes[0].detail.find("WatchProgress"), std::string::npos);
}

TEST(SimulatorLockstep, NeverGoesOnWithoutTheRenderersFrames) {
  Config c = LockstepConfig();
  c.sync_with_renderer = true;
  SimulatorCore core(c);
  Outputs out;
  core.OnWatch(Promise("e1", -1));  // nothing to say: no mistake
  core.OnRequest(Request("e1"), 0, out);
  out = {};
  core.Advance(1.0, 1 * kMs, out);
  EXPECT_TRUE(out.world.empty()) << "stepped before any renderer was heard from";
  core.SetRendererAlive(true);
  core.Advance(1.0, 1 * kMs, out);
  const int64_t held = out.world.back().sim_time_ns;
  out = {};
  core.Advance(1.0, 2'000 * kMs, out);  // past frame_wait_s (0.5 s), within lockstep_wait_s
  EXPECT_TRUE(out.world.empty()) << "went on without the frame in lockstep";
  EXPECT_EQ(core.frames_waited_out(), 0u);
  core.OnFrame("e1", 0);
  core.OnFrame("e1", held - 10 * kMs);
  core.Advance(1.0, 2'001 * kMs, out);
  ASSERT_FALSE(out.world.empty());
  EXPECT_GT(out.world.back().sim_time_ns, held);
  out = {};
  core.Advance(1.0, 2'002 * kMs, out);  // held at the next frame's limit from here on
  core.Advance(1.0, 9'000 * kMs, out);  // no frame for longer than lockstep_wait_s
  ASSERT_EQ(out.outcomes.size(), 1u);
  EXPECT_EQ(out.outcomes[0].reason, "lockstep_timeout");
  EXPECT_NE(out.outcomes[0].detail.find("renderer"), std::string::npos);
}

}  // namespace
}  // namespace h2r::simulator

// A person at the console: the Interruption pauses the arm at once (no correction deadline yet),
// the Reminder that follows starts the deadline, and without words the arm carries on.
namespace h2r::simulator {
namespace {

Config PersonConfig() {
  Config c = TestConfig();
  c.sync_with_renderer = false;
  c.interruption_wait_s = 1.0;
  return c;
}

bool LastPaused(const Outputs& out) { return !out.status.empty() && out.status.back().paused; }

TEST(SimulatorInterruption, PausesAtOnceAndWaitsForTheWordsNotTheDeadline) {
  SimulatorCore core(PersonConfig());
  Outputs out;
  EpisodeRequest r = Request("e1");
  r.correction_deadline_s = 0.1;
  core.OnRequest(r, 0, out);
  core.Advance(0.5, 1 * kMs, out);
  Interruption stop;
  stop.episode_id = "e1";
  stop.participant = "ada";
  stop.cause = "stop_button";
  stop.sim_time_ns = 400 * kMs;
  out = {};
  core.OnInterruption(stop, 10 * kMs, out);
  ASSERT_TRUE(LastPaused(out));
  const int64_t held_at = out.world.back().sim_time_ns;
  // Typing for 0.6 s of wall time (past the correction deadline): the arm holds still.
  out = {};
  core.Advance(0.5, 600 * kMs, out);
  EXPECT_TRUE(out.world.empty()) << "moved while the person typed";
  Reminder words;
  words.episode_id = "e1";
  words.sim_time_ns = stop.sim_time_ns;
  words.published_wall_ns = 650 * kMs;
  words.text = "the other cup";
  out = {};
  core.OnReminder(words, 650 * kMs, out);
  EXPECT_TRUE(LastPaused(out));
  // Now the correction deadline runs: 0.1 s later the robot carries on with its plan.
  out = {};
  core.Advance(0.5, 800 * kMs, out);
  ASSERT_FALSE(out.world.empty());
  EXPECT_GT(out.world.back().sim_time_ns, held_at);
  bool carried_on = false;
  for (const EpisodeStatus& s : out.status) carried_on |= s.detail.find("no correction") != std::string::npos;
  EXPECT_TRUE(carried_on);
}

TEST(SimulatorInterruption, WithoutWordsTheArmCarriesOnAndMayBeStoppedAgain) {
  SimulatorCore core(PersonConfig());
  Outputs out;
  core.OnRequest(Request("e1"), 0, out);
  core.Advance(0.3, 1 * kMs, out);
  Interruption stop;
  stop.episode_id = "e1";
  out = {};
  core.OnInterruption(stop, 10 * kMs, out);
  ASSERT_TRUE(LastPaused(out));
  out = {};
  core.Advance(0.3, 500 * kMs, out);
  EXPECT_TRUE(out.world.empty());
  out = {};
  core.Advance(0.3, 1100 * kMs, out);  // 1 s without words
  EXPECT_FALSE(out.world.empty());
  EXPECT_FALSE(out.status.empty() || out.status.back().paused);
  out = {};
  core.OnInterruption(stop, 1200 * kMs, out);
  EXPECT_TRUE(LastPaused(out)) << "a second stop after the arm carried on";
}

TEST(SimulatorInterruption, AHoldAfterAStopWaitsForTheAnswer) {
  SimulatorCore core(PersonConfig());
  Outputs out;
  EpisodeRequest r = Request("e1");
  r.mistake = Mistake::kWrongRegion;
  r.correction_deadline_s = 5;
  core.OnRequest(r, 0, out);
  core.Advance(0.3, 1 * kMs, out);
  Interruption stop;
  stop.episode_id = "e1";
  core.OnInterruption(stop, 10 * kMs, out);
  Reminder words;
  words.episode_id = "e1";
  words.text = "the blue one";
  core.OnReminder(words, 20 * kMs, out);
  CorrectionCommand hold;
  hold.episode_id = "e1";
  hold.status = Status::kLowConfidence;
  hold.choice.kind = CorrectionKind::kHold;
  out = {};
  core.OnCorrection(hold, 30 * kMs, out);
  EXPECT_TRUE(out.outcomes.empty()) << "the robot asked; the episode is not over";
  // The answer, a second reminder, and a second correction: still within the episode.
  words.text = "the blue mug on my left";
  out = {};
  core.OnReminder(words, 500 * kMs, out);
  EXPECT_TRUE(LastPaused(out));
  out = {};
  core.OnCorrection(hold, 520 * kMs, out);  // unsure again: now it stays held
  ASSERT_EQ(out.outcomes.size(), 1u);
  EXPECT_EQ(out.outcomes[0].reason, "held");
  EXPECT_TRUE(out.outcomes[0].reminder_received);
}

// Unsure of the words (a low-confidence hold), the robot asks back once even without a stop;
// the answer (a second reminder) gets a second correction. Unanswered within answer_wait_s it
// stays held; with ask_when_unsure off it holds at once.
TEST(SimulatorInterruption, UnsureTheRobotAsksTheSimulatedPanelOnce) {
  Config c = PersonConfig();
  c.answer_wait_s = 2.0;
  for (int variant = 0; variant < 3; ++variant) {
    SCOPED_TRACE(variant);
    c.ask_when_unsure = variant != 2;
    SimulatorCore core(c);
    Outputs out;
    EpisodeRequest r = Request("e1");
    r.mistake = Mistake::kWrongRegion;
    r.correction_deadline_s = 5;
    core.OnRequest(r, 0, out);
    core.Advance(0.3, 1 * kMs, out);
    Reminder words;
    words.episode_id = "e1";
    words.text = "the blue one";
    core.OnReminder(words, 20 * kMs, out);
    CorrectionCommand hold;
    hold.episode_id = "e1";
    hold.status = Status::kLowConfidence;
    hold.choice.kind = CorrectionKind::kHold;
    out = {};
    core.OnCorrection(hold, 30 * kMs, out);
    if (variant == 2) {
      ASSERT_EQ(out.outcomes.size(), 1u);
      EXPECT_EQ(out.outcomes[0].reason, "held");
      continue;
    }
    EXPECT_TRUE(out.outcomes.empty()) << "the robot asked; the episode is not over";
    out = {};
    core.Advance(0.3, 1000 * kMs, out);
    EXPECT_TRUE(out.world.empty()) << "moved while waiting for the answer";
    if (variant == 1) {  // nobody answers
      core.Advance(0.3, 2100 * kMs, out);
      ASSERT_EQ(out.outcomes.size(), 1u);
      EXPECT_EQ(out.outcomes[0].reason, "held");
      continue;
    }
    words.text = "the blue mug on my left";
    out = {};
    core.OnReminder(words, 1100 * kMs, out);
    EXPECT_TRUE(LastPaused(out));
    CorrectionCommand sure;
    sure.episode_id = "e1";
    sure.status = Status::kOk;
    sure.choice.kind = CorrectionKind::kNone;
    out = {};
    core.OnCorrection(sure, 1110 * kMs, out);
    EXPECT_TRUE(out.outcomes.empty());
    ASSERT_FALSE(out.status.empty());
    EXPECT_FALSE(out.status.back().paused) << "the answer's correction did not resume the arm";
  }
}

TEST(SimulatorInterruption, TheSimulatedPanelsHoldStillEndsTheEpisode) {
  SimulatorCore core(PersonConfig());
  Outputs out;
  core.OnRequest(Request("e1"), 0, out);
  Reminder words;
  words.episode_id = "e1";
  core.OnReminder(words, 20 * kMs, out);
  CorrectionCommand hold;
  hold.episode_id = "e1";
  hold.choice.kind = CorrectionKind::kHold;
  out = {};
  core.OnCorrection(hold, 30 * kMs, out);
  ASSERT_EQ(out.outcomes.size(), 1u);  // no person to answer a question: held, as before
  EXPECT_EQ(out.outcomes[0].reason, "held");
}

// h2r study --confusion: the request says which object a wrong region takes, and the episode
// the simulator runs takes it (sim::InitialPlan's confusion; 0 the nearest).
TEST(SimulatorRequest, AWrongRegionTakesTheObjectTheRequestNames) {
  std::set<std::string> targets;
  for (uint64_t confusion : {0ull, 1ull, 2ull, 3ull, 4ull, 5ull}) {
    SimulatorCore core(TestConfig());
    Outputs out;
    EpisodeRequest r = Request("e1");
    r.mistake = Mistake::kWrongRegion;
    r.confusion = confusion;
    core.OnRequest(r, 0, out);
    ASSERT_FALSE(out.world.empty());
    const sim::Layout layout = sim::MakeLayout(r.scenario, r.seed);
    EXPECT_EQ(out.world.front().plan.target_object,
              sim::InitialPlan(layout, Mistake::kWrongRegion, confusion).target_object)
        << confusion;
    targets.insert(out.world.front().plan.target_object);
  }
  EXPECT_GT(targets.size(), 1u) << "the confusion changed nothing";
}

}  // namespace
}  // namespace h2r::simulator
