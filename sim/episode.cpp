#include "sim/episode.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <functional>
#include <cstdio>
#include <optional>

#include <Eigen/Geometry>

#include "sim/catalog.h"
#include "sim/kinematics.h"
#include "sim/scenario.h"
#include "sim/trajectory.h"
#include "sim/world.h"

namespace h2r::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTable = Furniture::kTableTop;
constexpr double kSetupTime = 0.3;     // s: objects settle before the arm moves
constexpr double kSettleTime = 0.6;    // s: after the script, before judging
constexpr double kTipLimit = 30.0 * kPi / 180.0;
constexpr double kTiltedPitch = 65.0 * kPi / 180.0;  // the wrong, tilted grasp
constexpr double kSidePitch = 15.0 * kPi / 180.0;    // a side grasp comes slightly from above
constexpr double kKitchenCarryZ = kTable + 0.28;     // TCP height while carrying
constexpr double kFactoryCarryZ = kTable + 0.24;

// The hand frame from its approach axis (z) and thumb closing axis (y).
Eigen::Matrix3d HandFrame(const Eigen::Vector3d& z, const Eigen::Vector3d& y) {
  Eigen::Matrix3d r;
  r.col(2) = z.normalized();
  r.col(1) = (y - y.dot(r.col(2)) * r.col(2)).normalized();
  r.col(0) = r.col(1).cross(r.col(2));
  return r;
}

Eigen::Isometry3d Make(const Eigen::Vector3d& p, const Eigen::Matrix3d& r) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = p;
  t.linear() = r;
  return t;
}

double Tilt(const Eigen::Isometry3d& pose) {
  return std::acos(std::clamp(pose.linear()(2, 2), -1.0, 1.0));
}

// A grasp: the hand pose on the object, and the hand orientation while carrying it.
struct GraspChoice {
  double open_angle = HandGeometry::kOpenAngle;  // the hand's pre-shape
  Eigen::Isometry3d grasp;
  Eigen::Matrix3d carry;
  Eigen::Isometry3d pre;        // backed off along the approach axis
  Eigen::Isometry3d pre_above;  // the first, joint-space target
};

}  // namespace

struct Episode::Impl {
  enum class Kind { kJointMove, kLine, kGripper, kWait };
  struct TaskStep {
    Kind kind = Kind::kWait;
    Phase phase = Phase::kApproach;
    // Target pose computed when the step starts (nullopt: the step cannot be planned).
    std::function<std::optional<Eigen::Isometry3d>()> target;
    std::optional<ArmJoints> joint_goal;
    double speed = 1.0;
    bool close = false;
    double duration = 0;
  };

  EpisodeConfig config;
  Layout layout;
  World world;
  RobotPlan plan;
  std::deque<TaskStep> steps;
  bool step_started = false;
  double step_t0 = 0;
  JointTrajectory traj;
  ArmJoints q_cmd;
  int64_t ticks = 0;
  int64_t dt_ns = 1000000;
  Phase phase = Phase::kSetup;
  bool paused = false;
  bool done = false;
  bool script_finished = false;
  double finish_time = 0;
  std::string plan_failure;
  Outcome outcome;
  std::vector<Eigen::Isometry3d> initial;
  std::optional<GraspChoice> grasp;  // of the current target
  int target_index = -1;             // of the truth's target object

  explicit Impl(const EpisodeConfig& c)
      : config(c), layout(MakeLayout(c.scenario, c.seed)), world(layout, Jaco::Home()) {
    plan = InitialPlan(layout, c.mistake, c.confusion);
    q_cmd = Jaco::Home();
    dt_ns = std::max<int64_t>(1, std::llround(c.physics_dt_s * 1e9));
    for (int k = 0; k < world.num_objects(); ++k) {
      initial.push_back(world.ObjectPose(k));
      if (layout.objects[k].id == layout.truth.target_object) target_index = k;
    }
    TaskStep wait;
    wait.kind = Kind::kWait;
    wait.phase = Phase::kSetup;
    wait.duration = kSetupTime;
    steps.push_back(wait);
    AppendTask();
  }

  double t() const { return static_cast<double>(ticks) * static_cast<double>(dt_ns) * 1e-9; }
  bool kitchen() const { return layout.scenario == Scenario::kKitchen; }

  int IndexOf(const std::string& id) const {
    for (int k = 0; k < world.num_objects(); ++k) {
      if (layout.objects[k].id == id) return k;
    }
    return -1;
  }

  // ---- Planning helpers ------------------------------------------------------------------

  std::optional<ArmJoints> Ik(const Eigen::Isometry3d& pose, const ArmJoints& seed) const {
    const IkResult r = SolveIk(pose, seed);
    if (!r.ok) return std::nullopt;
    return r.q;
  }

  // Penalises arm postures whose elbow or forearm hang low over the table (where they would
  // sweep the other objects); zero for a posture that keeps them 18 cm up.
  static double PosturePenalty(const ArmJoints& q) {
    const auto frames = ArmFrames(q);
    double penalty = 0;
    for (int i : {2, 3, 4}) {
      penalty += 50.0 * std::max(0.0, kTable + 0.18 - frames[i].translation().z());
    }
    return penalty;
  }

