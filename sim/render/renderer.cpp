#include "sim/render/renderer.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <random>

#include <Eigen/Geometry>

#include "sim/render/gl_objects.h"
#include "sim/render/mesh.h"

namespace h2r::render {
namespace {

using Matrix4f = Eigen::Matrix4f;
using Vector3f = Eigen::Vector3f;

constexpr double kNear = 0.02;  // metres
constexpr double kFar = 20.0;
constexpr size_t kMaxFramebuffers = 4;  // frame sizes kept ready at once

// ---- Shaders -------------------------------------------------------------------------------

constexpr const char* kSceneVertex = R"(#version 330 core
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
uniform mat4 u_model;            // world from mesh, scale included
uniform mat3 u_normal_matrix;    // inverse transpose of u_model's 3x3
uniform mat4 u_view_projection;  // clip from world
uniform mat4 u_light_matrix;     // shadow-map texture coordinates (and depth) from world
out vec3 v_world;
out vec3 v_normal;
out vec3 v_shadow;
void main() {
  vec4 world = u_model * vec4(a_position, 1.0);
  v_world = world.xyz;
  v_normal = u_normal_matrix * a_normal;
  v_shadow = (u_light_matrix * world).xyz;
  gl_Position = u_view_projection * world;
}
)";

constexpr const char* kSceneFragment = R"(#version 330 core
in vec3 v_world;
in vec3 v_normal;
in vec3 v_shadow;
uniform vec3 u_albedo;     // linear
uniform float u_alpha;
uniform float u_specular;
uniform float u_shininess;
uniform uint u_label;
uniform vec3 u_eye;
uniform vec3 u_key_direction;
uniform vec3 u_key_color;
uniform vec3 u_fill_direction;
uniform vec3 u_fill_color;
uniform vec3 u_sky;
uniform vec3 u_ground;
uniform sampler2DShadow u_shadow_map;
layout(location = 0) out vec4 o_color;
layout(location = 1) out uint o_label;

// Fraction of the key light reaching this point: one bilinear-filtered depth comparison (the
// four nearest texels; llvmpipe pays for every texel fetched, and a second, offset tap only
// softened the penumbra by a fraction of a texel); 1 outside the shadow map.
float KeyVisibility(float n_dot_l) {
  if (any(lessThan(v_shadow, vec3(0.0))) || any(greaterThan(v_shadow, vec3(1.0)))) return 1.0;
  float depth = v_shadow.z - (0.0015 + 0.003 * (1.0 - n_dot_l));
  return texture(u_shadow_map, vec3(v_shadow.xy, depth));
}

void main() {
  vec3 n = normalize(v_normal);
  if (!gl_FrontFacing) n = -n;  // two-sided: open meshes still shade from behind
  vec3 v = normalize(u_eye - v_world);
  // Blinn-Phong: key light (shadowed, with specular), fill light (diffuse), hemisphere ambient.
  float key_n_dot_l = max(dot(n, u_key_direction), 0.0);
  float key = key_n_dot_l > 0.0 ? KeyVisibility(key_n_dot_l) : 0.0;
  float fill_n_dot_l = max(dot(n, u_fill_direction), 0.0);
  vec3 ambient = mix(u_ground, u_sky, 0.5 + 0.5 * n.z);
  vec3 diffuse = ambient + key * key_n_dot_l * u_key_color + fill_n_dot_l * u_fill_color;
  float n_dot_h = max(dot(n, normalize(u_key_direction + v)), 0.0);
  vec3 specular = (u_specular * key * exp2(u_shininess * (n_dot_h - 1.0) * 1.4427)) * u_key_color;
  // Albedo is linear (gamma 2); sqrt encodes for display.
  o_color = vec4(sqrt(clamp(u_albedo * diffuse + specular, 0.0, 1.0)), u_alpha);
  o_label = u_label;
}
)";

constexpr const char* kDepthVertex = R"(#version 330 core
layout(location = 0) in vec3 a_position;
uniform mat4 u_model;
uniform mat4 u_light_view_projection;
void main() { gl_Position = u_light_view_projection * (u_model * vec4(a_position, 1.0)); }
)";

constexpr const char* kDepthFragment = R"(#version 330 core
void main() {}
)";

// ---- GL helpers ----------------------------------------------------------------------------

std::string GlErrorName(GLenum code) {
  switch (code) {
    case GL_INVALID_ENUM: return "GL_INVALID_ENUM";
    case GL_INVALID_VALUE: return "GL_INVALID_VALUE";
    case GL_INVALID_OPERATION: return "GL_INVALID_OPERATION";
    case GL_INVALID_FRAMEBUFFER_OPERATION: return "GL_INVALID_FRAMEBUFFER_OPERATION";
    case GL_OUT_OF_MEMORY: return "GL_OUT_OF_MEMORY";
    default: return "GL error " + std::to_string(code);
  }
}

