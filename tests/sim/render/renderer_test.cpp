#include "sim/render/renderer.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <map>
#include <sstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "sim/render/mesh.h"
#include "tests/sim/render/fixtures.h"

namespace h2r::render {
namespace {

using testing::Body;
using testing::Table;
using testing::TempAssets;

constexpr double kPi = 3.14159265358979323846;

Quat AxisAngle(double ax, double ay, double az, double angle) {
  const Eigen::Quaterniond q(Eigen::AngleAxisd(angle, Eigen::Vector3d(ax, ay, az).normalized()));
  return {q.w(), q.x(), q.y(), q.z()};
}

class RendererTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string error;
    renderer_ = Renderer::Create(320, 240, assets_.dir(), &error);
    ASSERT_NE(renderer_, nullptr) << error;
  }
  TempAssets assets_{"h2r-render-test"};
  std::unique_ptr<Renderer> renderer_;
};

// Pixels of `frame` carrying `label`.
int CountLabel(const Frame& frame, uint16_t label) {
  return static_cast<int>(std::count(frame.labels.begin(), frame.labels.end(), label));
}

// Bounding rectangle (in whole pixels) of the pixels carrying `label`; width 0 when none.
PixelBox LabelBox(const Frame& frame, uint16_t label) {
  PixelBox box{1e9, 1e9, -1e9, -1e9};
  bool any = false;
  for (int v = 0; v < frame.height; ++v) {
    for (int u = 0; u < frame.width; ++u) {
      if (frame.labels[static_cast<size_t>(v) * frame.width + u] != label) continue;
      any = true;
      box.u_min = std::min<double>(box.u_min, u);
      box.v_min = std::min<double>(box.v_min, v);
      box.u_max = std::max<double>(box.u_max, u + 1);
      box.v_max = std::max<double>(box.v_max, v + 1);
    }
  }
  return any ? box : PixelBox{};
}

double Luminance(const Frame& frame, size_t pixel) {
  return 0.299 * frame.rgb[3 * pixel] + 0.587 * frame.rgb[3 * pixel + 1] +
         0.114 * frame.rgb[3 * pixel + 2];
}

// Boxes of several sizes and orientations on the table, none hiding another: the label mask of
// each must match the exact silhouette of the box (the convex hull of its projected corners,
// sampled at pixel centres as the rasteriser does) with IoU >= 0.9.
TEST_F(RendererTest, SegmentationMatchesProjectedSilhouettes) {
  struct Spec { Vec3 size, center; Quat q; };
  const std::vector<Spec> specs = {
      {{0.08, 0.08, 0.09}, {0.30, 0.30, 0.795}, {}},
      {{0.10, 0.05, 0.04}, {0.42, -0.28, 0.77}, AxisAngle(0, 0, 1, 0.6)},
      {{0.06, 0.06, 0.06}, {0.52, 0.25, 0.78}, AxisAngle(1, 1, 0, 0.5)},
      {{0.12, 0.08, 0.03}, {0.62, -0.30, 0.765}, AxisAngle(0, 0, 1, -0.9)},
      {{0.05, 0.05, 0.15}, {0.74, 0.10, 0.825}, AxisAngle(0, 0, 1, 0.3)},
      {{0.07, 0.07, 0.07}, {0.50, -0.05, 1.00}, AxisAngle(1, 0.3, 0.2, 1.1)},  // in the air
  };
  WorldState world;
  world.seed = 3;
  world.bodies.push_back(Table(1));
  for (size_t i = 0; i < specs.size(); ++i) {
    world.bodies.push_back(Body("box" + std::to_string(i), "cube.obj", specs[i].size,
                                specs[i].center, static_cast<uint16_t>(10 + i),
                                {0.3f, 0.6f, 0.8f, 1.0f}, specs[i].q));
  }
  for (uint64_t camera_seed : {0, 1, 2}) {
    const Camera camera = RobotCamera(Scenario::kKitchen, camera_seed);
    const Frame frame = renderer_->Render(world, camera);
    ASSERT_FALSE(frame.empty());
    ASSERT_TRUE(frame.problems.empty()) << frame.problems.front();
    ASSERT_EQ(frame.labels.size(), 320u * 240u);
    std::vector<std::vector<Eigen::Vector2d>> hulls;
    for (size_t i = 0; i < specs.size(); ++i) {
      hulls.push_back(ProjectedHull(camera, world.bodies[i + 1].pose, specs[i].size));
      ASSERT_GE(hulls.back().size(), 4u);
    }
    for (size_t i = 0; i < specs.size(); ++i) {
      const auto label = static_cast<uint16_t>(10 + i);
      const std::vector<Eigen::Vector2d>& hull = hulls[i];
      int both = 0, either = 0, in_hull = 0;
      for (int v = 0; v < frame.height; ++v) {
        for (int u = 0; u < frame.width; ++u) {
          const bool in_mask = frame.labels[static_cast<size_t>(v) * frame.width + u] == label;
          const bool inside = InsideConvex(hull, {u + 0.5, v + 0.5});
          for (size_t j = 0; j < hulls.size(); ++j) {  // the layout keeps the boxes apart
            ASSERT_FALSE(inside && j != i && InsideConvex(hulls[j], {u + 0.5, v + 0.5}))
                << "boxes " << i << " and " << j << " overlap in the image";
          }
          both += in_mask && inside;
          either += in_mask || inside;
          in_hull += inside;
        }
      }
      ASSERT_GT(in_hull, 100) << "box " << i << " too small to judge";
      const double iou = static_cast<double>(both) / either;
      EXPECT_GE(iou, 0.9) << "box " << i << " camera seed " << camera_seed;
    }
  }
}

