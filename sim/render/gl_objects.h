// RAII owners of OpenGL object names (buffers, vertex arrays, textures, renderbuffers,
// framebuffers, shaders, programs). Internal to the renderer; a valid context must be current
// when one is created or destroyed.
#pragma once

#include <utility>

#define GL_GLEXT_PROTOTYPES 1
#include <GL/glcorearb.h>

namespace h2r::render {

// One GL object name, deleted with Deleter::Delete(name) when it is non-zero.
template <typename Deleter>
class GlName final {
 public:
  GlName() = default;
  explicit GlName(GLuint name) : name_(name) {}
  ~GlName() { Reset(); }
  GlName(GlName&& other) noexcept : name_(std::exchange(other.name_, 0)) {}
  GlName& operator=(GlName&& other) noexcept {
    if (this != &other) {
      Reset();
      name_ = std::exchange(other.name_, 0);
    }
    return *this;
  }
  GlName(const GlName&) = delete;
  GlName& operator=(const GlName&) = delete;

  GLuint get() const { return name_; }
  explicit operator bool() const { return name_ != 0; }
  void Reset() {
    if (name_ != 0) Deleter::Delete(name_);
    name_ = 0;
  }

 private:
  GLuint name_ = 0;
};

struct BufferDeleter { static void Delete(GLuint n) { glDeleteBuffers(1, &n); } };
struct VertexArrayDeleter { static void Delete(GLuint n) { glDeleteVertexArrays(1, &n); } };
struct TextureDeleter { static void Delete(GLuint n) { glDeleteTextures(1, &n); } };
struct RenderbufferDeleter { static void Delete(GLuint n) { glDeleteRenderbuffers(1, &n); } };
struct FramebufferDeleter { static void Delete(GLuint n) { glDeleteFramebuffers(1, &n); } };
struct ShaderDeleter { static void Delete(GLuint n) { glDeleteShader(n); } };
struct ProgramDeleter { static void Delete(GLuint n) { glDeleteProgram(n); } };

using GlBuffer = GlName<BufferDeleter>;
using GlVertexArray = GlName<VertexArrayDeleter>;
using GlTexture = GlName<TextureDeleter>;
using GlRenderbuffer = GlName<RenderbufferDeleter>;
using GlFramebuffer = GlName<FramebufferDeleter>;
using GlShader = GlName<ShaderDeleter>;
using GlProgram = GlName<ProgramDeleter>;

// Generates one name of each kind.
inline GlBuffer MakeBuffer() { GLuint n = 0; glGenBuffers(1, &n); return GlBuffer(n); }
inline GlVertexArray MakeVertexArray() {
  GLuint n = 0; glGenVertexArrays(1, &n); return GlVertexArray(n);
}
inline GlTexture MakeTexture() { GLuint n = 0; glGenTextures(1, &n); return GlTexture(n); }
inline GlRenderbuffer MakeRenderbuffer() {
  GLuint n = 0; glGenRenderbuffers(1, &n); return GlRenderbuffer(n);
}
inline GlFramebuffer MakeFramebuffer() {
  GLuint n = 0; glGenFramebuffers(1, &n); return GlFramebuffer(n);
}

}  // namespace h2r::render
