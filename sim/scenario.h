// Scene layout helpers shared by the episode, the oracle and the tools: where things are,
// what a placement relation means, and which plan the robot starts with for a mistake.
//
// Relations are in the person's frame: the person sits at +x facing -x, so "right of"
// is +y, "left of" is -y, "in front of" is +x (towards the person), "behind" is -x.
#pragma once

#include <optional>
#include <string>

#include <Eigen/Geometry>

#include "sim/catalog.h"
#include "sim/episode.h"

namespace h2r::sim {

// Segmentation labels (0 is the background): task objects 1..19, then the rest.
inline constexpr uint16_t kLabelPlate = 20;
inline constexpr uint16_t kLabelTable = 21;
inline constexpr uint16_t kLabelRejectBin = 22;
inline constexpr uint16_t kLabelGoodBin = 23;
inline constexpr uint16_t kLabelTray = 24;
inline constexpr uint16_t kLabelPerson = 25;
inline constexpr uint16_t kLabelRobotBase = 30;
inline constexpr uint16_t kLabelLink1 = 31;    // links 1..6: 31..36
inline constexpr uint16_t kLabelFinger1 = 37;  // fingers 1..3: 37..39

// The catalog variant an object was drawn from (by category, shape and size).
const ObjectVariant& VariantOf(const ObjectInfo& object);
const ObjectInfo* FindObject(const Layout& layout, const std::string& id);
const PlaceInfo* FindPlace(const Layout& layout, const std::string& id);

// Where the centre of `object`'s base should end up for `relation` to `place`: beside the
// plate, or inside a bin (nullopt when the relation makes no sense for that place).
std::optional<Eigen::Vector3d> PlacementGoal(const Layout& layout, const ObjectInfo& object,
                                             Relation relation, const std::string& place);

// The plan the robot starts with when `mistake` is injected (the truth for kNone). A wrong
// region takes another object of the target's category: with `confusion` 0 the nearest one
// (the believable confusion, as in every study episode); otherwise the one this number picks
// among them, so that a dataset does not teach "the object meant is the neighbour of the one
// taken" and a model has to read which one the words describe.
RobotPlan InitialPlan(const Layout& layout, Mistake mistake, uint64_t confusion = 0);

// Which mistake the watching person can see in `state` (kNone: nothing wrong is visible);
// MistakeVisible(layout, state) is VisibleCue(layout, state) != Mistake::kNone. The cues:
// wrong region - the hand holds, or closes in on, an object of the target's kind that is not
// the target; wrong action - a closed hand holding nothing moves low at the target; wrong
// pose - near the target the hand is tilted away from the grasp that fits it (> 25 deg);
// wrong spatial relation - the target is carried to (or lies in) the wrong place.
Mistake VisibleCue(const Layout& layout, const WorldState& state);

// The grasp the robot would use for `object` when it grasps it correctly.
GraspPose NaturalGrasp(const ObjectInfo& object);

Eigen::Vector3d ToEigen(const Vec3& v);
Vec3 ToVec3(const Eigen::Vector3d& v);
Eigen::Quaterniond ToEigen(const Quat& q);
Quat ToQuat(const Eigen::Quaterniond& q);

}  // namespace h2r::sim