// Empty when no GL error is pending, else the names of all pending errors.
std::string TakeGlErrors() {
  std::string errors;
  for (GLenum code = glGetError(); code != GL_NO_ERROR; code = glGetError()) {
    errors += (errors.empty() ? "" : ", ") + GlErrorName(code);
  }
  return errors;
}

GlShader CompileShader(GLenum kind, const char* source, const std::string& what,
                       std::string* error) {
  GlShader shader(glCreateShader(kind));
  glShaderSource(shader.get(), 1, &source, nullptr);
  glCompileShader(shader.get());
  GLint ok = GL_FALSE;
  glGetShaderiv(shader.get(), GL_COMPILE_STATUS, &ok);
  if (ok != GL_TRUE) {
    char log[2048] = {0};
    glGetShaderInfoLog(shader.get(), sizeof log, nullptr, log);
    *error = what + " shader does not compile: " + log;
    return GlShader();
  }
  return shader;
}

GlProgram LinkProgram(const char* vertex, const char* fragment, const std::string& what,
                      std::string* error) {
  GlShader vs = CompileShader(GL_VERTEX_SHADER, vertex, what + " vertex", error);
  if (!vs) return GlProgram();
  GlShader fs = CompileShader(GL_FRAGMENT_SHADER, fragment, what + " fragment", error);
  if (!fs) return GlProgram();
  GlProgram program(glCreateProgram());
  glAttachShader(program.get(), vs.get());
  glAttachShader(program.get(), fs.get());
  glLinkProgram(program.get());
  GLint ok = GL_FALSE;
  glGetProgramiv(program.get(), GL_LINK_STATUS, &ok);
  if (ok != GL_TRUE) {
    char log[2048] = {0};
    glGetProgramInfoLog(program.get(), sizeof log, nullptr, log);
    *error = what + " program does not link: " + log;
    return GlProgram();
  }
  return program;
}

Vector3f ToVector3f(const std::array<float, 3>& a) { return {a[0], a[1], a[2]}; }

// Display colour (0..1) to linear light, taking the display's gamma as 2.
Vector3f ToLinear(float r, float g, float b) {
  const Vector3f c = Vector3f(r, g, b).cwiseMax(0.0f).cwiseMin(1.0f);
  return c.cwiseProduct(c);
}

// OpenGL clip coordinates from camera coordinates (x right, y down, z forward) for a pinhole
// camera, mapping image row v to window row v so that glReadPixels returns the top row first.
Matrix4f ProjectionFromIntrinsics(const CameraIntrinsics& k) {
  const double w = k.width, h = k.height;
  Matrix4f p = Matrix4f::Zero();
  p(0, 0) = static_cast<float>(2.0 * k.fx / w);
  p(0, 2) = static_cast<float>(2.0 * k.cx / w - 1.0);
  p(1, 1) = static_cast<float>(2.0 * k.fy / h);
  p(1, 2) = static_cast<float>(2.0 * k.cy / h - 1.0);
  p(2, 2) = static_cast<float>((kFar + kNear) / (kFar - kNear));
  p(2, 3) = static_cast<float>(-2.0 * kFar * kNear / (kFar - kNear));
  p(3, 2) = 1.0f;
  return p;
}

// Orthographic light view of the shadow box: returns the matrix to clip space of the light.
Matrix4f LightViewProjection(const SceneLighting& lighting) {
  const Vector3f to_light = ToVector3f(lighting.key_direction).normalized();
  // Light frame: z along the light's view direction (from the light to the scene).
  const Vector3f z = -to_light;
  Vector3f x = z.cross(Vector3f::UnitZ());
  if (x.norm() < 1e-4f) x = z.cross(Vector3f::UnitX());
  x.normalize();
  const Vector3f y = z.cross(x);
  Eigen::Matrix3f light_from_world;
  light_from_world.row(0) = x;
  light_from_world.row(1) = y;
  light_from_world.row(2) = z;
  // Fit an orthographic box around the eight corners of the shadow region.
  Vector3f lo = Vector3f::Constant(INFINITY), hi = Vector3f::Constant(-INFINITY);
  for (int i = 0; i < 8; ++i) {
    const Vector3f corner((i & 1) ? lighting.shadow_max[0] : lighting.shadow_min[0],
                          (i & 2) ? lighting.shadow_max[1] : lighting.shadow_min[1],
                          (i & 4) ? lighting.shadow_max[2] : lighting.shadow_min[2]);
    const Vector3f c = light_from_world * corner;
    lo = lo.cwiseMin(c);
    hi = hi.cwiseMax(c);
  }
  Matrix4f m = Matrix4f::Identity();
  const Vector3f scale = (2.0f * (hi - lo).cwiseInverse());
  m.block<3, 3>(0, 0) = scale.asDiagonal() * light_from_world;
  m.block<3, 1>(0, 3) = -scale.cwiseProduct(lo) - Vector3f::Ones();
  return m;  // clip = m * world; depth grows away from the light
}