TEST_F(RendererTest, SameWorldGivesIdenticalBytes) {
  WorldState world;
  world.seed = 11;
  world.bodies.push_back(Table(1));
  world.bodies.push_back(Body("cup", "cylinder.obj", {0.08, 0.08, 0.09}, {0.5, 0.1, 0.795}, 5));
  world.bodies.push_back(
      Body("gear", "cylinder.obj", {0.09, 0.09, 0.02}, {0.4, -0.2, 0.76}, 6, {0.8f, 0.8f, 0.1f, 1}));
  const Camera camera = RobotCamera(Scenario::kKitchen, 11);
  const Frame a = renderer_->Render(world, camera);
  const Frame b = renderer_->Render(world, camera);
  ASSERT_FALSE(a.empty());
  EXPECT_EQ(a.rgb, b.rgb);
  EXPECT_EQ(a.labels, b.labels);
  // A second renderer in the same process gives the same bytes too.
  std::string error;
  auto other = Renderer::Create(320, 240, assets_.dir(), &error);
  ASSERT_NE(other, nullptr) << error;
  const Frame c = other->Render(world, camera);
  EXPECT_EQ(a.rgb, c.rgb);
  EXPECT_EQ(a.labels, c.labels);
  // Something moved: different bytes.
  world.bodies[1].pose.position.x += 0.01;
  EXPECT_NE(renderer_->Render(world, camera).rgb, a.rgb);
  EXPECT_EQ(renderer_->cached_meshes(), 2u);
}

// An 8 cm cup and a flat 8 cm gear at the corners and the middle of the workspace are fully in
// the robot's 320 x 240 image and cover at least 12 x 12 pixels there.
TEST_F(RendererTest, TaskObjectsCoverTwelvePixelsWhenRendered) {
  for (Scenario scenario : {Scenario::kKitchen, Scenario::kFactory}) {
    for (uint64_t seed = 0; seed < 4; ++seed) {
      WorldState world;
      world.scenario = scenario;
      world.seed = seed;
      world.bodies.push_back(Table(1));
      uint16_t label = 10;
      for (double x : {0.30, 0.525, 0.75}) {
        for (double y : {-0.40, 0.0, 0.40}) {
          const bool cup = (label % 2) == 0;
          const double height = cup ? 0.09 : 0.015;
          world.bodies.push_back(Body("object", "cylinder.obj", {0.08, 0.08, height},
                                      {x, y, 0.75 + height / 2}, label++));
        }
      }
      const Frame frame = renderer_->Render(world, RobotCamera(scenario, seed, 320, 240));
      ASSERT_FALSE(frame.empty());
      for (uint16_t l = 10; l < label; ++l) {
        const PixelBox box = LabelBox(frame, l);
        EXPECT_GE(box.width(), 12.0) << "label " << l << " seed " << seed;
        EXPECT_GE(box.height(), 12.0) << "label " << l << " seed " << seed;
        EXPECT_GT(box.u_min, 0.0) << "label " << l << " touches the left edge";
        EXPECT_GT(box.v_min, 0.0) << "label " << l << " touches the top edge";
        EXPECT_LT(box.u_max, 320.0) << "label " << l << " touches the right edge";
        EXPECT_LT(box.v_max, 240.0) << "label " << l << " touches the bottom edge";
      }
    }
  }
}

