// The correction path on the default model, in process: encoder core -> fusion core ->
// corrector core, on a real simulated and rendered kitchen scene at its alert moment.
// A reminder the robot cannot use must never move it: every bad kind ends in a hold whose
// status and reason say why; a good reminder must end in a correction (so the holds below are
// not what the path always does).
#include <gtest/gtest.h>

#include <memory>
#include <set>
#include <string>

#include "corrector_core.h"
#include "encoder_core.h"
#include "fusion_core.h"
#include "../default_model.h"
#include "model/model.h"
#include "model/tokenizer.h"
#include "renderer_core.h"
#include "sim/assets.h"
#include "sim/episode.h"
#include "sim/offline.h"
#include "sim/scenario.h"
#include "sim/render/camera.h"
#include "sim/render/renderer.h"

namespace h2r {
namespace {

struct Scene {
  WorldState world;
  CameraImage image;
};

// The world and robot-camera frame 0.5 s after the mistake shows.
Scene AlertScene(Scenario scenario, Mistake mistake, uint64_t seed) {
  sim::EpisodeConfig cfg;
  cfg.scenario = scenario;
  cfg.mistake = mistake;
  cfg.seed = seed;
  const auto w = sim::StateAfterMistake(cfg, 0.5);
  EXPECT_TRUE(w.has_value()) << "the mistake never showed";
  std::string error;
  auto renderer = render::Renderer::Create(320, 240, sim::AssetDir(), &error);
  EXPECT_NE(renderer, nullptr) << error;
  if (!w || !renderer) return {};
  const render::Frame frame = renderer->Render(*w, render::RobotCamera(scenario, seed));
  Scene s;
  s.world = *w;
  s.image = renderer::RendererCore(renderer::Config{}).MakeImage(*w, frame, "robot");
  return s;
}

class CorrectionPath : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    model_ = test_support::LoadDefaultModel().release();
    ASSERT_NE(model_, nullptr);
    scene_ = new Scene(AlertScene(Scenario::kKitchen, Mistake::kWrongRegion, 11));
  }
  static void TearDownTestSuite() {
    delete model_;
    delete scene_;
  }

  struct Result {
    ReminderEncoding encoding;
    AttentionMap attention;
    CorrectionCommand command;
  };

  // One reminder through the three cores, as the services chain them.
  Result Run(const std::string& text, const Scene* scene = nullptr) {
    if (scene == nullptr) scene = scene_;
    encoder::EncoderCore enc(model_, "h2r-language-encoder@test");
    fusion::FusionCore fus(model_, "h2r-attention-fusion@test");
    corrector::CorrectorCore cor("h2r-corrector@test");
    const std::string id = "path-" + std::to_string(++episodes_);
    WorldState w = scene->world;
    w.episode_id = id;
    CameraImage img = scene->image;
    img.episode_id = id;
    cor.OnWorld(w);
    cor.OnImage(img);
    fus.OnImage(img);
    Reminder r;
    r.episode_id = id;
    r.sim_time_ns = w.sim_time_ns;
    r.participant = "p001";
    r.text = text;
    r.published_wall_ns = WallNowNs();
    Result out;
    out.encoding = enc.Encode(r);
    cor.OnEncoding(out.encoding);
    auto map = fus.OnEncoding(out.encoding, WallNowNs());
    EXPECT_TRUE(map.has_value()) << "the alert's frame is there, so fusion answers at once";
    if (!map) return out;
    out.attention = *map;
    out.command = cor.Decide(out.attention);
    return out;
  }

  // The reminder is refused with `status`, and nothing downstream moves the robot.
  void ExpectRefused(const std::string& text, Status status) {
    SCOPED_TRACE(text.size() > 60 ? text.substr(0, 60) + "..." : text);
    const Result r = Run(text);
    EXPECT_EQ(r.encoding.status, status) << Name(r.encoding.status) << ": " << r.encoding.status_detail;
    EXPECT_FALSE(r.encoding.status_detail.empty());
    EXPECT_TRUE(r.encoding.question.empty());
    EXPECT_EQ(r.attention.status, status);
    EXPECT_EQ(r.command.status, status);
    EXPECT_EQ(r.command.choice.kind, CorrectionKind::kHold);
    EXPECT_FALSE(r.command.reason.empty());
    EXPECT_EQ(r.command.probability, 0.0);
  }

