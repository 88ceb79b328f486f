// Headless rendering: EGL surfaceless / OSMesa contexts and MuJoCo's offscreen renderer.
#include "rarbot/sim/renderer.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GL/osmesa.h>
#include <dlfcn.h>
#include <mujoco/mujoco.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <cstring>
#include <map>
#include <stdexcept>
#include <vector>

namespace rarbot::sim {

const char* GlBackendName(GlBackend backend) {
  return backend == GlBackend::kEgl ? "egl" : "osmesa";
}

GlBackend ParseGlBackend(const std::string& name) {
  std::string n = name;
  std::transform(n.begin(), n.end(), n.begin(), [](unsigned char c) { return std::tolower(c); });
  if (n == "egl") return GlBackend::kEgl;
  if (n == "osmesa") return GlBackend::kOsmesa;
  throw std::invalid_argument("unknown OpenGL back-end '" + name + "': expected 'egl' or 'osmesa'");
}

GlBackend DefaultGlBackend() {
  const char* env = std::getenv("RARBOT_GL");
  if (!env || !*env) return GlBackend::kEgl;
  try {
    return ParseGlBackend(env);
  } catch (const std::invalid_argument&) {
    throw std::invalid_argument(std::string("RARBOT_GL='") + env + "': expected 'egl' or 'osmesa'");
  }
}

namespace {
std::string OtherBackendHint(GlBackend failed) {
  return failed == GlBackend::kEgl
             ? "; try the OSMesa back-end instead: RARBOT_GL=osmesa (needs libosmesa6-dev)"
             : "; try the EGL back-end instead: RARBOT_GL=egl (needs libegl-dev libegl-mesa0)";
}
[[noreturn]] void ContextError(GlBackend b, const std::string& what) {
  throw std::runtime_error(std::string("cannot create an OpenGL context with the ") +
                           GlBackendName(b) + " back-end: " + what + OtherBackendHint(b));
}
}  // namespace

// The back-end libraries are loaded at run time (dlopen RTLD_GLOBAL), never linked. Why:
// MuJoCo 2.2.2's GL loader (src/render/glad/glad.c, mjGlad_open_gl) takes its entry points
// from the first of eglGetProcAddress, OSMesaGetProcAddress, glXGetProcAddressARB found in the
// process's GLOBAL symbol scope (dlopen(NULL)), else from the first libGL/libGLX/libEGL/
// libOSMesa in load order. With libEGL linked into the executable it always found
// eglGetProcAddress, whose libglvnd entry points never reach an OSMesa context (gladLoadGL
// error). Loading only the chosen back-end, globally, makes MuJoCo take that back-end's
// loader; the GL back-end is one per process anyway (GlContext::Shared).
namespace {

void* LoadBackendLibrary(GlBackend backend) {
  static const char* const kEgl[] = {"libEGL.so.1", "libEGL.so", nullptr};
  static const char* const kOsmesa[] = {"libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so",
                                        nullptr};
  std::string errors;
  for (const char* const* name = backend == GlBackend::kEgl ? kEgl : kOsmesa; *name; ++name) {
    if (void* handle = dlopen(*name, RTLD_NOW | RTLD_GLOBAL)) return handle;
    errors += std::string(errors.empty() ? "" : "; ") + dlerror();
  }
  ContextError(backend, "cannot load the library (" + errors + ")");
}

template <typename F>
F Symbol(void* library, const char* name, GlBackend backend) {
  void* f = dlsym(library, name);
  if (!f) ContextError(backend, std::string("the library has no ") + name);
  return reinterpret_cast<F>(f);
}

// What MuJoCo's loader will find in the global scope (see above).
bool GloballyVisible(const char* symbol) {
  void* self = dlopen(nullptr, RTLD_NOW | RTLD_GLOBAL);
  return self && dlsym(self, symbol);
}

using OsmesaCreateContextExt = OSMesaContext (*)(GLenum, GLint, GLint, GLint, OSMesaContext);
using OsmesaMakeCurrent = GLboolean (*)(OSMesaContext, void*, GLenum, GLsizei, GLsizei);
using OsmesaDestroyContext = void (*)(OSMesaContext);

}  // namespace

struct GlContext::Impl {
  void* library = nullptr;  // never dlclosed: MuJoCo keeps its function pointers
  // EGL
  PFNEGLGETPROCADDRESSPROC egl_get_proc_address = nullptr;
  PFNEGLINITIALIZEPROC egl_initialize = nullptr;
  PFNEGLCHOOSECONFIGPROC egl_choose_config = nullptr;
  PFNEGLBINDAPIPROC egl_bind_api = nullptr;
  PFNEGLCREATECONTEXTPROC egl_create_context = nullptr;
  PFNEGLMAKECURRENTPROC egl_make_current = nullptr;
  PFNEGLDESTROYCONTEXTPROC egl_destroy_context = nullptr;
  PFNEGLTERMINATEPROC egl_terminate = nullptr;
  PFNEGLGETERRORPROC egl_get_error = nullptr;
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLContext context = EGL_NO_CONTEXT;
  // OSMesa
  OsmesaCreateContextExt osmesa_create = nullptr;
  OsmesaMakeCurrent osmesa_make_current = nullptr;
  OsmesaDestroyContext osmesa_destroy = nullptr;
  OSMesaContext osmesa = nullptr;
  std::vector<unsigned char> buffer;
};

GlContext::GlContext(GlBackend backend) : backend_(backend), impl_(std::make_unique<Impl>()) {
  Impl& g = *impl_;
  g.library = LoadBackendLibrary(backend);
  if (backend == GlBackend::kEgl) {
    g.egl_get_proc_address =
        Symbol<PFNEGLGETPROCADDRESSPROC>(g.library, "eglGetProcAddress", backend);
    g.egl_initialize = Symbol<PFNEGLINITIALIZEPROC>(g.library, "eglInitialize", backend);
    g.egl_choose_config = Symbol<PFNEGLCHOOSECONFIGPROC>(g.library, "eglChooseConfig", backend);
    g.egl_bind_api = Symbol<PFNEGLBINDAPIPROC>(g.library, "eglBindAPI", backend);
    g.egl_create_context = Symbol<PFNEGLCREATECONTEXTPROC>(g.library, "eglCreateContext", backend);
    g.egl_make_current = Symbol<PFNEGLMAKECURRENTPROC>(g.library, "eglMakeCurrent", backend);
    g.egl_destroy_context =
        Symbol<PFNEGLDESTROYCONTEXTPROC>(g.library, "eglDestroyContext", backend);
    g.egl_terminate = Symbol<PFNEGLTERMINATEPROC>(g.library, "eglTerminate", backend);
    g.egl_get_error = Symbol<PFNEGLGETERRORPROC>(g.library, "eglGetError", backend);
    auto get_platform_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
        g.egl_get_proc_address("eglGetPlatformDisplayEXT"));
    if (!get_platform_display) ContextError(backend, "eglGetPlatformDisplayEXT is not available");
    g.display = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    if (g.display == EGL_NO_DISPLAY) ContextError(backend, "no surfaceless Mesa EGL display");
    EGLint major = 0, minor = 0;
    if (!g.egl_initialize(g.display, &major, &minor))
      ContextError(backend,
                   "eglInitialize failed (EGL error 0x" + std::to_string(g.egl_get_error()) + ")");
    const EGLint config_attribs[] = {EGL_RED_SIZE,
                                     8,
                                     EGL_GREEN_SIZE,
                                     8,
                                     EGL_BLUE_SIZE,
                                     8,
                                     EGL_ALPHA_SIZE,
                                     8,
                                     EGL_DEPTH_SIZE,
                                     24,
                                     EGL_STENCIL_SIZE,
                                     8,
                                     EGL_RENDERABLE_TYPE,
                                     EGL_OPENGL_BIT,
                                     EGL_SURFACE_TYPE,
                                     0,
                                     EGL_NONE};
    EGLConfig config;
    EGLint n = 0;
    if (!g.egl_choose_config(g.display, config_attribs, &config, 1, &n) || n < 1)
      ContextError(backend, "no EGL config with RGBA8, depth 24, stencil 8, desktop OpenGL");
    if (!g.egl_bind_api(EGL_OPENGL_API)) ContextError(backend, "eglBindAPI(EGL_OPENGL_API) failed");
    g.context = g.egl_create_context(g.display, config, EGL_NO_CONTEXT, nullptr);
    if (g.context == EGL_NO_CONTEXT) ContextError(backend, "eglCreateContext failed");
  } else {
    if (GloballyVisible("eglGetProcAddress"))
      ContextError(backend,
                   "libEGL is in this process's global symbol scope (linked into the "
                   "executable or loaded with RTLD_GLOBAL), so MuJoCo 2.2.2 would take EGL's GL "
                   "entry points, which never reach an OSMesa context; run OSMesa in a process "
                   "that does not link libEGL");
    g.osmesa_create = Symbol<OsmesaCreateContextExt>(g.library, "OSMesaCreateContextExt", backend);
    g.osmesa_make_current = Symbol<OsmesaMakeCurrent>(g.library, "OSMesaMakeCurrent", backend);
    g.osmesa_destroy = Symbol<OsmesaDestroyContext>(g.library, "OSMesaDestroyContext", backend);
    g.osmesa = g.osmesa_create(OSMESA_RGBA, 24, 8, 0, nullptr);
    if (!g.osmesa) ContextError(backend, "OSMesaCreateContextExt failed");
    g.buffer.resize(4 * 4 * 4);  // rendering goes to MuJoCo's offscreen framebuffer object
  }
  // Check that it can be made current now, so that a broken set-up fails here, clearly.
  MakeCurrent();
  Release();
}