// The contact cue: a cube resting on the table casts a shadow that touches it in the image; the
// same cube hovering 10 cm higher casts one that lies apart from it.
TEST_F(RendererTest, ShadowTellsRestingFromHovering) {
  // Key light from the robot's left (+y), 45 degrees up: shadows fall to the right in the image,
  // while lifting the cube moves its image up.
  SceneLighting lighting;
  lighting.key_direction = {0.0f, 0.70710678f, 0.70710678f};
  const Camera camera = RobotCamera(Scenario::kKitchen, 0);
  WorldState empty;
  empty.bodies.push_back(Table(1));
  const Frame bare = renderer_->Render(empty, camera, lighting);
  struct Result { int shadowed = 0; double nearest = 1e9; };
  const auto measure = [&](double lift) {
    WorldState world = empty;
    world.bodies.push_back(
        Body("cube", "cube.obj", {0.06, 0.06, 0.06}, {0.5, 0.0, 0.78 + lift}, 7));
    const Frame frame = renderer_->Render(world, camera, lighting);
    std::vector<Eigen::Vector2d> cube_pixels;
    for (int v = 0; v < frame.height; ++v) {
      for (int u = 0; u < frame.width; ++u) {
        if (frame.labels[static_cast<size_t>(v) * frame.width + u] == 7) cube_pixels.push_back({u, v});
      }
    }
    Result r;
    for (int v = 0; v < frame.height; ++v) {
      for (int u = 0; u < frame.width; ++u) {
        const size_t i = static_cast<size_t>(v) * frame.width + u;
        if (frame.labels[i] != 1 || Luminance(frame, i) > 0.8 * Luminance(bare, i)) continue;
        ++r.shadowed;  // table pixel at least 20% darker than without the cube
        for (const Eigen::Vector2d& c : cube_pixels) {
          r.nearest = std::min(r.nearest, (c - Eigen::Vector2d(u, v)).norm());
        }
      }
    }
    return r;
  };
  const Result resting = measure(0.0);
  const Result hovering = measure(0.10);
  EXPECT_GT(resting.shadowed, 20);
  EXPECT_GT(hovering.shadowed, 20);
  EXPECT_LE(resting.nearest, 1.5);
  EXPECT_GE(hovering.nearest, 5.0);
}

TEST_F(RendererTest, LightingVariesWithTheSeedButLabelsDoNot) {
  const SceneLighting a = LightingFor(Scenario::kKitchen, 1);
  const SceneLighting b = LightingFor(Scenario::kKitchen, 1);
  const SceneLighting c = LightingFor(Scenario::kKitchen, 2);
  EXPECT_EQ(a.key_direction, b.key_direction);
  EXPECT_EQ(a.key_color, b.key_color);
  EXPECT_NE(a.key_direction, c.key_direction);
  const Eigen::Vector3f d(a.key_direction[0], a.key_direction[1], a.key_direction[2]);
  EXPECT_NEAR(d.norm(), 1.0f, 1e-5f);
  EXPECT_GT(d.z(), 0.3f);
  WorldState world;
  world.bodies.push_back(Table(1));
  world.bodies.push_back(Body("cup", "cylinder.obj", {0.08, 0.08, 0.09}, {0.5, 0.1, 0.795}, 5));
  const Camera camera = RobotCamera(Scenario::kKitchen, 0);
  world.seed = 1;
  const Frame f1 = renderer_->Render(world, camera);
  world.seed = 2;
  const Frame f2 = renderer_->Render(world, camera);
  EXPECT_NE(f1.rgb, f2.rgb);
  EXPECT_EQ(f1.labels, f2.labels);
}