// True when the box [lo, hi] (mesh coordinates) lies wholly outside one clip plane of
// `clip_from_mesh`: left, right, bottom, top, and near and far unless `depth_clamped` (then
// nothing is clipped in depth). Everything in such a box is clipped away, so skipping it
// changes no pixel; the test leaves a margin for rounding.
bool OutsideClip(const Matrix4f& clip_from_mesh, const std::array<float, 3>& lo,
                 const std::array<float, 3>& hi, bool depth_clamped) {
  unsigned all = depth_clamped ? 0x0Fu : 0x3Fu;
  for (int i = 0; i < 8 && all != 0; ++i) {
    const Eigen::Vector4f corner((i & 1) ? hi[0] : lo[0], (i & 2) ? hi[1] : lo[1],
                                 (i & 4) ? hi[2] : lo[2], 1.0f);
    const Eigen::Vector4f c = clip_from_mesh * corner;
    const float w = c.w() + 1e-4f * std::abs(c.w()) + 1e-6f;
    unsigned out = 0;
    if (c.x() < -w) out |= 0x01u;
    if (c.x() > w) out |= 0x02u;
    if (c.y() < -w) out |= 0x04u;
    if (c.y() > w) out |= 0x08u;
    if (c.z() < -w) out |= 0x10u;
    if (c.z() > w) out |= 0x20u;
    all &= out;
  }
  return all != 0;
}

// Draws the chunks of `part` that are not wholly outside the clip volume of `clip_from_mesh`,
// consecutive ones in one call, in their order. Returns the triangles drawn.
size_t DrawVisibleChunks(const MeshPart& part, const Matrix4f& clip_from_mesh,
                         bool depth_clamped) {
  size_t drawn = 0;
  uint32_t first = 0, count = 0;  // the run of visible chunks not yet drawn
  const auto flush = [&] {
    if (count == 0) return;
    glDrawElements(GL_TRIANGLES, static_cast<GLsizei>(count), GL_UNSIGNED_INT,
                   reinterpret_cast<const void*>(sizeof(uint32_t) * first));
    drawn += count / 3;
    count = 0;
  };
  for (const MeshChunk& chunk : part.chunks) {
    if (OutsideClip(clip_from_mesh, chunk.min, chunk.max, depth_clamped)) {
      flush();
      continue;
    }
    if (count == 0) first = chunk.first_index;
    count += chunk.index_count;
  }
  flush();
  return drawn;
}

// True when some chunk of `part` may be seen through `clip_from_mesh`.
bool AnyChunkVisible(const MeshPart& part, const Matrix4f& clip_from_mesh, bool depth_clamped) {
  return std::any_of(part.chunks.begin(), part.chunks.end(), [&](const MeshChunk& chunk) {
    return !OutsideClip(clip_from_mesh, chunk.min, chunk.max, depth_clamped);
  });
}

Matrix4f ModelMatrix(const BodyState& body) {
  Eigen::Affine3f t = WorldFromPose(body.pose).cast<float>();
  t.scale(Vector3f(static_cast<float>(body.scale.x), static_cast<float>(body.scale.y),
                   static_cast<float>(body.scale.z)));
  return t.matrix();
}

}  // namespace

// ---- Lighting ------------------------------------------------------------------------------

SceneLighting LightingFor(Scenario scenario, uint64_t seed) {
  SceneLighting lighting;
  if (scenario == Scenario::kFactory) {
    // Cooler, brighter overhead light on a factory floor.
    lighting.key_direction = {-0.25f, 0.30f, 0.92f};
    lighting.key_color = {0.82f, 0.85f, 0.88f};
    lighting.background = {0.70f, 0.72f, 0.74f};
  }
  std::mt19937_64 rng(seed ^ 0x5EEDF00DCAFEULL);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f);
  // Key direction: turned about the vertical by up to 20 degrees, tilted by up to 8 degrees.
  Vector3f key = ToVector3f(lighting.key_direction).normalized();
  const float yaw = unit(rng) * 20.0f * 3.14159265f / 180.0f;
  const float tilt = unit(rng) * 8.0f * 3.14159265f / 180.0f;
  key = Eigen::AngleAxisf(yaw, Vector3f::UnitZ()) * key;
  const Vector3f side = key.cross(Vector3f::UnitZ()).normalized();
  key = (Eigen::AngleAxisf(tilt, side) * key).normalized();
  if (key.z() < 0.3f) key = Vector3f(key.x(), key.y(), 0.3f).normalized();
  lighting.key_direction = {key.x(), key.y(), key.z()};
  // Brightness and colour temperature of the key light; ambient level.
  const float brightness = 1.0f + 0.08f * unit(rng);
  const float warmth = 0.04f * unit(rng);
  lighting.key_color = {lighting.key_color[0] * brightness * (1.0f + warmth),
                        lighting.key_color[1] * brightness,
                        lighting.key_color[2] * brightness * (1.0f - warmth)};
  const float ambient = 1.0f + 0.12f * unit(rng);
  for (int i = 0; i < 3; ++i) {
    lighting.sky_ambient[i] *= ambient;
    lighting.ground_ambient[i] *= ambient;
  }
  return lighting;
}