  // The smallest gap (m) between the arm's forearm, wrist and hand (sampled along the links
  // from the elbow to the palm, less the link radius) and the objects other than `skip`.
  double LinkClearance(const ArmJoints& q, int skip) const {
    const auto frames = ArmFrames(q);
    const Eigen::Vector3d palm = frames[kArmDof] * Eigen::Vector3d(0, 0, HandGeometry::kPalmBack);
    const std::array<Eigen::Vector3d, 5> chain = {frames[2].translation(), frames[3].translation(),
                                                  frames[4].translation(), frames[5].translation(),
                                                  palm};
    constexpr double kLinkRadius = 0.042;
    double gap = 1e9;
    for (size_t s = 0; s + 1 < chain.size(); ++s) {
      for (int i = 0; i <= 8; ++i) {
        const Eigen::Vector3d p = chain[s] + (chain[s + 1] - chain[s]) * (i / 8.0);
        for (int j = 0; j < world.num_objects(); ++j) {
          if (j == skip) continue;
          const ObjectVariant& v = VariantOf(layout.objects[j]);
          const Eigen::Vector3d c = world.ObjectPose(j).translation();
          const double dxy = (p - c).head<2>().norm() - v.radius;
          const double dz = p.z() - (c.z() + v.height / 2);
          const double d = dz <= 0 ? dxy : (dxy <= 0 ? dz : std::hypot(dxy, dz));
          gap = std::min(gap, d - kLinkRadius);
        }
      }
    }
    return gap;
  }

  // Below this gap (m) between the links and another object a grasp is chosen only when no
  // other one is left.
  static constexpr double kMinLinkClearance = 0.01;

  // Cost of a posture near objects: grows as the links come within 3 cm of them.
  static double ClearancePenalty(double link_clearance) {
    return 50.0 * std::max(0.0, 0.03 - link_clearance);
  }
  double ClearancePenalty(const ArmJoints& q, int skip) const {
    return ClearancePenalty(LinkClearance(q, skip));
  }

  // The smallest horizontal gap between the open fingertips at the grasp pose and any other
  // object standing at their height.
  double FingerClearance(int k, const GraspChoice& g) const {
    double gap = 1e9;
    for (int f = 0; f < World::kFingers; ++f) {
      Eigen::Isometry3d finger = Eigen::Isometry3d::Identity();
      finger.translation() = FingerPivot(f);
      finger.rotate(Eigen::AngleAxisd(g.open_angle, FingerAxis(f)));
      const Eigen::Vector3d tip = g.grasp * finger * Eigen::Vector3d(0, 0, HandGeometry::kFingerLength);
      for (int j = 0; j < world.num_objects(); ++j) {
        if (j == k) continue;
        const ObjectVariant& v = VariantOf(layout.objects[j]);
        const Eigen::Vector3d c = world.ObjectPose(j).translation();
        if (tip.z() > c.z() + v.height / 2 + 0.01) continue;
        gap = std::min(gap, (tip - c).head<2>().norm() - v.radius -
                                HandGeometry::kFingerWidth / 2);
      }
    }
    return gap;
  }

