#include "sim/world.h"

#include <algorithm>
#include <cmath>
#include <mutex>

#include <ode/ode.h>

#include "sim/catalog.h"
#include "sim/scenario.h"

namespace h2r::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kServoGain = 40.0;     // 1/s, position loop around the velocity servo
constexpr double kFingerTorque = 0.8;   // N m per finger motor
constexpr double kPadLever = 0.065;     // m, pivot to the pad's centre of pressure
constexpr double kFingerCloseSpeed = 1.5;

// Collision categories.
constexpr unsigned long kCatPlane = 1, kCatStatic = 2, kCatLink = 4, kCatHand = 8,
                        kCatFinger = 16, kCatObject = 32, kCatBaseLink = 64;

// Geom user data: kind in the high bits, index in the low 16.
enum GeomKind : intptr_t { kPlane = 1, kStatic = 2, kLink = 3, kPalm = 4, kFinger = 5, kObj = 6 };
void* Code(GeomKind kind, int index) {
  return reinterpret_cast<void*>((static_cast<intptr_t>(kind) << 16) | index);
}
GeomKind KindOf(dGeomID g) {
  return static_cast<GeomKind>(reinterpret_cast<intptr_t>(dGeomGetData(g)) >> 16);
}
int IndexOf(dGeomID g) { return static_cast<int>(reinterpret_cast<intptr_t>(dGeomGetData(g)) & 0xFFFF); }

// ODE is initialised once per process and its per-thread collision data once per thread, so
// that episodes may run on any thread.
void InitOdeForThisThread() {
  static std::once_flag once;
  std::call_once(once, [] { dInitODE2(0); });
  thread_local bool allocated = false;
  if (!allocated) {
    dAllocateODEDataForThread(dAllocateMaskAll);
    allocated = true;
  }
}

// ODE's quick-step solver draws from one process-wide random generator (to reorder
// constraints). Each world keeps its own generator state and swaps it in under this lock, so
// episodes stay deterministic however many run at once.
std::mutex& OdeRandomMutex() {
  static std::mutex m;
  return m;
}

Eigen::Isometry3d BodyPose(dBodyID b) {
  const dReal* p = dBodyGetPosition(b);
  const dReal* r = dBodyGetRotation(b);  // 3x4 row-major
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
  Eigen::Matrix3d m;
  m << r[0], r[1], r[2], r[4], r[5], r[6], r[8], r[9], r[10];
  t.linear() = m;
  return t;
}

void SetBodyPose(dBodyID b, const Eigen::Isometry3d& t) {
  dBodySetPosition(b, t.translation().x(), t.translation().y(), t.translation().z());
  dMatrix3 r;
  const Eigen::Matrix3d& m = t.linear();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r[i * 4 + j] = m(i, j);
    r[i * 4 + 3] = 0;
  }
  dBodySetRotation(b, r);
}

void ToDMatrix(const Eigen::Matrix3d& m, dMatrix3 r) {
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r[i * 4 + j] = m(i, j);
    r[i * 4 + 3] = 0;
  }
}

// Rotation taking local z onto `dir`.
Eigen::Matrix3d AlignZ(const Eigen::Vector3d& dir) {
  return Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), dir.normalized())
      .toRotationMatrix();
}

Pose ToPose(const Eigen::Isometry3d& t) {
  Pose p;
  p.position = ToVec3(t.translation());
  p.orientation = ToQuat(Eigen::Quaterniond(t.linear()));
  return p;
}

constexpr Rgba kRobotColor{0.13f, 0.13f, 0.15f, 1.0f};
constexpr Rgba kFingerColor{0.22f, 0.22f, 0.25f, 1.0f};

Rgba ColorOf(const std::string& name) {
  for (const NamedColor& c : CupColors()) {
    if (c.name == name) return {c.r, c.g, c.b, 1.0f};
  }
  if (name == "silver") return {0.72f, 0.73f, 0.75f, 1.0f};
  if (name == "dark grey") return {0.30f, 0.30f, 0.32f, 1.0f};
  if (name == "clear") return {0.70f, 0.85f, 0.90f, 0.6f};
  return {0.8f, 0.8f, 0.8f, 1.0f};
}

}  // namespace