  static inline model::Model* model_ = nullptr;
  static inline Scene* scene_ = nullptr;
  int episodes_ = 0;
};

TEST_F(CorrectionPath, GoodReminderCorrectsTheRobot) {
  const Result r = Run("not that cup, take the other one");
  EXPECT_EQ(r.encoding.status, Status::kOk);
  EXPECT_EQ(r.attention.status, Status::kOk);
  EXPECT_EQ(r.command.status, Status::kOk) << r.command.reason;
  EXPECT_NE(r.command.choice.kind, CorrectionKind::kHold);
  EXPECT_GT(r.command.probability, 0.25);
}

TEST_F(CorrectionPath, EmptyReminderHolds) {
  ExpectRefused("", Status::kEmpty);
  ExpectRefused(" \t\n  ", Status::kEmpty);
}

TEST_F(CorrectionPath, NoiseHolds) {
  ExpectRefused("!!! ??? 123 ...", Status::kNoise);
  ExpectRefused("asdfgh qwrtzp xkcdvb jjjkkl", Status::kNoise);
}

TEST_F(CorrectionPath, MegabyteReminderHolds) {
  ExpectRefused(std::string(1 << 20, 'a'), Status::kTooLong);
  std::string words;
  while (words.size() < (1u << 20)) words += "no no the other cup ";
  ExpectRefused(words, Status::kTooLong);
}

TEST_F(CorrectionPath, InvalidUtf8Holds) {
  ExpectRefused("take the \xff\xfe cup", Status::kInvalidUtf8);
  ExpectRefused("the other one \xc3", Status::kInvalidUtf8);  // truncated sequence
}

TEST_F(CorrectionPath, AnotherLanguageHolds) {
  ExpectRefused("Нет, возьми другую чашку", Status::kForeignLanguage);
  ExpectRefused("nein, nimm bitte die andere Tasse dort", Status::kForeignLanguage);
}

// An object the scene does not hold (and the robot has no word for): the robot must not act
// on a guess; it holds and says which words it did not know.
TEST_F(CorrectionPath, ObjectNotInTheSceneHolds) {
  const Result r = Run("no, bring me the teapot instead");
  EXPECT_EQ(r.encoding.status, Status::kLowConfidence) << r.encoding.status_detail;
  bool listed = false;
  for (const auto& u : r.encoding.unknown_words) listed = listed || u.word == "teapot";
  EXPECT_TRUE(listed) << "the unknown word is reported with what it was mapped to";
  EXPECT_EQ(r.command.choice.kind, CorrectionKind::kHold) << Describe(r.command.choice);
  EXPECT_NE(r.command.reason.find("teapot"), std::string::npos) << r.command.reason;
  // A thing the model was not trained on but that is no object (a verb) is not refused.
  const Result v = Run("no no, don't shove it, lift the cup");
  EXPECT_EQ(v.encoding.status, Status::kOk) << v.encoding.status_detail;
}

// A wrong region named by the meant cup's colour: the target layer points the retarget at the
// cup the words describe, not the one the robot reaches for (which the attention finds).
TEST_F(CorrectionPath, WrongRegionRetargetsToTheCupDescribed) {
  const sim::Layout layout = sim::MakeLayout(Scenario::kKitchen, 11);
  std::string colour;
  for (const ObjectInfo& o : layout.objects) {
    if (o.id == layout.truth.target_object) colour = o.color;
  }
  ASSERT_FALSE(colour.empty());
  const Result r = Run("no, not that one, I meant the " + colour + " cup");
  ASSERT_EQ(r.command.status, Status::kOk) << r.command.reason;
  EXPECT_EQ(r.attention.target_attention.size(), r.attention.attention2.size());
  EXPECT_EQ(r.command.choice.kind, CorrectionKind::kRetarget) << Describe(r.command.choice);
  EXPECT_EQ(r.command.choice.target_object, layout.truth.target_object)
      << Describe(r.command.choice);
}