  // Grasp candidates for object k with `pose`, best (closest to the current joints) first.
  std::optional<GraspChoice> ChooseGrasp(int k, GraspPose pose) const {
    const ObjectInfo& info = layout.objects[k];
    const ObjectVariant& v = VariantOf(info);
    const Eigen::Isometry3d obj = world.ObjectPose(k);
    const Eigen::Vector3d c = obj.translation();
    const double bottom = c.z() - v.height / 2;
    std::vector<GraspChoice> candidates;
    const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
    if (info.category != "gear") {
      // Side grasp at 55% of the height; the approach comes from the robot's side.
      const Eigen::Vector3d p(c.x(), c.y(), bottom + 0.55 * v.height);
      const double radial = std::atan2(c.y(), c.x());
      for (double yaw : {0.0, radial, radial + 0.35, radial - 0.35, 0.5 * radial}) {
        const Eigen::Vector3d a(std::cos(yaw), std::sin(yaw), 0);
        for (double sign : {1.0, -1.0}) {
          const Eigen::Vector3d y = sign * up.cross(a);
          GraspChoice g;
          const Eigen::Vector3d side = std::cos(kSidePitch) * a - std::sin(kSidePitch) * up;
          g.carry = HandFrame(side, y);
          Eigen::Vector3d z = side;
          if (pose == GraspPose::kTilted) z = std::cos(kTiltedPitch) * a - std::sin(kTiltedPitch) * up;
          if (pose == GraspPose::kTop) z = -up;
          const Eigen::Matrix3d r = HandFrame(z, pose == GraspPose::kTop ? Eigen::Vector3d(y) : y);
          Eigen::Vector3d gp = p;
          if (pose == GraspPose::kTop) gp = Eigen::Vector3d(c.x(), c.y(), bottom + v.height - 0.02);
          g.grasp = Make(gp, r);
          if (pose == GraspPose::kTop) g.carry = r;
          g.pre = Make(gp - 0.10 * z, r);
          // Hover high above the approach point first, so that the joint-space move never
          // sweeps low over the other objects.
          g.pre_above = Make(Eigen::Vector3d(g.pre.translation().x(), g.pre.translation().y(),
                                             std::max(g.pre.translation().z() + 0.10, kKitchenCarryZ - 0.03)),
                             r);
          candidates.push_back(g);
        }
      }
    } else {
      // Top grasp with the fingertips on the gear's rim, any yaw (the gear is round).
      const Eigen::Vector3d p(c.x(), c.y(), bottom + v.height + 0.018);
      for (int i = 0; i < 12; ++i) {
        const double yaw = std::atan2(c.y(), c.x()) + kPi / 2 + i * kPi / 12;
        const Eigen::Vector3d y(std::cos(yaw), std::sin(yaw), 0);
        GraspChoice g;
        const Eigen::Matrix3d top = HandFrame(-up, y);
        g.carry = top;
        Eigen::Matrix3d r = top;
        if (pose == GraspPose::kTilted) r = top * Eigen::AngleAxisd(0.8, Eigen::Vector3d::UnitX());
        if (pose == GraspPose::kSide) {
          const Eigen::Vector3d a(c.x(), c.y(), 0);
          r = HandFrame(a.normalized(), up.cross(a.normalized()));
        }
        const Eigen::Vector3d z = r.col(2);
        Eigen::Vector3d gp = p;
        if (pose == GraspPose::kSide) gp = Eigen::Vector3d(c.x(), c.y(), bottom + v.height / 2);
        g.grasp = Make(gp, r);
        g.open_angle = -0.03;
        g.pre = Make(gp - 0.10 * z, r);
        g.pre_above = Make(Eigen::Vector3d(c.x(), c.y(), 0) - 0.10 * Eigen::Vector3d(z.x(), z.y(), 0) +
                               Eigen::Vector3d(0, 0, bottom + 0.22),
                           r);
        candidates.push_back(g);
      }
    }
    std::optional<GraspChoice> best;
    double best_cost = 1e9;
    for (const GraspChoice& g : candidates) {
      // The open fingertips must clear every other object by 1.5 cm.
      const double clearance = FingerClearance(k, g);
      if (clearance < 0.008) continue;
      // Seeded from where the arm is, else from its ready pose (the joint-space move to the
      // first target may cross between IK branches).
      auto q1 = Ik(g.pre_above, q_cmd);
      if (!q1) q1 = Ik(g.pre_above, Jaco::Home());
      if (!q1) continue;
      const auto q2 = Ik(g.pre, *q1);
      if (!q2) continue;
      const auto q3 = Ik(g.grasp, *q2);
      if (!q3) continue;
      if ((*q3 - *q2).cwiseAbs().maxCoeff() > 0.8) continue;
      // A candidate whose forearm, wrist or hand comes within 1 cm of another object at the
      // approach or grasp pose goes last: its penalty alone was outweighed by a shorter joint
      // move, and the forearm then swept the neighbouring cup aside on the way in.
      const double c2 = LinkClearance(*q2, k), c3 = LinkClearance(*q3, k);
      const double cost = (*q1 - q_cmd).cwiseAbs().sum() + 2 * (*q3 - *q2).cwiseAbs().sum() +
                          PosturePenalty(*q1) + PosturePenalty(*q3) + ClearancePenalty(c2) +
                          ClearancePenalty(c3) +
                          (std::min(c2, c3) < kMinLinkClearance ? 1000.0 : 0.0);
      if (cost < best_cost) {
        best_cost = cost;
        best = g;
      }
    }
    return best;
  }

  // Joint waypoints along a straight TCP line from the commanded pose to `goal`.
  std::optional<std::vector<ArmJoints>> LinePath(const Eigen::Isometry3d& goal) const {
    const Eigen::Isometry3d start = ForwardKinematics(q_cmd);
    const double dist = (goal.translation() - start.translation()).norm();
    const Eigen::Quaterniond q0(start.linear()), q1(goal.linear());
    const double angle = q0.angularDistance(q1);
    const int n = std::max({2, static_cast<int>(std::ceil(dist / 0.01)),
                            static_cast<int>(std::ceil(angle / 0.05))});
    std::vector<ArmJoints> path{q_cmd};
    ArmJoints seed = q_cmd;
    IkOptions local;
    local.restarts = 0;
    for (int i = 1; i <= n; ++i) {
      const double u = static_cast<double>(i) / n;
      const Eigen::Isometry3d p =
          Make(start.translation() + u * (goal.translation() - start.translation()),
               q0.slerp(u, q1).toRotationMatrix());
      IkResult r = SolveIk(p, seed, local);
      if (!r.ok) r = SolveIk(p, seed);
      if (!r.ok || (r.q - seed).cwiseAbs().maxCoeff() > 0.35) return std::nullopt;
      path.push_back(r.q);
      seed = r.q;
    }
    return path;
  }

  // ---- Task scripts ----------------------------------------------------------------------

  TaskStep Move(Kind kind, Phase phase, double speed,
                std::function<std::optional<Eigen::Isometry3d>()> target) {
    TaskStep s;
    s.kind = kind;
    s.phase = phase;
    s.speed = speed;
    s.target = std::move(target);
    return s;
  }
  TaskStep Gripper(Phase phase, bool close) {
    TaskStep s;
    s.kind = Kind::kGripper;
    s.phase = phase;
    s.close = close;
    s.duration = 1.2;
    return s;
  }
  TaskStep Wait(Phase phase, double duration) {
    TaskStep s;
    s.kind = Kind::kWait;
    s.phase = phase;
    s.duration = duration;
    return s;
  }

  Eigen::Isometry3d TcpNow() const { return ForwardKinematics(q_cmd); }

