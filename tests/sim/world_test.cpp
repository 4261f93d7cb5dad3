#include <cmath>

#include <gtest/gtest.h>

#include "sim/episode.h"
#include "sim/kinematics.h"
#include "sim/trajectory.h"
#include "sim/world.h"

namespace h2r::sim {
namespace {

TEST(World, ArmHoldsItsPoseUnderGravity) {
  const Layout layout = MakeLayout(Scenario::kKitchen, 1);
  World world(layout, Jaco::Home());
  for (int i = 0; i < 1000; ++i) {
    world.SetArmTarget(Jaco::Home(), ArmJoints::Zero());
    world.Step(0.001);
  }
  EXPECT_LT((world.q() - Jaco::Home()).cwiseAbs().maxCoeff(), 2e-3);
  // The joint angles read from the hinges agree with the bodies' poses.
  const Eigen::Isometry3d fk = ForwardKinematics(world.q());
  EXPECT_LT((world.Tcp().translation() - fk.translation()).norm(), 5e-4);
  // Gravity loads the shoulder: its servo carries a torque.
  EXPECT_GT(std::abs(world.effort()[1]), 1.0);
}

TEST(World, ServosTrackAJointTrajectory) {
  const Layout layout = MakeLayout(Scenario::kFactory, 2);
  World world(layout, Jaco::Home());
  ArmJoints goal = Jaco::Home();
  goal[0] += 0.6;
  goal[1] += 0.3;
  goal[4] -= 0.5;
  const JointTrajectory t({Jaco::Home(), goal}, 1.0, 1.0);
  double worst = 0;
  ArmJoints q, qd;
  for (double s = 0; s < t.duration() + 0.5; s += 0.001) {
    t.Sample(s, &q, &qd);
    world.SetArmTarget(q, qd);
    world.Step(0.001);
    worst = std::max(worst, (world.Tcp().translation() - ForwardKinematics(q).translation()).norm());
  }
  EXPECT_LT(worst, 0.01);
  EXPECT_LT((world.q() - goal).cwiseAbs().maxCoeff(), 2e-3);
}

TEST(World, OpenHandGraspsNothing) {
  const Layout layout = MakeLayout(Scenario::kKitchen, 4);
  World world(layout, Jaco::Home());
  for (int i = 0; i < 500; ++i) {
    world.SetArmTarget(Jaco::Home(), ArmJoints::Zero());
    world.Step(0.001);
  }
  EXPECT_EQ(world.held(), -1);
  EXPECT_GT(world.gripper_opening(), 0.9);
  world.SetGripperClosed(true);
  for (int i = 0; i < 800; ++i) world.Step(0.001);
  // Closing on thin air: the fingers close fully and no grasp engages.
  EXPECT_EQ(world.held(), -1);
  EXPECT_LT(world.gripper_opening(), 0.1);
}

// A grasped object stays in the hand against gravity for 5 s while the arm holds still.
void HoldFiveSeconds(Scenario scenario, uint64_t seed) {
  EpisodeConfig config;
  config.scenario = scenario;
  config.seed = seed;
  Episode episode(config);
  const std::string target = episode.layout().truth.target_object;
  while (!episode.done() && episode.phase() != Phase::kTransport) episode.Step();
  ASSERT_FALSE(episode.done());
  WorldState s = episode.State();
  ASSERT_EQ(s.gripper.held_object, target);
  episode.Pause();
  const auto object_of = [&](const WorldState& w) {
    for (const ObjectInfo& o : w.objects) {
      if (o.id == target) return o;
    }
    return ObjectInfo{};
  };
  const ObjectInfo before = object_of(s);
  const Vec3 tcp_before = s.end_effector.position;
  for (int i = 0; i < 5000; ++i) episode.Step();
  s = episode.State();
  const ObjectInfo after = object_of(s);
  EXPECT_EQ(s.gripper.held_object, target);
  EXPECT_TRUE(s.paused);
  // The object has not sagged relative to the hand by more than 3 mm.
  const double dz = (after.pose.position.z - s.end_effector.position.z) -
                    (before.pose.position.z - tcp_before.z);
  EXPECT_LT(std::abs(dz), 0.003);
  EXPECT_GT(after.pose.position.z - after.extents.z / 2, 0.75 + 0.05);
}

TEST(World, GraspedCupHeldAgainstGravityForFiveSeconds) { HoldFiveSeconds(Scenario::kKitchen, 1); }
TEST(World, GraspedGearHeldAgainstGravityForFiveSeconds) { HoldFiveSeconds(Scenario::kFactory, 1); }

}  // namespace
}  // namespace h2r::sim
