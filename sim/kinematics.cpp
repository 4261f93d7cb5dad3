#include "sim/kinematics.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

#include "sim/catalog.h"

namespace h2r::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Isometry3d DhTransform(double theta, const Jaco::DhRow& row) {
  // T = Rz(theta) Tz(d) Tx(a) Rx(alpha)
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.rotate(Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ()));
  t.translate(Eigen::Vector3d(row.a, 0, row.d));
  t.rotate(Eigen::AngleAxisd(row.alpha, Eigen::Vector3d::UnitX()));
  return t;
}

double Deg(double d) { return d * kPi / 180.0; }

// Joints 1, 4, 5 and 6 turn without end stops; they are bounded at +-4 turns.
constexpr double kContinuous = 8 * kPi;
constexpr std::array<bool, kArmDof> kIsContinuous = {true, false, false, true, true, true};

}  // namespace

std::array<Jaco::DhRow, kArmDof> Jaco::DhTable() {
  const double sa = std::sin(kAa);
  const double s2a = std::sin(2 * kAa);
  const double d4b = kD3 + sa / s2a * kD4;
  const double d5b = sa / s2a * kD4 + sa / s2a * kD5;
  const double d6b = sa / s2a * kD5 + kD6;
  return {{{kD1, 0, kPi / 2},
           {0, kD2, kPi},
           {-kE2, 0, kPi / 2},
           {-d4b, 0, 2 * kAa},
           {-d5b, 0, 2 * kAa},
           {-d6b, 0, kPi}}};
}

ArmJoints Jaco::LowerLimits() {
  ArmJoints q;
  q << -kContinuous, Deg(42), Deg(17), -kContinuous, -kContinuous, -kContinuous;
  return q;
}

ArmJoints Jaco::UpperLimits() {
  ArmJoints q;
  q << kContinuous, Deg(318), Deg(343), kContinuous, kContinuous, kContinuous;
  return q;
}

ArmJoints Jaco::MaxVelocity() {
  ArmJoints v;
  v << 0.628, 0.628, 0.628, 0.837, 0.837, 0.837;
  return v;
}

ArmJoints Jaco::MaxAcceleration() {
  ArmJoints a;
  a << 1.5, 1.5, 1.5, 2.5, 2.5, 2.5;
  return a;
}

ArmJoints Jaco::MaxTorque() {
  ArmJoints t;
  t << 40, 80, 40, 20, 20, 20;
  return t;
}

std::array<double, kArmDof> Jaco::LinkMasses() { return {0.75, 0.99, 0.35, 0.68, 0.43, 0.73}; }

ArmJoints Jaco::Home() {
  ArmJoints q;
  q << Deg(180), Deg(200), Deg(60), Deg(270), Deg(180), Deg(0);
  return q;
}

Eigen::Isometry3d ArmBase() {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(0, 0, 0.75);
  return t;
}

std::array<Eigen::Isometry3d, kArmDof + 1> ArmFrames(const ArmJoints& q) {
  const auto table = Jaco::DhTable();
  std::array<Eigen::Isometry3d, kArmDof + 1> frames;
  frames[0] = ArmBase();
  for (int i = 0; i < kArmDof; ++i) {
    const double theta = Jaco::kDhSign[i] * q[i] + Jaco::kDhOffset[i];
    frames[i + 1] = frames[i] * DhTransform(theta, table[i]);
  }
  return frames;
}

Eigen::Isometry3d ForwardKinematics(const ArmJoints& q) { return ArmFrames(q)[kArmDof]; }

Eigen::Matrix<double, 6, kArmDof> ArmJacobian(const ArmJoints& q) {
  const auto frames = ArmFrames(q);
  const Eigen::Vector3d p = frames[kArmDof].translation();
  Eigen::Matrix<double, 6, kArmDof> j;
  for (int i = 0; i < kArmDof; ++i) {
    // Joint i turns about z of frame i (DH z_{i-1}); the physical angle has sign kDhSign.
    const Eigen::Vector3d z = frames[i].linear().col(2) * Jaco::kDhSign[i];
    const Eigen::Vector3d o = frames[i].translation();
    j.block<3, 1>(0, i) = z.cross(p - o);
    j.block<3, 1>(3, i) = z;
  }
  return j;
}

LinkSegment LinkSegmentOf(int link) {
  // The previous joint origin expressed in frame `link`: inverse of Tz(d) Tx(a) Rx(alpha)
  // applied to the origin (the Rz(theta) part leaves the origin fixed).
  const auto table = Jaco::DhTable();
  const Jaco::DhRow& row = table[link - 1];
  const Eigen::Isometry3d t = DhTransform(0.0, row);
  const Eigen::Vector3d prev = t.inverse() * Eigen::Vector3d::Zero();
  static constexpr std::array<double, kArmDof> kRadius = {0.045, 0.040, 0.045,
                                                          0.036, 0.034, 0.034};
  LinkSegment s{prev, Eigen::Vector3d::Zero(), kRadius[link - 1]};
  if (link == 6) {
    // The last link ends at the back of the palm; the hand is drawn and collided separately.
    s.b = Eigen::Vector3d(0, 0, HandGeometry::kPalmBack);
  }
  return s;
}

