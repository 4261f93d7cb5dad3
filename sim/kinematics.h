// Kinova JACO (Gen 1, 6 DoF, 55-degree wrist) kinematics: the manufacturer's classic DH
// table ("DH Parameters of Jaco", Kinova R&D, D1..D6, e2, aa = 11*pi/72), the published
// joint limits, forward kinematics, the geometric Jacobian and a damped least-squares IK.
//
// Joint coordinates are Kinova's physical angles q (radians); the DH angle of joint i is
// kDhSign[i] * q[i] + kDhOffset[i]. The arm's base frame sits on the table top at
// (0, 0, 0.75), z up, and the DH frame 0 coincides with it. The tool frame is DH frame 6
// (z = approach direction out of the palm, y = the thumb's closing direction); its origin is
// the centre of the hand, the tool-centre point (TCP) used for grasping.
#pragma once

#include <array>

#include <Eigen/Geometry>

namespace h2r::sim {

inline constexpr int kArmDof = 6;
using ArmJoints = Eigen::Matrix<double, kArmDof, 1>;

struct Jaco {
  // Robot lengths (m) from the DH document.
  static constexpr double kD1 = 0.2755;  // base to shoulder
  static constexpr double kD2 = 0.4100;  // upper arm
  static constexpr double kD3 = 0.2073;  // forearm
  static constexpr double kD4 = 0.0743;  // first wrist segment
  static constexpr double kD5 = 0.0743;  // second wrist segment
  static constexpr double kD6 = 0.1687;  // wrist to centre of the hand
  static constexpr double kE2 = 0.0098;  // elbow lateral offset
  static constexpr double kAa = 11.0 * 3.14159265358979323846 / 72.0;  // wrist half-angle

  // Classic DH rows (theta is the joint variable): d, a, alpha.
  struct DhRow {
    double d, a, alpha;
  };
  static std::array<DhRow, kArmDof> DhTable();

  static constexpr std::array<double, kArmDof> kDhSign = {-1, 1, 1, 1, 1, 1};
  static constexpr std::array<double, kArmDof> kDhOffset = {
      0.0, -3.14159265358979323846 / 2, 3.14159265358979323846 / 2, 0.0,
      -3.14159265358979323846, 3.14159265358979323846 / 2};

  // Physical joint limits (rad). Joints 1, 4, 5, 6 turn continuously on the real arm; they
  // are bounded here at +-4 turns, and IK picks the turn nearest its seed.
  static ArmJoints LowerLimits();
  static ArmJoints UpperLimits();
  // Speed and acceleration limits (rad/s, rad/s^2).
  static ArmJoints MaxVelocity();
  static ArmJoints MaxAcceleration();
  // Motor torque limits (N m) of the velocity servos.
  static ArmJoints MaxTorque();
  // Link masses (kg), link 6 including the palm (without the fingers).
  static std::array<double, kArmDof> LinkMasses();

  // A relaxed "ready" pose above the table, hand in front of the robot.
  static ArmJoints Home();
};

// The robot base in the world.
Eigen::Isometry3d ArmBase();

// DH frames 0..6 in the world for joint angles q; frames[6] is the tool frame (TCP).
std::array<Eigen::Isometry3d, kArmDof + 1> ArmFrames(const ArmJoints& q);
Eigen::Isometry3d ForwardKinematics(const ArmJoints& q);

// Geometric Jacobian (6 x 6) of the TCP in the world frame: rows 0-2 linear, 3-5 angular.
Eigen::Matrix<double, 6, kArmDof> ArmJacobian(const ArmJoints& q);

// The segment of link i (1..6) between its two joint origins, in DH frame i coordinates.
struct LinkSegment {
  Eigen::Vector3d a, b;
  double radius;
};
LinkSegment LinkSegmentOf(int link);
// Where the ODE body of link i (1..6) has its origin (centre of mass), in DH frame i.
Eigen::Vector3d LinkBodyOrigin(int link);

// The hand in the tool frame: finger f's pivot (0 = thumb on +y, 1 and 2 on -y) and the
// axis about which a positive angle closes it.
Eigen::Vector3d FingerPivot(int finger);
Eigen::Vector3d FingerAxis(int finger);

struct IkOptions {
  double position_tolerance_m = 2e-4;
  double orientation_tolerance_rad = 2e-3;
  int max_iterations = 200;
  int restarts = 9;       // extra restarts (each from a perturbed seed and its wrist flip)
  double damping = 0.02;  // lambda of damped least squares
};

struct IkResult {
  bool ok = false;
  ArmJoints q = ArmJoints::Zero();
  double position_error_m = 0;
  double orientation_error_rad = 0;
  int iterations = 0;
};

// Joint angles within the limits that put the TCP at `target`, starting from `seed`.
IkResult SolveIk(const Eigen::Isometry3d& target, const ArmJoints& seed,
                 const IkOptions& options = {});

// Orientation error as a rotation vector (world frame) taking `current` to `target`.
Eigen::Vector3d RotationError(const Eigen::Matrix3d& target, const Eigen::Matrix3d& current);

}  // namespace h2r::sim