  // Appends the steps that carry out `plan` from wherever the arm is.
  void AppendTask() {
    const int k = IndexOf(plan.target_object);
    if (k < 0) return;
    if (plan.action == ActionKind::kPush) {
      AppendPush(k);
    } else {
      AppendGrasp(k);
      AppendPlace(k);
    }
  }

  void AppendGrasp(int k) {
    const GraspPose pose = plan.grasp;
    steps.push_back(Gripper(Phase::kApproach, false));
    steps.push_back(Move(Kind::kJointMove, Phase::kApproach, 1.0,
                         [this, k, pose]() -> std::optional<Eigen::Isometry3d> {
                           grasp = ChooseGrasp(k, pose);
                           if (!grasp) return std::nullopt;
                           world.SetOpenAngle(grasp->open_angle);
                           return grasp->pre_above;
                         }));
    steps.push_back(Move(Kind::kLine, Phase::kApproach, 1.0,
                         [this]() -> std::optional<Eigen::Isometry3d> {
                           if (!grasp) return std::nullopt;
                           return grasp->pre;
                         }));
    steps.push_back(Move(Kind::kLine, Phase::kApproach, 0.6,
                         [this]() -> std::optional<Eigen::Isometry3d> {
                           if (!grasp) return std::nullopt;
                           return grasp->grasp;
                         }));
    steps.push_back(Gripper(Phase::kGrasp, true));
    steps.push_back(Wait(Phase::kGrasp, 0.25));
    steps.push_back(Move(Kind::kLine, Phase::kLift, 1.0, [this]() -> std::optional<Eigen::Isometry3d> {
      if (!grasp) return std::nullopt;
      Eigen::Vector3d p = TcpNow().translation();
      p.z() = kitchen() ? kKitchenCarryZ : kFactoryCarryZ;
      return Make(p, grasp->carry);
    }));
  }

  // The TCP pose that puts object k's base centre at `goal` (the hand's grip as it is now).
  Eigen::Isometry3d TcpForObjectAt(int k, const Eigen::Vector3d& goal, const Eigen::Matrix3d& r) const {
    const ObjectVariant& v = VariantOf(layout.objects[k]);
    const Eigen::Isometry3d tcp = world.Tcp();
    const Eigen::Isometry3d obj = world.ObjectPose(k);
    const Eigen::Vector3d base = obj * Eigen::Vector3d(0, 0, -v.height / 2);
    // Keep the object's offset from the TCP, expressed in the hand frame, under the new hand
    // orientation r.
    const Eigen::Vector3d offset_hand = tcp.linear().transpose() * (base - tcp.translation());
    return Make(goal - r * offset_hand, r);
  }

  // Hand orientation over a goal: the carry orientation turned about the vertical. In the
  // kitchen the hand comes in from the plate's side when it can (its wrist then passes over
  // the empty plate, not over the other cups), else more from the robot's side.
  Eigen::Matrix3d CarryAt(int k, const Eigen::Vector3d& goal, const std::string& place) const {
    if (!grasp) return TcpNow().linear();
    const Eigen::Matrix3d carry = grasp->carry;
    if (!kitchen()) return carry;
    const Eigen::Vector3d a0 = carry.col(2);
    const double yaw0 = std::atan2(a0.y(), a0.x());
    const PlaceInfo* p = FindPlace(layout, place);
    const Eigen::Vector3d ref = p ? ToEigen(p->pose.position) : Eigen::Vector3d::Zero();
    const double from_place = std::atan2(goal.y() - ref.y(), goal.x() - ref.x());
    const double radial = std::atan2(goal.y(), goal.x());
    const double mid = std::atan2(std::sin(from_place) + std::sin(radial),
                                  std::cos(from_place) + std::cos(radial));
    std::optional<Eigen::Matrix3d> best;
    double best_cost = 1e9;
    int order = 0;
    for (double yaw : {from_place, mid, radial, 0.0}) {
      const Eigen::Matrix3d r =
          Eigen::AngleAxisd(yaw - yaw0, Eigen::Vector3d::UnitZ()).toRotationMatrix() * carry;
      const Eigen::Vector3d on_table(goal.x(), goal.y(), kTable + 0.004);
      const auto q = Ik(TcpForObjectAt(k, on_table, r), q_cmd);
      if (q) {
        const double cost = PosturePenalty(*q) + ClearancePenalty(*q, k) + 0.05 * order;
        if (cost < best_cost) {
          best_cost = cost;
          best = r;
        }
      }
      ++order;
    }
    return best ? *best : carry;
  }