// Rows come out top first: a body high above the table appears above one on the table, and one
// further from the robot's base (+x) appears further right in the robot's image, as
// Project() says (the camera stands at the robot's right, looking across the table).
TEST_F(RendererTest, ImageIsUprightAndNotMirrored) {
  WorldState world;
  world.bodies.push_back(Body("low", "cube.obj", {0.06, 0.06, 0.06}, {0.5, 0.0, 0.78}, 2));
  world.bodies.push_back(Body("high", "cube.obj", {0.06, 0.06, 0.06}, {0.5, 0.0, 1.00}, 3));
  world.bodies.push_back(Body("far", "cube.obj", {0.06, 0.06, 0.06}, {0.7, 0.0, 0.78}, 4));
  const Camera camera = RobotCamera(Scenario::kKitchen, 0);
  const Frame frame = renderer_->Render(world, camera);
  const PixelBox low = LabelBox(frame, 2), high = LabelBox(frame, 3), far = LabelBox(frame, 4);
  ASSERT_GT(low.area(), 0);
  ASSERT_GT(high.area(), 0);
  ASSERT_GT(far.area(), 0);
  EXPECT_LT(high.v_max, low.v_min + 1);
  EXPECT_GT(far.u_min, low.u_max);
  // The same sense as the projection.
  EXPECT_GT(Project(camera, Vec3{0.7, 0.0, 0.78})->x(), Project(camera, Vec3{0.5, 0.0, 0.78})->x());
}

TEST_F(RendererTest, InsideOutMeshRendersLikeTheRightOne) {
  // The cube with every face wound the other way round.
  {
    std::ifstream in(assets_.mesh_dir() / "cube.obj");
    std::ofstream out(assets_.mesh_dir() / "cube_inside_out.obj");
    std::string line;
    while (std::getline(in, line)) {
      if (line.rfind("f ", 0) == 0) {
        std::istringstream fields(line.substr(2));
        std::vector<std::string> ids;
        for (std::string id; fields >> id;) ids.push_back(id);
        std::reverse(ids.begin(), ids.end());
        line = "f";
        for (const std::string& id : ids) line += " " + id;
      }
      out << line << "\n";
    }
  }
  WorldState world;
  world.bodies.push_back(Table(1));
  world.bodies.push_back(Body("cube", "cube.obj", {0.1, 0.1, 0.1}, {0.5, 0.0, 0.80}, 4));
  const Camera camera = RobotCamera(Scenario::kKitchen, 0);
  const Frame right = renderer_->Render(world, camera);
  world.bodies[1].mesh = "cube_inside_out.obj";
  const Frame flipped = renderer_->Render(world, camera);
  ASSERT_TRUE(flipped.problems.empty());
  EXPECT_EQ(right.labels, flipped.labels);
  EXPECT_EQ(right.rgb, flipped.rgb);
}

// Writes an OBJ of two unit cubes (edge 1), one centred on the origin and one on `offset`.
void WriteTwoCubes(const std::filesystem::path& path, const Eigen::Vector3d& offset) {
  std::ofstream out(path);
  out << std::setprecision(10);
  for (int c = 0; c < 2; ++c) {
    const Eigen::Vector3d o = c == 0 ? Eigen::Vector3d::Zero() : offset;
    for (int i = 0; i < 8; ++i) {
      out << "v " << o.x() + ((i & 1) ? 0.5 : -0.5) << " " << o.y() + ((i & 2) ? 0.5 : -0.5)
          << " " << o.z() + ((i & 4) ? 0.5 : -0.5) << "\n";
    }
  }
  for (int c = 0; c < 2; ++c) {
    const int b = 8 * c;
    const int faces[6][4] = {{1, 3, 4, 2}, {5, 6, 8, 7}, {1, 2, 6, 5},
                             {3, 7, 8, 4}, {1, 5, 7, 3}, {2, 4, 8, 6}};
    for (const auto& f : faces) {
      out << "f " << b + f[0] << " " << b + f[1] << " " << b + f[2] << " " << b + f[3] << "\n";
    }
  }
}

