// Headless rendering of a WorldState: colour and per-pixel segmentation labels, through EGL and
// desktop OpenGL 3.3 core into an off-screen framebuffer, with meshes read by assimp (each file
// read and uploaded once), Blinn-Phong shading and a shadow map from the key light (so an object
// resting on the table and one hovering above it look different).
//
// Use from one thread at a time; the thread that calls Render gets the context made current.
// Rendering the same WorldState with the same camera and lighting twice gives identical bytes.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "interfaces/messages.h"
#include "sim/render/camera.h"
#include "sim/render/egl_context.h"

namespace h2r::render {

// One rendered image.
struct Frame {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;      // (height, width, 3) RGB8, row-major, top row first
  std::vector<uint16_t> labels;  // (height, width) BodyState.label per pixel, 0 for background
  Camera camera;                 // the camera it was taken with
  // Bodies that could not be drawn ("body 'cup_1': meshes/cup.obj: no such file") and, when the
  // frame is empty (width 0), why nothing was rendered. Empty when all went well.
  std::vector<std::string> problems;

  bool empty() const { return width == 0 || height == 0; }
};

// Light of the scene: a key light that casts the shadows, an unshadowed fill light, and a
// hemisphere ambient (sky above, ground below). Colours are linear RGB.
struct SceneLighting {
  std::array<float, 3> key_direction{-0.35f, 0.45f, 0.82f};  // unit, from the scene to the light
  std::array<float, 3> key_color{0.85f, 0.83f, 0.78f};
  std::array<float, 3> fill_direction{0.6f, -0.5f, 0.62f};
  std::array<float, 3> fill_color{0.18f, 0.19f, 0.21f};
  std::array<float, 3> sky_ambient{0.26f, 0.27f, 0.30f};
  std::array<float, 3> ground_ambient{0.12f, 0.11f, 0.10f};
  std::array<float, 3> background{0.78f, 0.80f, 0.83f};  // what shows where no body is
  // The world box (metres) in which surfaces receive shadows; casters between it and the light
  // cast whether inside or not. The default covers the table top and what stands on it.
  std::array<float, 3> shadow_min{-0.35f, -0.65f, 0.70f};
  std::array<float, 3> shadow_max{1.30f, 0.65f, 1.60f};
};

// The lighting of the scene for an episode seed: the defaults above with the key light turned a
// little (up to about 20 degrees), its brightness and colour temperature varied by a few percent
// and the ambient by a little more, all drawn from `seed`. Same seed, same lighting.
SceneLighting LightingFor(Scenario scenario, uint64_t seed);

struct RendererOptions {
  int width = 320;          // size of a frame whose camera gives no size of its own
  int height = 240;
  std::string asset_dir;    // meshes are read from <asset_dir>/meshes/<BodyState.mesh>
  int shadow_map_size = 256;  // texels on a side of the key light's depth map (about 6 mm each)
  // Skip triangles facing away from the camera. Closed meshes wound inside out are turned
  // right when read (by the sign of their volume); turn this off only for meshes of open
  // surfaces that must be seen from both sides.
  bool cull_back_faces = true;
  EglOptions egl;
};

class Renderer final {
 public:
  // A renderer for frames of width x height. An empty asset_dir falls back on $H2R_ASSET_DIR.
  // nullptr, with the reason in *error (which EGL/GL step failed, or which argument is bad),
  // when no context can be made or the sizes are out of range.
  static std::unique_ptr<Renderer> Create(int width, int height, std::string asset_dir,
                                          std::string* error);
  static std::unique_ptr<Renderer> Create(const RendererOptions& options, std::string* error);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Draws every body of `world` as seen by `camera`, lit by LightingFor(world.scenario,
  // world.seed). The frame has the camera's size (intrinsics.width x height) where it gives one,
  // else the renderer's. Bodies that cannot be drawn are skipped and named in Frame::problems.
  Frame Render(const WorldState& world, const Camera& camera);
  Frame Render(const WorldState& world, const Camera& camera, const SceneLighting& lighting);
  // The same into an existing frame, reusing its buffers (for loops that render many frames).
  void RenderInto(const WorldState& world, const Camera& camera, const SceneLighting& lighting,
                  Frame* frame);

  const std::string& asset_dir() const { return asset_dir_; }
  // The OpenGL renderer string, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)".
  const std::string& gl_renderer() const { return egl_->gl_renderer(); }
  const std::string& egl_platform() const { return egl_->platform(); }
  // Mesh files read so far (each one is read and uploaded once).
  size_t cached_meshes() const;

 private:
  struct Gpu;  // GL objects: programs, meshes, framebuffers
  Renderer() = default;

  std::unique_ptr<EglContext> egl_;
  std::unique_ptr<Gpu> gpu_;
  std::string asset_dir_;
  int width_ = 0, height_ = 0;
  bool cull_back_faces_ = true;
};

// Encodes a frame's colour as an image file in memory: ".png" or ".jpg" (quality 0..100,
// JPEG only). Empty on failure (an empty frame or an unknown extension).
std::vector<uint8_t> EncodeImage(const Frame& frame, const std::string& extension,
                                 int jpeg_quality = 90);
// Writes the frame's colour to `path` (format from the extension). False with *error on failure.
bool WriteImage(const Frame& frame, const std::string& path, std::string* error);
// The label image as a colour picture (each label its own hue, background black), for looking at.
Frame ColorizeLabels(const Frame& frame);

}  // namespace h2r::render