// ---- GPU state -----------------------------------------------------------------------------

struct GpuMesh {
  GlVertexArray vao;
  GlBuffer vertices;
  GlBuffer indices;
  std::vector<MeshPart> parts;
};

struct Framebuffer {
  int width = 0, height = 0;
  GlFramebuffer fbo;
  GlRenderbuffer color, labels, depth;
};

struct Renderer::Gpu {
  GlProgram scene, depth;
  // Uniform locations of the scene program.
  GLint s_model = -1, s_normal_matrix = -1, s_view_projection = -1, s_light_matrix = -1;
  GLint s_albedo = -1, s_alpha = -1, s_specular = -1, s_shininess = -1, s_label = -1;
  GLint s_eye = -1, s_key_direction = -1, s_key_color = -1, s_fill_direction = -1;
  GLint s_fill_color = -1, s_sky = -1, s_ground = -1, s_shadow_map = -1;
  GLint d_model = -1, d_light_view_projection = -1;

  int shadow_size = 0;
  GlTexture shadow_texture;
  GlFramebuffer shadow_fbo;

  std::vector<Framebuffer> framebuffers;  // most recently used last
  // Meshes by name; a null entry remembers a file that could not be read, with its reason.
  std::map<std::string, std::unique_ptr<GpuMesh>> meshes;
  std::map<std::string, std::string> mesh_errors;
  std::vector<uint8_t> rgba;  // read-back buffer of the colour target
};

namespace {

std::unique_ptr<GpuMesh> Upload(const MeshData& data) {
  auto mesh = std::make_unique<GpuMesh>();
  mesh->vao = MakeVertexArray();
  mesh->vertices = MakeBuffer();
  mesh->indices = MakeBuffer();
  mesh->parts = data.parts;
  glBindVertexArray(mesh->vao.get());
  glBindBuffer(GL_ARRAY_BUFFER, mesh->vertices.get());
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(data.vertices.size() * sizeof(float)),
               data.vertices.data(), GL_STATIC_DRAW);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, mesh->indices.get());
  glBufferData(GL_ELEMENT_ARRAY_BUFFER,
               static_cast<GLsizeiptr>(data.indices.size() * sizeof(uint32_t)),
               data.indices.data(), GL_STATIC_DRAW);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), nullptr);
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float),
                        reinterpret_cast<const void*>(3 * sizeof(float)));
  glBindVertexArray(0);
  return mesh;
}

// Colour (RGBA8), labels (R16UI) and depth renderbuffers of one size. Empty fbo on failure.
Framebuffer MakeFramebufferOfSize(int width, int height, std::string* error) {
  Framebuffer fb;
  fb.width = width;
  fb.height = height;
  fb.fbo = MakeFramebuffer();
  fb.color = MakeRenderbuffer();
  fb.labels = MakeRenderbuffer();
  fb.depth = MakeRenderbuffer();
  glBindRenderbuffer(GL_RENDERBUFFER, fb.color.get());
  glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, width, height);
  glBindRenderbuffer(GL_RENDERBUFFER, fb.labels.get());
  glRenderbufferStorage(GL_RENDERBUFFER, GL_R16UI, width, height);
  glBindRenderbuffer(GL_RENDERBUFFER, fb.depth.get());
  glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, width, height);
  glBindFramebuffer(GL_FRAMEBUFFER, fb.fbo.get());
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, fb.color.get());
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT1, GL_RENDERBUFFER, fb.labels.get());
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, fb.depth.get());
  const GLenum draw_buffers[] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1};
  glDrawBuffers(2, draw_buffers);
  const GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER);
  const std::string gl_errors = TakeGlErrors();
  if (status != GL_FRAMEBUFFER_COMPLETE || !gl_errors.empty()) {
    *error = "framebuffer " + std::to_string(width) + "x" + std::to_string(height) +
             " incomplete (status 0x" + std::to_string(status) + ")" +
             (gl_errors.empty() ? "" : ": " + gl_errors);
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    return Framebuffer();
  }
  return fb;
}

}  // namespace

// ---- Renderer ------------------------------------------------------------------------------

std::unique_ptr<Renderer> Renderer::Create(int width, int height, std::string asset_dir,
                                           std::string* error) {
  RendererOptions options;
  options.width = width;
  options.height = height;
  options.asset_dir = std::move(asset_dir);
  return Create(options, error);
}