TEST(MeshChunksTest, ChunksCoverEachPartInOrderWithTheirBounds) {
  TempAssets assets("h2r-chunk-test");
  WriteTwoCubes(assets.mesh_dir() / "two.obj", {10, 0, 0});
  std::string error;
  std::optional<MeshData> mesh = LoadMesh((assets.mesh_dir() / "two.obj").string(), &error);
  ASSERT_TRUE(mesh) << error;
  ASSERT_EQ(mesh->parts.size(), 1u);
  const auto check_cover = [&](const MeshPart& part) {
    uint32_t next = part.first_index;
    for (const MeshChunk& c : part.chunks) {
      EXPECT_EQ(c.first_index, next);
      EXPECT_EQ(c.index_count % 3, 0u);
      EXPECT_GT(c.index_count, 0u);
      for (uint32_t i = c.first_index; i < c.first_index + c.index_count; ++i) {
        const float* p = &mesh->vertices[6 * static_cast<size_t>(mesh->indices[i])];
        for (int k = 0; k < 3; ++k) {
          EXPECT_GE(p[k], c.min[k]);
          EXPECT_LE(p[k], c.max[k]);
        }
      }
      next += c.index_count;
    }
    EXPECT_EQ(next, part.first_index + part.index_count);
  };
  // By default the two small cubes (12 triangles each) share one chunk...
  check_cover(mesh->parts[0]);
  EXPECT_EQ(mesh->parts[0].chunks.size(), 1u);
  // ...split where one piece ends when chunks may be small, and at max_triangles.
  SplitIntoChunks(&*mesh, 1, 1024);
  check_cover(mesh->parts[0]);
  ASSERT_EQ(mesh->parts[0].chunks.size(), 2u);
  EXPECT_NEAR(mesh->parts[0].chunks[0].max[0], 0.5f, 1e-6f);
  EXPECT_NEAR(mesh->parts[0].chunks[1].min[0], 9.5f, 1e-6f);
  SplitIntoChunks(&*mesh, 1, 5);
  check_cover(mesh->parts[0]);
  EXPECT_EQ(mesh->parts[0].chunks.size(), 6u);  // 12 = 5 + 5 + 2 per cube
}

// Pieces of a mesh outside the view are skipped: that changes no pixel, and a piece that
// reaches into the image from outside it is still drawn.
TEST_F(RendererTest, SkippingPiecesOutsideTheViewChangesNoPixel) {
  const Camera camera = LookAt({0.5, -0.6, 1.7}, {0.5, 0.0, 0.75}, IntrinsicsFromFov(320, 240, 1.0));
  // Where the ray through the left edge of the image (row 120) meets z = 0.80.
  const Eigen::Isometry3d world_from_camera = WorldFromCamera(camera);
  const CameraIntrinsics& k = camera.intrinsics;
  const Eigen::Vector3d ray =
      world_from_camera.linear() * Eigen::Vector3d((0.0 - k.cx) / k.fx, (120.0 - k.cy) / k.fy, 1);
  const Eigen::Vector3d eye = world_from_camera.translation();
  const Eigen::Vector3d edge = eye + ray * ((0.80 - eye.z()) / ray.z());
  const Eigen::Vector3d centre(0.5, 0.0, 0.80);
  constexpr double kSize = 0.1;
  WriteTwoCubes(assets_.mesh_dir() / "edge_pair.obj", (edge - centre) / kSize);
  WriteTwoCubes(assets_.mesh_dir() / "far_pair.obj", {1000, 0, 0});
  const Rgba color{0.3f, 0.6f, 0.2f, 1.0f};
  WorldState separate, one_mesh, far_piece;
  for (WorldState* w : {&separate, &one_mesh, &far_piece}) w->bodies.push_back(Table(1));
  separate.bodies.push_back(Body("a", "cube.obj", {kSize, kSize, kSize},
                                 {centre.x(), centre.y(), centre.z()}, 4, color));
  separate.bodies.push_back(Body("b", "cube.obj", {kSize, kSize, kSize},
                                 {edge.x(), edge.y(), edge.z()}, 4, color));
  one_mesh.bodies.push_back(Body("ab", "edge_pair.obj", {kSize, kSize, kSize},
                                 {centre.x(), centre.y(), centre.z()}, 4, color));
  far_piece.bodies.push_back(Body("a", "far_pair.obj", {kSize, kSize, kSize},
                                  {centre.x(), centre.y(), centre.z()}, 4, color));
  const Frame a = renderer_->Render(separate, camera);
  const Frame b = renderer_->Render(one_mesh, camera);
  ASSERT_FALSE(a.empty());
  ASSERT_TRUE(b.problems.empty());
  // The second cube straddles the left edge: some of it is in column 0.
  int in_first_column = 0;
  for (int v = 0; v < a.height; ++v) in_first_column += a.labels[static_cast<size_t>(v) * a.width] == 4;
  EXPECT_GT(in_first_column, 3);
  EXPECT_EQ(a.labels, b.labels);
  EXPECT_EQ(a.rgb, b.rgb);
  // A piece far outside every view: the same pixels as the cube alone.
  separate.bodies.pop_back();
  const Frame alone = renderer_->Render(separate, camera);
  const Frame with_far = renderer_->Render(far_piece, camera);
  ASSERT_TRUE(with_far.problems.empty());
  EXPECT_EQ(alone.labels, with_far.labels);
  EXPECT_EQ(alone.rgb, with_far.rgb);
}