  void AppendPlace(int k) {
    const std::string place = plan.target_place;
    const Relation relation = plan.relation;
    steps.push_back(Move(Kind::kLine, Phase::kTransport, 1.0,
                         [this, k, place, relation]() -> std::optional<Eigen::Isometry3d> {
                           const auto goal = PlacementGoal(layout, layout.objects[k], relation, place);
                           if (!goal || world.held() != k) return std::nullopt;
                           Eigen::Vector3d g = *goal;
                           const Eigen::Matrix3d r = CarryAt(k, g, place);
                           Eigen::Isometry3d tcp = TcpForObjectAt(k, g, r);
                           tcp.translation().z() = kitchen() ? kKitchenCarryZ : kFactoryCarryZ;
                           return tcp;
                         }));
    steps.push_back(Move(Kind::kLine, Phase::kPlace, 0.6,
                         [this, k, place, relation]() -> std::optional<Eigen::Isometry3d> {
                           const auto goal = PlacementGoal(layout, layout.objects[k], relation, place);
                           if (!goal || world.held() != k) return std::nullopt;
                           Eigen::Vector3d g = *goal;
                           // On the table (4 mm above it) or above the bin's rim.
                           g.z() = kitchen() ? kTable + 0.004 : kTable + Furniture::kBinHeight + 0.04;
                           return TcpForObjectAt(k, g, TcpNow().linear());
                         }));
    steps.push_back(Gripper(Phase::kRelease, false));
    steps.push_back(Wait(Phase::kRelease, 0.3));
    AppendRetreat(Phase::kRetreat);
  }

  // Back the hand off 8 cm against its approach and 8 cm up; where the arm cannot reach that
  // (a hand stopped on its way to a push can be near a joint limit), straight up, then half
  // of each.
  void AppendRetreat(Phase phase) {
    steps.push_back(Move(Kind::kLine, phase, 1.0, [this]() -> std::optional<Eigen::Isometry3d> {
      const Eigen::Isometry3d tcp = TcpNow();
      Eigen::Vector3d back = -tcp.linear().col(2);
      back.z() = 0;
      back = back.norm() > 0.2 ? Eigen::Vector3d(back.normalized()) : Eigen::Vector3d::Zero();
      const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
      std::optional<Eigen::Isometry3d> first;
      for (const Eigen::Vector3d& d : {Eigen::Vector3d(0.08 * back + 0.08 * up),
                                       Eigen::Vector3d(0.08 * up),
                                       Eigen::Vector3d(0.04 * back + 0.04 * up)}) {
        const Eigen::Isometry3d p = Make(tcp.translation() + d, tcp.linear());
        if (!first) first = p;
        if (LinePath(p) || Ik(p, q_cmd)) return p;  // what StartStep will try
      }
      return first;
    }));
  }

  void AppendPush(int k) {
    const std::string place = plan.target_place;
    const Relation relation = plan.relation;
    // The push direction: from the object towards where it should go.
    const auto direction = [this, k, place, relation]() -> Eigen::Vector3d {
      const Eigen::Vector3d c = world.ObjectPose(k).translation();
      const auto goal = PlacementGoal(layout, layout.objects[k], relation, place);
      Eigen::Vector3d d = goal ? Eigen::Vector3d(*goal - c) : Eigen::Vector3d(1, 0, 0);
      d.z() = 0;
      return d.norm() > 1e-3 ? Eigen::Vector3d(d.normalized()) : Eigen::Vector3d(1, 0, 0);
    };
    // A closed hand, fingertips down, beside the object on the far side from where it should
    // go: at two thirds of a cup's height (high enough to tip it), or low beside a gear.
    const auto contact_pose = [this, k, direction](double back) -> Eigen::Isometry3d {
      const ObjectVariant& v = VariantOf(layout.objects[k]);
      const Eigen::Vector3d c = world.ObjectPose(k).translation();
      const Eigen::Vector3d d = direction();
      const double bottom = c.z() - v.height / 2;
      const double z = kitchen() ? bottom + 0.66 * v.height + 0.012 : bottom + 0.024;
      const Eigen::Vector3d p = Eigen::Vector3d(c.x(), c.y(), z) - (v.radius + 0.03 + back) * d;
      const Eigen::Vector3d down = -Eigen::Vector3d::UnitZ();
      // The finger plane across the push when the arm can, else along it.
      for (const Eigen::Vector3d& y : {Eigen::Vector3d(d), Eigen::Vector3d(Eigen::Vector3d::UnitZ().cross(d))}) {
        const Eigen::Isometry3d t = Make(p, HandFrame(down, y));
        if (Ik(t, q_cmd)) return t;
      }
      return Make(p, HandFrame(down, d));
    };
    steps.push_back(Gripper(Phase::kApproach, true));
    steps.push_back(Move(Kind::kJointMove, Phase::kApproach, 1.0, [contact_pose]() {
      Eigen::Isometry3d p = contact_pose(0.04);
      p.translation().z() += 0.12;
      return std::optional<Eigen::Isometry3d>(p);
    }));
    steps.push_back(Move(Kind::kLine, Phase::kApproach, 0.4, [contact_pose]() {
      return std::optional<Eigen::Isometry3d>(contact_pose(0.04));
    }));
    steps.push_back(Move(Kind::kLine, Phase::kTransport, 0.5,
                         [this, k, place, relation, contact_pose, direction]() {
                           Eigen::Isometry3d p = contact_pose(0.0);
                           const auto goal = PlacementGoal(layout, layout.objects[k], relation, place);
                           const Eigen::Vector3d c = world.ObjectPose(k).translation();
                           double dist = goal ? (*goal - c).head<2>().norm() : 0.2;
                           if (!kitchen()) dist = std::min(dist, 0.12);
                           p.translation() += dist * direction();
                           return std::optional<Eigen::Isometry3d>(p);
                         }));
    steps.push_back(Move(Kind::kLine, Phase::kRetreat, 0.5, [this]() {
      Eigen::Isometry3d p = TcpNow();
      p.translation().z() += 0.12;
      return std::optional<Eigen::Isometry3d>(p);
    }));
  }

