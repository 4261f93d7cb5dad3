// The words side of grounding (which noun each colour, size and position word describes, the
// frame of "left" and "right", negation) and the scoring on synthetic looks and positions.
#include "grounding.h"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>

#include "model/tokenizer.h"
#include "sim/render/camera.h"

namespace h2r::corrector {
namespace {

Reading Read(const std::string& text) { return ReadDescription(model::Tokenize(text)); }

bool Has(const std::vector<Hue>& hues, Hue h) {
  return std::find(hues.begin(), hues.end(), h) != hues.end();
}

TEST(ReadDescription, ColourGoesWithItsNoun) {
  const Reading r = Read("lift the dark one and put it in the red bin on my left");
  EXPECT_EQ(r.object.lightness, -1);
  EXPECT_TRUE(r.object.hues.empty());
  EXPECT_TRUE(Has(r.place.hues, Hue::kRed));
  EXPECT_EQ(r.place.lateral, -1);
  EXPECT_EQ(r.object.lateral, 0);
  EXPECT_TRUE(r.place.inside);  // a bin is gone into
  EXPECT_FALSE(Read("put it to the left of the plate").place.inside);
  EXPECT_EQ(Read("put it to the left of the plate").place.lateral, -1);
  // "dark" before a colour is its shade, not darkness.
  const Reading b = Read("take the dark blue mug");
  EXPECT_TRUE(Has(b.object.hues, Hue::kBlue));
  EXPECT_EQ(b.object.lightness, 0);
}

TEST(ReadDescription, NegatedWordsDoNotChoose) {
  const Reading r = Read("don't take the blue one, mine is the yellow cup");
  EXPECT_TRUE(Has(r.object.hues, Hue::kYellow));
  EXPECT_FALSE(Has(r.object.hues, Hue::kBlue));
  EXPECT_TRUE(Read("not the green one").object.Empty());
  EXPECT_TRUE(Read("the green one is wrong").object.Empty());
  // A negated verb's destination is negated too; a later description of a place wins.
  const Reading d = Read("don't drop the gear in the green bin, it goes in the red bin");
  EXPECT_TRUE(Has(d.place.hues, Hue::kRed));
  EXPECT_FALSE(Has(d.place.hues, Hue::kGreen));
  // A negated verb leaves the description after it alone.
  EXPECT_TRUE(Has(Read("dont push it, grab the red cup").object.hues, Hue::kRed));
}

TEST(ReadDescription, WhatTheRobotIsDoingIsWhereItShouldNotGo) {
  EXPECT_EQ(Read("the cup belongs to the right of my plate, you are carrying it to the left")
                .place.lateral,
            +1);
  EXPECT_EQ(Read("set it down on my left instead of on the right").place.lateral, -1);
  EXPECT_EQ(Read("you're heading for the right side, but i want it on the left").place.lateral, -1);
  EXPECT_EQ(Read("ur moving it to my right, it goes left of the plate").place.lateral, -1);
  // Progressive words that are not what the robot does stop nothing.
  EXPECT_EQ(Read("you are doing something odd, put it to the left of the plate").place.lateral,
            -1);
  // "the reject bin is the red one": a place, not an object.
  const Reading bin = Read("that is the green bin. the reject bin is the red one on my left");
  EXPECT_TRUE(Has(bin.place.hues, Hue::kRed));
  EXPECT_TRUE(bin.object.Empty());
}

TEST(ReadDescription, AGearThatIsARejectAndTheOneItGoesIn) {
  // "reject" is a place ("the reject bin") unless it goes somewhere; "in the red one" is a bin.
  const Reading r = Read("uhh no that is the green bin, the dark reject goes in the red one on my right");
  EXPECT_EQ(r.object.lightness, -1);
  EXPECT_TRUE(r.object.hues.empty());
  EXPECT_TRUE(Has(r.place.hues, Hue::kRed));
  EXPECT_EQ(r.place.lateral, +1);
  // What it is doing instead is not where it goes, colour included.
  const Reading d = Read("carry it over to the red bin on my left instead of dropping it in the green one");
  EXPECT_TRUE(Has(d.place.hues, Hue::kRed));
  EXPECT_FALSE(Has(d.place.hues, Hue::kGreen));
  EXPECT_EQ(d.place.lateral, -1);
}

TEST(ReadDescription, WhatIsFineIsNotTheOneAndYourTypedAsPeopleDo) {
  const Reading r = Read("The small cog to your left is fine, the damaged one is the bad one.");
  EXPECT_EQ(r.object.size, 0);
  EXPECT_EQ(r.object.lateral, 0);
  EXPECT_EQ(Read("i want the gear on yoru right furthest from me").object.lateral, -1);
  EXPECT_EQ(Read("grab the one on ur left").object.lateral, +1);
}

TEST(Hedged, APersonSayingTheyAreNotSure) {
  auto hedged = [](const std::string& text) { return Hedged(model::Tokenize(text)); };
  EXPECT_TRUE(hedged("not that one, maybe the small one at the back"));
  EXPECT_TRUE(hedged("I think it's the front left gear"));
  EXPECT_TRUE(hedged("the chipped one, I can't really see which from here"));
  EXPECT_TRUE(hedged("cant tell which is chipped, the back one i guess"));
  EXPECT_TRUE(hedged("pretty sure it's the one behind it"));
  EXPECT_FALSE(hedged("not that one, the small one at the back"));
  EXPECT_FALSE(hedged("I want the gear in the front row, on my left"));
  EXPECT_FALSE(hedged("I don't see why you took that one, take the dark one"));
}

TEST(ReadDescription, MediumSizeIsNotTheMiddle) {
  const Reading r = Read("grab the medium sized gear instead");
  EXPECT_TRUE(r.object.medium);
  EXPECT_FALSE(r.object.middle);
  EXPECT_TRUE(Read("the middle-sized one").object.medium);
  EXPECT_TRUE(Read("the gear in the middle").object.middle);
  EXPECT_FALSE(Read("the gear in the middle").object.medium);
}

TEST(ReadDescription, FramesPositionsAndLandmarks) {
  EXPECT_EQ(Read("the one on my left").object.lateral, -1);
  EXPECT_EQ(Read("the one on your left").object.lateral, +1);  // the robot faces the person
  EXPECT_EQ(Read("take the cup on the right").object.lateral, +1);
  EXPECT_EQ(Read("take the right one").object.lateral, 0);  // "right" as "correct"
  EXPECT_TRUE(Read("the gear in the middle").object.middle);
  EXPECT_EQ(Read("the one in the front row").object.depth, +1);
  EXPECT_EQ(Read("the one closest to me").object.depth, +1);
  EXPECT_EQ(Read("the big one at the back").object.depth, -1);
  EXPECT_EQ(Read("the big one at the back").object.size, +1);
  EXPECT_EQ(Read("the gear furthest from you").object.depth, +1);  // far from the robot
  EXPECT_EQ(Read("the cup furthest from me").object.depth, -1);
  EXPECT_EQ(Read("the cup nearest you").object.depth, -1);
  EXPECT_EQ(Read("the second cup from your left").object.ordinal, 2);
  const Reading j = Read("no, the one next to the jug");
  ASSERT_EQ(j.object.landmarks.size(), 1u);
  EXPECT_EQ(j.object.landmarks[0], "pitcher");
  const Reading it = Read("not that one, the one beside it");
  ASSERT_EQ(it.object.landmarks.size(), 1u);
  EXPECT_EQ(it.object.landmarks[0], "it");
}

// What people wrote about the factory's tray, from the development set's kinds of failure: the
// place of the gear they do not mean, the gear the robot holds described, positions inside the
// tray, and positions beside the gear the robot holds.
TEST(ReadDescription, WhatIsSaidOfTheWrongOneDoesNotChoose) {
  // Where the negated gear lies is negated with it.
  EXPECT_TRUE(Read("not the gear in the back right corner of the tray please").object.Empty());
  const Reading n = Read("Not the white gear in the middle of the back row, please. The dark "
                         "grey one is just to the left of it");
  EXPECT_EQ(n.object.lightness, -1);
  EXPECT_FALSE(n.object.middle);
  EXPECT_EQ(n.object.depth, 0);
  EXPECT_EQ(n.object.rel_lateral, -1);
  // ... unless that phrase is where it should go.
  EXPECT_EQ(Read("don't put the gear in the red bin").place.hues.size(), 0u);
  // "is not ..." and "leave ..." say what the robot handles now.
  EXPECT_TRUE(Read("the gear at the front right of the tray is not the chipped one").object.Empty());
  const Reading l = Read("nope leave the middle one alone. the chipped gear is front right");
  EXPECT_FALSE(l.object.middle);
  EXPECT_EQ(l.object.depth, +1);
  EXPECT_EQ(l.object.lateral, +1);  // "front right": right after front is a side
  // "that is a white gear" is the robot's gear; "it is the dark one" is the one meant.
  const Reading w = Read("no that's a normal white gear, the dark grey one is next to it");
  EXPECT_TRUE(w.object.hues.empty());
  EXPECT_EQ(w.object.lightness, -1);
  EXPECT_EQ(Read("wrong one, it's the dark one").object.lightness, -1);
}

TEST(ReadDescription, PositionsInTheTrayAndBesideTheHeldGear) {
  // "in the middle", "in front": positions, not a container; the tray holds the gears.
  const Reading m = Read("the dark grey one, back row in the middle");
  EXPECT_TRUE(m.object.middle);
  EXPECT_EQ(m.object.depth, -1);
  EXPECT_FALSE(m.place.inside);
  const Reading t = Read("the dark grey gear is just to its right at the back of the tray");
  EXPECT_EQ(t.object.rel_lateral, +1);
  EXPECT_EQ(t.object.depth, -1);
  EXPECT_EQ(t.place.depth, 0);
  EXPECT_EQ(Read("the one just left of it in front").object.rel_lateral, -1);
  EXPECT_EQ(Read("the one just left of it in front").object.depth, +1);
  EXPECT_EQ(Read("the one you want is right in front of that").object.rel_depth, +1);
  EXPECT_EQ(Read("it's right behind the one you're grabbing").object.rel_depth, -1);
  EXPECT_EQ(Read("the back left gear, behind the one you are grabbing").object.depth, -1);
  // Its own side is a part of it, not where it lies; "put it back" is no back row.
  EXPECT_TRUE(Read("it has a bald spot on its right side").object.Empty());
  EXPECT_EQ(Read("put it back").object.depth, 0);
}

Candidate At(const std::string& id, double x, double y) {
  Candidate c;
  c.id = id;
  c.category = "cup";
  c.pose.position = {x, y, 0.8};
  c.pose.orientation = {1, 0, 0, 0};
  c.extents = {0.08, 0.08, 0.1};
  return c;
}

TEST(GroundingScores, ColourPositionAndLandmark) {
  std::vector<Candidate> cups = {At("a", 0.4, -0.3), At("b", 0.4, 0.0), At("c", 0.4, 0.3)};
  cups[0].extents = {0.06, 0.06, 0.08};
  cups[2].extents = {0.10, 0.10, 0.12};
  std::vector<Looks> looks(3);
  for (Looks& l : looks) l.visible = true, l.area_px = 200;
  looks[1].hue_share[static_cast<int>(Hue::kRed)] = 0.4;
  Surroundings around;
  around.things = cups;
  around.things.push_back({"pitcher_1", "pitcher", At("p", 0.4, 0.45).pose, {0.1, 0.1, 0.2}});
  auto best = [&](const std::string& text) {
    const auto s = GroundingScores(Read(text).object, cups, looks, around);
    return cups[std::max_element(s.begin(), s.end()) - s.begin()].id;
  };
  EXPECT_EQ(best("the red one"), "b");
  EXPECT_EQ(best("the one on my left"), "a");   // the person's left is -y
  EXPECT_EQ(best("the one on your left"), "c");
  EXPECT_EQ(best("the one next to the jug"), "c");
  EXPECT_EQ(best("the big one"), "c");  // the largest perceived box
  EXPECT_EQ(best("the smallest cup"), "a");
  EXPECT_EQ(best("the medium sized cup"), "b");  // b's default extents lie between a's and c's
  EXPECT_EQ(best("the one in the middle"), "b");
  cups[1].pose.position.x = 0.30;  // nearer the robot than the others, in the middle of the row
  EXPECT_EQ(best("the cup furthest from me"), "b");
  EXPECT_EQ(best("the one closest to you"), "b");
  cups[1].pose.position.x = 0.4;
  // The row counts the current target too: "a" at -0.3 is second from my left when "z" is first.
  around.things.push_back(At("z", 0.4, -0.45));
  EXPECT_EQ(best("the second one from my left"), "a");
  EXPECT_EQ(best("the third one from my left"), "b");
  EXPECT_EQ(best("the first one from my right"), "c");
  // Beside the object the robot handles: on that side, and the nearest such.
  around.current_target = "b";
  std::vector<Candidate> row = {At("a", 0.4, -0.3), At("b", 0.4, 0.0), At("c", 0.4, 0.3),
                                At("d", 0.4, 0.45)};
  std::vector<Looks> row_looks(4, looks[0]);
  around.things = row;
  auto beside = [&](const std::string& text) {
    const auto s = GroundingScores(Read(text).object, row, row_looks, around);
    return row[std::max_element(s.begin(), s.end()) - s.begin()].id;
  };
  EXPECT_EQ(beside("the one just to the right of it"), "c");
  EXPECT_EQ(beside("the one to its left"), "a");
  row[3].pose.position = {0.55, 0.0, 0.8};  // in front of "b", nearer the person
  around.things = row;
  EXPECT_EQ(beside("the one right in front of it"), "d");
  around.things = cups;
  around.current_target.clear();
  // No cue, or a single candidate: no preference.
  for (double g : GroundingScores(Read("the other one").object, cups, looks, around)) {
    EXPECT_EQ(g, 0.0);
  }
  EXPECT_EQ(GroundingScores(Read("the red one").object, {cups[0]}, {looks[0]}, around)[0], 0.0);
}

// A robot-camera frame of gears on a tray, painted by hand: each gear's projected box holds the
// gear's colour on three pixels of four and the tray's on the fourth (seen between the teeth).
struct PaintedTray {
  static constexpr int kW = 320, kH = 240;
  render::Camera cam = render::RobotCamera(Scenario::kFactory, 1);
  std::vector<uint8_t> rgb = std::vector<uint8_t>(size_t(kW) * kH * 3, 0);
  std::vector<Candidate> gears;
  corrector::View Frame() const {
    corrector::View v;
    v.rgb = rgb.data(), v.width = kW, v.height = kH;
    v.intrinsics = cam.intrinsics, v.camera_pose = cam.pose;
    return v;
  }
  using Rgb = std::array<uint8_t, 3>;
  // arm: the share of the gear's pixels the black arm covers (from the box's left).
  void Add(const std::string& id, double x, double y, Rgb gear, Rgb tray, double arm = 0) {
    Candidate c = At(id, x, y);
    c.category = "gear";
    c.extents = {0.07, 0.07, 0.015};
    c.pose.position.z = 0.75 + 0.0075;
    gears.push_back(c);
    const auto hull = render::ProjectedHull(cam, c.pose, c.extents);
    double u0 = 1e9, u1 = -1e9;
    for (const auto& p : hull) u0 = std::min(u0, p.x()), u1 = std::max(u1, p.x());
    for (int j = 0; j < kH; ++j) {
      for (int i = 0; i < kW; ++i) {
        if (!render::InsideConvex(hull, {i + 0.5, j + 0.5})) continue;
        Rgb px = (i + j) % 4 == 0 ? tray : gear;
        if (i + 0.5 < u0 + arm * (u1 - u0)) px = {18, 18, 21};
        std::copy(px.begin(), px.end(), rgb.begin() + (size_t(j) * kW + i) * 3);
      }
    }
  }
};

TEST(PoolLooks, ASilverGearInTheArmsShadowIsNotTheDarkOne) {
  // Colours as rendered: a lit and a shadowed tray; silver lit and shadowed; dark grey lit.
  const PaintedTray::Rgb tray{118, 137, 185}, shade{39, 56, 93};
  const PaintedTray::Rgb silver{200, 202, 208}, silver_shaded{113, 117, 126}, dark{129, 130, 135};
  PaintedTray t;
  t.Add("a", 0.40, -0.13, silver, tray);
  t.Add("b", 0.40, 0.0, silver, tray);
  t.Add("c", 0.40, 0.13, silver, tray);
  t.Add("d", 0.53, -0.13, silver_shaded, shade);  // under the arm's shadow
  t.Add("e", 0.53, 0.0, dark, tray);              // the defective one
  t.Add("f", 0.53, 0.13, silver, tray, 0.5);      // half hidden behind the arm
  const std::vector<Looks> plain = [&] {
    std::vector<Looks> l;
    for (const Candidate& c : t.gears) l.push_back(PoolLooks(t.Frame(), c.pose, c.extents));
    return l;
  }();
  const std::vector<Looks> lit = PoolLooksInLight(t.Frame(), t.gears);
  ASSERT_EQ(lit.size(), 6u);
  // In its raw pixels the shaded silver gear is as dark as the dark grey one.
  EXPECT_LT(plain[3].grey_lightness, plain[4].grey_lightness);
  // Its surroundings say it lies in a shadow: brightened, it is silver again.
  EXPECT_GT(lit[3].gain, 1.5);
  EXPECT_EQ(lit[4].gain, 1.0);
  EXPECT_GT(lit[3].grey_lightness, lit[4].grey_lightness + 0.2);
  // The arm's black pixels are not the gear's: half hidden, it still looks silver.
  EXPECT_GT(lit[5].grey_lightness, 0.7);
  EXPECT_LT(lit[5].area_px, 0.7 * lit[2].area_px);
  Surroundings around;
  around.things = t.gears;
  const auto best = [&](const std::string& text, const std::vector<Looks>& looks) {
    const auto s = GroundingScores(Read(text).object, t.gears, looks, around);
    return t.gears[std::max_element(s.begin(), s.end()) - s.begin()].id;
  };
  EXPECT_EQ(best("the dark grey gear", lit), "e");
  EXPECT_EQ(best("the dark grey gear", plain), "d");  // what the robot chose before
  // A gear the arm hides entirely stays neutral; the others are still compared.
  std::vector<Looks> hidden = lit;
  hidden[4] = Looks{};
  const auto silver_scores = GroundingScores(Read("the silver one").object, t.gears, hidden, around);
  EXPECT_NEAR(silver_scores[4], 0.0, 1e-9);  // neutral: at the others' mean
  EXPECT_GT(*std::max_element(silver_scores.begin(), silver_scores.end()), 0.5);
  hidden = lit;
  hidden[0] = Looks{};
  EXPECT_EQ(best("the dark grey gear", hidden), "e");
}

}  // namespace
}  // namespace h2r::corrector