GlContext::~GlContext() {
  Impl& g = *impl_;
  if (g.context != EGL_NO_CONTEXT) {
    g.egl_make_current(g.display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    g.egl_destroy_context(g.display, g.context);
  }
  if (g.display != EGL_NO_DISPLAY) g.egl_terminate(g.display);
  if (g.osmesa) g.osmesa_destroy(g.osmesa);
}

void GlContext::MakeCurrent() {
  Impl& g = *impl_;
  if (backend_ == GlBackend::kEgl) {
    if (!g.egl_make_current(g.display, EGL_NO_SURFACE, EGL_NO_SURFACE, g.context))
      ContextError(backend_, "eglMakeCurrent failed");
  } else {
    if (!g.osmesa_make_current(g.osmesa, g.buffer.data(), GL_UNSIGNED_BYTE, 4, 4))
      ContextError(backend_, "OSMesaMakeCurrent failed");
  }
}

void GlContext::Release() {
  Impl& g = *impl_;
  if (backend_ == GlBackend::kEgl) {
    g.egl_make_current(g.display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  } else {
    g.osmesa_make_current(nullptr, nullptr, 0, 0, 0);
  }
}

GlContext& GlContext::Shared(GlBackend backend) {
  // MuJoCo loads its OpenGL function table once per process, from the first context it sees:
  // the entry points of the other back-end would be no-ops. So one back-end per process.
  static std::mutex mutex;
  static GlContext* context = nullptr;  // intentionally never freed (see header)
  std::lock_guard<std::mutex> lock(mutex);
  if (!context) {
    context = new GlContext(backend);
  } else if (context->backend() != backend) {
    throw std::runtime_error(
        std::string("cannot render with the ") + GlBackendName(backend) +
        " back-end: this process already renders with " + GlBackendName(context->backend()) +
        " (MuJoCo's OpenGL function table is process-wide: one back-end per process); "
        "choose it before the first render with RARBOT_GL=egl|osmesa");
  }
  return *context;
}

GlContext::Scope::Scope(GlContext& context) : context_(context) {
  context_.mutex_.lock();
  try {
    context_.MakeCurrent();
  } catch (...) {
    context_.mutex_.unlock();
    throw;
  }
}

GlContext::Scope::~Scope() {
  context_.Release();
  context_.mutex_.unlock();
}

namespace {

// MuJoCo's default error handler exits the process ("Press Enter to exit"); rendering errors
// must reach the caller (Python users) as exceptions instead.
[[noreturn]] void ThrowMujocoError(const char* message) {
  throw std::runtime_error(std::string("MuJoCo: ") + message);
}
void InstallMujocoErrorHandler() {
  static const bool installed = [] {
    if (!mju_user_error) mju_user_error = ThrowMujocoError;
    return true;
  }();
  (void)installed;
}

}  // namespace

struct Renderer::Impl {
  GlContext* gl = nullptr;
  mjvScene scene;
  mjvOption option;
  mjvCamera camera;
  mjrContext context;
  const mjModel* model = nullptr;
  int offwidth = 0, offheight = 0;
  std::vector<unsigned char> rgb;
  std::vector<float> depth;
};

Renderer::Renderer(const World& world) : Renderer(world, DefaultGlBackend()) {}

Renderer::Renderer(const World& world, GlBackend backend) : impl_(std::make_unique<Impl>()) {
  impl_->gl = &GlContext::Shared(backend);
  GlContext::Scope current(*impl_->gl);
  impl_->model = world.model();
  mjv_defaultScene(&impl_->scene);
  mjv_defaultOption(&impl_->option);
  mjv_defaultCamera(&impl_->camera);
  mjr_defaultContext(&impl_->context);
  InstallMujocoErrorHandler();
  mjv_makeScene(world.model(), &impl_->scene, 2000);
  try {
    mjr_makeContext(world.model(), &impl_->context, mjFONTSCALE_100);
  } catch (const std::runtime_error& e) {
    mjv_freeScene(&impl_->scene);
    std::string why = e.what();
    if (backend == GlBackend::kOsmesa)
      why +=
          " (MuJoCo 2.2.2 takes its GL entry points from the first of eglGetProcAddress, "
          "OSMesaGetProcAddress, glXGetProcAddressARB in the global symbol scope)";
    throw std::runtime_error(
        std::string("sim::Renderer: cannot set up MuJoCo rendering with the ") +
        GlBackendName(backend) + " back-end: " + why + OtherBackendHint(backend));
  }
  mjr_setBuffer(mjFB_OFFSCREEN, &impl_->context);
  if (impl_->context.currentBuffer != mjFB_OFFSCREEN) {
    mjr_freeContext(&impl_->context);
    mjv_freeScene(&impl_->scene);
    throw std::runtime_error(
        std::string("sim::Renderer: the offscreen framebuffer is not supported by the ") +
        GlBackendName(backend) + " context" + OtherBackendHint(backend));
  }
  impl_->offwidth = impl_->context.offWidth;
  impl_->offheight = impl_->context.offHeight;
  options_.shadows = world.config().shadows;
  options_.offsamples = world.config().offsamples;
}

Renderer::~Renderer() {
  GlContext::Scope current(*impl_->gl);
  mjr_freeContext(&impl_->context);
  mjv_freeScene(&impl_->scene);
}

GlBackend Renderer::backend() const { return impl_->gl->backend(); }

void Renderer::RenderInto(World& world, int camera_id, RgbdImage& out) {
  if (world.model() != impl_->model)
    throw std::logic_error("sim::Renderer: built for another World (make one Renderer per World)");
  const int w = out.width, h = out.height;
  if (w <= 0 || h <= 0 || w > impl_->offwidth || h > impl_->offheight)
    throw std::invalid_argument("sim::Renderer: image " + std::to_string(h) + "x" +
                                std::to_string(w) + " must be within the offscreen buffer " +
                                std::to_string(impl_->offheight) + "x" +
                                std::to_string(impl_->offwidth));
  GlContext::Scope current(*impl_->gl);
  // Renderers share the context: bind this one's offscreen buffer.
  mjr_setBuffer(mjFB_OFFSCREEN, &impl_->context);
  world.Kinematics();
  impl_->camera.type = mjCAMERA_FIXED;
  impl_->camera.fixedcamid = camera_id;
  mjv_updateScene(world.model(), world.data(), &impl_->option, nullptr, &impl_->camera, mjCAT_ALL,
                  &impl_->scene);
  impl_->scene.flags[mjRND_SHADOW] = options_.shadows ? 1 : 0;
  const mjrRect viewport{0, 0, w, h};
  mjr_render(viewport, &impl_->scene, &impl_->context);
  const size_t n = static_cast<size_t>(w) * h;
  impl_->rgb.resize(3 * n);
  impl_->depth.resize(n);
  mjr_readPixels(impl_->rgb.data(), depth_ ? impl_->depth.data() : nullptr, viewport,
                 &impl_->context);
  out.rgb.resize(3 * n);
  out.depth.resize(n);
  // GL rows start at the bottom: flip to top-first.
  const size_t row = 3 * static_cast<size_t>(w);
  for (int r = 0; r < h; ++r)
    std::memcpy(out.rgb.data() + r * row, impl_->rgb.data() + (h - 1 - r) * row, row);
  if (depth_) {
    const double extent = world.model()->stat.extent;
    const double near_m = world.model()->vis.map.znear * extent;
    const double far_m = world.model()->vis.map.zfar * extent;
    for (int r = 0; r < h; ++r) {
      const float* src = impl_->depth.data() + static_cast<size_t>(h - 1 - r) * w;
      float* dst = out.depth.data() + static_cast<size_t>(r) * w;
      for (int c = 0; c < w; ++c) dst[c] = MetricDepth(src[c], near_m, far_m);
    }
  } else {
    std::fill(out.depth.begin(), out.depth.end(), 0.0f);
  }
}

RgbdImage Renderer::Render(World& world, const std::string& camera, int height, int width) {
  RgbdImage out(height, width);
  RenderInto(world, world.CameraId(camera), out);
  return out;
}

RgbdImage Renderer::RenderWrist(World& world) {
  const auto& c = world.config().wrist_camera;
  return Render(world, kWristCamera, c.height, c.width);
}

RgbdImage Renderer::RenderThirdPerson(World& world) {
  const auto& c = world.config().third_person_camera;
  return Render(world, kThirdPersonCamera, c.height, c.width);
}

}  // namespace rarbot::sim
