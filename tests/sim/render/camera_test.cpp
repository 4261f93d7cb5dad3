#include "sim/render/camera.h"

#include <cmath>

#include <gtest/gtest.h>

namespace h2r::render {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Bounding rectangle of a cylinder's silhouette (axis z), from points on its two rims.
PixelBox CylinderImage(const Camera& camera, Vec3 center, double diameter, double height,
                       bool* visible) {
  PixelBox box{1e9, 1e9, -1e9, -1e9};
  *visible = true;
  for (int rim = 0; rim < 2; ++rim) {
    for (int i = 0; i < 64; ++i) {
      const double a = 2 * kPi * i / 64;
      const Vec3 p{center.x + 0.5 * diameter * std::cos(a),
                   center.y + 0.5 * diameter * std::sin(a),
                   center.z + (rim == 0 ? -0.5 : 0.5) * height};
      const auto uv = Project(camera, p);
      if (!uv) {
        *visible = false;
        continue;
      }
      box.u_min = std::min(box.u_min, uv->x());
      box.v_min = std::min(box.v_min, uv->y());
      box.u_max = std::max(box.u_max, uv->x());
      box.v_max = std::max(box.v_max, uv->y());
    }
  }
  return box;
}

TEST(CameraTest, IntrinsicsFromFovGivesTheFieldOfView) {
  const CameraIntrinsics k = IntrinsicsFromFov(320, 240, 90.0 * kPi / 180.0);
  EXPECT_DOUBLE_EQ(k.fx, 160.0);
  EXPECT_DOUBLE_EQ(k.fy, 160.0);
  EXPECT_DOUBLE_EQ(k.cx, 160.0);
  EXPECT_DOUBLE_EQ(k.cy, 120.0);
  EXPECT_EQ(k.width, 320u);
  EXPECT_EQ(k.height, 240u);
}

TEST(CameraTest, ProjectFollowsThePinholeModel) {
  // Camera at the origin looking along world +x: camera x is world -y, camera y is world -z.
  const Camera camera = LookAt({0, 0, 0}, {1, 0, 0}, IntrinsicsFromFov(320, 240, kPi / 2));
  const auto centre = Project(camera, Vec3{2, 0, 0});
  ASSERT_TRUE(centre.has_value());
  EXPECT_NEAR(centre->x(), 160.0, 1e-9);
  EXPECT_NEAR(centre->y(), 120.0, 1e-9);
  // 0.5 m to the right (world -y) and 0.25 m up (world +z) at 2 m: u = 160 + 160 * 0.25.
  const auto p = Project(camera, Vec3{2, -0.5, 0.25});
  ASSERT_TRUE(p.has_value());
  EXPECT_NEAR(p->x(), 200.0, 1e-9);
  EXPECT_NEAR(p->y(), 100.0, 1e-9);
  EXPECT_FALSE(Project(camera, Vec3{-1, 0, 0}).has_value());
  EXPECT_FALSE(Project(camera, Vec3{0, 0.3, 0}).has_value());
}

TEST(CameraTest, LookAtPutsTheTargetInTheCentreAndUpAtTheTop) {
  const Camera camera =
      LookAt({-0.2, 0.1, 1.5}, {0.5, -0.1, 0.75}, IntrinsicsFromFov(320, 240, 1.0));
  const auto target = Project(camera, Vec3{0.5, -0.1, 0.75});
  ASSERT_TRUE(target.has_value());
  EXPECT_NEAR(target->x(), 160.0, 1e-9);
  EXPECT_NEAR(target->y(), 120.0, 1e-9);
  const auto above = Project(camera, Vec3{0.5, -0.1, 0.85});
  ASSERT_TRUE(above.has_value());
  EXPECT_LT(above->y(), target->y());
  EXPECT_NEAR(above->x(), target->x(), 1e-6);  // no roll
  // The camera frame is a rotation (x right, y down, z forward, right-handed).
  const Eigen::Matrix3d r = WorldFromCamera(camera).linear();
  EXPECT_NEAR((r.transpose() * r - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-9);
  EXPECT_NEAR(r.determinant(), 1.0, 1e-9);
}

TEST(CameraTest, PoseRoundTripsThroughIsometry) {
  Pose pose;
  pose.position = {0.1, -0.2, 0.3};
  const Eigen::Quaterniond q =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()));
  pose.orientation = {q.w(), q.x(), q.y(), q.z()};
  const Pose back = PoseFromIsometry(WorldFromPose(pose));
  EXPECT_NEAR(back.position.y, -0.2, 1e-12);
  const Eigen::Quaterniond qb(back.orientation.w, back.orientation.x, back.orientation.y,
                              back.orientation.z);
  EXPECT_NEAR(q.angularDistance(qb), 0.0, 1e-9);
}

