// The console's core without a network: sessions, access, ownership, limits and the episode's
// phases, asserted on what it would publish and send.
#include "console_core.h"

#include <gtest/gtest.h>

#include "sim/episode.h"
#include "sim/scenario.h"

namespace h2r::console {
namespace {

constexpr int64_t kSecond = 1'000'000'000;

std::vector<Slot> TwoPeople() {
  std::vector<Slot> slots;
  for (int p = 1; p <= 2; ++p) {
    Slot s;
    s.participant = "p00" + std::to_string(p);
    for (auto [sc, mi, c] : {std::tuple{Scenario::kKitchen, Mistake::kWrongRegion, 2},
                             std::tuple{Scenario::kFactory, Mistake::kWrongPose, 3}}) {
      EpisodeRequest r;
      r.study_id = "s7";
      r.participant = s.participant;
      r.scenario = sc;
      r.mistake = mi;
      r.case_number = c;
      r.seed = 100 + p * 10 + c;
      r.correction_deadline_s = 2;
      r.episode_id = "s7-" + s.participant + "-" + std::string(Name(sc)) + "-" +
                     std::string(Name(mi));
      s.episodes.push_back(r);
    }
    slots.push_back(s);
  }
  return slots;
}

nlohmann::json LastTo(const Outbox& out, uint64_t conn, const std::string& type) {
  for (auto it = out.to_client.rbegin(); it != out.to_client.rend(); ++it) {
    if (it->first != conn) continue;
    auto j = nlohmann::json::parse(it->second);
    if (j["type"] == type) return j;
  }
  return {};
}

struct Fixture : ::testing::Test {
  Config config = [] {
    Config c;
    c.access_code = "K3Y";
    return c;
  }();
  ConsoleCore core{config, "s7", TwoPeople(), 42};
  int64_t t = 100 * kSecond;