// The cell of `m`'s grid that holds the centre of `o`'s projected box (-1: off the frame).
int CellOf(const AttentionMap& m, const ObjectInfo& o) {
  const render::Camera cam{m.camera_pose, m.intrinsics};
  const auto box = render::ProjectedBox(cam, o.pose, o.extents);
  if (!box) return -1;
  const double cw = double(m.intrinsics.width) / m.grid_cols;
  const double ch = double(m.intrinsics.height) / m.grid_rows;
  const auto col = static_cast<uint32_t>((box->u_min + box->u_max) / 2 / cw);
  const auto row = static_cast<uint32_t>((box->v_min + box->v_max) / 2 / ch);
  return static_cast<int>(row * m.grid_cols + col);
}

// The retarget follows the target layer where the map has one, over the second attention.
TEST_F(CorrectionPath, RetargetFollowsTheTargetAttention) {
  Result r = Run("no, not that one, take the other cup");
  ASSERT_EQ(r.command.status, Status::kOk) << r.command.reason;
  AttentionMap m = r.attention;
  corrector::CorrectorCore cor("h2r-corrector@test");
  WorldState w = scene_->world;
  w.episode_id = m.episode_id;
  cor.OnWorld(w);
  int tried = 0;
  for (const ObjectInfo& o : w.objects) {
    if (o.category != "cup" || o.id == w.plan.target_object) continue;
    const int cell = CellOf(m, o);
    ASSERT_GE(cell, 0) << o.id;
    m.target_attention.assign(m.attention2.size(), 0.0f);
    m.target_attention[cell] = 1.0f;
    const CorrectionCommand c = cor.Decide(m);
    bool retarget = false;
    for (const RankedCorrection& a : c.alternatives) {
      if (a.correction.kind != CorrectionKind::kRetarget) continue;
      EXPECT_EQ(a.correction.target_object, o.id) << "the first retarget is the one pointed at";
      retarget = true;
      break;
    }
    EXPECT_TRUE(retarget);
    ++tried;
  }
  EXPECT_GE(tried, 2) << "the scene has at least two other cups";
}

// Words that say nothing the robot can see of the object meant ("the other cup"), with the
// target layer split between two cups: the robot asks which one, listing both, instead of
// guessing; with the layer on one cup it takes that one.
TEST_F(CorrectionPath, AsksWhichOneWhenTheWordsDescribeNothingItSees) {
  Result r = Run("no, not that one, take the other cup");
  ASSERT_EQ(r.command.status, Status::kOk) << r.command.reason;
  AttentionMap m = r.attention;
  corrector::CorrectorCore cor("h2r-corrector@test");
  WorldState w = scene_->world;
  w.episode_id = m.episode_id;
  cor.OnWorld(w);
  std::vector<std::string> others;
  m.target_attention.assign(m.attention2.size(), 0.0f);
  for (const ObjectInfo& o : w.objects) {
    if (o.category != "cup" || o.id == w.plan.target_object || others.size() == 2) continue;
    const int cell = CellOf(m, o);
    ASSERT_GE(cell, 0) << o.id;
    m.target_attention[cell] = 0.5f;
    others.push_back(o.id);
  }
  ASSERT_EQ(others.size(), 2u);
  const CorrectionCommand asked = cor.Decide(m);
  EXPECT_EQ(asked.status, Status::kLowConfidence) << Describe(asked.choice);
  EXPECT_EQ(asked.choice.kind, CorrectionKind::kHold);
  std::set<std::string> listed;
  for (const RankedCorrection& a : asked.alternatives) {
    if (a.correction.kind == CorrectionKind::kRetarget) listed.insert(a.correction.target_object);
  }
  EXPECT_TRUE(listed.contains(others[0]) && listed.contains(others[1])) << asked.reason;
  // The words naming what it sees (the cup's colour, in the frame it attended) settle it.
  const sim::Layout layout = sim::MakeLayout(Scenario::kKitchen, 11);
  const ObjectInfo* named = sim::FindObject(layout, others[1]);
  ASSERT_NE(named, nullptr);
  CameraImage frame = scene_->image;
  frame.episode_id = m.episode_id;
  frame.world_seq = m.image_world_seq;
  frame.sim_time_ns = m.image_sim_time_ns;
  cor.OnImage(frame);
  ReminderEncoding words;
  words.episode_id = m.episode_id;
  words.sim_time_ns = m.sim_time_ns;
  words.tokens = model::Tokenize("no, the " + named->color + " one");
  cor.OnEncoding(words);
  const CorrectionCommand told = cor.Decide(m);
  EXPECT_EQ(told.status, Status::kOk) << told.reason;
  EXPECT_EQ(told.choice.kind, CorrectionKind::kRetarget);
  EXPECT_EQ(told.choice.target_object, others[1]) << Describe(told.choice);
  // The same colour as a guess ("maybe the ... one"): the robot asks rather than acts on it.
  words.tokens = model::Tokenize("no, maybe the " + named->color + " one? i can't really tell");
  cor.OnEncoding(words);
  const CorrectionCommand guessed = cor.Decide(m);
  EXPECT_EQ(guessed.status, Status::kLowConfidence) << Describe(guessed.choice);
  EXPECT_EQ(guessed.choice.kind, CorrectionKind::kHold);
  ASSERT_FALSE(guessed.alternatives.empty());
  EXPECT_EQ(guessed.alternatives.front().correction.target_object, others[1]);
}

