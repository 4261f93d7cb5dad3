#include "sim/render/egl_context.h"

#include <cstdio>
#include <map>
#include <mutex>
#include <vector>

#include <EGL/eglext.h>
#define GL_GLEXT_PROTOTYPES 1
#include <GL/glcorearb.h>

namespace h2r::render {
namespace {

// EGL displays are per process: eglGetPlatformDisplay returns the same handle to every caller
// and eglTerminate ends it for all of them. Contexts that share a display count their users
// here, so that the last one terminates it and two renderers can live side by side.
std::mutex& DisplayMutex() {
  static std::mutex mutex;
  return mutex;
}
std::map<EGLDisplay, int>& DisplayUsers() {
  static std::map<EGLDisplay, int> users;
  return users;
}

bool HasExtension(const char* list, const std::string& name) {
  if (list == nullptr) return false;
  const std::string all = std::string(" ") + list + " ";
  return all.find(" " + name + " ") != std::string::npos;
}

std::string Describe(const std::string& what) {
  return what + " failed: " + EglErrorName(eglGetError());
}

// Initialises `display`, counting this user. False with *error when it cannot be initialised.
bool Acquire(EGLDisplay display, std::string* error) {
  if (display == EGL_NO_DISPLAY) {
    *error = Describe("eglGetPlatformDisplay");
    return false;
  }
  std::lock_guard<std::mutex> lock(DisplayMutex());
  EGLint major = 0, minor = 0;
  if (!eglInitialize(display, &major, &minor)) {
    *error = Describe("eglInitialize");
    return false;
  }
  ++DisplayUsers()[display];
  return true;
}

void Release(EGLDisplay display) {
  std::lock_guard<std::mutex> lock(DisplayMutex());
  auto it = DisplayUsers().find(display);
  if (it == DisplayUsers().end()) return;
  if (--it->second == 0) {
    eglTerminate(display);
    DisplayUsers().erase(it);
  }
}

struct Candidate {
  std::string name;
  EGLDisplay display;
};

// The displays to try for `platform`, in order.
std::vector<Candidate> Candidates(EglPlatform platform) {
  std::vector<Candidate> out;
  const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  auto get_platform_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  const bool any = platform == EglPlatform::kAuto;
  if ((any || platform == EglPlatform::kSurfaceless) && get_platform_display != nullptr &&
      HasExtension(client, "EGL_MESA_platform_surfaceless")) {
    out.push_back({"surfaceless", get_platform_display(EGL_PLATFORM_SURFACELESS_MESA,
                                                       EGL_DEFAULT_DISPLAY, nullptr)});
  }
  if ((any || platform == EglPlatform::kDevice) && get_platform_display != nullptr &&
      HasExtension(client, "EGL_EXT_device_enumeration") &&
      HasExtension(client, "EGL_EXT_platform_device")) {
    auto query_devices =
        reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
    EGLint count = 0;
    if (query_devices != nullptr && query_devices(0, nullptr, &count) && count > 0) {
      std::vector<EGLDeviceEXT> devices(static_cast<size_t>(count));
      query_devices(count, devices.data(), &count);
      for (EGLint i = 0; i < count; ++i) {
        out.push_back({"device " + std::to_string(i),
                       get_platform_display(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr)});
      }
    }
  }
  if (any || platform == EglPlatform::kDefault) {
    out.push_back({"default", eglGetDisplay(EGL_DEFAULT_DISPLAY)});
  }
  return out;
}

}  // namespace

std::string EglErrorName(EGLint code) {
  switch (code) {
    case EGL_SUCCESS: return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED: return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS: return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC: return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE: return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONTEXT: return "EGL_BAD_CONTEXT";
    case EGL_BAD_CONFIG: return "EGL_BAD_CONFIG";
    case EGL_BAD_CURRENT_SURFACE: return "EGL_BAD_CURRENT_SURFACE";
    case EGL_BAD_DISPLAY: return "EGL_BAD_DISPLAY";
    case EGL_BAD_SURFACE: return "EGL_BAD_SURFACE";
    case EGL_BAD_MATCH: return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER: return "EGL_BAD_PARAMETER";
    case EGL_BAD_NATIVE_PIXMAP: return "EGL_BAD_NATIVE_PIXMAP";
    case EGL_BAD_NATIVE_WINDOW: return "EGL_BAD_NATIVE_WINDOW";
    case EGL_CONTEXT_LOST: return "EGL_CONTEXT_LOST";
    default: return "EGL error 0x" + [code] {
      char buf[16];
      snprintf(buf, sizeof buf, "%04x", static_cast<unsigned>(code));
      return std::string(buf);
    }();
  }
}

std::unique_ptr<EglContext> EglContext::Create(const EglOptions& options, std::string* error) {
  std::string local_error;
  if (error == nullptr) error = &local_error;
  std::string failures;
  for (const Candidate& candidate : Candidates(options.platform)) {
    std::string why;
    std::unique_ptr<EglContext> egl(new EglContext());
    // Open the display.
    if (!Acquire(candidate.display, &why)) {
      failures += "; " + candidate.name + ": " + why;
      continue;
    }
    egl->display_ = candidate.display;
    egl->platform_ = candidate.name;
    if (!eglBindAPI(EGL_OPENGL_API)) {
      failures += "; " + candidate.name + ": " + Describe("eglBindAPI(EGL_OPENGL_API)");
      continue;  // egl's destructor releases the display
    }
    // Pick a config: none is needed where the display supports configless contexts.
    EGLConfig config = nullptr;
    const char* display_extensions = eglQueryString(egl->display_, EGL_EXTENSIONS);
    if (!HasExtension(display_extensions, "EGL_KHR_no_config_context") &&
        !HasExtension(display_extensions, "EGL_MESA_configless_context")) {
      const EGLint config_attributes[] = {EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_RENDERABLE_TYPE,
                                          EGL_OPENGL_BIT, EGL_NONE};
      EGLint count = 0;
      if (!eglChooseConfig(egl->display_, config_attributes, &config, 1, &count) || count < 1) {
        failures += "; " + candidate.name + ": no EGL config renders desktop OpenGL";
        continue;
      }
    }
    // Create the core-profile context.
    const EGLint context_attributes[] = {EGL_CONTEXT_MAJOR_VERSION,
                                         options.gl_major,
                                         EGL_CONTEXT_MINOR_VERSION,
                                         options.gl_minor,
                                         EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                         EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                         EGL_NONE};
    egl->context_ = eglCreateContext(egl->display_, config, EGL_NO_CONTEXT, context_attributes);
    if (egl->context_ == EGL_NO_CONTEXT) {
      failures += "; " + candidate.name + ": " +
                  Describe("eglCreateContext(OpenGL " + std::to_string(options.gl_major) + "." +
                           std::to_string(options.gl_minor) + " core)");
      continue;
    }
    if (!egl->MakeCurrent(&why)) {
      failures += "; " + candidate.name + ": " + why;
      continue;
    }
    const auto gl_string = [](GLenum name) {
      const GLubyte* s = glGetString(name);
      return s ? std::string(reinterpret_cast<const char*>(s)) : std::string("?");
    };
    egl->gl_renderer_ = gl_string(GL_RENDERER);
    egl->gl_version_ = gl_string(GL_VERSION);
    return egl;
  }
  *error = failures.empty() ? std::string("EGL: no display platform available")
                            : "EGL: no usable display (" + failures.substr(2) + ")";
  return nullptr;
}

EglContext::~EglContext() {
  if (display_ == EGL_NO_DISPLAY) return;
  if (context_ != EGL_NO_CONTEXT) {
    if (eglGetCurrentContext() == context_) {
      eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    }
    eglDestroyContext(display_, context_);
  }
  Release(display_);
}

bool EglContext::MakeCurrent(std::string* error) {
  if (eglGetCurrentContext() == context_) return true;
  if (!eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_)) {
    if (error) *error = Describe("eglMakeCurrent (surfaceless)");
    return false;
  }
  return true;
}

}  // namespace h2r::render
