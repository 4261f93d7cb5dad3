#include "sim/render/camera.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <random>

namespace h2r::render {
namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Vector3d ToEigen(const Vec3& v) { return {v.x, v.y, v.z}; }
Vec3 ToVec3(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

// Rotates the camera about its own axes by small angles (radians) and shifts it (metres, world).
Camera Jitter(Camera camera, uint64_t seed, uint64_t stream, double max_shift_m,
              double max_angle_rad) {
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ULL + stream);
  std::uniform_real_distribution<double> shift(-max_shift_m, max_shift_m);
  std::uniform_real_distribution<double> angle(-max_angle_rad, max_angle_rad);
  const double dx = shift(rng), dy = shift(rng), dz = shift(rng);
  const double yaw = angle(rng), pitch = angle(rng), roll = angle(rng);
  Eigen::Isometry3d world_from_camera = WorldFromCamera(camera);
  // Camera axes: x right, y down, z forward; yaw turns about y, pitch about x, roll about z.
  const Eigen::Matrix3d turn = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()) *
                                Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()) *
                                Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()))
                                   .toRotationMatrix();
  world_from_camera.linear() = world_from_camera.linear() * turn;
  world_from_camera.translation() += Eigen::Vector3d(dx, dy, dz);
  camera.pose = PoseFromIsometry(world_from_camera);
  return camera;
}

}  // namespace

CameraIntrinsics IntrinsicsFromFov(int width, int height, double horizontal_fov_rad) {
  assert(width > 0 && height > 0 && horizontal_fov_rad > 0 && horizontal_fov_rad < kPi);
  CameraIntrinsics k;
  k.width = static_cast<uint32_t>(width);
  k.height = static_cast<uint32_t>(height);
  k.fx = 0.5 * width / std::tan(0.5 * horizontal_fov_rad);
  k.fy = k.fx;
  k.cx = 0.5 * width;
  k.cy = 0.5 * height;
  return k;
}

Camera LookAt(const Vec3& eye, const Vec3& target, const CameraIntrinsics& intrinsics) {
  const Eigen::Vector3d e = ToEigen(eye);
  const Eigen::Vector3d forward = (ToEigen(target) - e).normalized();
  Eigen::Vector3d right = forward.cross(Eigen::Vector3d::UnitZ());
  assert(right.norm() > 1e-9 && "LookAt: view direction is vertical");
  right.normalize();
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Isometry3d world_from_camera = Eigen::Isometry3d::Identity();
  world_from_camera.linear().col(0) = right;
  world_from_camera.linear().col(1) = down;
  world_from_camera.linear().col(2) = forward;
  world_from_camera.translation() = e;
  return Camera{PoseFromIsometry(world_from_camera), intrinsics};
}

Camera RobotCamera(Scenario scenario, uint64_t seed, int width, int height) {
  // On a bracket of the robot's station at its right-hand side, 1.2 m above the table, looking
  // across the workspace. Behind the base the arm's own links (held out over the table from
  // the start) hide about 40% of the objects' pixels; from here under 2%. With a 51 degree
  // horizontal field of view the workspace, with a margin for the jitter, fills the frame, and
  // a flat 8 cm gear at the far side still spans about 15 pixels at 320 x 240.
  (void)scenario;  // both scenarios share the table and the workspace
  constexpr double kFovDeg = 51.0;
  Camera camera = LookAt({0.55, -0.70, 1.95}, {0.52, 0.0, 0.75},
                         IntrinsicsFromFov(width, height, kFovDeg * kPi / 180.0));
  return Jitter(camera, seed, /*stream=*/1, 0.005, 0.5 * kPi / 180.0);
}

Camera ObserverCamera(Scenario scenario, uint64_t seed, int width, int height) {
  // Just in front of the eyes of a person seated at x = 1.1, with the wide view of a person:
  // the whole workspace, the robot's base and the arm above it are in the frame.
  (void)scenario;
  constexpr double kFovDeg = 100.0;
  Camera camera = LookAt({1.00, 0.0, 1.30}, {0.30, 0.0, 0.80},
                         IntrinsicsFromFov(width, height, kFovDeg * kPi / 180.0));
  return Jitter(camera, seed, /*stream=*/2, 0.02, 2.0 * kPi / 180.0);
}

Eigen::Isometry3d WorldFromPose(const Pose& pose) {
  Eigen::Quaterniond q(pose.orientation.w, pose.orientation.x, pose.orientation.y,
                       pose.orientation.z);
  if (q.norm() < 1e-12) q = Eigen::Quaterniond::Identity();
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = q.normalized().toRotationMatrix();
  t.translation() = ToEigen(pose.position);
  return t;
}