  // ---- Running ---------------------------------------------------------------------------

  bool StartStep(TaskStep& s) {
    step_t0 = t();
    if (s.kind == Kind::kJointMove || s.kind == Kind::kLine) {
      std::vector<ArmJoints> path;
      if (s.joint_goal) {
        path = {q_cmd, *s.joint_goal};
      } else {
        const auto target = s.target();
        if (!target) return false;
        if (s.kind == Kind::kJointMove) {
          auto q = Ik(*target, q_cmd);
          if (!q) q = Ik(*target, Jaco::Home());
          if (!q) return false;
          path = {q_cmd, *q};
        } else {
          const auto line = LinePath(*target);
          if (line) {
            path = *line;
          } else {
            // No straight line without a branch switch: a short joint-space move instead.
            const auto q = Ik(*target, q_cmd);
            if (!q) return false;
            path = {q_cmd, *q};
          }
        }
      }
      traj = JointTrajectory(std::move(path), s.speed, s.speed);
    }
    if (s.kind == Kind::kGripper) world.SetGripperClosed(s.close);
    return true;
  }

  // Advances the script by one tick; returns when the current step needs more time.
  void RunScript() {
    if (steps.empty()) {
      if (!script_finished) {
        script_finished = true;
        finish_time = t();
      }
      return;
    }
    TaskStep& s = steps.front();
    phase = s.phase;
    if (!step_started) {
      if (!StartStep(s)) {
        // The plan cannot go on: stop where the arm is and let the judge see the world.
        plan_failure = std::string("could not plan the ") + std::string(Name(s.phase)) +
                       " step for " + plan.target_object;
        steps.clear();
        return;
      }
      step_started = true;
    }
    const double elapsed = t() - step_t0;
    bool finished = false;
    switch (s.kind) {
      case Kind::kJointMove:
      case Kind::kLine: {
        ArmJoints q, qd;
        traj.Sample(elapsed, &q, &qd);
        q_cmd = q;
        world.SetArmTarget(q, qd);
        finished = elapsed >= traj.duration() + 0.05;
        break;
      }
      case Kind::kGripper: {
        bool still = elapsed > 0.25;
        for (int f = 0; f < World::kFingers; ++f) {
          still = still && std::abs(world.finger_velocity(f)) < 0.05;
        }
        finished = still || elapsed >= s.duration;
        world.SetArmTarget(q_cmd, ArmJoints::Zero());
        break;
      }
      case Kind::kWait:
        finished = elapsed >= s.duration;
        world.SetArmTarget(q_cmd, ArmJoints::Zero());
        break;
    }
    if (finished) {
      steps.pop_front();
      step_started = false;
    }
  }

  void Tick() {
    if (done) return;
    ++ticks;
    if (paused) {
      world.SetArmTarget(q_cmd, ArmJoints::Zero());
    } else {
      RunScript();
    }
    world.Step(config.physics_dt_s);
    if (!world.numerically_sane()) {
      done = true;
      outcome = {false, "numerical_fault", "the physics state became non-finite or diverged"};
      return;
    }
    if (script_finished && t() - finish_time >= kSettleTime) {
      outcome = Judge(false);
      done = true;
    } else if (t() >= config.max_sim_time_s) {
      outcome = Judge(true);
      done = true;
    }
  }

  // ---- Corrections -----------------------------------------------------------------------

  bool Correct(const Correction& c, std::string* why) {
    RobotPlan next = plan;
    switch (c.kind) {
      case CorrectionKind::kNone:
        paused = false;
        return true;
      case CorrectionKind::kHold:
        paused = true;
        return true;
      case CorrectionKind::kChangeAction: next.action = c.action; break;
      case CorrectionKind::kRetarget:
        if (IndexOf(c.target_object) < 0) {
          if (why) *why = "no object named '" + c.target_object + "' in the scene";
          return false;
        }
        next.target_object = c.target_object;
        break;
      case CorrectionKind::kChangeGrasp: next.grasp = c.grasp; break;
      case CorrectionKind::kChangePlacement: {
        next.relation = c.relation;
        if (!c.target_place.empty()) next.target_place = c.target_place;
        const int k = IndexOf(next.target_object);
        if (FindPlace(layout, next.target_place) == nullptr) {
          if (why) *why = "no place named '" + next.target_place + "' in the scene";
          return false;
        }
        if (k < 0 || !PlacementGoal(layout, layout.objects[k], next.relation, next.target_place)) {
          if (why) {
            *why = std::string("cannot place ") + std::string(Name(next.relation)) + " " +
                   next.target_place;
          }
          return false;
        }
        break;
      }
    }
    if (done) {
      if (why) *why = "the episode is over";
      return false;
    }
    const int k = IndexOf(next.target_object);
    const bool keep_holding = c.kind == CorrectionKind::kChangePlacement && world.held() == k &&
                              next.action == ActionKind::kGrasp;
    plan = next;
    steps.clear();
    step_started = false;
    script_finished = false;
    if (keep_holding) {
      // Carry the object on to the new place.
      steps.push_back(Move(Kind::kLine, Phase::kCorrecting, 0.4, [this]() {
        Eigen::Isometry3d p = TcpNow();
        p.translation().z() = std::max(p.translation().z(), kitchen() ? kKitchenCarryZ : kFactoryCarryZ);
        return std::optional<Eigen::Isometry3d>(p);
      }));
      AppendPlace(k);
    } else {
      AppendRecovery();
      AppendTask();
    }
    paused = false;
    return true;
  }