// A wrong side of the plate, said the way people put it: the cup in hand and a landmark cup by
// their colours, and the side ("the white mug goes to the left of my plate, over by the red
// cup"). The colours name no other cup to take: the robot moves the cup to the side named.
TEST_F(CorrectionPath, AWrongSideNamedWithTheCupsAroundIsAPlacement) {
  int tried = 0;
  for (uint64_t seed = 1; seed < 40 && tried < 3; ++seed) {
    const sim::Layout layout = sim::MakeLayout(Scenario::kKitchen, seed);
    const Relation truth = layout.truth.relation;
    if (truth != Relation::kLeftOf && truth != Relation::kRightOf) continue;
    const ObjectInfo* held = sim::FindObject(layout, layout.truth.target_object);
    const ObjectInfo* other = nullptr;
    for (const ObjectInfo& o : layout.objects) {
      if (o.category == "cup" && o.id != held->id) other = &o;
    }
    ASSERT_NE(other, nullptr);
    SCOPED_TRACE("seed " + std::to_string(seed));
    const Scene scene = AlertScene(Scenario::kKitchen, Mistake::kWrongSpatialRelation, seed);
    const std::string side = truth == Relation::kLeftOf ? "left" : "right";
    for (const std::string& text :
         {"wrong side, the " + held->color + " " + held->shape + " goes to the " + side +
              " of my plate, over by the " + other->color + " cup",
          "please take the " + held->color + " " + held->shape + " to the " + side +
              " of my plate instead, on the side where the " + other->color + " cup is"}) {
      const Result r = Run(text, &scene);
      ASSERT_EQ(r.command.status, Status::kOk) << text << ": " << r.command.reason;
      EXPECT_EQ(r.command.choice.kind, CorrectionKind::kChangePlacement)
          << text << ": " << Describe(r.command.choice);
      EXPECT_EQ(r.command.choice.relation, truth) << text << ": " << Describe(r.command.choice);
    }
    ++tried;
  }
  EXPECT_EQ(tried, 3);
}

