// Headless OpenGL rendering of a World: EGL (surfaceless Mesa platform) or OSMesa, no X
// server. RGB uint8 HWC with row 0 at the top, metric depth float32 in metres along the
// optical axis (z = near / (1 - d (1 - near / far)) from the depth buffer value d).
//
// One back-end per process (the first Renderer's): MuJoCo's GL function table is global.
// The back-end library (libEGL.so.1 / libOSMesa.so.8) is dlopened (RTLD_GLOBAL) when the
// first context is made, not linked: MuJoCo 2.2.2 takes its GL entry points from whichever
// *GetProcAddress is globally visible (EGL's first), so a linked libEGL broke OSMesa. An
// OSMesa context in a process whose executable links libEGL itself fails with that reason.
// Threading: an OpenGL context is current on at most one thread at a time. There is one
// process-wide context (GlContext::Shared, created on first use, kept for the process's
// life); every Renderer call takes that context's lock, makes it current, works and releases
// it again. So Renderers (and SimRobots) may be created on one thread and used from another
// (e.g. a control loop in a worker thread); calls on the same back-end are serialised.
#pragma once

#include <memory>
#include <mutex>
#include <string>

#include "rarbot/image.h"
#include "rarbot/sim/world.h"

namespace rarbot::sim {

enum class GlBackend { kEgl, kOsmesa };

// "egl" / "osmesa" (what RARBOT_GL accepts).
const char* GlBackendName(GlBackend backend);
// Parses "egl" / "osmesa" (case-insensitive); throws std::invalid_argument otherwise.
GlBackend ParseGlBackend(const std::string& name);
// RARBOT_GL when set (throws on a bad value, naming the variable), else EGL.
GlBackend DefaultGlBackend();

// One OpenGL context (plus its dummy OSMesa buffer). Creation failure throws
// std::runtime_error naming the back-end, the failing call and how to pick the other one.
class GlContext {
 public:
  // The process-wide context (never destroyed: Mesa's exit handlers and static destruction
  // order make tearing it down at exit unsafe). One back-end per process: MuJoCo loads its GL
  // function table once, so asking for the other back-end later throws std::runtime_error.
  static GlContext& Shared(GlBackend backend);
  explicit GlContext(GlBackend backend);
  ~GlContext();
  GlContext(const GlContext&) = delete;
  GlContext& operator=(const GlContext&) = delete;
  GlBackend backend() const { return backend_; }

  // Holds the context's lock with the context current on the calling thread; releases both.
  class Scope {
   public:
    explicit Scope(GlContext& context);
    ~Scope();
    Scope(const Scope&) = delete;
    Scope& operator=(const Scope&) = delete;

   private:
    GlContext& context_;
  };

 private:
  void MakeCurrent();
  void Release();
  GlBackend backend_;
  std::mutex mutex_;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct RenderOptions {
  bool shadows = false;
  int offsamples = 0;  // informational: the MSAA of the offscreen buffer is set in the MJCF
};

// Renders one World (the mjrContext holds that model's meshes and textures: build a new
// Renderer for a new World).
class Renderer {
 public:
  // Uses the calling thread's context of `backend` (DefaultGlBackend() when not given).
  explicit Renderer(const World& world);
  Renderer(const World& world, GlBackend backend);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Renders camera `camera` (a name in the world's MJCF) at height x width (at most the
  // offscreen size, the largest configured camera). Updates kinematics first.
  RgbdImage Render(World& world, const std::string& camera, int height, int width);
  RgbdImage RenderWrist(World& world);        // wrist camera at its configured intrinsics
  RgbdImage RenderThirdPerson(World& world);  // third-person camera, RGB and depth
  // Renders into an existing image (no allocation when the size matches).
  void RenderInto(World& world, int camera_id, RgbdImage& out);

  GlBackend backend() const;
  const RenderOptions& options() const { return options_; }
  void set_options(const RenderOptions& options) { options_ = options; }
  bool depth_enabled() const { return depth_; }
  void set_depth_enabled(bool on) { depth_ = on; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  RenderOptions options_;
  bool depth_ = true;
};

// Converts an OpenGL depth-buffer value to metric depth (metres) for near/far planes.
inline float MetricDepth(float d, double near_m, double far_m) {
  return static_cast<float>(near_m / (1.0 - d * (1.0 - near_m / far_m)));
}

}  // namespace rarbot::sim