TEST(CameraTest, ConvexHullDropsInnerPoints) {
  std::vector<Eigen::Vector2d> points = {{0, 0}, {4, 0}, {4, 3}, {0, 3}, {2, 1}, {1, 2}, {2, 0}};
  const std::vector<Eigen::Vector2d> hull = ConvexHull(points);
  ASSERT_EQ(hull.size(), 4u);
  EXPECT_TRUE(InsideConvex(hull, {2, 1.5}));
  EXPECT_TRUE(InsideConvex(hull, {4, 1}));  // on the boundary
  EXPECT_FALSE(InsideConvex(hull, {4.1, 1}));
  EXPECT_FALSE(InsideConvex(hull, {-0.01, 2}));
}

TEST(CameraTest, ProjectedBoxClipsToTheImageAndRejectsBoxesBehind) {
  const Camera camera = LookAt({0, 0, 0}, {1, 0, 0}, IntrinsicsFromFov(320, 240, kPi / 2));
  Pose centred;
  centred.position = {2, 0, 0};
  const auto box = ProjectedBox(camera, centred, {0.2, 0.4, 0.2});
  ASSERT_TRUE(box.has_value());
  // Nearest face at x = 1.9: half-width 0.2 m -> 160 * 0.2 / 1.9 pixels either side.
  EXPECT_NEAR(box->u_min, 160 - 160 * 0.2 / 1.9, 1e-9);
  EXPECT_NEAR(box->u_max, 160 + 160 * 0.2 / 1.9, 1e-9);
  Pose off_edge;
  off_edge.position = {1, -1.0, 0};  // half of it right of the image
  const auto clipped = ProjectedBox(camera, off_edge, {0.2, 0.2, 0.2});
  ASSERT_TRUE(clipped.has_value());
  EXPECT_DOUBLE_EQ(clipped->u_max, 320.0);
  Pose behind;
  behind.position = {-2, 0, 0};
  EXPECT_FALSE(ProjectedBox(camera, behind, {0.2, 0.2, 0.2}).has_value());
  Pose outside;
  outside.position = {1, 5, 0};
  EXPECT_FALSE(ProjectedBox(camera, outside, {0.2, 0.2, 0.2}).has_value());
  EXPECT_TRUE(ProjectedHull(camera, behind, {0.2, 0.2, 0.2}).empty());
}

TEST(CameraTest, ProjectedHullOfAFaceOnBoxIsItsFrontFace) {
  const Camera camera = LookAt({0, 0, 0}, {1, 0, 0}, IntrinsicsFromFov(320, 240, kPi / 2));
  Pose pose;
  pose.position = {2, 0, 0};
  const auto hull = ProjectedHull(camera, pose, {0.2, 0.2, 0.2});
  ASSERT_EQ(hull.size(), 4u);  // the back face projects inside the front face
  const auto box = ProjectedBox(camera, pose, {0.2, 0.2, 0.2});
  for (const Eigen::Vector2d& p : hull) {
    EXPECT_TRUE(std::abs(p.x() - box->u_min) < 1e-9 || std::abs(p.x() - box->u_max) < 1e-9);
  }
}