std::unique_ptr<Renderer> Renderer::Create(const RendererOptions& options, std::string* error) {
  std::string local_error;
  if (error == nullptr) error = &local_error;
  // Check the arguments.
  if (options.width <= 0 || options.height <= 0) {
    *error = "renderer: frame size " + std::to_string(options.width) + "x" +
             std::to_string(options.height) + " is not positive";
    return nullptr;
  }
  if (options.shadow_map_size < 16) {
    *error = "renderer: shadow_map_size " + std::to_string(options.shadow_map_size) +
             " is below 16";
    return nullptr;
  }
  std::string asset_dir = options.asset_dir;
  if (asset_dir.empty()) {
    const char* env = std::getenv("H2R_ASSET_DIR");
    if (env != nullptr) asset_dir = env;
  }
  if (asset_dir.empty()) {
    *error = "renderer: no asset folder given and $H2R_ASSET_DIR is not set";
    return nullptr;
  }
  std::error_code ec;
  if (!std::filesystem::is_directory(asset_dir, ec)) {
    *error = "renderer: asset folder '" + asset_dir + "' is not a directory";
    return nullptr;
  }

  std::unique_ptr<Renderer> renderer(new Renderer());
  renderer->asset_dir_ = asset_dir;
  renderer->width_ = options.width;
  renderer->height_ = options.height;
  renderer->cull_back_faces_ = options.cull_back_faces;
  // Context.
  renderer->egl_ = EglContext::Create(options.egl, error);
  if (!renderer->egl_) return nullptr;
  GLint max_size = 0;
  glGetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &max_size);
  if (options.width > max_size || options.height > max_size || options.shadow_map_size > max_size) {
    *error = "renderer: size " + std::to_string(options.width) + "x" +
             std::to_string(options.height) + " (shadow map " +
             std::to_string(options.shadow_map_size) + ") exceeds GL_MAX_RENDERBUFFER_SIZE " +
             std::to_string(max_size);
    return nullptr;
  }

  // Programs and their uniforms.
  auto gpu = std::make_unique<Gpu>();
  gpu->scene = LinkProgram(kSceneVertex, kSceneFragment, "scene", error);
  if (!gpu->scene) return nullptr;
  gpu->depth = LinkProgram(kDepthVertex, kDepthFragment, "shadow", error);
  if (!gpu->depth) return nullptr;
  const GLuint s = gpu->scene.get();
  gpu->s_model = glGetUniformLocation(s, "u_model");
  gpu->s_normal_matrix = glGetUniformLocation(s, "u_normal_matrix");
  gpu->s_view_projection = glGetUniformLocation(s, "u_view_projection");
  gpu->s_light_matrix = glGetUniformLocation(s, "u_light_matrix");
  gpu->s_albedo = glGetUniformLocation(s, "u_albedo");
  gpu->s_alpha = glGetUniformLocation(s, "u_alpha");
  gpu->s_specular = glGetUniformLocation(s, "u_specular");
  gpu->s_shininess = glGetUniformLocation(s, "u_shininess");
  gpu->s_label = glGetUniformLocation(s, "u_label");
  gpu->s_eye = glGetUniformLocation(s, "u_eye");
  gpu->s_key_direction = glGetUniformLocation(s, "u_key_direction");
  gpu->s_key_color = glGetUniformLocation(s, "u_key_color");
  gpu->s_fill_direction = glGetUniformLocation(s, "u_fill_direction");
  gpu->s_fill_color = glGetUniformLocation(s, "u_fill_color");
  gpu->s_sky = glGetUniformLocation(s, "u_sky");
  gpu->s_ground = glGetUniformLocation(s, "u_ground");
  gpu->s_shadow_map = glGetUniformLocation(s, "u_shadow_map");
  gpu->d_model = glGetUniformLocation(gpu->depth.get(), "u_model");
  gpu->d_light_view_projection = glGetUniformLocation(gpu->depth.get(), "u_light_view_projection");

  // Shadow map: a depth texture compared in the shader (bilinear PCF).
  gpu->shadow_size = options.shadow_map_size;
  gpu->shadow_texture = MakeTexture();
  glBindTexture(GL_TEXTURE_2D, gpu->shadow_texture.get());
  glTexImage2D(GL_TEXTURE_2D, 0, GL_DEPTH_COMPONENT24, gpu->shadow_size, gpu->shadow_size, 0,
               GL_DEPTH_COMPONENT, GL_UNSIGNED_INT, nullptr);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_COMPARE_MODE, GL_COMPARE_REF_TO_TEXTURE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_COMPARE_FUNC, GL_LEQUAL);
  gpu->shadow_fbo = MakeFramebuffer();
  glBindFramebuffer(GL_FRAMEBUFFER, gpu->shadow_fbo.get());
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_TEXTURE_2D,
                         gpu->shadow_texture.get(), 0);
  glDrawBuffer(GL_NONE);
  glReadBuffer(GL_NONE);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
    *error = "renderer: shadow-map framebuffer incomplete";
    return nullptr;
  }

  // The default frame size, made now so that a bad size fails here rather than in Render.
  Framebuffer fb = MakeFramebufferOfSize(options.width, options.height, error);
  if (!fb.fbo) {
    *error = "renderer: " + *error;
    return nullptr;
  }
  gpu->framebuffers.push_back(std::move(fb));
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  if (const std::string gl_errors = TakeGlErrors(); !gl_errors.empty()) {
    *error = "renderer: OpenGL set-up failed: " + gl_errors;
    return nullptr;
  }
  renderer->gpu_ = std::move(gpu);
  return renderer;
}