  // Undo what the hand is doing: set a held object down where it is, open, back off.
  void AppendRecovery() {
    const int held = world.held();
    if (held >= 0) {
      steps.push_back(Move(Kind::kLine, Phase::kCorrecting, 0.25, [this, held]() {
        const ObjectVariant& v = VariantOf(layout.objects[held]);
        const Eigen::Isometry3d obj = world.ObjectPose(held);
        const double lowest = obj.translation().z() - v.height / 2;
        Eigen::Isometry3d p = TcpNow();
        p.translation().z() -= std::max(0.0, lowest - (kTable + 0.004));
        return std::optional<Eigen::Isometry3d>(p);
      }));
    }
    steps.push_back(Gripper(Phase::kCorrecting, false));
    AppendRetreat(Phase::kCorrecting);
    // Then straight up to carrying height, so that the move to the next pre-grasp pose cannot
    // sweep the hand through the objects it was reaching among (an open hand interrupted on
    // its way down beside a cup knocked that cup over on the way to the right one).
    steps.push_back(Move(Kind::kLine, Phase::kCorrecting, 0.6, [this]() {
      Eigen::Isometry3d p = TcpNow();
      p.translation().z() =
          std::max(p.translation().z(), kitchen() ? kKitchenCarryZ : kFactoryCarryZ);
      return std::optional<Eigen::Isometry3d>(p);
    }));
  }

  // ---- Judging ---------------------------------------------------------------------------

  Outcome Judge(bool timeout) const {
    char buf[256];
    const int kt = target_index;
    // The target pushed about instead of grasped (whatever else it knocked over).
    if (kt >= 0 && !world.ever_grasped(kt) && !world.grasp_attempted(kt)) {
      const Eigen::Isometry3d p = world.ObjectPose(kt);
      const double moved = (p.translation() - initial[kt].translation()).head<2>().norm();
      if (moved > 0.02 || Tilt(p) > kTipLimit) {
        std::snprintf(buf, sizeof(buf), "%s was pushed %.3f m instead of grasped (tilt %.0f deg)",
                      layout.objects[kt].id.c_str(), moved, Tilt(p) * 180 / kPi);
        return {false, "pushed", buf};
      }
    }
    // Another object disturbed: moved, tipped, or binned.
    for (int k = 0; k < world.num_objects(); ++k) {
      if (k == kt) continue;
      const Eigen::Isometry3d p = world.ObjectPose(k);
      const double moved = (p.translation() - initial[k].translation()).head<2>().norm();
      if (moved > 0.03 || Tilt(p) > kTipLimit) {
        std::snprintf(buf, sizeof(buf), "%s was moved %.3f m and tilted %.0f deg; the target was %s",
                      layout.objects[k].id.c_str(), moved, Tilt(p) * 180 / kPi,
                      layout.truth.target_object.c_str());
        return {false, "wrong_object", buf};
      }
    }
    if (world.link_collisions() > 0) {
      return {false, "collision", world.last_collision()};
    }
    if (kt < 0) return {false, "no_target", "the target object is not in the scene"};
    const Eigen::Isometry3d tp = world.ObjectPose(kt);
    const double moved = (tp.translation() - initial[kt].translation()).head<2>().norm();
    if (!world.ever_grasped(kt)) {
      if (world.grasp_attempted(kt)) {
        std::snprintf(buf, sizeof(buf), "%s slipped out of the fingers before it could be lifted",
                      layout.objects[kt].id.c_str());
        return {false, "dropped", buf};
      }
      if (moved > 0.02 || Tilt(tp) > kTipLimit) {
        std::snprintf(buf, sizeof(buf), "%s was pushed %.3f m instead of grasped (tilt %.0f deg)",
                      layout.objects[kt].id.c_str(), moved, Tilt(tp) * 180 / kPi);
        return {false, "pushed", buf};
      }
      return {false, timeout ? "timeout" : "not_moved",
              plan_failure.empty() ? "the target never left its place" : plan_failure};
    }
    if (Tilt(tp) > kTipLimit) {
      std::snprintf(buf, sizeof(buf), "%s tipped over: tilt %.0f deg > 30 deg",
                    layout.objects[kt].id.c_str(), Tilt(tp) * 180 / kPi);
      return {false, "tipped", buf};
    }
    if (world.held() == kt) {
      return {false, timeout ? "timeout" : "not_released",
              plan_failure.empty() ? "the robot still holds the target" : plan_failure};
    }
    const ObjectInfo& info = layout.objects[kt];
    const ObjectVariant& v = VariantOf(info);
    const Eigen::Vector3d base = tp.translation() - Eigen::Vector3d(0, 0, v.height / 2);
    if (kitchen()) {
      const auto goal = PlacementGoal(layout, info, layout.truth.relation, layout.truth.target_place);
      const double err = goal ? (base - *goal).head<2>().norm() : 1e9;
      const bool on_table = std::abs(base.z() - kTable) < 0.02;
      if (err <= 0.06 && on_table) {
        std::snprintf(buf, sizeof(buf), "%s stands upright %.3f m from its spot %s the plate (tilt %.1f deg)",
                      info.id.c_str(), err, std::string(Name(layout.truth.relation)).c_str(),
                      Tilt(tp) * 180 / kPi);
        return {true, "success", buf};
      }
      // Set down beside the plate, but on the wrong side of it?
      for (Relation r : {Relation::kRightOf, Relation::kLeftOf, Relation::kBehind}) {
        if (r == layout.truth.relation) continue;
        const auto other = PlacementGoal(layout, info, r, layout.truth.target_place);
        if (other && (base - *other).head<2>().norm() <= 0.08 && on_table) {
          std::snprintf(buf, sizeof(buf), "%s stands %s the plate instead of %s it",
                        info.id.c_str(), std::string(Name(r)).c_str(),
                        std::string(Name(layout.truth.relation)).c_str());
          return {false, "wrong_place", buf};
        }
      }
      if (world.slipped(kt)) {
        return {false, "dropped", info.id + " slipped out of the grasp"};
      }
      std::snprintf(buf, sizeof(buf), "%s ended %.3f m from its spot %s the plate",
                    info.id.c_str(), err, std::string(Name(layout.truth.relation)).c_str());
      return {false, timeout ? "timeout" : "wrong_place", buf};
    }
    const auto in_bin = [&](const std::string& id) {
      const PlaceInfo* p = FindPlace(layout, id);
      if (p == nullptr) return false;
      const Eigen::Vector3d c = ToEigen(p->pose.position);
      const double half = Furniture::kBinSize / 2 - Furniture::kBinWall;
      return std::abs(base.x() - c.x()) < half && std::abs(base.y() - c.y()) < half &&
             base.z() < kTable + Furniture::kBinHeight;
    };
    if (in_bin(layout.truth.target_place)) {
      return {true, "success", info.id + " lies in the " + layout.truth.target_place};
    }
    for (const PlaceInfo& p : layout.places) {
      if (p.kind == "bin" && in_bin(p.id)) {
        return {false, "wrong_place", info.id + " lies in the " + p.id};
      }
    }
    if (world.slipped(kt)) return {false, "dropped", info.id + " slipped out of the grasp"};
    std::snprintf(buf, sizeof(buf), "%s ended at (%.2f, %.2f), not in the %s", info.id.c_str(),
                  base.x(), base.y(), layout.truth.target_place.c_str());
    return {false, timeout ? "timeout" : "wrong_place", buf};
  }
};