struct World::Ode {
  dWorldID world = nullptr;
  dSpaceID space = nullptr;
  dJointGroupID contacts = nullptr;
  dJointFeedback fix_feedback{};
  std::array<dJointFeedback, kArmDof> hinge_feedback{};
  unsigned long rand_state = 0;
  ~Ode() {
    if (contacts) dJointGroupDestroy(contacts);
    if (space) dSpaceDestroy(space);
    if (world) dWorldDestroy(world);
  }
};

World::World(const Layout& layout, const ArmJoints& q0) : ode_(std::make_unique<Ode>()) {
  InitOdeForThisThread();
  ode_->world = dWorldCreate();
  ode_->space = dSimpleSpaceCreate(nullptr);
  ode_->contacts = dJointGroupCreate(0);
  ode_->rand_state = static_cast<unsigned long>(layout.seed * 2654435761ull + 7);
  dWorldSetGravity(ode_->world, 0, 0, -9.81);
  dWorldSetERP(ode_->world, 0.2);
  dWorldSetCFM(ode_->world, 1e-6);
  dWorldSetQuickStepNumIterations(ode_->world, 20);
  dWorldSetAutoDisableFlag(ode_->world, 0);
  dWorldSetContactSurfaceLayer(ode_->world, 0.0005);
  BuildFurniture(layout);
  BuildArm(q0);
  BuildObjects(layout);
  contacts_.resize(objects_.size());
}

World::~World() = default;