TEST_F(RendererTest, FrameTakesTheCameraSize) {
  WorldState world;
  world.bodies.push_back(Table(1));
  const Frame small = renderer_->Render(world, RobotCamera(Scenario::kKitchen, 0, 64, 48));
  EXPECT_EQ(small.width, 64);
  EXPECT_EQ(small.height, 48);
  EXPECT_EQ(small.rgb.size(), 64u * 48u * 3u);
  Camera sizeless = RobotCamera(Scenario::kKitchen, 0, 320, 240);
  sizeless.intrinsics.width = sizeless.intrinsics.height = 0;
  const Frame fallback = renderer_->Render(world, sizeless);
  EXPECT_EQ(fallback.width, 320);
  EXPECT_EQ(fallback.height, 240);
  Camera bad = sizeless;
  bad.intrinsics.fx = 0;
  const Frame none = renderer_->Render(world, bad);
  EXPECT_TRUE(none.empty());
  ASSERT_FALSE(none.problems.empty());
  EXPECT_NE(none.problems.front().find("fx"), std::string::npos);
}

TEST_F(RendererTest, BodiesThatCannotBeDrawnAreNamedAndTheRestDrawn) {
  std::ofstream(assets_.mesh_dir() / "broken.obj") << "v 0 0 0\nf 1 2 3 4\nthis is not obj\n";
  WorldState world;
  world.bodies.push_back(Table(1));
  world.bodies.push_back(Body("ghost", "missing.obj", {0.1, 0.1, 0.1}, {0.5, 0, 0.8}, 2));
  world.bodies.push_back(Body("escape", "../../etc/passwd", {0.1, 0.1, 0.1}, {0.5, 0, 0.8}, 3));
  world.bodies.push_back(Body("junk", "broken.obj", {0.1, 0.1, 0.1}, {0.5, 0, 0.8}, 4));
  world.bodies.push_back(Body("cup", "cylinder.obj", {0.08, 0.08, 0.09}, {0.5, 0.2, 0.795}, 5));
  for (int round = 0; round < 2; ++round) {  // the second time from the cache
    const Frame frame = renderer_->Render(world, RobotCamera(Scenario::kKitchen, 0));
    ASSERT_FALSE(frame.empty());
    ASSERT_EQ(frame.problems.size(), 3u);
    EXPECT_NE(frame.problems[0].find("ghost"), std::string::npos);
    EXPECT_NE(frame.problems[0].find("missing.obj"), std::string::npos);
    EXPECT_NE(frame.problems[1].find("leaves the mesh folder"), std::string::npos);
    EXPECT_NE(frame.problems[2].find("junk"), std::string::npos);
    EXPECT_GT(CountLabel(frame, 5), 50);
    EXPECT_GT(CountLabel(frame, 1), 1000);
    EXPECT_EQ(CountLabel(frame, 2) + CountLabel(frame, 3) + CountLabel(frame, 4), 0);
  }
}