TEST(CameraTest, RobotCameraIsSeededAndJitteredSlightly) {
  const Camera a = RobotCamera(Scenario::kKitchen, 7);
  const Camera b = RobotCamera(Scenario::kKitchen, 7);
  const Camera c = RobotCamera(Scenario::kKitchen, 8);
  EXPECT_EQ(a.pose.position.x, b.pose.position.x);
  EXPECT_EQ(a.pose.orientation.w, b.pose.orientation.w);
  const double shift = std::hypot(a.pose.position.x - c.pose.position.x,
                                  a.pose.position.y - c.pose.position.y,
                                  a.pose.position.z - c.pose.position.z);
  EXPECT_GT(shift, 1e-5);
  EXPECT_LT(shift, 0.06);
  EXPECT_EQ(a.intrinsics.width, 320u);
  EXPECT_EQ(a.intrinsics.height, 240u);
}

// Every task object anywhere in the workspace, for many seeds: fully inside the robot's image
// and at least 12 x 12 pixels at 320 x 240. Cups are 8 cm wide and 9 cm tall; a gear lying flat
// is 8 cm across and 1.5 cm thick (the smallest silhouettes of the two scenarios).
TEST(CameraTest, TaskObjectsCoverTwelvePixelsInTheRobotCamera) {
  struct Shape { const char* name; double diameter, height; };
  const Shape shapes[] = {{"cup", 0.08, 0.09}, {"gear", 0.08, 0.015}};
  double smallest = 1e9;
  for (Scenario scenario : {Scenario::kKitchen, Scenario::kFactory}) {
    for (uint64_t seed = 0; seed < 200; ++seed) {
      const Camera camera = RobotCamera(scenario, seed, 320, 240);
      for (const Shape& shape : shapes) {
        for (double x = 0.30; x <= 0.75 + 1e-9; x += 0.075) {
          for (double y = -0.40; y <= 0.40 + 1e-9; y += 0.10) {
            bool visible = false;
            const PixelBox box =
                CylinderImage(camera, {x, y, 0.75 + 0.5 * shape.height}, shape.diameter,
                              shape.height, &visible);
            ASSERT_TRUE(visible) << shape.name << " seed " << seed;
            ASSERT_GE(box.u_min, 0.0) << shape.name << " at " << x << "," << y << " seed " << seed;
            ASSERT_GE(box.v_min, 0.0) << shape.name << " at " << x << "," << y << " seed " << seed;
            ASSERT_LE(box.u_max, 320.0) << shape.name << " at " << x << "," << y << " seed " << seed;
            ASSERT_LE(box.v_max, 240.0) << shape.name << " at " << x << "," << y << " seed " << seed;
            ASSERT_GE(box.width(), 12.0) << shape.name << " at " << x << "," << y;
            ASSERT_GE(box.height(), 12.0) << shape.name << " at " << x << "," << y;
            smallest = std::min({smallest, box.width(), box.height()});
          }
        }
      }
    }
  }
  RecordProperty("smallest_side_px", std::to_string(smallest));
}

TEST(CameraTest, ObserverCameraSeesTheWorkspaceAndTheRobot) {
  for (uint64_t seed = 0; seed < 50; ++seed) {
    const Camera camera = ObserverCamera(Scenario::kKitchen, seed);
    for (const Vec3& p : {Vec3{0.30, -0.40, 0.75}, Vec3{0.30, 0.40, 0.75},
                          Vec3{0.75, -0.40, 0.75}, Vec3{0.75, 0.40, 0.75}, Vec3{0, 0, 0.9}, Vec3{0, 0, 1.3}}) {
      const auto uv = Project(camera, p);
      ASSERT_TRUE(uv.has_value());
      EXPECT_GT(uv->x(), 0.0);
      EXPECT_LT(uv->x(), 640.0);
      EXPECT_GT(uv->y(), 0.0);
      EXPECT_LT(uv->y(), 480.0);
    }
  }
}

}  // namespace
}  // namespace h2r::render
