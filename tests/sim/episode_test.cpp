#include <filesystem>
#include <set>
#include <thread>

#include <gtest/gtest.h>

#include "sim/assets.h"
#include "sim/episode.h"
#include "sim/offline.h"
#include "sim/scenario.h"

namespace h2r::sim {
namespace {

TEST(Layout, SameSeedSameLayoutAndObjectsOnTheTable) {
  for (Scenario sc : {Scenario::kKitchen, Scenario::kFactory}) {
    for (uint64_t seed = 1; seed <= 20; ++seed) {
      const Layout a = MakeLayout(sc, seed), b = MakeLayout(sc, seed);
      ASSERT_EQ(a.objects.size(), b.objects.size());
      std::set<uint16_t> labels;
      std::set<std::string> ids;
      bool target_found = false;
      for (size_t i = 0; i < a.objects.size(); ++i) {
        const ObjectInfo& o = a.objects[i];
        EXPECT_EQ(o.pose.position.x, b.objects[i].pose.position.x);
        EXPECT_GE(o.pose.position.x, 0.30);
        EXPECT_LE(o.pose.position.x, 0.75);
        EXPECT_GE(o.pose.position.y, -0.40);
        EXPECT_LE(o.pose.position.y, 0.40);
        EXPECT_NEAR(o.pose.position.z - o.extents.z / 2, 0.75, 1e-9);
        EXPECT_FALSE(o.color.empty());
        EXPECT_FALSE(o.shape.empty());
        EXPECT_FALSE(o.size.empty());
        EXPECT_GT(o.label, 0);
        labels.insert(o.label);
        ids.insert(o.id);
        target_found = target_found || o.id == a.truth.target_object;
      }
      EXPECT_EQ(labels.size(), a.objects.size());
      EXPECT_EQ(ids.size(), a.objects.size());
      EXPECT_TRUE(target_found);
      EXPECT_NE(FindPlace(a, a.truth.target_place), nullptr);
    }
  }
}

TEST(Layout, FactoryHasExactlyOneVisiblyDefectiveGearAndItIsTheTarget) {
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const Layout l = MakeLayout(Scenario::kFactory, seed);
    int defective = 0;
    for (const ObjectInfo& o : l.objects) {
      const bool odd = o.shape == "chipped gear" || o.color != "silver";
      if (odd) {
        ++defective;
        EXPECT_EQ(o.id, l.truth.target_object);
      }
    }
    EXPECT_EQ(defective, 1) << "seed " << seed;
  }
}

TEST(Layout, KitchenCupsDifferInColour) {
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const Layout l = MakeLayout(Scenario::kKitchen, seed);
    std::set<std::string> colours;
    int cups = 0;
    for (const ObjectInfo& o : l.objects) {
      if (o.category != "cup") continue;
      ++cups;
      colours.insert(o.color);
    }
    EXPECT_GE(cups, 3);
    EXPECT_EQ(static_cast<int>(colours.size()), cups);
  }
}

TEST(Episode, EveryBodyHasAMeshAndALabel) {
  for (Scenario sc : {Scenario::kKitchen, Scenario::kFactory}) {
    EpisodeConfig c;
    c.scenario = sc;
    Episode e(c);
    const WorldState s = e.State();
    EXPECT_GE(s.bodies.size(), 12u);
    std::set<uint16_t> labels;
    for (const BodyState& b : s.bodies) {
      EXPECT_TRUE(std::filesystem::exists(MeshPath(b.mesh))) << b.mesh;
      EXPECT_GT(b.label, 0) << b.name;
      labels.insert(b.label);
    }
    EXPECT_EQ(labels.size(), s.bodies.size());
    EXPECT_EQ(s.joints.size(), 9u);
  }
}