TEST(RendererCreateTest, ReportsContextFailureInsteadOfCrashing) {
  TempAssets assets("h2r-render-create");
  RendererOptions options;
  options.asset_dir = assets.dir();
  options.egl.gl_major = 9;  // no driver offers OpenGL 9.9
  options.egl.gl_minor = 9;
  std::string error;
  EXPECT_EQ(Renderer::Create(options, &error), nullptr);
  EXPECT_NE(error.find("eglCreateContext"), std::string::npos) << error;
  EXPECT_NE(error.find("9.9"), std::string::npos) << error;
}

TEST(RendererCreateTest, ReportsBadArguments) {
  TempAssets assets("h2r-render-create");
  std::string error;
  EXPECT_EQ(Renderer::Create(0, 240, assets.dir(), &error), nullptr);
  EXPECT_NE(error.find("0x240"), std::string::npos) << error;
  EXPECT_EQ(Renderer::Create(320, 240, assets.dir() + "/nowhere", &error), nullptr);
  EXPECT_NE(error.find("nowhere"), std::string::npos) << error;
  EXPECT_EQ(Renderer::Create(1 << 20, 16, assets.dir(), &error), nullptr);
  EXPECT_NE(error.find("GL_MAX_RENDERBUFFER_SIZE"), std::string::npos) << error;
  // A null error pointer is allowed.
  EXPECT_EQ(Renderer::Create(-1, 240, assets.dir(), nullptr), nullptr);
}

TEST(RendererCreateTest, TwoRenderersLiveSideBySide) {
  TempAssets assets("h2r-render-create");
  std::string error;
  auto a = Renderer::Create(64, 48, assets.dir(), &error);
  ASSERT_NE(a, nullptr) << error;
  auto b = Renderer::Create(64, 48, assets.dir(), &error);
  ASSERT_NE(b, nullptr) << error;
  WorldState world;
  world.bodies.push_back(Table(1));
  const Camera camera = RobotCamera(Scenario::kKitchen, 0, 64, 48);
  const Frame fa = a->Render(world, camera);
  a.reset();  // the display stays up for b
  const Frame fb = b->Render(world, camera);
  ASSERT_FALSE(fb.empty()) << (fb.problems.empty() ? "" : fb.problems.front());
  EXPECT_EQ(fa.rgb, fb.rgb);
}

TEST_F(RendererTest, EncodesPngLosslesslyAndJpeg) {
  WorldState world;
  world.bodies.push_back(Table(1));
  world.bodies.push_back(Body("cup", "cylinder.obj", {0.08, 0.08, 0.09}, {0.5, 0.1, 0.795}, 5));
  const Frame frame = renderer_->Render(world, RobotCamera(Scenario::kKitchen, 0));
  const std::vector<uint8_t> png = EncodeImage(frame, ".png");
  ASSERT_GT(png.size(), 8u);
  const cv::Mat decoded = cv::imdecode(png, cv::IMREAD_COLOR);  // BGR
  ASSERT_EQ(decoded.cols, 320);
  ASSERT_EQ(decoded.rows, 240);
  for (int v = 0; v < 240; v += 37) {
    for (int u = 0; u < 320; u += 41) {
      const cv::Vec3b bgr = decoded.at<cv::Vec3b>(v, u);
      const size_t i = 3 * (static_cast<size_t>(v) * 320 + u);
      EXPECT_EQ(bgr[2], frame.rgb[i]);
      EXPECT_EQ(bgr[1], frame.rgb[i + 1]);
      EXPECT_EQ(bgr[0], frame.rgb[i + 2]);
    }
  }
  const std::vector<uint8_t> jpeg = EncodeImage(frame, ".jpg", 80);
  ASSERT_GT(jpeg.size(), 2u);
  EXPECT_EQ(jpeg[0], 0xFF);
  EXPECT_EQ(jpeg[1], 0xD8);
  EXPECT_TRUE(EncodeImage(frame, ".bmpx").empty());
  EXPECT_TRUE(EncodeImage(Frame{}, ".png").empty());
  std::string error;
  EXPECT_FALSE(WriteImage(frame, assets_.dir() + "/no/such/dir/x.png", &error));
  EXPECT_NE(error.find("cannot open"), std::string::npos);
  const Frame colored = ColorizeLabels(frame);
  EXPECT_EQ(colored.rgb.size(), frame.rgb.size());
}

}  // namespace
}  // namespace h2r::render
