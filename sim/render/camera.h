// Pinhole cameras of the scene and the projection of world points and boxes into their images.
// No OpenGL: the corrector, the dataset tools and the renderer share these (target h2r_camera).
//
// Conventions. World: z up, metres. Camera frame: x right, y down, z forward (optical axis);
// Camera::pose is the camera frame in the world. Image: u to the right, v down, in pixels;
// pixel (i, j) (column i, row j, row 0 at the top) covers u in [i, i+1) and v in [j, j+1), so
// its centre is (i + 0.5, j + 0.5). A camera point (x, y, z) with z > 0 projects to
// u = fx * x / z + cx, v = fy * y / z + cy.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Geometry>

#include "interfaces/messages.h"

namespace h2r::render {

struct Camera {
  Pose pose;                    // camera frame in the world
  CameraIntrinsics intrinsics;  // pixels; width and height are the image size
};

// Points closer to the camera than this (metres, along the optical axis) do not project.
inline constexpr double kMinProjectDepth = 1e-3;

// Square-pixel intrinsics with the principal point at the image centre and the given
// horizontal field of view (radians, in (0, pi)).
CameraIntrinsics IntrinsicsFromFov(int width, int height, double horizontal_fov_rad);

// A camera at `eye` looking at `target` with the image's up direction as close as possible to
// world +z (`eye` and `target` must differ and not be vertically aligned).
Camera LookAt(const Vec3& eye, const Vec3& target, const CameraIntrinsics& intrinsics);

// The robot's camera: fixed to the robot's station on its right-hand side (at (0.55, -0.70,
// 1.95); the arm's base sits at (0, 0, 0.75)), looking down across the workspace x in
// [0.30, 0.75], y in [-0.40, 0.40] on the table top, so that the arm does not stand between it
// and the objects. The robot's base is on the left of the image, the person on the right. The
// mounting carries a small jitter drawn from `seed` (up to 5 mm, up to 0.5 degree), so a data
// set sees slightly different views. Its field of view does not depend on the size: an 8 cm
// object anywhere in the workspace covers at least 12 x 12 pixels at 320 x 240.
Camera RobotCamera(Scenario scenario, uint64_t seed, int width = 320, int height = 240);

// The person's view: just in front of the eyes of an adult seated across the table (at
// x = 1.0, z = 1.3), looking at the workspace and the robot, with a wide (100 degree) view;
// slightly jittered by `seed`.
Camera ObserverCamera(Scenario scenario, uint64_t seed, int width = 640, int height = 480);

// Rigid transform from camera coordinates to world coordinates.
Eigen::Isometry3d WorldFromCamera(const Camera& camera);
Eigen::Isometry3d WorldFromPose(const Pose& pose);
Pose PoseFromIsometry(const Eigen::Isometry3d& transform);

// Pixel coordinates (u, v) of `world_point`; nullopt when it lies less than kMinProjectDepth in
// front of the camera. The point may project outside the image.
std::optional<Eigen::Vector2d> Project(const Camera& camera, const Vec3& world_point);
std::optional<Eigen::Vector2d> Project(const Camera& camera, const Eigen::Vector3d& world_point);

// An axis-aligned rectangle in pixel coordinates, [u_min, u_max) x [v_min, v_max).
struct PixelBox {
  double u_min = 0, v_min = 0, u_max = 0, v_max = 0;
  double width() const { return u_max - u_min; }
  double height() const { return v_max - v_min; }
  double area() const { return width() * height(); }
};

// The eight corners (world frame) of the box of full size `extents` centred on `pose`.
std::vector<Eigen::Vector3d> BoxCorners(const Pose& pose, const Vec3& extents);

// The image of a box (full size `extents`, centred on `pose`; ObjectInfo and PlaceInfo use this
// convention): the bounding rectangle of its projected corners, clipped to the image. nullopt
// when a corner lies behind the near limit or the rectangle misses the image entirely.
std::optional<PixelBox> ProjectedBox(const Camera& camera, const Pose& pose, const Vec3& extents);

// The exact silhouette of that box: the convex hull of its eight projected corners,
// counter-clockwise in the (u, v) plane taken as x-y (clockwise as seen on screen, where v points
// down), not clipped to the image.
// Empty when a corner lies behind the near limit.
std::vector<Eigen::Vector2d> ProjectedHull(const Camera& camera, const Pose& pose,
                                           const Vec3& extents);

// Convex hull of 2-D points (Andrew's monotone chain); collinear points dropped.
std::vector<Eigen::Vector2d> ConvexHull(std::vector<Eigen::Vector2d> points);

// True when `p` lies inside or on the convex polygon `hull` (as returned by ConvexHull).
bool InsideConvex(const std::vector<Eigen::Vector2d>& hull, const Eigen::Vector2d& p);

}  // namespace h2r::render