  Outbox Send(uint64_t conn, const nlohmann::json& m) {
    Outbox out;
    t += kSecond / 10;
    core.OnText(conn, m.dump(), t, out);
    return out;
  }
  std::string Join(uint64_t conn, const std::string& id = "") {
    core.OnConnect(conn, false, t);
    Outbox out = Send(conn, {{"type", "hello"}, {"code", "K3Y"}, {"participant", id}});
    return LastTo(out, conn, "welcome").value("token", "");
  }
  CameraImage Frame(const std::string& episode, int64_t sim_ns, uint64_t seq) {
    CameraImage img;
    img.episode_id = episode;
    img.camera = "observer";
    img.sim_time_ns = sim_ns;
    img.world_seq = seq;
    return img;
  }
};

TEST_F(Fixture, RefusesAJoinWithoutTheAccessCodeAndClosesIt) {
  core.OnConnect(1, false, t);
  Outbox out = Send(1, {{"type", "hello"}, {"participant", "ada"}});
  EXPECT_EQ(LastTo(out, 1, "refused")["reason"], "access_code");
  EXPECT_EQ(out.close, std::vector<uint64_t>{1});
  EXPECT_EQ(core.Refused(Refusal::kAccessCode), 1u);
  out = Send(1, {{"type", "hello"}, {"code", "wrong"}});
  EXPECT_EQ(core.Refused(Refusal::kAccessCode), 2u);
  // Before joining, nothing else is heard.
  out = Send(1, {{"type", "stop"}, {"episode", "s7-p001-kitchen-wrong_region"}});
  EXPECT_EQ(LastTo(out, 1, "refused")["reason"], "not_joined");
}

TEST_F(Fixture, AnEnteredIdRenamesTheEpisodesAndStartPublishesTheRequest) {
  const std::string token = Join(1, "ada");
  ASSERT_EQ(token.size(), 64u);
  Outbox out = Send(1, {{"type", "hello"}, {"code", "K3Y"}});
  EXPECT_EQ(LastTo(out, 1, "refused")["reason"], "wrong_phase");
  ServiceHeartbeat hb;
  hb.instance = "simA";
  hb.service = "h2r-simulator";
  core.OnHeartbeat(hb, t);
  out = Send(1, {{"type", "start"}, {"token", token}, {"episode", "s7-ada-kitchen-wrong_region"}});
  ASSERT_EQ(out.requests.size(), 1u);
  EXPECT_EQ(out.requests[0].participant, "ada");
  EXPECT_EQ(out.requests[0].episode_id, "s7-ada-kitchen-wrong_region");
  EXPECT_EQ(out.requests[0].simulator_id, "simA");
  const auto state = LastTo(out, 1, "state");
  EXPECT_EQ(state["episodes"][0]["phase"], "watching");
  // The task as the paper told it, from the scene's truth.
  EXPECT_NE(state["episodes"][0]["briefing"].get<std::string>().find("The robot will serve you water"),
            std::string::npos);
  // Only the participant's next episode may start.
  out = Send(1, {{"type", "start"}, {"token", token}, {"episode", "s7-ada-factory-wrong_pose"}});
  EXPECT_EQ(LastTo(out, 1, "refused")["reason"], "wrong_phase");
  // The name is taken now; a planned id of another place too.
  core.OnConnect(2, false, t);
  out = Send(2, {{"type", "hello"}, {"code", "K3Y"}, {"participant", "ada"}});
  EXPECT_EQ(LastTo(out, 2, "refused")["reason"], "name_taken");
  out = Send(2, {{"type", "hello"}, {"code", "K3Y"}, {"participant", "<b>x</b>"}});
  EXPECT_EQ(LastTo(out, 2, "refused")["reason"], "bad_field");
}

TEST_F(Fixture, TokensAndEpisodesBelongToOneParticipant) {
  const std::string a = Join(1, "ada"), b = Join(2);
  ASSERT_FALSE(a.empty());
  ASSERT_FALSE(b.empty());
  EXPECT_NE(a, b);
  // b with a's token, a wrong token, no token, a's episode with b's own token.
  Outbox out = Send(2, {{"type", "start"}, {"token", a}, {"episode", "s7-ada-kitchen-wrong_region"}});
  EXPECT_EQ(LastTo(out, 2, "refused")["reason"], "foreign_token");
  out = Send(2, {{"type", "start"}, {"token", std::string(64, 'f')}, {"episode", "x"}});
  EXPECT_EQ(LastTo(out, 2, "refused")["reason"], "bad_token");
  out = Send(2, {{"type", "start"}, {"episode", "x"}});
  EXPECT_EQ(LastTo(out, 2, "refused")["reason"], "bad_token");
  out = Send(2, {{"type", "start"}, {"token", b}, {"episode", "s7-ada-kitchen-wrong_region"}});
  EXPECT_EQ(LastTo(out, 2, "refused")["reason"], "not_your_episode");
  EXPECT_TRUE(out.requests.empty());
  // Frames of a's episode go to a's page only.
  Send(1, {{"type", "start"}, {"token", a}, {"episode", "s7-ada-kitchen-wrong_region"}});
  EXPECT_EQ(core.OnFrame(Frame("s7-ada-kitchen-wrong_region", kSecond, 9)),
            std::vector<uint64_t>{1});
  EXPECT_TRUE(core.OnFrame(Frame("s7-p002-kitchen-wrong_region", kSecond, 9)).empty());
  EXPECT_EQ(core.Refused(Refusal::kForeignToken), 1u);
  EXPECT_EQ(core.Refused(Refusal::kBadToken), 2u);
  EXPECT_EQ(core.Refused(Refusal::kNotYourEpisode), 1u);
  // A reloaded page rejoins with its token, without the code; the old page loses the session.
  core.OnConnect(3, false, t);
  out = Send(3, {{"type", "hello"}, {"token", a}});
  EXPECT_EQ(LastTo(out, 3, "welcome")["participant"], "ada");
  EXPECT_EQ(out.close, std::vector<uint64_t>{1});
}

TEST_F(Fixture, OneEpisodeThroughEveryPhase) {
  const std::string tok = Join(1, "ada");
  const std::string id = "s7-ada-kitchen-wrong_region";
  Send(1, {{"type", "start"}, {"token", tok}, {"episode", id}});
  const sim::Layout layout = sim::MakeLayout(Scenario::kKitchen, 100 + 10 + 2);
  WorldState w;
  w.episode_id = id;
  w.sim_time_ns = 2 * kSecond;
  w.objects = layout.objects;
  w.places = layout.places;
  for (const ObjectInfo& o : layout.objects) {  // the robot goes for another cup: the mistake
    if (o.category == "cup" && o.id != layout.truth.target_object) w.plan.target_object = o.id;
  }
  core.OnWorld(w);
  core.OnFrame(Frame(id, 2 * kSecond, 200));
  core.OnFrame(Frame(id, 2 * kSecond + kSecond / 15, 207));
  // Trust and words before the stop are refused.
  Outbox out = Send(1, {{"type", "reminder"}, {"token", tok}, {"episode", id}, {"text", "no"}});
  EXPECT_EQ(LastTo(out, 1, "refused")["reason"], "wrong_phase");
  out = Send(1, {{"type", "stop"}, {"token", tok}, {"episode", id}, {"cause", "typing"},
                 {"frame_sim_time_ns", 2 * kSecond}});
  ASSERT_EQ(out.interruptions.size(), 1u);
  EXPECT_EQ(out.interruptions[0].sim_time_ns, 2 * kSecond);  // the frame the person saw
  EXPECT_EQ(out.interruptions[0].frame_world_seq, 200u);
  EXPECT_EQ(out.interruptions[0].cause, "typing");
  EXPECT_EQ(out.interruptions[0].participant, "ada");
  out = Send(1, {{"type", "reminder"}, {"token", tok}, {"episode", id}, {"text", "the red one"}});
  EXPECT_EQ(LastTo(out, 1, "refused")["detail"], "rate your trust first");
  out = Send(1, {{"type", "trust"}, {"token", tok}, {"episode", id}, {"phase", "before"},
                 {"level", 9}});
  EXPECT_EQ(LastTo(out, 1, "refused")["reason"], "bad_field");
  out = Send(1, {{"type", "trust"}, {"token", tok}, {"episode", id}, {"phase", "before"},
                 {"level", 2}});
  ASSERT_EQ(out.trust.size(), 1u);
  EXPECT_EQ(out.trust[0].phase, TrustPhase::kBefore);
  EXPECT_EQ(out.trust[0].level, 2);
  EXPECT_EQ(out.trust[0].case_number, 2);
  out = Send(1, {{"type", "click"}, {"token", tok}, {"episode", id}, {"u", 1.5}, {"v", 0.5}});
  EXPECT_EQ(LastTo(out, 1, "refused")["reason"], "bad_field");
  out = Send(1, {{"type", "reminder"}, {"token", tok}, {"episode", id}, {"text", "   "}});
  EXPECT_EQ(LastTo(out, 1, "refused")["reason"], "empty_text");
  out = Send(1, {{"type", "reminder"}, {"token", tok}, {"episode", id},
                 {"text", std::string(601, 'a')}});
  EXPECT_EQ(LastTo(out, 1, "refused")["reason"], "text_too_long");
  // The words go out as typed, markup and all: the pages show them as text.
  const std::string words = "<script>alert(1)</script> not that one, mine is the other cup";
  out = Send(1, {{"type", "reminder"}, {"token", tok}, {"episode", id}, {"text", words},
                 {"language", "en-GB"}});
  ASSERT_EQ(out.reminders.size(), 1u);
  EXPECT_EQ(out.reminders[0].text, words);
  EXPECT_EQ(out.reminders[0].language, "en-GB");
  EXPECT_EQ(out.reminders[0].sim_time_ns, 2 * kSecond);
  ASSERT_EQ(out.annotations.size(), 1u);
  EXPECT_EQ(out.annotations[0].mistake, Mistake::kWrongRegion);
  EXPECT_EQ(out.annotations[0].expected.kind, CorrectionKind::kRetarget);
  EXPECT_EQ(out.annotations[0].focus_object, w.plan.target_object);  // no click: the truth
  EXPECT_FALSE(out.annotations[0].focus_cells.empty());
  // The robot is unsure: its question; the answer is a second reminder.
  CorrectionCommand hold;
  hold.episode_id = id;
  hold.status = Status::kLowConfidence;
  hold.choice.kind = CorrectionKind::kHold;
  for (const ObjectInfo& o : layout.objects) {
    if (o.category != "cup" || hold.alternatives.size() == 2) continue;
    RankedCorrection rc;
    rc.correction.kind = CorrectionKind::kRetarget;
    rc.correction.target_object = o.id;
    hold.alternatives.push_back(rc);
  }
  ASSERT_EQ(hold.alternatives.size(), 2u);
  out = {};
  core.OnCorrection(hold, out);
  const auto asked = LastTo(out, 1, "state")["episodes"][0];
  EXPECT_EQ(asked["phase"], "asked");
  EXPECT_EQ(asked["question"].get<std::string>().rfind("Which one: the ", 0), 0u) << asked;
  out = Send(1, {{"type", "reminder"}, {"token", tok}, {"episode", id}, {"text", "the red one"}});
  ASSERT_EQ(out.reminders.size(), 1u);
  EXPECT_TRUE(out.annotations.empty());  // one annotation per episode
  CorrectionCommand ok;
  ok.episode_id = id;
  ok.choice.kind = CorrectionKind::kRetarget;
  ok.choice.target_object = layout.truth.target_object;
  out = {};
  core.OnCorrection(ok, out);
  const auto understood = LastTo(out, 1, "state")["episodes"][0];
  EXPECT_EQ(understood["phase"], "understood");
  const ObjectInfo* mine = sim::FindObject(layout, layout.truth.target_object);
  EXPECT_EQ(understood["understood"], "I will take the " + mine->color + " " + mine->shape +
                                          " instead.");
  // Trust after only once the outcome has shown.
  out = Send(1, {{"type", "trust"}, {"token", tok}, {"episode", id}, {"phase", "after"},
                 {"level", 4}});
  EXPECT_EQ(LastTo(out, 1, "refused")["reason"], "wrong_phase");
  EpisodeOutcome o;
  o.episode_id = id;
  o.success = true;
  o.reason = "success";
  out = {};
  core.OnOutcome(o, out);
  out = Send(1, {{"type", "trust"}, {"token", tok}, {"episode", id}, {"phase", "after"},
                 {"level", 4}});
  ASSERT_EQ(out.trust.size(), 1u);
  EXPECT_EQ(out.trust[0].phase, TrustPhase::kAfter);
  const auto next = LastTo(out, 1, "state");
  EXPECT_EQ(next["current"], 1);
  EXPECT_EQ(next["episodes"][0]["phase"], "done");
  EXPECT_EQ(core.episodes_done(), 1u);
  EXPECT_EQ(core.TrustCsv(),
            "participant,scenario,case,phase,level\nada,kitchen,2,before,2\nada,kitchen,2,after,4\n");
  const auto monitor = core.MonitorJson();
  EXPECT_EQ(monitor["progress"]["done"], 1);
  EXPECT_EQ(monitor["episodes"][0]["words"][0], words);
}

TEST_F(Fixture, FloodsAndOversizeAreRefusedAndCounted) {
  const std::string tok = Join(1);
  Outbox out;
  int refused_before = static_cast<int>(core.Refused(Refusal::kRate));
  for (int i = 0; i < 1000; ++i) {  // 1,000 messages within one millisecond
    core.OnText(1, R"({"type":"nothing"})", t + i * 1000, out);
  }
  const uint64_t rate = core.Refused(Refusal::kRate) - refused_before;
  EXPECT_GE(rate, 1000u - 41u);
  EXPECT_LE(rate, 1000u - 1u);
  EXPECT_LT(out.log.size(), 60u);  // a flood is not logged line by line
  t += 10 * kSecond;               // the bucket refills
  out = {};
  core.OnText(1, std::string(9000, '{'), t, out);
  EXPECT_EQ(core.Refused(Refusal::kTooLarge), 1u);
  EXPECT_EQ(out.close, std::vector<uint64_t>{1});
  core.OnText(2, "not json", t, out);
  EXPECT_EQ(core.Refused(Refusal::kNotJson), 1u);
  EXPECT_GT(core.refused_total(), 900u);
  (void)tok;
}

TEST(Console, OriginMustBeTheHostItself) {
  EXPECT_TRUE(OriginAllowed("http://127.0.0.1:8080", "127.0.0.1:8080"));
  EXPECT_TRUE(OriginAllowed("", "127.0.0.1:8080"));
  EXPECT_FALSE(OriginAllowed("http://evil.example", "127.0.0.1:8080"));
  EXPECT_FALSE(OriginAllowed("http://127.0.0.1:8081", "127.0.0.1:8080"));
  EXPECT_FALSE(OriginAllowed("null", "127.0.0.1:8080"));
}

TEST(Console, PlanRoundTripsAndBadPlansAreNamed) {
  const auto j = PlanToJson("s7", TwoPeople());
  std::vector<Slot> slots;
  std::string error;
  ASSERT_TRUE(PlanFromJson(j, &slots, &error)) << error;
  ASSERT_EQ(slots.size(), 2u);
  EXPECT_EQ(slots[1].episodes[1].episode_id, "s7-p002-factory-wrong_pose");
  EXPECT_EQ(slots[1].episodes[1].seed, 100u + 20 + 3);
  nlohmann::json bad = j;
  bad["slots"][1]["episodes"][0]["mistake"] = "wrong_colour";
  slots.clear();
  EXPECT_FALSE(PlanFromJson(bad, &slots, &error));
  EXPECT_NE(error.find("slots[1].episodes[0]"), std::string::npos) << error;
}

TEST(Console, TheRobotsWordsNameWhatItWillDo) {
  const sim::Layout layout = sim::MakeLayout(Scenario::kFactory, 5);
  Correction c;
  c.kind = CorrectionKind::kChangePlacement;
  c.relation = Relation::kInside;
  c.target_place = "reject_bin";
  EXPECT_EQ(UnderstoodText(c, layout), "I will put it in the reject bin instead.");
  c = {};
  c.kind = CorrectionKind::kChangeGrasp;
  c.grasp = GraspPose::kSide;
  EXPECT_EQ(UnderstoodText(c, layout), "I will hold it from the side instead.");
  CorrectionCommand none;
  EXPECT_EQ(QuestionText(none, layout), "I did not understand. Could you say it another way?");
}

}  // namespace
}  // namespace h2r::console