void World::BuildFurniture(const Layout& layout) {
  constexpr double kTop = Furniture::kTableTop;
  dGeomID plane = dCreatePlane(ode_->space, 0, 0, 1, kTop);
  dGeomSetData(plane, Code(kPlane, 0));
  dGeomSetCategoryBits(plane, kCatPlane);
  dGeomSetCollideBits(plane, kCatLink | kCatHand | kCatFinger | kCatObject);
  const auto add_box = [&](const Eigen::Vector3d& c, const Eigen::Vector3d& size) {
    dGeomID g = dCreateBox(ode_->space, size.x(), size.y(), size.z());
    dGeomSetPosition(g, c.x(), c.y(), c.z());
    dGeomSetData(g, Code(kStatic, 0));
    dGeomSetCategoryBits(g, kCatStatic);
    dGeomSetCollideBits(g, kCatLink | kCatHand | kCatFinger | kCatObject);
  };
  const auto at = [](double x, double y, double z, double yaw = 0) {
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.translation() = Eigen::Vector3d(x, y, z);
    t.rotate(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
    return t;
  };
  const double table_cx = (Furniture::kTableX0 + Furniture::kTableX1) / 2;
  statics_.push_back({"table", "table.obj", {0.55f, 0.38f, 0.24f, 1.0f}, kLabelTable,
                      at(table_cx, 0, kTop)});
  statics_.push_back({"robot_base", "jaco_base.obj", kRobotColor, kLabelRobotBase, at(0, 0, kTop)});
  for (const PlaceInfo& p : layout.places) {
    const Eigen::Vector3d c = ToEigen(p.pose.position);
    if (p.kind == "plate") {
      dGeomID g = dCreateCylinder(ode_->space, Furniture::kPlateRadius, Furniture::kPlateHeight);
      dGeomSetPosition(g, c.x(), c.y(), kTop + Furniture::kPlateHeight / 2);
      dGeomSetData(g, Code(kStatic, 0));
      dGeomSetCategoryBits(g, kCatStatic);
      dGeomSetCollideBits(g, kCatLink | kCatHand | kCatFinger | kCatObject);
      statics_.push_back({"plate", "plate.obj", {0.95f, 0.95f, 0.93f, 1.0f}, kLabelPlate,
                          at(c.x(), c.y(), kTop)});
    } else if (p.kind == "seat") {
      statics_.push_back({"person", "person.obj", {0.85f, 0.66f, 0.52f, 1.0f}, kLabelPerson,
                          at(c.x() + 0.05, c.y(), 0.0, kPi)});
    } else if (p.kind == "tray") {
      const double hx = Furniture::kTrayX / 2, hy = Furniture::kTrayY / 2;
      const double w = Furniture::kTrayWall, h = Furniture::kTrayWallHeight;
      add_box({c.x() - hx + w / 2, c.y(), kTop + h / 2}, {w, 2 * hy, h});
      add_box({c.x() + hx - w / 2, c.y(), kTop + h / 2}, {w, 2 * hy, h});
      add_box({c.x(), c.y() - hy + w / 2, kTop + h / 2}, {2 * hx, w, h});
      add_box({c.x(), c.y() + hy - w / 2, kTop + h / 2}, {2 * hx, w, h});
      statics_.push_back({"tray", "tray.obj", {0.25f, 0.35f, 0.55f, 1.0f}, kLabelTray,
                          at(c.x(), c.y(), kTop)});
    } else if (p.kind == "bin") {
      const double s = Furniture::kBinSize / 2, w = Furniture::kBinWall, h = Furniture::kBinHeight;
      add_box({c.x() - s + w / 2, c.y(), kTop + h / 2}, {w, 2 * s, h});
      add_box({c.x() + s - w / 2, c.y(), kTop + h / 2}, {w, 2 * s, h});
      add_box({c.x(), c.y() - s + w / 2, kTop + h / 2}, {2 * s, w, h});
      add_box({c.x(), c.y() + s - w / 2, kTop + h / 2}, {2 * s, w, h});
      const bool reject = p.id == "reject_bin";
      statics_.push_back({p.id, "bin.obj",
                          reject ? Rgba{0.80f, 0.15f, 0.12f, 1.0f} : Rgba{0.15f, 0.60f, 0.22f, 1.0f},
                          reject ? kLabelRejectBin : kLabelGoodBin, at(c.x(), c.y(), kTop)});
    }
  }
}

void World::BuildArm(const ArmJoints& q0) {
  q0_ = q0;
  q_ = q0;
  q_des_ = q0;
  const auto frames = ArmFrames(q0);
  const auto masses = Jaco::LinkMasses();
  const ArmJoints torque = Jaco::MaxTorque();
  for (int i = 1; i <= kArmDof; ++i) {
    const LinkSegment seg = LinkSegmentOf(i);
    const Eigen::Vector3d com = LinkBodyOrigin(i);
    Eigen::Isometry3d in_frame = Eigen::Isometry3d::Identity();
    in_frame.translation() = com;
    link_in_frame_[i - 1] = in_frame;
    dBodyID b = dBodyCreate(ode_->world);
    SetBodyPose(b, frames[i] * in_frame);
    dMass m;
    const Eigen::Vector3d axis = seg.b - seg.a;
    const double len = axis.norm();
    dGeomID g = nullptr;
    if (len < 0.03) {
      dMassSetSphereTotal(&m, masses[i - 1], seg.radius);
      g = dCreateSphere(ode_->space, seg.radius);
      dGeomSetBody(g, b);
    } else {
      dMassSetCapsuleTotal(&m, masses[i - 1], 3, seg.radius, len);
      dMatrix3 r;
      ToDMatrix(AlignZ(axis), r);
      dMassRotate(&m, r);
      g = dCreateCapsule(ode_->space, seg.radius, len);
      dGeomSetBody(g, b);
      dGeomSetOffsetRotation(g, r);
    }
    dBodySetMass(b, &m);
    dGeomSetData(g, Code(kLink, i - 1));
    // Link 1 stands on the table: it never collides with it.
    dGeomSetCategoryBits(g, i == 1 ? kCatBaseLink : kCatLink);
    dGeomSetCollideBits(g, i == 1 ? kCatObject : (kCatPlane | kCatStatic | kCatObject));
    if (i == kArmDof) {
      // The palm: a cylinder along the tool axis, on the last link's body.
      const double len_palm = HandGeometry::kPalmFront - HandGeometry::kPalmBack;
      dGeomID palm = dCreateCylinder(ode_->space, HandGeometry::kPalmRadius, len_palm);
      dGeomSetBody(palm, b);
      const Eigen::Vector3d c(0, 0, (HandGeometry::kPalmFront + HandGeometry::kPalmBack) / 2);
      const Eigen::Vector3d off = c - com;
      dGeomSetOffsetPosition(palm, off.x(), off.y(), off.z());
      dGeomSetData(palm, Code(kPalm, 0));
      dGeomSetCategoryBits(palm, kCatHand);
      dGeomSetCollideBits(palm, kCatPlane | kCatStatic | kCatObject);
    }
    links_[i - 1] = b;
    // Hinge about DH z_{i-1}, at o_{i-1}; positive angle = positive physical joint angle.
    dJointID h = dJointCreateHinge(ode_->world, nullptr);
    dJointAttach(h, b, i == 1 ? nullptr : static_cast<dBodyID>(links_[i - 2]));
    const Eigen::Vector3d o = frames[i - 1].translation();
    const Eigen::Vector3d z = frames[i - 1].linear().col(2) * Jaco::kDhSign[i - 1];
    dJointSetHingeAnchor(h, o.x(), o.y(), o.z());
    dJointSetHingeAxis(h, z.x(), z.y(), z.z());
    dJointSetHingeParam(h, dParamFMax, torque[i - 1]);
    dJointSetHingeParam(h, dParamVel, 0);
    dJointSetFeedback(h, &ode_->hinge_feedback[i - 1]);
    hinges_[i - 1] = h;
  }
  // Fingers: the thumb on +y, two fingers on -y, pivoting about the tool x axis.
  const Eigen::Isometry3d tool = frames[kArmDof];
  for (int f = 0; f < kFingers; ++f) {
    const Eigen::Vector3d pivot = FingerPivot(f);
    const Eigen::Vector3d axis = FingerAxis(f);
    const double phi0 = HandGeometry::kOpenAngle;
    Eigen::Isometry3d local = Eigen::Isometry3d::Identity();
    local.translation() = pivot;
    local.rotate(Eigen::AngleAxisd(phi0, axis));
    local.translate(Eigen::Vector3d(0, 0, HandGeometry::kFingerLength / 2));
    dBodyID b = dBodyCreate(ode_->world);
    SetBodyPose(b, tool * local);
    dMass m;
    dMassSetBoxTotal(&m, HandGeometry::kFingerMass, HandGeometry::kFingerWidth,
                     HandGeometry::kFingerThickness, HandGeometry::kFingerLength);
    dBodySetMass(b, &m);
    dGeomID g = dCreateBox(ode_->space, HandGeometry::kFingerWidth, HandGeometry::kFingerThickness,
                           HandGeometry::kFingerLength);
    dGeomSetBody(g, b);
    dGeomSetData(g, Code(kFinger, f));
    dGeomSetCategoryBits(g, kCatFinger);
    dGeomSetCollideBits(g, kCatPlane | kCatStatic | kCatObject);
    fingers_[f] = b;
    dJointID h = dJointCreateHinge(ode_->world, nullptr);
    dJointAttach(h, b, static_cast<dBodyID>(links_[kArmDof - 1]));
    const Eigen::Vector3d pw = tool * pivot;
    const Eigen::Vector3d aw = tool.linear() * axis;
    dJointSetHingeAnchor(h, pw.x(), pw.y(), pw.z());
    dJointSetHingeAxis(h, aw.x(), aw.y(), aw.z());
    dJointSetHingeParam(h, dParamLoStop, -0.02);
    dJointSetHingeParam(h, dParamHiStop, HandGeometry::kClosedAngle - phi0);
    dJointSetHingeParam(h, dParamFMax, kFingerTorque);
    finger_hinges_[f] = h;
  }
}

void World::BuildObjects(const Layout& layout) {
  for (const ObjectInfo& info : layout.objects) {
    const ObjectVariant& v = VariantOf(info);
    Object o;
    o.id = info.id;
    o.mesh = std::string(v.name) + ".obj";
    o.color = ColorOf(info.color);
    o.label = info.label;
    o.radius = v.radius;
    o.height = v.height;
    o.gear = v.category == "gear";
    dBodyID b = dBodyCreate(ode_->world);
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.translation() = ToEigen(info.pose.position);
    pose.linear() = ToEigen(info.pose.orientation).normalized().toRotationMatrix();
    SetBodyPose(b, pose);
    dMass m;
    dMassSetCylinderTotal(&m, v.mass, 3, v.radius, v.height);
    dBodySetMass(b, &m);
    dBodySetDamping(b, 0.002, 0.01);
    // Objects at rest drop out of the solver until something touches them.
    dBodySetAutoDisableFlag(b, 1);
    dBodySetAutoDisableLinearThreshold(b, 0.004);
    dBodySetAutoDisableAngularThreshold(b, 0.02);
    dBodySetAutoDisableSteps(b, 30);
    dBodySetAutoDisableTime(b, 0);
    dGeomID g = dCreateCylinder(ode_->space, v.radius, v.height);
    dGeomSetBody(g, b);
    dGeomSetData(g, Code(kObj, static_cast<int>(objects_.size())));
    dGeomSetCategoryBits(g, kCatObject);
    dGeomSetCollideBits(g, kCatPlane | kCatStatic | kCatBaseLink | kCatLink | kCatHand | kCatFinger |
                               kCatObject);
    o.body = b;
    objects_.push_back(o);
  }
}

void World::SetArmTarget(const ArmJoints& q_des, const ArmJoints& qd_des) {
  q_des_ = q_des;
  qd_des_ = qd_des;
}

void World::SetGripperClosed(bool closed) {
  if (closed && !gripper_closed_) {
    // A grasp attempt on every object the hand closes around.
    const Eigen::Vector3d tcp = Tcp().translation();
    for (Object& o : objects_) {
      if ((BodyPose(static_cast<dBodyID>(o.body)).translation() - tcp).norm() < 0.06) {
        o.attempted = true;
      }
    }
  }
  gripper_closed_ = closed;
}

void World::NearCallback(void* data, void* g1, void* g2) {
  static_cast<World*>(data)->Collide(g1, g2);
}

void World::Collide(void* vg1, void* vg2) {
  dGeomID g1 = static_cast<dGeomID>(vg1), g2 = static_cast<dGeomID>(vg2);
  GeomKind k1 = KindOf(g1), k2 = KindOf(g2);
  // Order the pair so that the finger (or link) comes first.
  if (k2 == kFinger || ((k2 == kLink || k2 == kPalm) && k1 != kFinger)) {
    std::swap(g1, g2);
    std::swap(k1, k2);
  }
  dBodyID b1 = dGeomGetBody(g1), b2 = dGeomGetBody(g2);
  // Resting objects (disabled) against the furniture or each other need no contacts.
  const bool idle1 = b1 == nullptr || !dBodyIsEnabled(b1);
  const bool idle2 = b2 == nullptr || !dBodyIsEnabled(b2);
  if (idle1 && idle2) return;
  constexpr int kMaxContacts = 4;
  dContactGeom cg[kMaxContacts];
  const int n = dCollide(g1, g2, kMaxContacts, cg, sizeof(dContactGeom));
  if (n == 0) return;
  // Friction: rubber pads on cups, on metal gears; objects on the table and furniture.
  double mu = 0.6;
  if (k1 == kFinger && k2 == kObj) mu = objects_[IndexOf(g2)].gear ? 0.5 : 0.9;
  if (k1 == kObj && k2 == kObj) mu = 0.4;
  for (int i = 0; i < n; ++i) {
    dContact c{};
    c.geom = cg[i];
    c.surface.mode = dContactApprox1 | dContactSoftERP | dContactSoftCFM;
    c.surface.mu = mu;
    c.surface.soft_erp = 0.25;
    c.surface.soft_cfm = 1e-5;
    dJointID j = dJointCreateContact(ode_->world, ode_->contacts, &c);
    dJointAttach(j, b1, b2);
  }
  if (k1 == kFinger && k2 == kObj) {
    // The normal points from g2 (the object) towards g1 (the finger): out of the object.
    FingerContact& fc = contacts_[IndexOf(g2)][IndexOf(g1)];
    for (int i = 0; i < n; ++i) {
      fc.count += 1;
      fc.position += Eigen::Vector3d(cg[i].pos[0], cg[i].pos[1], cg[i].pos[2]);
      fc.normal += Eigen::Vector3d(cg[i].normal[0], cg[i].normal[1], cg[i].normal[2]);
    }
  }
  if (k1 == kLink) {
    double depth = 0;
    for (int i = 0; i < n; ++i) depth = std::max<double>(depth, cg[i].depth);
    if (depth > 0.004) {
      ++link_collisions_;
      last_collision_ = "link_" + std::to_string(IndexOf(g1) + 1) + " hit " +
                        (k2 == kObj ? objects_[IndexOf(g2)].id : std::string("the furniture"));
    }
  }
}

bool World::Antipodal(int k) const {
  const auto& c = contacts_[k];
  if (c[0].count == 0 || c[1].count + c[2].count == 0) return false;
  const Eigen::Vector3d pt = c[0].position / c[0].count;
  const Eigen::Vector3d nt = c[0].normal.normalized();
  const Eigen::Vector3d pf = (c[1].position + c[2].position) / (c[1].count + c[2].count);
  const Eigen::Vector3d nf = (c[1].normal + c[2].normal).normalized();
  Eigen::Vector3d d = pf - pt;
  if (d.norm() < 1e-3) return false;
  d.normalize();
  const double mu = objects_[k].gear ? 0.5 : 0.9;
  const double cos_cone = std::cos(std::atan(mu));
  // Each side pushes into the object (-normal); that push must lie in the friction cone
  // around the line joining the two contacts.
  return (-nt).dot(d) > cos_cone && (-nf).dot(-d) > cos_cone;
}

void World::Release(bool slipped) {
  if (fix_ != nullptr) dJointDestroy(static_cast<dJointID>(fix_));
  fix_ = nullptr;
  if (held_ >= 0 && slipped) objects_[held_].slipped = true;
  held_ = -1;
  lost_steps_ = 0;
  overload_steps_ = 0;
}

void World::UpdateGrasp() {
  if (!gripper_closed_) {
    if (held_ >= 0) Release(false);
    for (Object& o : objects_) o.stable_steps = 0;
    return;
  }
  if (held_ >= 0) {
    // The grasp holds while both sides keep touching and friction can carry the load.
    const auto& c = contacts_[held_];
    const bool touching = c[0].count > 0 && c[1].count + c[2].count > 0;
    lost_steps_ = touching ? 0 : lost_steps_ + 1;
    // The load friction must carry: the fix's force on the object across the closing
    // direction (along it, the finger contacts push; across it, only friction holds).
    const dJointFeedback& fb = ode_->fix_feedback;
    const Eigen::Vector3d f(fb.f2[0], fb.f2[1], fb.f2[2]);
    const Eigen::Vector3d n = Tcp().linear().col(1);
    const double load = (f - f.dot(n) * n).norm();
    const double mu = objects_[held_].gear ? 0.5 : 0.9;
    const double capacity = 2 * mu * kFingerTorque / kPadLever;
    overload_steps_ = load > capacity ? overload_steps_ + 1 : 0;
    if (lost_steps_ > 40 || overload_steps_ > 10) Release(true);
    return;
  }
  for (int k = 0; k < num_objects(); ++k) {
    Object& o = objects_[k];
    o.stable_steps = Antipodal(k) ? o.stable_steps + 1 : 0;
    if (o.stable_steps >= kGraspSettleSteps) {
      dJointID fix = dJointCreateFixed(ode_->world, nullptr);
      dJointAttach(fix, static_cast<dBodyID>(links_[kArmDof - 1]), static_cast<dBodyID>(o.body));
      dJointSetFixed(fix);
      ode_->fix_feedback = {};
      dJointSetFeedback(fix, &ode_->fix_feedback);
      fix_ = fix;
      held_ = k;
      o.ever_grasped = true;
      o.stable_steps = 0;
      break;
    }
  }
}

void World::ReadJoints() {
  for (int i = 0; i < kArmDof; ++i) {
    const double a = dJointGetHingeAngle(static_cast<dJointID>(hinges_[i]));
    q_[i] += std::remainder(a - last_angle_[i], 2 * kPi);
    last_angle_[i] = a;
  }
}

void World::Step(double dt) {
  InitOdeForThisThread();
  // Arm servos: velocity command from the trajectory plus a position loop.
  const ArmJoints vmax = Jaco::MaxVelocity();
  for (int i = 0; i < kArmDof; ++i) {
    const double v = std::clamp(qd_des_[i] + kServoGain * (q_des_[i] - q_[i]), -2 * vmax[i],
                                2 * vmax[i]);
    dJointSetHingeParam(static_cast<dJointID>(hinges_[i]), dParamVel, v);
  }
  // Finger servos: close at a constant speed until blocked, or open to the open angle.
  const auto phi = finger_angles();
  for (int f = 0; f < kFingers; ++f) {
    const double v = gripper_closed_ ? kFingerCloseSpeed
                                     : std::clamp(8.0 * (open_angle_ - phi[f]), -2.0, 2.0);
    dJointSetHingeParam(static_cast<dJointID>(finger_hinges_[f]), dParamVel, v);
  }
  // Contacts, grasp, integration.
  for (auto& per_object : contacts_) per_object = {};
  dSpaceCollide(ode_->space, this, [](void* data, dGeomID a, dGeomID b) {
    NearCallback(data, a, b);
  });
  UpdateGrasp();
  {
    std::lock_guard<std::mutex> lock(OdeRandomMutex());
    dRandSetSeed(ode_->rand_state);
    dWorldQuickStep(ode_->world, dt);
    ode_->rand_state = dRandGetSeed();
  }
  dJointGroupEmpty(ode_->contacts);
  ReadJoints();
}

ArmJoints World::qd() const {
  ArmJoints v;
  for (int i = 0; i < kArmDof; ++i) v[i] = dJointGetHingeAngleRate(static_cast<dJointID>(hinges_[i]));
  return v;
}

ArmJoints World::effort() const {
  ArmJoints e;
  for (int i = 0; i < kArmDof; ++i) {
    const dJointFeedback& fb = ode_->hinge_feedback[i];
    dVector3 axis;
    dJointGetHingeAxis(static_cast<dJointID>(hinges_[i]), axis);
    e[i] = fb.t1[0] * axis[0] + fb.t1[1] * axis[1] + fb.t1[2] * axis[2];
  }
  return e;
}

std::array<double, World::kFingers> World::finger_angles() const {
  std::array<double, kFingers> a{};
  for (int f = 0; f < kFingers; ++f) {
    a[f] = HandGeometry::kOpenAngle + dJointGetHingeAngle(static_cast<dJointID>(finger_hinges_[f]));
  }
  return a;
}

double World::finger_velocity(int finger) const {
  return dJointGetHingeAngleRate(static_cast<dJointID>(finger_hinges_[finger]));
}

double World::gripper_opening() const {
  const auto a = finger_angles();
  const double mean = (a[0] + a[1] + a[2]) / 3;
  return std::clamp((HandGeometry::kClosedAngle - mean) /
                        (HandGeometry::kClosedAngle - HandGeometry::kOpenAngle),
                    0.0, 1.0);
}

Eigen::Isometry3d World::Tcp() const {
  // The tool frame from the last link's body (its pose in DH frame 6 is link_in_frame_).
  return BodyPose(static_cast<dBodyID>(links_[kArmDof - 1])) * link_in_frame_[kArmDof - 1].inverse();
}

Eigen::Isometry3d World::ObjectPose(int k) const {
  return BodyPose(static_cast<dBodyID>(objects_[k].body));
}

Eigen::Vector3d World::ObjectVelocity(int k) const {
  const dReal* v = dBodyGetLinearVel(static_cast<dBodyID>(objects_[k].body));
  return {v[0], v[1], v[2]};
}

bool World::numerically_sane() const {
  for (void* b : links_) {
    const dReal* p = dBodyGetPosition(static_cast<dBodyID>(b));
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) return false;
    if (std::abs(p[0]) > 10 || std::abs(p[1]) > 10 || std::abs(p[2]) > 10) return false;
  }
  for (const Object& o : objects_) {
    const dReal* p = dBodyGetPosition(static_cast<dBodyID>(o.body));
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) return false;
  }
  return true;
}

