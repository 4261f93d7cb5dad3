#include "sim/scenario.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <Eigen/Geometry>

namespace h2r::sim {
namespace {

constexpr double kTable = Furniture::kTableTop;
// Gap left between a placed cup and the plate's rim.
constexpr double kBesideGap = 0.035;

double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}
int UniformInt(std::mt19937_64& rng, int lo, int hi) {
  return std::uniform_int_distribution<int>(lo, hi)(rng);
}

Pose PoseAt(double x, double y, double z, double yaw = 0) {
  Pose p;
  p.position = {x, y, z};
  const Eigen::Quaterniond q(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
  p.orientation = ToQuat(q);
  return p;
}

ObjectInfo MakeObject(const std::string& id, const ObjectVariant& v, const std::string& color,
                      double x, double y, double yaw, uint16_t label) {
  ObjectInfo o;
  o.id = id;
  o.category = std::string(v.category);
  o.color = color;
  o.shape = std::string(v.shape);
  o.size = std::string(v.size);
  o.pose = PoseAt(x, y, kTable + v.height / 2, yaw);
  o.extents = {2 * v.radius, 2 * v.radius, v.height};
  o.label = label;
  return o;
}

Layout KitchenLayout(uint64_t seed) {
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + 11);
  Layout l;
  l.scenario = Scenario::kKitchen;
  l.seed = seed;
  // The person's place: a plate in front of the person, the person across the table.
  const double plate_x = Uniform(rng, 0.63, 0.68);
  const double plate_y = Uniform(rng, -0.06, 0.06);
  l.places.push_back({"plate", "plate", PoseAt(plate_x, plate_y, kTable),
                      {2 * Furniture::kPlateRadius, 2 * Furniture::kPlateRadius,
                       Furniture::kPlateHeight}});
  l.places.push_back({"person_place", "seat", PoseAt(1.10, plate_y, kTable), {0.5, 0.6, 0.0}});
  // Cups in distinct colours, one extra (bottle or pitcher); each gets a lane in y.
  const int cups = UniformInt(rng, 3, 4);
  std::vector<NamedColor> colors = CupColors();
  std::shuffle(colors.begin(), colors.end(), rng);
  const int n = cups + 1;
  // The tall extra stands at one end of the row, away from the places beside the plate.
  const int extra_slot = UniformInt(rng, 0, 1) == 0 ? 0 : n - 1;
  const int extra_kind = UniformInt(rng, 0, 1);
  int cup_index = 0;
  for (int slot = 0; slot < n; ++slot) {
    const double y = std::clamp(-0.385 + slot * (0.77 / (n - 1)) + Uniform(rng, -0.015, 0.015),
                                -0.40, 0.40);
    const double x = Uniform(rng, 0.34, 0.46);
    const double yaw = Uniform(rng, -3.14159, 3.14159);
    const uint16_t label = static_cast<uint16_t>(l.objects.size() + 1);
    if (slot == extra_slot) {
      const ObjectVariant& v = KitchenExtras()[extra_kind];
      l.objects.push_back(MakeObject(std::string(v.category) + "_1", v,
                                     extra_kind == 0 ? "clear" : "white", x, y, yaw, label));
    } else {
      const auto& variants = CupVariants();
      const ObjectVariant& v = variants[UniformInt(rng, 0, static_cast<int>(variants.size()) - 1)];
      ++cup_index;
      l.objects.push_back(MakeObject("cup_" + std::to_string(cup_index), v,
                                     std::string(colors[cup_index - 1].name), x, y, yaw, label));
    }
  }
  // The truth: which cup is the person's, and on which side of the plate it goes.
  const int target = UniformInt(rng, 1, cups);
  l.truth.target_object = "cup_" + std::to_string(target);
  l.truth.target_place = "plate";
  l.truth.relation = UniformInt(rng, 0, 1) == 0 ? Relation::kRightOf : Relation::kLeftOf;
  l.truth.grasp = GraspPose::kSide;
  l.truth.action = ActionKind::kGrasp;
  return l;
}

Layout FactoryLayout(uint64_t seed) {
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + 23);
  Layout l;
  l.scenario = Scenario::kFactory;
  l.seed = seed;
  const double tray_x = Uniform(rng, 0.44, 0.48);
  const double tray_y = Uniform(rng, -0.03, 0.03);
  l.places.push_back({"tray", "tray", PoseAt(tray_x, tray_y, kTable),
                      {Furniture::kTrayX, Furniture::kTrayY, Furniture::kTrayWallHeight}});
  // Bins on either side of the tray; which side holds the reject bin is drawn.
  const bool reject_left = UniformInt(rng, 0, 1) == 0;
  const double bin_x = Uniform(rng, 0.46, 0.54);
  const double bin_y = 0.37;
  const Vec3 bin_ext{Furniture::kBinSize, Furniture::kBinSize, Furniture::kBinHeight};
  l.places.push_back(
      {"reject_bin", "bin", PoseAt(bin_x, reject_left ? -bin_y : bin_y, kTable), bin_ext});
  l.places.push_back(
      {"good_bin", "bin", PoseAt(bin_x, reject_left ? bin_y : -bin_y, kTable), bin_ext});
  // Gears on a 2 x 3 grid in the tray; one of them is defective.
  const int gears = UniformInt(rng, 5, 6);
  std::vector<int> cells = {0, 1, 2, 3, 4, 5};
  std::shuffle(cells.begin(), cells.end(), rng);
  cells.resize(gears);
  std::sort(cells.begin(), cells.end());
  const int defective = UniformInt(rng, 0, gears - 1);
  const bool chipped = UniformInt(rng, 0, 1) == 0;
  for (int i = 0; i < gears; ++i) {
    const int cx = cells[i] / 3, cy = cells[i] % 3;
    const double x = tray_x + (cx == 0 ? -0.065 : 0.065) + Uniform(rng, -0.005, 0.005);
    const double y = tray_y + (cy - 1) * 0.125 + Uniform(rng, -0.005, 0.005);
    const auto& variants = GearVariants();
    ObjectVariant v = variants[UniformInt(rng, 0, static_cast<int>(variants.size()) - 1)];
    std::string color = "silver";
    if (i == defective) {
      if (chipped) {
        v = ChippedGear(v);
      } else {
        color = "dark grey";
      }
    }
    l.objects.push_back(MakeObject("gear_" + std::to_string(i + 1), v, color, x, y,
                                   Uniform(rng, -3.14159, 3.14159),
                                   static_cast<uint16_t>(i + 1)));
  }
  l.truth.target_object = "gear_" + std::to_string(defective + 1);
  l.truth.target_place = "reject_bin";
  l.truth.relation = Relation::kInside;
  l.truth.grasp = GraspPose::kTop;
  l.truth.action = ActionKind::kGrasp;
  return l;
}