Renderer::~Renderer() {
  // GL objects go first, while the context is still current.
  if (egl_ && gpu_) {
    std::string ignored;
    egl_->MakeCurrent(&ignored);
  }
  gpu_.reset();
}

size_t Renderer::cached_meshes() const {
  size_t n = 0;
  for (const auto& [name, mesh] : gpu_->meshes) n += mesh != nullptr;
  return n;
}

Frame Renderer::Render(const WorldState& world, const Camera& camera) {
  return Render(world, camera, LightingFor(world.scenario, world.seed));
}

Frame Renderer::Render(const WorldState& world, const Camera& camera,
                       const SceneLighting& lighting) {
  Frame frame;
  RenderInto(world, camera, lighting, &frame);
  return frame;
}

void Renderer::RenderInto(const WorldState& world, const Camera& camera,
                          const SceneLighting& lighting, Frame* frame) {
  Gpu& gpu = *gpu_;
  frame->problems.clear();
  frame->camera = camera;
  const auto fail = [frame](std::string why) {
    frame->width = frame->height = 0;
    frame->rgb.clear();
    frame->labels.clear();
    frame->problems.push_back(std::move(why));
  };
  std::string error;
  if (!egl_->MakeCurrent(&error)) return fail("renderer: " + error);
  TakeGlErrors();  // start clean

  // Frame size and intrinsics.
  Camera& cam = frame->camera;
  if (cam.intrinsics.width == 0 || cam.intrinsics.height == 0) {
    cam.intrinsics.width = static_cast<uint32_t>(width_);
    cam.intrinsics.height = static_cast<uint32_t>(height_);
  }
  const int width = static_cast<int>(cam.intrinsics.width);
  const int height = static_cast<int>(cam.intrinsics.height);
  if (!(cam.intrinsics.fx > 0) || !(cam.intrinsics.fy > 0) || !std::isfinite(cam.intrinsics.cx) ||
      !std::isfinite(cam.intrinsics.cy)) {
    return fail("renderer: camera intrinsics fx/fy must be positive and cx/cy finite");
  }
  // The framebuffer of that size, made on first use; the least recently used one goes.
  auto fb_it = std::find_if(gpu.framebuffers.begin(), gpu.framebuffers.end(),
                            [&](const Framebuffer& f) { return f.width == width && f.height == height; });
  if (fb_it == gpu.framebuffers.end()) {
    GLint max_size = 0;
    glGetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &max_size);
    if (width > max_size || height > max_size) {
      return fail("renderer: camera size " + std::to_string(width) + "x" + std::to_string(height) +
                  " exceeds GL_MAX_RENDERBUFFER_SIZE " + std::to_string(max_size));
    }
    Framebuffer made = MakeFramebufferOfSize(width, height, &error);
    if (!made.fbo) return fail("renderer: " + error);
    if (gpu.framebuffers.size() >= kMaxFramebuffers) gpu.framebuffers.erase(gpu.framebuffers.begin());
    gpu.framebuffers.push_back(std::move(made));
    fb_it = gpu.framebuffers.end() - 1;
  } else if (fb_it != gpu.framebuffers.end() - 1) {
    std::rotate(fb_it, fb_it + 1, gpu.framebuffers.end());
    fb_it = gpu.framebuffers.end() - 1;
  }
  const Framebuffer& fb = *fb_it;

  // Resolve each body's mesh (reading and uploading files on first use) and its transform.
  struct Draw {
    const GpuMesh* mesh;
    const BodyState* body;
    Matrix4f model;
    double depth;  // along the optical axis, for ordering
    bool transparent;
  };
  std::vector<Draw> draws;
  draws.reserve(world.bodies.size());
  const Eigen::Isometry3d camera_from_world = WorldFromCamera(cam).inverse();
  for (const BodyState& body : world.bodies) {
    if (body.color.a <= 0.0f) continue;  // invisible by request
    auto it = gpu.meshes.find(body.mesh);
    if (it == gpu.meshes.end()) {
      std::string why;
      std::unique_ptr<GpuMesh> uploaded;
      if (ValidMeshName(body.mesh, &why)) {
        const std::string path = asset_dir_ + "/meshes/" + body.mesh;
        std::optional<MeshData> data = LoadMesh(path, &why);
        if (data) uploaded = Upload(*data);
      }
      if (!uploaded) gpu.mesh_errors[body.mesh] = why;
      it = gpu.meshes.emplace(body.mesh, std::move(uploaded)).first;
    }
    if (it->second == nullptr) {
      frame->problems.push_back("body '" + body.name + "': " + gpu.mesh_errors[body.mesh]);
      continue;
    }
    const Eigen::Vector3d p(body.pose.position.x, body.pose.position.y, body.pose.position.z);
    draws.push_back({it->second.get(), &body, ModelMatrix(body), (camera_from_world * p).z(),
                     body.color.a < 1.0f});
  }
  // Opaque bodies near to far (cheap depth rejection), then transparent ones far to near.
  std::stable_sort(draws.begin(), draws.end(), [](const Draw& a, const Draw& b) {
    if (a.transparent != b.transparent) return !a.transparent;
    return a.transparent ? a.depth > b.depth : a.depth < b.depth;
  });

  // Pass 1: depth from the key light into the shadow map.
  const Matrix4f light_view_projection = LightViewProjection(lighting);
  glBindFramebuffer(GL_FRAMEBUFFER, gpu.shadow_fbo.get());
  glViewport(0, 0, gpu.shadow_size, gpu.shadow_size);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDepthMask(GL_TRUE);
  glDisable(GL_BLEND);
  glFrontFace(GL_CW);
  // The light's frame is set up like a camera's (x right, y down, z forward): front faces run
  // clockwise in its window too.
  if (cull_back_faces_) {
    glEnable(GL_CULL_FACE);
    glCullFace(GL_BACK);
  } else {
    glDisable(GL_CULL_FACE);
  }
  glEnable(GL_POLYGON_OFFSET_FILL);
  glPolygonOffset(1.5f, 2.0f);
  glEnable(GL_DEPTH_CLAMP);  // casters nearer the light than the box still cast
  glClear(GL_DEPTH_BUFFER_BIT);
  glUseProgram(gpu.depth.get());
  glUniformMatrix4fv(gpu.d_light_view_projection, 1, GL_FALSE, light_view_projection.data());
  for (const Draw& d : draws) {
    if (d.transparent) continue;
    // Casters outside the light's view cast on nothing the shadow map holds.
    const Matrix4f clip_from_mesh = light_view_projection * d.model;
    if (!std::any_of(d.mesh->parts.begin(), d.mesh->parts.end(), [&](const MeshPart& part) {
          return AnyChunkVisible(part, clip_from_mesh, /*depth_clamped=*/true);
        })) {
      continue;
    }
    glUniformMatrix4fv(gpu.d_model, 1, GL_FALSE, d.model.data());
    glBindVertexArray(d.mesh->vao.get());
    for (const MeshPart& part : d.mesh->parts) {
      DrawVisibleChunks(part, clip_from_mesh, /*depth_clamped=*/true);
    }
  }
  glDisable(GL_POLYGON_OFFSET_FILL);
  glDisable(GL_DEPTH_CLAMP);

  // Pass 2: colour and labels from the camera.
  glBindFramebuffer(GL_FRAMEBUFFER, fb.fbo.get());
  glViewport(0, 0, width, height);
  const float clear_color[4] = {lighting.background[0], lighting.background[1],
                                lighting.background[2], 1.0f};
  const GLuint clear_label[4] = {0, 0, 0, 0};
  glClearBufferfv(GL_COLOR, 0, clear_color);
  glClearBufferuiv(GL_COLOR, 1, clear_label);
  glClear(GL_DEPTH_BUFFER_BIT);
  // Image rows map to window rows unflipped, so a front face runs clockwise in the window.
  glFrontFace(GL_CW);
  if (cull_back_faces_) {
    glEnable(GL_CULL_FACE);
    glCullFace(GL_BACK);
  } else {
    glDisable(GL_CULL_FACE);
  }
  glUseProgram(gpu.scene.get());
  const Matrix4f view = camera_from_world.matrix().cast<float>();
  const Matrix4f view_projection = ProjectionFromIntrinsics(cam.intrinsics) * view;
  // Shadow-map texture coordinates: clip [-1, 1] to [0, 1].
  Matrix4f bias = Matrix4f::Identity() * 0.5f;
  bias(3, 3) = 1.0f;
  bias.block<3, 1>(0, 3) = Vector3f::Constant(0.5f);
  const Matrix4f light_matrix = bias * light_view_projection;
  const Vector3f eye(static_cast<float>(cam.pose.position.x),
                     static_cast<float>(cam.pose.position.y),
                     static_cast<float>(cam.pose.position.z));
  const Vector3f key_direction = ToVector3f(lighting.key_direction).normalized();
  const Vector3f fill_direction = ToVector3f(lighting.fill_direction).normalized();
  glUniformMatrix4fv(gpu.s_view_projection, 1, GL_FALSE, view_projection.data());
  glUniformMatrix4fv(gpu.s_light_matrix, 1, GL_FALSE, light_matrix.data());
  glUniform3fv(gpu.s_eye, 1, eye.data());
  glUniform3fv(gpu.s_key_direction, 1, key_direction.data());
  glUniform3fv(gpu.s_key_color, 1, lighting.key_color.data());
  glUniform3fv(gpu.s_fill_direction, 1, fill_direction.data());
  glUniform3fv(gpu.s_fill_color, 1, lighting.fill_color.data());
  glUniform3fv(gpu.s_sky, 1, lighting.sky_ambient.data());
  glUniform3fv(gpu.s_ground, 1, lighting.ground_ambient.data());
  glUniform1i(gpu.s_shadow_map, 0);
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D, gpu.shadow_texture.get());
  bool blending = false;
  std::vector<bool> visible_scratch;
  for (const Draw& d : draws) {
    // Bodies and pieces of bodies outside the view are not drawn (no pixel changes).
    const Matrix4f clip_from_mesh = view_projection * d.model;
    std::vector<bool>& part_visible = visible_scratch;
    part_visible.assign(d.mesh->parts.size(), false);
    bool any_visible = false;
    for (size_t i = 0; i < d.mesh->parts.size(); ++i) {
      part_visible[i] = AnyChunkVisible(d.mesh->parts[i], clip_from_mesh, false);
      any_visible = any_visible || part_visible[i];
    }
    if (!any_visible) continue;
    if (d.transparent && !blending) {
      // Transparent bodies blend their colour; labels (an integer target) are written as is.
      glEnable(GL_BLEND);
      glBlendFunci(0, GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
      glDepthMask(GL_FALSE);
      blending = true;
    }
    const Eigen::Matrix3f normal_matrix = d.model.block<3, 3>(0, 0).inverse().transpose();
    glUniformMatrix4fv(gpu.s_model, 1, GL_FALSE, d.model.data());
    glUniformMatrix3fv(gpu.s_normal_matrix, 1, GL_FALSE, normal_matrix.data());
    glUniform1ui(gpu.s_label, d.body->label);
    glUniform1f(gpu.s_alpha, std::clamp(d.body->color.a, 0.0f, 1.0f));
    const Vector3f body_color = ToLinear(d.body->color.r, d.body->color.g, d.body->color.b);
    glBindVertexArray(d.mesh->vao.get());
    for (size_t i = 0; i < d.mesh->parts.size(); ++i) {
      if (!part_visible[i]) continue;
      const MeshPart& part = d.mesh->parts[i];
      Vector3f albedo = body_color;
      if (part.has_diffuse) albedo = albedo.cwiseProduct(Vector3f(part.diffuse[0], part.diffuse[1], part.diffuse[2]));
      glUniform3fv(gpu.s_albedo, 1, albedo.data());
      glUniform1f(gpu.s_specular, part.specular);
      glUniform1f(gpu.s_shininess, part.shininess);
      DrawVisibleChunks(part, clip_from_mesh, /*depth_clamped=*/false);
    }
  }
  if (blending) {
    glDisable(GL_BLEND);
    glDepthMask(GL_TRUE);
  }
  glBindVertexArray(0);

  // Read back colour and labels (rows come out top first: see ProjectionFromIntrinsics).
  frame->width = width;
  frame->height = height;
  frame->rgb.resize(static_cast<size_t>(width) * height * 3);
  frame->labels.resize(static_cast<size_t>(width) * height);
  // RGBA, the colour buffer's own layout, is a plain copy in llvmpipe (GL_RGB is converted
  // pixel by pixel there); dropping alpha here costs less.
  glPixelStorei(GL_PACK_ALIGNMENT, 4);
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  const size_t pixels = static_cast<size_t>(width) * height;
  gpu.rgba.resize(4 * pixels);
  glReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, gpu.rgba.data());
  {
    const uint8_t* in = gpu.rgba.data();
    uint8_t* out = frame->rgb.data();
    for (size_t i = 0; i < pixels; ++i, in += 4, out += 3) {
      out[0] = in[0];
      out[1] = in[1];
      out[2] = in[2];
    }
  }
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadBuffer(GL_COLOR_ATTACHMENT1);
  glReadPixels(0, 0, width, height, GL_RED_INTEGER, GL_UNSIGNED_SHORT, frame->labels.data());
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  if (const std::string gl_errors = TakeGlErrors(); !gl_errors.empty()) {
    fail("renderer: OpenGL error while rendering: " + gl_errors);
  }
}

}  // namespace h2r::render