TEST(Episode, SameSeedGivesTheSameWorldStateSequenceToTheBit) {
  EpisodeConfig c;
  c.scenario = Scenario::kKitchen;
  c.mistake = Mistake::kWrongPose;
  c.seed = 3;
  Episode a(c), b(c);
  const Correction fix = RightCorrection(a.layout(), c.mistake);
  for (int i = 0; i < 9000; ++i) {
    if (i == 3000) {
      // The same interruption in both.
      a.Pause();
      b.Pause();
    }
    if (i == 3300) {
      std::string why;
      ASSERT_TRUE(a.ApplyCorrection(fix, &why)) << why;
      ASSERT_TRUE(b.ApplyCorrection(fix, &why)) << why;
    }
    a.Step();
    b.Step();
    if (i % 10 != 0) continue;
    const WorldState sa = a.State(), sb = b.State();
    ASSERT_EQ(sa.sim_time_ns, sb.sim_time_ns);
    ASSERT_EQ(sa.phase, sb.phase);
    for (size_t j = 0; j < sa.joints.size(); ++j) {
      ASSERT_EQ(sa.joints[j].position, sb.joints[j].position) << "step " << i;
      ASSERT_EQ(sa.joints[j].velocity, sb.joints[j].velocity) << "step " << i;
    }
    ASSERT_EQ(sa.bodies.size(), sb.bodies.size());
    for (size_t j = 0; j < sa.bodies.size(); ++j) {
      const Pose &pa = sa.bodies[j].pose, &pb = sb.bodies[j].pose;
      ASSERT_EQ(pa.position.x, pb.position.x) << sa.bodies[j].name << " step " << i;
      ASSERT_EQ(pa.position.y, pb.position.y);
      ASSERT_EQ(pa.position.z, pb.position.z);
      ASSERT_EQ(pa.orientation.w, pb.orientation.w);
      ASSERT_EQ(pa.orientation.x, pb.orientation.x);
    }
  }
}

TEST(Episode, EpisodesOnTwoThreadsMatchASequentialRun) {
  const auto run = [](uint64_t seed) {
    EpisodeConfig c;
    c.scenario = Scenario::kFactory;
    c.seed = seed;
    Episode e(c);
    for (int i = 0; i < 3000; ++i) e.Step();
    return e.State().joints;
  };
  const auto a0 = run(1), b0 = run(2);
  std::vector<JointState> a1, b1;
  std::thread ta([&] { a1 = run(1); });
  std::thread tb([&] { b1 = run(2); });
  ta.join();
  tb.join();
  ASSERT_EQ(a0.size(), a1.size());
  for (size_t i = 0; i < a0.size(); ++i) {
    EXPECT_EQ(a0[i].position, a1[i].position);
    EXPECT_EQ(b0[i].position, b1[i].position);
  }
}

TEST(Episode, BadCorrectionsAreRefusedWithAReason) {
  EpisodeConfig c;
  c.scenario = Scenario::kFactory;
  c.mistake = Mistake::kWrongRegion;
  Episode e(c);
  for (int i = 0; i < 500; ++i) e.Step();
  e.Pause();
  Correction bad;
  bad.kind = CorrectionKind::kRetarget;
  bad.target_object = "teapot_9";
  std::string why;
  EXPECT_FALSE(e.ApplyCorrection(bad, &why));
  EXPECT_NE(why.find("teapot_9"), std::string::npos);
  EXPECT_FALSE(e.paused());  // the robot carries on with its plan
  Correction beside_bin;
  beside_bin.kind = CorrectionKind::kChangePlacement;
  beside_bin.relation = Relation::kLeftOf;
  beside_bin.target_place = "reject_bin";
  EXPECT_FALSE(e.ApplyCorrection(beside_bin, &why));
  EXPECT_FALSE(why.empty());
}

TEST(Episode, PlanShowsTheMistakeAndTheCorrectionChangesIt) {
  EpisodeConfig c;
  c.scenario = Scenario::kKitchen;
  c.mistake = Mistake::kWrongSpatialRelation;
  c.seed = 5;
  Episode e(c);
  EXPECT_NE(e.State().plan.relation, e.layout().truth.relation);
  for (int i = 0; i < 200; ++i) e.Step();
  e.Pause();
  EXPECT_EQ(e.phase(), Phase::kPaused);
  std::string why;
  ASSERT_TRUE(e.ApplyCorrection(RightCorrection(e.layout(), c.mistake), &why)) << why;
  EXPECT_EQ(e.State().plan.relation, e.layout().truth.relation);
  EXPECT_FALSE(e.paused());
}

