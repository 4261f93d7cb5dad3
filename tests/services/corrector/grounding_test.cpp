// The words side of grounding (which noun each colour, size and position word describes, the
// frame of "left" and "right", negation) and the scoring on synthetic looks and positions.
#include "grounding.h"

#include <gtest/gtest.h>

#include "model/tokenizer.h"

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
  // No cue, or a single candidate: no preference.
  for (double g : GroundingScores(Read("the other one").object, cups, looks, around)) {
    EXPECT_EQ(g, 0.0);
  }
  EXPECT_EQ(GroundingScores(Read("the red one").object, {cups[0]}, {looks[0]}, around)[0], 0.0);
}

}  // namespace
}  // namespace h2r::corrector