bool Holding(const WorldState& s, const std::string& id) { return s.gripper.held_object == id; }

const ObjectInfo* StateObject(const WorldState& s, const std::string& id) {
  for (const ObjectInfo& o : s.objects) {
    if (o.id == id) return &o;
  }
  return nullptr;
}

const PlaceInfo* StatePlace(const WorldState& s, const std::string& id) {
  for (const PlaceInfo& p : s.places) {
    if (p.id == id) return &p;
  }
  return nullptr;
}

bool Approaching(Phase p) { return p == Phase::kApproach || p == Phase::kGrasp; }

}  // namespace

Eigen::Vector3d ToEigen(const Vec3& v) { return {v.x, v.y, v.z}; }
Vec3 ToVec3(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
Eigen::Quaterniond ToEigen(const Quat& q) { return Eigen::Quaterniond(q.w, q.x, q.y, q.z); }
Quat ToQuat(const Eigen::Quaterniond& q) { return {q.w(), q.x(), q.y(), q.z()}; }

Layout MakeLayout(Scenario scenario, uint64_t seed) {
  return scenario == Scenario::kKitchen ? KitchenLayout(seed) : FactoryLayout(seed);
}

const ObjectVariant& VariantOf(const ObjectInfo& object) {
  const auto match = [&](const std::vector<ObjectVariant>& list) -> const ObjectVariant* {
    for (const ObjectVariant& v : list) {
      if (v.category == object.category && v.size == object.size &&
          (v.shape == object.shape || v.category == "gear")) {
        return &v;
      }
    }
    return nullptr;
  };
  if (object.category == "gear") {
    const ObjectVariant* good = match(GearVariants());
    if (good == nullptr) return GearVariants().front();
    if (object.shape == "chipped gear") {
      const ObjectVariant* chipped = FindVariant(ChippedGear(*good).name);
      if (chipped != nullptr) return *chipped;
    }
    return *good;
  }
  if (const ObjectVariant* v = match(CupVariants())) return *v;
  if (const ObjectVariant* v = match(KitchenExtras())) return *v;
  return CupVariants().front();
}

const ObjectInfo* FindObject(const Layout& layout, const std::string& id) {
  for (const ObjectInfo& o : layout.objects) {
    if (o.id == id) return &o;
  }
  return nullptr;
}

const PlaceInfo* FindPlace(const Layout& layout, const std::string& id) {
  for (const PlaceInfo& p : layout.places) {
    if (p.id == id) return &p;
  }
  return nullptr;
}

std::optional<Eigen::Vector3d> PlacementGoal(const Layout& layout, const ObjectInfo& object,
                                             Relation relation, const std::string& place) {
  const PlaceInfo* p = FindPlace(layout, place);
  if (p == nullptr) return std::nullopt;
  const Eigen::Vector3d c = ToEigen(p->pose.position);
  const double r = object.extents.x / 2;
  if (p->kind == "bin") {
    if (relation != Relation::kInside) return std::nullopt;
    return Eigen::Vector3d(c.x(), c.y(), c.z());
  }
  if (p->kind != "plate") return std::nullopt;
  const double d = Furniture::kPlateRadius + r + kBesideGap;
  switch (relation) {
    case Relation::kRightOf: return Eigen::Vector3d(c.x(), c.y() + d, c.z());
    case Relation::kLeftOf: return Eigen::Vector3d(c.x(), c.y() - d, c.z());
    case Relation::kBehind: return Eigen::Vector3d(c.x() - d, c.y(), c.z());
    default: return std::nullopt;
  }
}

GraspPose NaturalGrasp(const ObjectInfo& object) {
  return object.category == "gear" ? GraspPose::kTop : GraspPose::kSide;
}

RobotPlan InitialPlan(const Layout& layout, Mistake mistake, uint64_t confusion) {
  RobotPlan plan;
  plan.action = layout.truth.action;
  plan.target_object = layout.truth.target_object;
  plan.grasp = layout.truth.grasp;
  plan.relation = layout.truth.relation;
  plan.target_place = layout.truth.target_place;
  const ObjectInfo* target = FindObject(layout, layout.truth.target_object);
  switch (mistake) {
    case Mistake::kNone: break;
    case Mistake::kWrongAction: plan.action = ActionKind::kPush; break;
    case Mistake::kWrongRegion: {
      std::vector<const ObjectInfo*> others;
      for (const ObjectInfo& o : layout.objects) {
        if (o.id != target->id && o.category == target->category) others.push_back(&o);
      }
      if (others.empty()) break;
      if (confusion != 0) {
        plan.target_object = others[confusion % others.size()]->id;
        break;
      }
      // The nearest object of the same category: the believable confusion.
      double best = 1e9;
      for (const ObjectInfo* o : others) {
        const double d = (ToEigen(o->pose.position) - ToEigen(target->pose.position)).norm();
        if (d < best) {
          best = d;
          plan.target_object = o->id;
        }
      }
      break;
    }
    case Mistake::kWrongPose: plan.grasp = GraspPose::kTilted; break;
    case Mistake::kWrongSpatialRelation:
      if (layout.scenario == Scenario::kKitchen) {
        plan.relation = layout.truth.relation == Relation::kRightOf ? Relation::kLeftOf
                                                                    : Relation::kRightOf;
      } else {
        plan.target_place = "good_bin";
      }
      break;
  }
  return plan;
}

Correction RightCorrection(const Layout& layout, Mistake mistake) {
  Correction c;
  c.action = layout.truth.action;
  c.grasp = layout.truth.grasp;
  c.relation = layout.truth.relation;
  switch (mistake) {
    case Mistake::kNone: c.kind = CorrectionKind::kNone; break;
    case Mistake::kWrongAction: c.kind = CorrectionKind::kChangeAction; break;
    case Mistake::kWrongRegion:
      c.kind = CorrectionKind::kRetarget;
      c.target_object = layout.truth.target_object;
      break;
    case Mistake::kWrongPose: c.kind = CorrectionKind::kChangeGrasp; break;
    case Mistake::kWrongSpatialRelation:
      c.kind = CorrectionKind::kChangePlacement;
      c.target_place = layout.truth.target_place;
      break;
  }
  return c;
}

std::string FocusOf(const Layout& layout, Mistake mistake, const RobotPlan& plan) {
  switch (mistake) {
    case Mistake::kNone: return "";
    case Mistake::kWrongAction:
    case Mistake::kWrongRegion:
    case Mistake::kWrongPose: return plan.target_object;
    case Mistake::kWrongSpatialRelation:
      return layout.scenario == Scenario::kKitchen ? layout.truth.target_place
                                                   : plan.target_place;
  }
  return "";
}

std::string TargetOf(const Layout& layout, Mistake mistake, const RobotPlan& plan) {
  switch (mistake) {
    case Mistake::kWrongRegion: return layout.truth.target_object;
    case Mistake::kWrongSpatialRelation: return layout.truth.target_place;
    default: return FocusOf(layout, mistake, plan);
  }
}

bool MistakeVisible(const Layout& layout, const WorldState& state) {
  return VisibleCue(layout, state) != Mistake::kNone;
}

Mistake VisibleCue(const Layout& layout, const WorldState& state) {
  const std::string& target_id = layout.truth.target_object;
  const ObjectInfo* target = StateObject(state, target_id);
  if (target == nullptr) return Mistake::kNone;
  const Eigen::Vector3d tcp = ToEigen(state.end_effector.position);
  const Eigen::Vector3d approach = ToEigen(state.end_effector.orientation) *
                                   Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d tp = ToEigen(target->pose.position);
  const double target_top = tp.z() + target->extents.z / 2;
  const bool holding_nothing = state.gripper.held_object.empty();
  const bool kitchen = layout.scenario == Scenario::kKitchen;

  // Wrong region: the hand holds, or closes in on, an object that is not the target.
  if (!holding_nothing && !Holding(state, target_id)) return Mistake::kWrongRegion;
  if (holding_nothing && Approaching(state.phase)) {
    for (const ObjectInfo& o : state.objects) {
      if (o.id == target_id || o.category != target->category) continue;
      const Eigen::Vector3d op = ToEigen(o.pose.position);
      const double dxy = (tcp - op).head<2>().norm();
      const double dtarget = (tcp - tp).head<2>().norm();
      const double top = op.z() + o.extents.z / 2;
      if (kitchen && dxy < 0.14 && dtarget > 0.20 && tcp.z() < top + 0.10) return Mistake::kWrongRegion;
      if (!kitchen && dxy < 0.025 && dtarget > 0.06 && tcp.z() < top + 0.15) return Mistake::kWrongRegion;
    }
  }
  // Wrong action: a closed hand, holding nothing, moving low towards the target.
  const double dtarget3 = (tcp - tp).norm();
  if (holding_nothing && state.gripper.opening < 0.3 &&
      (state.phase == Phase::kApproach || state.phase == Phase::kTransport) &&
      dtarget3 < 0.20 && tcp.z() < target_top + 0.20) {
    return Mistake::kWrongAction;
  }
  // Wrong pose: near the target the hand is not in the grasp orientation that fits it.
  if (holding_nothing && Approaching(state.phase) && dtarget3 < 0.14) {
    constexpr double kMaxDeviation = 25.0 * 3.14159265358979 / 180.0;
    if (layout.truth.grasp == GraspPose::kSide && std::abs(approach.z()) > std::sin(kMaxDeviation)) {
      return Mistake::kWrongPose;
    }
    if (layout.truth.grasp == GraspPose::kTop && approach.z() > -std::cos(kMaxDeviation)) {
      return Mistake::kWrongPose;
    }
  }
  // Wrong spatial relation: the target is carried to, or lies in, the wrong place.
  const bool carrying = Holding(state, target_id) &&
                        (state.phase == Phase::kTransport || state.phase == Phase::kPlace);
  if (kitchen) {
    const PlaceInfo* plate = StatePlace(state, layout.truth.target_place);
    if (plate != nullptr && carrying) {
      const Eigen::Vector3d pc = ToEigen(plate->pose.position);
      const double side = layout.truth.relation == Relation::kLeftOf ? -1.0 : 1.0;
      const double dy = (tcp.y() - pc.y()) * side;
      if (std::abs(tcp.x() - pc.x()) < 0.07 && dy < -0.12 && dy > -0.35) return Mistake::kWrongSpatialRelation;
    }
  } else {
    for (const PlaceInfo& p : state.places) {
      if (p.kind != "bin" || p.id == layout.truth.target_place) continue;
      const Eigen::Vector3d pc = ToEigen(p.pose.position);
      const double half = p.extents.x / 2 + 0.02;
      const bool over = std::abs(tcp.x() - pc.x()) < half && std::abs(tcp.y() - pc.y()) < half;
      const bool inside = std::abs(tp.x() - pc.x()) < half && std::abs(tp.y() - pc.y()) < half;
      if ((carrying && over) || inside) return Mistake::kWrongSpatialRelation;
    }
  }
  return Mistake::kNone;
}

}  // namespace h2r::sim
