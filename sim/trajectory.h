// Joint-space trajectories under per-joint velocity and acceleration limits: a path through
// joint waypoints, timed by one trapezoidal profile along it, so that no joint exceeds its
// limits on a straight stretch (the waypoints of a Cartesian path are dense, so the corners
// between them are small).
#pragma once

#include <vector>

#include "sim/kinematics.h"

namespace h2r::sim {

class JointTrajectory final {
 public:
  JointTrajectory() = default;
  // `speed` (0, 1] scales the velocity limits; `accel` (0, 1] scales the acceleration limits.
  JointTrajectory(std::vector<ArmJoints> waypoints, double speed, double accel);

  double duration() const { return duration_; }
  bool empty() const { return waypoints_.empty(); }
  const ArmJoints& start() const { return waypoints_.front(); }
  const ArmJoints& goal() const { return waypoints_.back(); }
  // Position and velocity at time t in [0, duration] (clamped outside).
  void Sample(double t, ArmJoints* q, ArmJoints* qd) const;

 private:
  std::vector<ArmJoints> waypoints_;
  std::vector<double> s_;  // cumulative normalised path length at each waypoint
  double length_ = 0;      // total normalised length (seconds at full speed)
  double peak_ = 1;        // peak path speed
  double accel_ = 1;       // path acceleration
  double t_ramp_ = 0;      // duration of the acceleration ramp
  double duration_ = 0;
};

}  // namespace h2r::sim
