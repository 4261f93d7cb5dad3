// The briefing names the participant's own object and place from the scene's truth.
#include "participant/briefing.h"

#include <gtest/gtest.h>

#include "sim/scenario.h"

namespace h2r::participant {
namespace {

TEST(Briefing, KitchenNamesTheTargetCupAndTheSide) {
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const sim::Layout layout = sim::MakeLayout(Scenario::kKitchen, seed);
    const ObjectInfo* cup = sim::FindObject(layout, layout.truth.target_object);
    ASSERT_NE(cup, nullptr);
    const std::string text = TaskBriefing(layout);
    EXPECT_NE(text.find("Your cup is the " + cup->color + " " + cup->shape), std::string::npos)
        << text;
    const std::string side = layout.truth.relation == Relation::kRightOf ? "right" : "left";
    EXPECT_NE(text.find("to the " + side + " of your plate"), std::string::npos) << text;
  }
}

TEST(Briefing, FactoryNamesTheDefectAndTheRejectBinsSide) {
  bool saw_chipped = false, saw_dark = false;
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const sim::Layout layout = sim::MakeLayout(Scenario::kFactory, seed);
    const ObjectInfo* gear = sim::FindObject(layout, layout.truth.target_object);
    const PlaceInfo* bin = sim::FindPlace(layout, "reject_bin");
    ASSERT_NE(gear, nullptr);
    ASSERT_NE(bin, nullptr);
    const std::string text = TaskBriefing(layout);
    if (gear->shape == "chipped gear") {
      saw_chipped = true;
      EXPECT_NE(text.find("missing teeth"), std::string::npos) << text;
    } else {
      saw_dark = true;
      EXPECT_NE(text.find(gear->color + " gear"), std::string::npos) << text;
    }
    const std::string side = bin->pose.position.y < 0 ? "on your left" : "on your right";
    EXPECT_NE(text.find("reject bin, " + side), std::string::npos) << text;
  }
  EXPECT_TRUE(saw_chipped && saw_dark);
}

}  // namespace
}  // namespace h2r::participant