TEST(Episode, NoMistakeIsNeverVisibleInACorrectRun) {
  for (Scenario sc : {Scenario::kKitchen, Scenario::kFactory}) {
    EpisodeConfig c;
    c.scenario = sc;
    c.seed = 2;
    const OfflineResult r = RunOffline(c, false);
    EXPECT_TRUE(r.success) << r.reason << ": " << r.detail;
    EXPECT_LT(r.visible_at_s, 0) << "visible at " << r.visible_at_s;
  }
}

// Two study episodes whose right correction, applied at the study's alert moment, used to
// fail in the carrying out: the forearm swept the neighbouring cup aside on the way to the
// right one (its grasp cost ignored a link touching that cup), and a hand stopped on its way
// to a push could not back off 8 cm and up (no fallback), so the plan stopped.
TEST(Episode, RightCorrectionAtAStudyAlertMomentIsCarriedOut) {
  struct Case {
    Mistake mistake;
    uint64_t seed;
    double alert_s;
  };
  for (const Case& k : {Case{Mistake::kWrongRegion, 702758043, 4.29},
                        Case{Mistake::kWrongAction, 518073307, 3.80}}) {
    EpisodeConfig c;
    c.scenario = Scenario::kKitchen;
    c.mistake = k.mistake;
    c.seed = k.seed;
    const OfflineResult r = RunOffline(c, true, 0.01, k.alert_s);
    EXPECT_TRUE(r.correction_applied) << r.correction_error;
    EXPECT_NEAR(r.corrected_at_s, k.alert_s, 0.002);
    EXPECT_TRUE(r.success) << Name(k.mistake) << " seed " << k.seed << ": " << r.reason << " "
                           << r.detail;
  }
}

TEST(Episode, RightCorrectionNamesTheTruth) {
  const Layout l = MakeLayout(Scenario::kFactory, 7);
  EXPECT_EQ(RightCorrection(l, Mistake::kNone).kind, CorrectionKind::kNone);
  EXPECT_EQ(RightCorrection(l, Mistake::kWrongAction).action, ActionKind::kGrasp);
  EXPECT_EQ(RightCorrection(l, Mistake::kWrongRegion).target_object, l.truth.target_object);
  EXPECT_EQ(RightCorrection(l, Mistake::kWrongPose).grasp, GraspPose::kTop);
  EXPECT_EQ(RightCorrection(l, Mistake::kWrongSpatialRelation).target_place, "reject_bin");
  EXPECT_EQ(FocusOf(l, Mistake::kWrongSpatialRelation, InitialPlan(l, Mistake::kWrongSpatialRelation)),
            "good_bin");
}

TEST(Episode, WrongRegionTakesTheNearestOtherObjectOfTheKindOrTheOneConfusionPicks) {
  const Layout l = MakeLayout(Scenario::kKitchen, 11);
  const ObjectInfo* target = FindObject(l, l.truth.target_object);
  ASSERT_NE(target, nullptr);
  auto distance = [&](const std::string& id) {
    const ObjectInfo* o = FindObject(l, id);
    return (ToEigen(o->pose.position) - ToEigen(target->pose.position)).norm();
  };
  std::set<std::string> others;
  for (const ObjectInfo& o : l.objects) {
    if (o.id != target->id && o.category == target->category) others.insert(o.id);
  }
  ASSERT_GE(others.size(), 2u) << "the kitchen has several cups";
  const std::string nearest = InitialPlan(l, Mistake::kWrongRegion).target_object;
  ASSERT_TRUE(others.contains(nearest));
  for (const std::string& id : others) EXPECT_LE(distance(nearest), distance(id)) << id;
  // A non-zero confusion picks among all of them, never the target itself.
  std::set<std::string> picked;
  for (uint64_t confusion = 1; confusion <= 16; ++confusion) {
    const std::string id = InitialPlan(l, Mistake::kWrongRegion, confusion).target_object;
    EXPECT_TRUE(others.contains(id)) << id;
    picked.insert(id);
  }
  EXPECT_EQ(picked, others);
  // The confusion changes nothing but a wrong region.
  EXPECT_EQ(InitialPlan(l, Mistake::kWrongPose, 3).target_object, l.truth.target_object);
}

}  // namespace
}  // namespace h2r::sim
