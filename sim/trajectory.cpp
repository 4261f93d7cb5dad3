#include "sim/trajectory.h"

#include <algorithm>
#include <cmath>

namespace h2r::sim {

JointTrajectory::JointTrajectory(std::vector<ArmJoints> waypoints, double speed, double accel)
    : waypoints_(std::move(waypoints)) {
  const ArmJoints vmax = Jaco::MaxVelocity() * std::clamp(speed, 1e-3, 1.0);
  const ArmJoints amax = Jaco::MaxAcceleration() * std::clamp(accel, 1e-3, 1.0);
  // Normalised length: at path speed 1 the slowest-limited joint moves at its limit.
  s_.assign(waypoints_.size(), 0.0);
  double max_ratio = 0;  // worst acceleration-to-velocity ratio over moving joints
  for (size_t i = 1; i < waypoints_.size(); ++i) {
    const ArmJoints d = waypoints_[i] - waypoints_[i - 1];
    double seg = 0;
    for (int j = 0; j < kArmDof; ++j) seg = std::max(seg, std::abs(d[j]) / vmax[j]);
    s_[i] = s_[i - 1] + seg;
  }
  length_ = s_.empty() ? 0 : s_.back();
  // Path acceleration: a joint moving at its limit speed at path speed 1 accelerates at
  // (amax/vmax) * s_ddot; take the most restrictive joint.
  max_ratio = 0;
  for (int j = 0; j < kArmDof; ++j) max_ratio = std::max(max_ratio, vmax[j] / amax[j]);
  accel_ = 1.0 / max_ratio;
  // Trapezoid (or triangle when too short to reach full speed).
  peak_ = 1.0;
  if (length_ < peak_ * peak_ / accel_) peak_ = std::sqrt(length_ * accel_);
  t_ramp_ = peak_ > 0 ? peak_ / accel_ : 0;
  const double cruise = peak_ > 0 ? (length_ - peak_ * t_ramp_) / peak_ : 0;
  duration_ = 2 * t_ramp_ + std::max(0.0, cruise);
}

void JointTrajectory::Sample(double t, ArmJoints* q, ArmJoints* qd) const {
  if (waypoints_.empty()) return;
  if (waypoints_.size() == 1 || length_ <= 0) {
    *q = waypoints_.front();
    qd->setZero();
    return;
  }
  t = std::clamp(t, 0.0, duration_);
  // Path coordinate s(t) and its rate.
  double s = 0, sd = 0;
  if (t < t_ramp_) {
    s = 0.5 * accel_ * t * t;
    sd = accel_ * t;
  } else if (t > duration_ - t_ramp_) {
    const double r = duration_ - t;
    s = length_ - 0.5 * accel_ * r * r;
    sd = accel_ * r;
  } else {
    s = 0.5 * accel_ * t_ramp_ * t_ramp_ + peak_ * (t - t_ramp_);
    sd = peak_;
  }
  s = std::clamp(s, 0.0, length_);
  // Locate the segment and interpolate linearly within it.
  const auto it = std::upper_bound(s_.begin(), s_.end(), s);
  size_t i = std::clamp<size_t>(it - s_.begin(), 1, s_.size() - 1);
  const double seg = s_[i] - s_[i - 1];
  const double u = seg > 0 ? (s - s_[i - 1]) / seg : 1.0;
  *q = waypoints_[i - 1] + u * (waypoints_[i] - waypoints_[i - 1]);
  *qd = seg > 0 ? ArmJoints((waypoints_[i] - waypoints_[i - 1]) * (sd / seg)) : ArmJoints::Zero();
}

}  // namespace h2r::sim