Eigen::Isometry3d WorldFromCamera(const Camera& camera) { return WorldFromPose(camera.pose); }

Pose PoseFromIsometry(const Eigen::Isometry3d& transform) {
  const Eigen::Quaterniond q(transform.linear());
  Pose pose;
  pose.position = ToVec3(transform.translation());
  pose.orientation = {q.w(), q.x(), q.y(), q.z()};
  return pose;
}

std::optional<Eigen::Vector2d> Project(const Camera& camera, const Eigen::Vector3d& world_point) {
  const Eigen::Vector3d c = WorldFromCamera(camera).inverse() * world_point;
  if (c.z() < kMinProjectDepth) return std::nullopt;
  const CameraIntrinsics& k = camera.intrinsics;
  return Eigen::Vector2d(k.fx * c.x() / c.z() + k.cx, k.fy * c.y() / c.z() + k.cy);
}

std::optional<Eigen::Vector2d> Project(const Camera& camera, const Vec3& world_point) {
  return Project(camera, ToEigen(world_point));
}

std::vector<Eigen::Vector3d> BoxCorners(const Pose& pose, const Vec3& extents) {
  const Eigen::Isometry3d world_from_box = WorldFromPose(pose);
  const Eigen::Vector3d half = 0.5 * ToEigen(extents);
  std::vector<Eigen::Vector3d> corners;
  corners.reserve(8);
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d sign((i & 1) ? 1 : -1, (i & 2) ? 1 : -1, (i & 4) ? 1 : -1);
    corners.push_back(world_from_box * half.cwiseProduct(sign));
  }
  return corners;
}

std::optional<PixelBox> ProjectedBox(const Camera& camera, const Pose& pose, const Vec3& extents) {
  PixelBox box{1e300, 1e300, -1e300, -1e300};
  for (const Eigen::Vector3d& corner : BoxCorners(pose, extents)) {
    const std::optional<Eigen::Vector2d> uv = Project(camera, corner);
    if (!uv) return std::nullopt;
    box.u_min = std::min(box.u_min, uv->x());
    box.v_min = std::min(box.v_min, uv->y());
    box.u_max = std::max(box.u_max, uv->x());
    box.v_max = std::max(box.v_max, uv->y());
  }
  // Clip to the image.
  const double w = camera.intrinsics.width, h = camera.intrinsics.height;
  box.u_min = std::clamp(box.u_min, 0.0, w);
  box.u_max = std::clamp(box.u_max, 0.0, w);
  box.v_min = std::clamp(box.v_min, 0.0, h);
  box.v_max = std::clamp(box.v_max, 0.0, h);
  if (box.width() <= 0 || box.height() <= 0) return std::nullopt;
  return box;
}

std::vector<Eigen::Vector2d> ProjectedHull(const Camera& camera, const Pose& pose,
                                           const Vec3& extents) {
  std::vector<Eigen::Vector2d> points;
  for (const Eigen::Vector3d& corner : BoxCorners(pose, extents)) {
    const std::optional<Eigen::Vector2d> uv = Project(camera, corner);
    if (!uv) return {};
    points.push_back(*uv);
  }
  return ConvexHull(std::move(points));
}

std::vector<Eigen::Vector2d> ConvexHull(std::vector<Eigen::Vector2d> points) {
  std::sort(points.begin(), points.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  points.erase(std::unique(points.begin(), points.end()), points.end());
  if (points.size() < 3) return points;
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  std::vector<Eigen::Vector2d> hull(2 * points.size());
  size_t k = 0;
  // Lower chain, then upper chain.
  for (const Eigen::Vector2d& p : points) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], p) <= 0) --k;
    hull[k++] = p;
  }
  for (size_t i = points.size() - 1, lower = k + 1; i-- > 0;) {
    while (k >= lower && cross(hull[k - 2], hull[k - 1], points[i]) <= 0) --k;
    hull[k++] = points[i];
  }
  hull.resize(k - 1);
  return hull;
}

bool InsideConvex(const std::vector<Eigen::Vector2d>& hull, const Eigen::Vector2d& p) {
  if (hull.size() < 3) return false;
  for (size_t i = 0; i < hull.size(); ++i) {
    const Eigen::Vector2d& a = hull[i];
    const Eigen::Vector2d& b = hull[(i + 1) % hull.size()];
    if ((b.x() - a.x()) * (p.y() - a.y()) - (b.y() - a.y()) * (p.x() - a.x()) < 0) return false;
  }
  return true;
}

}  // namespace h2r::render