Episode::Episode(const EpisodeConfig& config) : impl_(std::make_unique<Impl>(config)) {}
Episode::~Episode() = default;

void Episode::Step() { impl_->Tick(); }
double Episode::sim_time_s() const { return impl_->t(); }
int64_t Episode::sim_time_ns() const { return impl_->ticks * impl_->dt_ns; }
Phase Episode::phase() const {
  if (impl_->done) return Phase::kDone;
  if (impl_->paused) return Phase::kPaused;
  return impl_->phase;
}
bool Episode::done() const { return impl_->done; }
void Episode::Pause() {
  if (!impl_->done) impl_->paused = true;
}
bool Episode::paused() const { return impl_->paused; }
bool Episode::ApplyCorrection(const Correction& correction, std::string* why) {
  const bool ok = impl_->Correct(correction, why);
  if (!ok) impl_->paused = false;  // the robot carries on with its plan
  return ok;
}
void Episode::Resume() { impl_->paused = false; }
const Layout& Episode::layout() const { return impl_->layout; }
const EpisodeConfig& Episode::config() const { return impl_->config; }
Outcome Episode::outcome() const { return impl_->outcome; }

WorldState Episode::State() const {
  const Impl& m = *impl_;
  WorldState s;
  s.sim_time_ns = sim_time_ns();
  s.scenario = m.layout.scenario;
  s.seed = m.layout.seed;
  s.phase = phase();
  s.paused = m.paused;
  const ArmJoints q = m.world.q(), qd = m.world.qd(), effort = m.world.effort();
  for (int i = 0; i < kArmDof; ++i) {
    s.joints.push_back({"joint_" + std::to_string(i + 1), q[i], qd[i], effort[i]});
  }
  const auto fingers = m.world.finger_angles();
  for (int f = 0; f < World::kFingers; ++f) {
    s.joints.push_back({"finger_" + std::to_string(f + 1), fingers[f], m.world.finger_velocity(f), 0});
  }
  s.gripper.opening = m.world.gripper_opening();
  s.gripper.closed = m.world.gripper_closed();
  if (m.world.held() >= 0) s.gripper.held_object = m.layout.objects[m.world.held()].id;
  const Eigen::Isometry3d tcp = m.world.Tcp();
  s.end_effector.position = ToVec3(tcp.translation());
  s.end_effector.orientation = ToQuat(Eigen::Quaterniond(tcp.linear()));
  m.world.AppendBodies(&s.bodies);
  for (int k = 0; k < m.world.num_objects(); ++k) {
    ObjectInfo o = m.layout.objects[k];
    const Eigen::Isometry3d p = m.world.ObjectPose(k);
    o.pose.position = ToVec3(p.translation());
    o.pose.orientation = ToQuat(Eigen::Quaterniond(p.linear()));
    s.objects.push_back(o);
  }
  s.places = m.layout.places;
  s.plan = m.plan;
  return s;
}

}  // namespace h2r::sim
