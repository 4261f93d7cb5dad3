// The simulated panel's lockstep promises (WatchProgress): it never speaks before a sim time it
// promised silence until, it promises the moment it will speak once it has noticed the mistake,
// and after speaking it promises nothing more.
#include "participant/simulated_panel.h"

#include <gtest/gtest.h>

#include <cctype>

#include "sim/episode.h"

namespace h2r::participant {
namespace {

struct Watched {
  std::vector<WatchProgress> promises;  // in the order published
  std::vector<Reminder> reminders;
  size_t promises_before_reminder = 0;
};

// Plays one episode's world states (every 10 ms of sim time, as the simulator publishes them)
// to a fresh panel, the way the lockstep simulator would let it through.
Watched Play(Scenario scenario, Mistake mistake, uint64_t seed) {
  SimulatedPanel panel(Config{});
  EpisodeRequest request;
  request.episode_id = "e1";
  request.participant = "p001";
  request.scenario = scenario;
  request.mistake = mistake;
  request.seed = seed;
  Watched run;
  Outputs out;
  auto take = [&] {
    for (const Reminder& r : out.reminders) {
      run.reminders.push_back(r);
      if (run.reminders.size() == 1) run.promises_before_reminder = run.promises.size();
    }
    for (const WatchProgress& p : out.progress) run.promises.push_back(p);
    out = {};
  };
  panel.OnRequest(request, out);
  take();
  EXPECT_TRUE(run.promises.empty()) << "a promise before any simulator took the episode";
  sim::EpisodeConfig cfg;
  cfg.scenario = scenario;
  cfg.mistake = mistake;
  cfg.seed = seed;
  sim::Episode episode(cfg);
  // The state at sim time 0, as the simulator publishes it before its first step.
  WorldState first = episode.State();
  first.episode_id = "e1";
  first.sim_time_ns = episode.sim_time_ns();
  panel.OnWorld(first, out);
  take();
  int64_t next_world = 10'000'000;
  while (!episode.done() && run.reminders.empty() && episode.sim_time_s() < 15) {
    episode.Step();
    if (episode.sim_time_ns() < next_world) continue;
    next_world += 10'000'000;
    WorldState w = episode.State();
    w.episode_id = "e1";
    w.sim_time_ns = episode.sim_time_ns();
    panel.OnWorld(w, out);
    take();
  }
  return run;
}

TEST(SimulatedPanelLockstep, NeverSpeaksBeforeItsPromiseAndSaysWhenItWill) {
  for (Mistake mistake : {Mistake::kWrongAction, Mistake::kWrongRegion, Mistake::kWrongPose,
                          Mistake::kWrongSpatialRelation}) {
    for (Scenario scenario : {Scenario::kKitchen, Scenario::kFactory}) {
      const Watched run = Play(scenario, mistake, 11);
      SCOPED_TRACE(std::string(Name(scenario)) + "/" + std::string(Name(mistake)));
      ASSERT_EQ(run.reminders.size(), 1u);
      ASSERT_FALSE(run.promises.empty());
      // The first promise comes with the first world state: silence for the shortest reaction
      // time.
      EXPECT_EQ(run.promises.front().quiet_until_sim_ns, 250'000'000);
      EXPECT_EQ(run.promises.front().reminders_sent, 0u);
      const int64_t spoke = run.reminders[0].sim_time_ns;
      int64_t last = -1;
      for (size_t i = 0; i < run.promises_before_reminder; ++i) {
        const WatchProgress& p = run.promises[i];
        EXPECT_LE(p.quiet_until_sim_ns, spoke) << "promised silence past the moment it spoke";
        EXPECT_GE(p.quiet_until_sim_ns, last) << "a promise went back";
        last = p.quiet_until_sim_ns;
      }
      // The last promise before speaking named the moment: the state it spoke at is the first
      // at or past it.
      EXPECT_GT(spoke - last, -1);
      EXPECT_LT(spoke - last, 10'000'001);
      // After: nothing more to say, one reminder sent.
      ASSERT_GT(run.promises.size(), run.promises_before_reminder);
      EXPECT_EQ(run.promises.back().quiet_until_sim_ns, -1);
      EXPECT_EQ(run.promises.back().reminders_sent, 1u);
      // About ten promises per second of sim time, not one per world state.
      EXPECT_LT(run.promises.size(), 12 * (spoke / 1'000'000'000 + 1) + 3);
    }
  }
}

TEST(SimulatedPanelLockstep, AnEpisodeWithoutAMistakeIsNeverWaitedFor) {
  const Watched run = Play(Scenario::kKitchen, Mistake::kNone, 5);
  ASSERT_EQ(run.promises.size(), 1u);
  EXPECT_EQ(run.promises[0].quiet_until_sim_ns, -1);
  EXPECT_TRUE(run.reminders.empty());
}

TEST(SimulatedPanelLockstep, AFirstStateBeforeItsRequestStillGetsItsPromise) {
  SimulatedPanel panel(Config{});
  EpisodeRequest request;
  request.episode_id = "e1";
  request.participant = "p001";
  request.mistake = Mistake::kWrongPose;
  request.seed = 3;
  sim::EpisodeConfig cfg;
  cfg.mistake = Mistake::kWrongPose;
  cfg.seed = 3;
  sim::Episode episode(cfg);
  WorldState first = episode.State();
  first.episode_id = "e1";
  first.sim_time_ns = 0;
  Outputs out;
  panel.OnWorld(first, out);  // across hosts the simulator's state can overtake the request
  EXPECT_TRUE(out.progress.empty());
  panel.OnRequest(request, out);
  ASSERT_EQ(out.progress.size(), 1u);
  EXPECT_EQ(out.progress[0].quiet_until_sim_ns, 250'000'000);
}

TEST(SimulatedPanelLockstep, AnOutcomeFromAnotherSimulatorDoesNotEndTheWatch) {
  SimulatedPanel panel(Config{});
  EpisodeRequest request;
  request.episode_id = "e1";
  request.participant = "p001";
  request.mistake = Mistake::kWrongRegion;
  request.seed = 3;
  request.simulator_id = "sim-a";
  Outputs out;
  panel.OnRequest(request, out);
  EpisodeOutcome forged;
  forged.episode_id = "e1";
  forged.simulator_id = "intruder@rogue";
  out = {};
  panel.OnOutcome(forged, out);
  EXPECT_TRUE(out.trust.empty()) << "a forged outcome was taken";
  EXPECT_EQ(panel.active(), 1u);
  EpisodeOutcome real = forged;
  real.simulator_id = "sim-a";
  panel.OnOutcome(real, out);
  EXPECT_EQ(out.trust.size(), 2u);  // before (never alerted) and after
  EXPECT_EQ(panel.active(), 0u);
}

// Starts episode "e1" of a wrong region on `panel` and plays its world states (every 10 steps)
// until the participant speaks; returns what they said (empty if the episode ended first).
std::vector<Reminder> FirstReminder(SimulatedPanel& panel, Scenario scenario,
                                    const std::string& participant, uint64_t seed) {
  EpisodeRequest request;
  request.episode_id = "e1";
  request.participant = participant;
  request.scenario = scenario;
  request.mistake = Mistake::kWrongRegion;
  request.seed = seed;
  Outputs out;
  panel.OnRequest(request, out);
  sim::EpisodeConfig cfg;
  cfg.scenario = scenario;
  cfg.mistake = request.mistake;
  cfg.seed = seed;
  sim::Episode episode(cfg);
  while (out.reminders.empty() && !episode.done()) {
    for (int i = 0; i < 10; ++i) episode.Step();
    WorldState w = episode.State();
    w.episode_id = "e1";
    w.sim_time_ns = episode.sim_time_ns();
    panel.OnWorld(w, out);
  }
  return out.reminders;
}

// The robot unsure of the words asks back once: the panel answers that question, with new
// words, at the sim time the arm stopped, and says it has sent two reminders; a second hold, a
// hold for another cause and a correction it is sure of get no answer.
TEST(SimulatedPanel, AnswersTheRobotsFirstQuestionOnly) {
  for (Scenario scenario : {Scenario::kKitchen, Scenario::kFactory}) {
    SimulatedPanel panel(Config{});
    const std::vector<Reminder> said = FirstReminder(panel, scenario, "p003", 5);
    ASSERT_EQ(said.size(), 1u);
    Outputs out;
    CorrectionCommand sure;
    sure.episode_id = "e1";
    sure.sim_time_ns = said[0].sim_time_ns;
    sure.status = Status::kOk;
    sure.choice.kind = CorrectionKind::kRetarget;
    panel.OnCorrection(sure, out);
    CorrectionCommand bad = sure;
    bad.status = Status::kNoise;
    bad.choice.kind = CorrectionKind::kHold;
    panel.OnCorrection(bad, out);
    EXPECT_TRUE(out.reminders.empty());
    CorrectionCommand unsure = bad;
    unsure.status = Status::kLowConfidence;
    CorrectionCommand other = unsure;
    other.episode_id = "e2";
    panel.OnCorrection(other, out);
    EXPECT_TRUE(out.reminders.empty());
    panel.OnCorrection(unsure, out);
    ASSERT_EQ(out.reminders.size(), 1u);
    EXPECT_EQ(out.reminders[0].sim_time_ns, said[0].sim_time_ns);
    EXPECT_FALSE(out.reminders[0].text.empty());
    EXPECT_NE(out.reminders[0].text, said[0].text);
    ASSERT_FALSE(out.progress.empty());
    EXPECT_EQ(out.progress.back().reminders_sent, 2u);
    EXPECT_EQ(out.progress.back().quiet_until_sim_ns, -1);
    out = {};
    panel.OnCorrection(unsure, out);
    EXPECT_TRUE(out.reminders.empty()) << "answered the robot twice";
  }
}


// Asked which object ("which one: this gear or that one?"), the participant says where it lies
// or what it looks like, not again only what is wrong with it ("the chipped one"), which the
// robot has just shown it cannot see, nor a place among the chipped ones only: over 400 factory
// episodes, nearly every answer has a word of place, colour or size, and few the defect.
TEST(SimulatedPanel, AskedWhichObjectTheAnswerSaysWhere) {
  int answered = 0, said_where = 0, plain = 0;
  for (uint64_t seed = 1; seed <= 400; ++seed) {
    SimulatedPanel panel(Config{});
    const std::vector<Reminder> said =
        FirstReminder(panel, Scenario::kFactory, "p" + std::to_string(seed % 7 + 1), seed);
    ASSERT_EQ(said.size(), 1u) << seed;
    Outputs out;
    CorrectionCommand which;
    which.episode_id = "e1";
    which.sim_time_ns = said[0].sim_time_ns;
    which.status = Status::kLowConfidence;
    which.choice.kind = CorrectionKind::kHold;
    for (const char* id : {"gear_1", "gear_2"}) {
      RankedCorrection rc;
      rc.correction.kind = CorrectionKind::kRetarget;
      rc.correction.target_object = id;
      rc.probability = 0.5;
      which.alternatives.push_back(rc);
    }
    panel.OnCorrection(which, out);
    ASSERT_EQ(out.reminders.size(), 1u) << seed;
    std::string text = out.reminders[0].text;
    for (char& c : text) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    bool where = false;
    for (const char* w : {"left", "right", "front", "back", "closest", "nearest", "furthest",
                          "farthest", "middle", "next to", "beside", "near", "dark", "grey",
                          "gray", "first", "second", "third", "lef", "rig", "clos", "furth", "small", "big",
                          "large", "medium", "little", "tiny", "smal", "larg"}) {
      where |= text.find(w) != std::string::npos;
    }
    said_where += where;
    // Not the defect the robot has just shown it did not see, a place among the chipped ones.
    bool defect = false;
    // (The sentence around it may still call it "the bad one"; its description is the point.)
    for (const char* w : {"chip", "missing", "teeth", "tooth", "broken", "damaged", "notch",
                          "gap"}) {
      defect |= text.find(w) != std::string::npos;
    }
    plain += !defect;
    ++answered;
  }
  // Over 400 people and scenes: where it lies or what it looks like, in nearly all (a few find
  // no words for it but the defect), and seldom the defect again (the drafts' first choice
  // alone gives 380: a place among the chipped ones, "the broken one on my right").
  EXPECT_EQ(answered, 400);
  EXPECT_GE(said_where, 390);
  EXPECT_GE(plain, 385) << "answers that name the defect again";
}

}  // namespace
}  // namespace h2r::participant
