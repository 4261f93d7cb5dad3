// A headless OpenGL context through EGL, with no window system: Mesa's surfaceless platform
// (llvmpipe or a DRI driver), else an EGL device (a GPU driver such as NVIDIA's), else the
// default display. Owns the display connection and the context; makes the context current on
// the calling thread.
#pragma once

#include <memory>
#include <string>

#include <EGL/egl.h>

namespace h2r::render {

// Which EGL platform to open. kAuto tries them in the order listed.
enum class EglPlatform { kAuto, kSurfaceless, kDevice, kDefault };

struct EglOptions {
  EglPlatform platform = EglPlatform::kAuto;
  // Desktop OpenGL core profile version to ask for.
  int gl_major = 3;
  int gl_minor = 3;
};

class EglContext final {
 public:
  // nullptr, with what failed and the EGL error code in *error, when no display can be
  // initialised or no context of the requested version can be created.
  static std::unique_ptr<EglContext> Create(const EglOptions& options, std::string* error);
  ~EglContext();
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;

  // Makes the context current on this thread (no surface). False with *error on failure.
  bool MakeCurrent(std::string* error);
  // "surfaceless", "device", "default": the platform that was opened.
  const std::string& platform() const { return platform_; }
  // GL_RENDERER and GL_VERSION, as the driver reports them.
  const std::string& gl_renderer() const { return gl_renderer_; }
  const std::string& gl_version() const { return gl_version_; }

 private:
  EglContext() = default;

  EGLDisplay display_ = EGL_NO_DISPLAY;
  EGLContext context_ = EGL_NO_CONTEXT;
  std::string platform_;
  std::string gl_renderer_;
  std::string gl_version_;
};

// "EGL_BAD_MATCH" etc. for an EGL error code.
std::string EglErrorName(EGLint code);

}  // namespace h2r::render