void World::AppendBodies(std::vector<BodyState>* bodies) const {
  for (const StaticBody& s : statics_) {
    BodyState b;
    b.name = s.name;
    b.mesh = s.mesh;
    b.color = s.color;
    b.pose = ToPose(s.pose);
    b.label = s.label;
    bodies->push_back(b);
  }
  for (int i = 0; i < kArmDof; ++i) {
    BodyState b;
    b.name = "link_" + std::to_string(i + 1);
    b.mesh = "jaco_link_" + std::to_string(i + 1) + ".obj";
    b.color = kRobotColor;
    b.pose = ToPose(BodyPose(static_cast<dBodyID>(links_[i])));
    b.label = static_cast<uint16_t>(kLabelLink1 + i);
    bodies->push_back(b);
  }
  for (int f = 0; f < kFingers; ++f) {
    BodyState b;
    b.name = "finger_" + std::to_string(f + 1);
    b.mesh = "jaco_finger.obj";
    b.color = kFingerColor;
    b.pose = ToPose(BodyPose(static_cast<dBodyID>(fingers_[f])));
    b.label = static_cast<uint16_t>(kLabelFinger1 + f);
    bodies->push_back(b);
  }
  for (const Object& o : objects_) {
    BodyState b;
    b.name = o.id;
    b.mesh = o.mesh;
    b.color = o.color;
    b.pose = ToPose(BodyPose(static_cast<dBodyID>(o.body)));
    b.label = o.label;
    bodies->push_back(b);
  }
}

}  // namespace h2r::sim