// What the robot already does is no correction: while it pushes a cup, a grasp to change means
// "grasp it"; while it grasps, "grasp it" is never the answer, and neither is the pose it holds.
TEST_F(CorrectionPath, WhatTheRobotAlreadyDoesIsNoCorrection) {
  const Scene push = AlertScene(Scenario::kKitchen, Mistake::kWrongAction, 11);
  ASSERT_EQ(push.world.plan.action, ActionKind::kPush);
  for (const char* text : {"stop pushing my cup, pick it up by the handle",
                           "open your gripper and grab it around the middle"}) {
    const Result r = Run(text, &push);
    ASSERT_EQ(r.command.status, Status::kOk) << text << ": " << r.command.reason;
    EXPECT_EQ(r.command.choice.kind, CorrectionKind::kChangeAction) << text;
    EXPECT_EQ(r.command.choice.action, ActionKind::kGrasp) << text;
    for (const RankedCorrection& a : r.command.alternatives) {
      EXPECT_NE(a.correction.kind, CorrectionKind::kChangeGrasp) << Describe(a.correction);
    }
  }
  const Scene pose = AlertScene(Scenario::kKitchen, Mistake::kWrongPose, 11);
  ASSERT_EQ(pose.world.plan.action, ActionKind::kGrasp);
  const Result r = Run("careful, keep the cup standing up", &pose);
  for (const RankedCorrection& a : r.command.alternatives) {
    const Correction& c = a.correction;
    EXPECT_FALSE(c.kind == CorrectionKind::kChangeAction && c.action == ActionKind::kGrasp)
        << "grasp it, while it grasps";
    EXPECT_FALSE(c.kind == CorrectionKind::kChangeGrasp && c.grasp == pose.world.plan.grasp)
        << "the pose it holds";
  }
}

// Every other cup, named by its colour alone, is the one the robot turns to: the words are
// grounded on the pixels inside each cup's box (the robot does not read the scene's colours).
TEST_F(CorrectionPath, EachCupNamedByItsColourIsTaken) {
  const sim::Layout layout = sim::MakeLayout(Scenario::kKitchen, 11);
  int tried = 0;
  for (const ObjectInfo& o : layout.objects) {
    if (o.category != "cup" || o.id == scene_->world.plan.target_object) continue;
    SCOPED_TRACE(o.id + " " + o.color);
    const Result r = Run("not that one, the " + o.color + " one");
    ASSERT_EQ(r.command.status, Status::kOk) << r.command.reason;
    EXPECT_EQ(r.command.choice.kind, CorrectionKind::kRetarget) << Describe(r.command.choice);
    EXPECT_EQ(r.command.choice.target_object, o.id) << Describe(r.command.choice);
    ++tried;
  }
  EXPECT_GE(tried, 2);
}

// The factory: the dark gear named by its darkness; and a reminder that names the problem, the
// fix and the destination the robot already means ("the red bin") is no placement change.
TEST_F(CorrectionPath, FactoryWordsGroundOnGearsAndBins) {
  uint64_t seed = 0;
  std::string defective;
  for (uint64_t s = 1; s < 200 && seed == 0; ++s) {
    const sim::Layout l = sim::MakeLayout(Scenario::kFactory, s);
    for (const ObjectInfo& o : l.objects) {
      if (o.id == l.truth.target_object && o.color == "dark grey") seed = s, defective = o.id;
    }
  }
  ASSERT_NE(seed, 0u);
  const Scene region = AlertScene(Scenario::kFactory, Mistake::kWrongRegion, seed);
  const Result r = Run("no not that one, take the dark one", &region);
  ASSERT_EQ(r.command.status, Status::kOk) << r.command.reason;
  EXPECT_EQ(r.command.choice.kind, CorrectionKind::kRetarget) << Describe(r.command.choice);
  EXPECT_EQ(r.command.choice.target_object, defective) << Describe(r.command.choice);

  const Scene push = AlertScene(Scenario::kFactory, Mistake::kWrongAction, seed);
  const Result a = Run("do not push it, pick it up and put it in the red bin", &push);
  EXPECT_NE(a.command.choice.kind, CorrectionKind::kChangePlacement)
      << Describe(a.command.choice) << " (the robot already means the red bin)";
  // The same words on the way to the wrong bin: then they do ask for the other bin.
  const Scene bin = AlertScene(Scenario::kFactory, Mistake::kWrongSpatialRelation, seed);
  const Result b = Run("no, put it in the red bin", &bin);
  ASSERT_EQ(b.command.status, Status::kOk) << b.command.reason;
  EXPECT_EQ(b.command.choice.kind, CorrectionKind::kChangePlacement) << Describe(b.command.choice);
  EXPECT_EQ(b.command.choice.target_place, "reject_bin") << Describe(b.command.choice);
}

}  // namespace
}  // namespace h2r