Eigen::Vector3d LinkBodyOrigin(int link) {
  const LinkSegment s = LinkSegmentOf(link);
  return (s.a + s.b) / 2;
}

Eigen::Vector3d FingerPivot(int finger) {
  constexpr double kX = HandGeometry::kFingerX, kY = HandGeometry::kPivotY;
  constexpr double kZ = HandGeometry::kPivotZ;
  if (finger == 0) return {0, kY, kZ};
  return {finger == 1 ? kX : -kX, -kY, kZ};
}

Eigen::Vector3d FingerAxis(int finger) {
  return finger == 0 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d(-Eigen::Vector3d::UnitX());
}

Eigen::Vector3d RotationError(const Eigen::Matrix3d& target, const Eigen::Matrix3d& current) {
  const Eigen::AngleAxisd aa(target * current.transpose());
  return aa.axis() * aa.angle();
}

IkResult SolveIk(const Eigen::Isometry3d& target, const ArmJoints& seed,
                 const IkOptions& options) {
  const ArmJoints lo = Jaco::LowerLimits();
  const ArmJoints hi = Jaco::UpperLimits();
  IkResult best;
  best.position_error_m = 1e9;
  best.orientation_error_rad = 1e9;
  // Deterministic restart seeds: the given seed, its wrist flip, then perturbations of the
  // shoulder, elbow and wrist.
  static constexpr std::array<std::array<double, kArmDof>, 10> kPerturb = {{
      {0, 0, 0, 0, 0, 0},
      {0, 0.3, -0.4, 0.8, 0.5, 0.3},
      {0, -0.3, 0.4, -0.8, -0.5, -0.3},
      {0.4, 0.2, 0.3, 1.6, 0.9, -0.9},
      {-0.4, -0.2, -0.3, -1.6, -0.9, 0.9},
      {0, 0.5, 0.8, 3.0, 0.0, 1.5},
      {0, -0.5, -0.8, -3.0, 0.0, -1.5},
      {0, 0.4, 1.2, 1.0, -1.0, 0.5},
      {0, -0.6, -1.0, 2.0, 1.2, -2.0},
      {0.8, 0.6, 1.6, -2.0, 1.5, 2.5},
  }};
  const int attempts = std::min<int>(2 + 2 * options.restarts, 2 * kPerturb.size());
  for (int attempt = 0; attempt < attempts; ++attempt) {
    ArmJoints q = seed;
    if (attempt % 2 == 1) {
      // The wrist flip: joint 4 half a turn on, joint 5 mirrored about its straight pose.
      q[3] += kPi;
      q[4] = 2 * kPi - q[4];
      q[5] += kPi;
    }
    for (int i = 0; i < kArmDof; ++i) {
      q[i] = std::clamp(q[i] + kPerturb[attempt / 2][i], lo[i], hi[i]);
    }
    int it = 0;
    double pe = 0, re = 0;
    for (; it < options.max_iterations; ++it) {
      // Error of the TCP pose: position (m) and rotation vector (rad), world frame.
      const Eigen::Isometry3d tcp = ForwardKinematics(q);
      Eigen::Matrix<double, 6, 1> e;
      e.head<3>() = target.translation() - tcp.translation();
      e.tail<3>() = RotationError(target.linear(), tcp.linear());
      pe = e.head<3>().norm();
      re = e.tail<3>().norm();
      if (pe < options.position_tolerance_m && re < options.orientation_tolerance_rad) break;
      // Damped least squares step, limited in size, then clamped to the joint limits.
      const Eigen::Matrix<double, 6, kArmDof> j = ArmJacobian(q);
      const Eigen::Matrix<double, 6, 6> jjt =
          j * j.transpose() +
          options.damping * options.damping * Eigen::Matrix<double, 6, 6>::Identity();
      ArmJoints dq = j.transpose() * jjt.ldlt().solve(e);
      const double n = dq.norm();
      if (n > 0.3) dq *= 0.3 / n;
      q += dq;
      for (int i = 0; i < kArmDof; ++i) q[i] = std::clamp(q[i], lo[i], hi[i]);
    }
    // A continuous joint takes the turn of its angle nearest to the seed.
    for (int i = 0; i < kArmDof; ++i) {
      if (kIsContinuous[i]) q[i] = seed[i] + std::remainder(q[i] - seed[i], 2 * kPi);
    }
    const bool ok = pe < options.position_tolerance_m && re < options.orientation_tolerance_rad;
    const double score = pe + 0.1 * re;
    if (ok || score < best.position_error_m + 0.1 * best.orientation_error_rad) {
      best.q = q;
      best.position_error_m = pe;
      best.orientation_error_rad = re;
      best.iterations = it;
      best.ok = ok;
    }
    if (ok) break;
  }
  return best;
}

}  // namespace h2r::sim
