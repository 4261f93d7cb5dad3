#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "sim/kinematics.h"
#include "sim/trajectory.h"

namespace h2r::sim {
namespace {

Eigen::Matrix3d Frame(const Eigen::Vector3d& z, const Eigen::Vector3d& y) {
  Eigen::Matrix3d r;
  r.col(2) = z.normalized();
  r.col(1) = (y - y.dot(r.col(2)) * r.col(2)).normalized();
  r.col(0) = r.col(1).cross(r.col(2));
  return r;
}

TEST(Kinematics, DhTableMatchesThePublishedWristLengths) {
  const auto t = Jaco::DhTable();
  // The document's derived lengths d4b, d5b, d6b for aa = 11 pi / 72.
  EXPECT_NEAR(t[3].d, -0.2491822, 1e-6);
  EXPECT_NEAR(t[4].d, -0.0837645, 1e-6);
  EXPECT_NEAR(t[5].d, -0.2105822, 1e-6);
  EXPECT_NEAR(t[1].a, 0.41, 1e-12);
  EXPECT_NEAR(t[0].d, 0.2755, 1e-12);
}

TEST(Kinematics, CandleConfigurationPointsStraightUp) {
  // Physical q2 = q3 = 180 deg stretches the arm vertically above the base.
  ArmJoints q;
  q << 0, M_PI, M_PI, 0, M_PI, 0;
  const auto frames = ArmFrames(q);
  const Eigen::Vector3d elbow = frames[2].translation();
  EXPECT_NEAR(elbow.x(), 0, 1e-9);
  EXPECT_NEAR(elbow.y(), 0, 1e-9);
  EXPECT_NEAR(elbow.z(), 0.75 + Jaco::kD1 + Jaco::kD2, 1e-9);
}

TEST(Kinematics, JacobianMatchesFiniteDifferences) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  for (int trial = 0; trial < 20; ++trial) {
    ArmJoints q = Jaco::Home();
    for (int i = 0; i < kArmDof; ++i) q[i] += u(rng);
    const auto j = ArmJacobian(q);
    const double h = 1e-6;
    for (int i = 0; i < kArmDof; ++i) {
      ArmJoints qp = q, qm = q;
      qp[i] += h;
      qm[i] -= h;
      const Eigen::Isometry3d tp = ForwardKinematics(qp), tm = ForwardKinematics(qm);
      const Eigen::Vector3d dv = (tp.translation() - tm.translation()) / (2 * h);
      const Eigen::Vector3d dw = RotationError(tp.linear(), tm.linear()) / (2 * h);
      EXPECT_LT((dv - j.block<3, 1>(0, i)).norm(), 1e-6) << "joint " << i;
      EXPECT_LT((dw - j.block<3, 1>(3, i)).norm(), 1e-6) << "joint " << i;
    }
  }
}

// IK reaches the grasp poses over the task area (x 0.30-0.75, y -0.40-0.40, three heights)
// to better than 2 mm within the joint limits, for at least one of the hand orientations the
// planner tries (side grasps pitched 15 deg down with five headings and both thumb sides;
// top grasps within 0.6 m of the base).
TEST(Kinematics, IkReachErrorBelowTwoMillimetresAcrossTheWorkspace) {
  int points = 0, reached = 0, solutions = 0;
  double worst = 0;
  const ArmJoints lo = Jaco::LowerLimits(), hi = Jaco::UpperLimits();
  for (double x = 0.30; x <= 0.75 + 1e-9; x += 0.05) {
    for (double y = -0.40; y <= 0.40 + 1e-9; y += 0.10) {
      for (double z : {0.79, 0.85, 0.95}) {
        const Eigen::Vector3d p(x, y, z);
        const double radial = std::atan2(y, x);
        std::vector<Eigen::Isometry3d> targets;
        for (double yaw : {0.0, radial, radial + 0.35, radial - 0.35, 0.5 * radial}) {
          const Eigen::Vector3d a(std::cos(yaw), std::sin(yaw), 0);
          const Eigen::Vector3d zz = std::cos(0.26) * a - std::sin(0.26) * Eigen::Vector3d::UnitZ();
          for (double sign : {1.0, -1.0}) {
            Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
            t.linear() = Frame(zz, sign * Eigen::Vector3d::UnitZ().cross(a));
            t.translation() = p;
            targets.push_back(t);
          }
        }
        if (std::hypot(x, y) < 0.6) {
          Eigen::Isometry3d top = Eigen::Isometry3d::Identity();
          top.linear() = Frame(-Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitY());
          top.translation() = p;
          targets.push_back(top);
        }
        bool any = false;
        for (const auto& t : targets) {
          const IkResult r = SolveIk(t, Jaco::Home());
          if (!r.ok) continue;
          any = true;
          ++solutions;
          const Eigen::Isometry3d fk = ForwardKinematics(r.q);
          const double err = (fk.translation() - t.translation()).norm();
          worst = std::max(worst, err);
          EXPECT_LT(err, 0.002);
          EXPECT_LT(RotationError(t.linear(), fk.linear()).norm(), 0.01);
          for (int i = 0; i < kArmDof; ++i) {
            EXPECT_GE(r.q[i], lo[i]);
            EXPECT_LE(r.q[i], hi[i]);
          }
        }
        ++points;
        reached += any ? 1 : 0;
      }
    }
  }
  EXPECT_EQ(points, 270);
  EXPECT_GE(reached, 0.98 * points);
  EXPECT_GT(solutions, 2000);
  RecordProperty("worst_ik_error_m", std::to_string(worst));
}

TEST(Trajectory, RespectsVelocityLimitsAndEndsAtGoal) {
  ArmJoints a = Jaco::Home(), b = Jaco::Home();
  b[0] += 1.2;
  b[3] -= 0.8;
  const JointTrajectory t({a, b}, 1.0, 1.0);
  const ArmJoints vmax = Jaco::MaxVelocity();
  ArmJoints q, qd, prev_qd = ArmJoints::Zero();
  const ArmJoints amax = Jaco::MaxAcceleration();
  const double dt = 0.001;
  for (double s = 0; s <= t.duration(); s += dt) {
    t.Sample(s, &q, &qd);
    for (int i = 0; i < kArmDof; ++i) {
      EXPECT_LE(std::abs(qd[i]), vmax[i] * (1 + 1e-9));
      EXPECT_LE(std::abs(qd[i] - prev_qd[i]) / dt, amax[i] * 1.01 + 1e-6);
    }
    prev_qd = qd;
  }
  t.Sample(t.duration(), &q, &qd);
  EXPECT_LT((q - b).norm(), 1e-12);
  EXPECT_LT(qd.norm(), 1e-9);
  // The slowest joint (joint 1: 1.2 rad at 0.628 rad/s) sets the duration.
  EXPECT_GT(t.duration(), 1.2 / vmax[0]);
}

}  // namespace
}  // namespace h2r::sim
