#include "participant/briefing.h"

#include "sim/scenario.h"

namespace h2r::participant {

namespace {

// "red mug", "dark grey gear", "chipped gear with missing teeth".
std::string Looks(const ObjectInfo& object) {
  if (object.shape == "chipped gear") return "chipped gear, the one with missing teeth";
  if (object.category == "gear") return object.color + " gear";
  return object.color + " " + object.shape;
}

}  // namespace

std::string TaskBriefing(const sim::Layout& layout) {
  const ObjectInfo* target = sim::FindObject(layout, layout.truth.target_object);
  const std::string looks = target != nullptr ? Looks(*target) : layout.truth.target_object;
  if (layout.scenario == Scenario::kKitchen) {
    const char* side = layout.truth.relation == Relation::kRightOf  ? "to the right of"
                       : layout.truth.relation == Relation::kLeftOf ? "to the left of"
                       : layout.truth.relation == Relation::kBehind ? "behind"
                                                                    : "in front of";
    return "The robot will serve you water. Your cup is the " + looks + "; it should go " +
           side + " your plate.";
  }
  const PlaceInfo* bin = sim::FindPlace(layout, layout.truth.target_place);
  // The person sits at +x facing -x: their left is -y.
  const std::string side =
      bin == nullptr ? "" : (bin->pose.position.y < 0 ? ", on your left" : ", on your right");
  return "The robot will sort the gears in the tray. The defective gear is the " + looks +
         "; it should go into the reject bin" + side + ".";
}

}  // namespace h2r::participant
