#include "deploy/runner.h"

#include <cstdio>
#include <stdexcept>

#include "rarbot/runtime/memory.h"
#include "rarbot/runtime/safety.h"

namespace rarbot::deploy {
namespace {

using namespace rarbot::runtime;

// The driver's camera model for the registration refinement; refuses --refine without one,
// naming the options that give it, instead of assuming the simulator's lens.
void CameraForRefinement(const RobotInfo& info, bool fovy_given, bool camera_xy_given,
                         RuntimeConfig& config) {
  if (!config.align.refine.enabled) return;
  if (info.camera) {
    if (!fovy_given) config.align.refine.fovy_deg = info.camera->FovyDeg();
    if (!camera_xy_given) {
      config.align.refine.camera_x_m = info.camera->offset_x_m;
      config.align.refine.camera_y_m = info.camera->offset_y_m;
    }
    return;
  }
  if (!fovy_given || !camera_xy_given)
    throw std::invalid_argument("--refine needs the wrist camera's model, and driver '" +
                                info.driver +
                                "' states none: pass --fovy and --camera-xy (or run without "
                                "--refine)");
}

void PrintRuntime(Runtime& runtime, const MethodOptions& method) {
  if (runtime.has_encoder())
    std::printf(
        "rarbot-deploy: method %s, %zu demos, %d feature rows (encoder %s, index %s), "
        "alignment %s\n",
        method.method.c_str(), runtime.memory().demos.size(), runtime.memory().index->Size(),
        runtime.encoder().EncoderName().c_str(), runtime.memory().index->Kind().c_str(),
        runtime.aligner().Name().c_str());
  else
    std::printf("rarbot-deploy: method %s, no retrieval, alignment %s (no goal)\n",
                method.method.c_str(), runtime.aligner().Name().c_str());
  if (const Policy* p = runtime.interaction_policy())
    std::printf("rarbot-deploy: interaction by policy %s, %d steps after the alignment\n",
                p->Name().c_str(), method.policy.max_steps);
  if (const auto& missing = runtime.memory().demos_without_features; !missing.empty()) {
    std::string names;
    for (const std::string& n : missing) names += (names.empty() ? "" : ", ") + n;
    std::fprintf(stderr,
                 "rarbot-deploy: warning: %zu demos have no features of this encoder and are "
                 "left out of retrieval: %s\n",
                 missing.size(), names.c_str());
  }
}

}  // namespace

Runner Runner::Load(const DeployOptions& o) {
  CheckMethodPaths(o.method, o.paths);
  Runner r;
  if (UsesRuntime(o.method)) {
    r.runtime_ = LoadMethodRuntime(o.method, o.paths, o.config);
    PrintRuntime(*r.runtime_, o.method);
    // The in-process simulator builds its scenes from the catalog of --catalog-seed.
    if (o.robot.url == "sim") CheckCatalogSeed(r.runtime_->memory(), o.robot.catalog_seed);
  } else {
    r.policy_ = LoadPolicyRunner(o.method, o.paths, o.config);
    std::printf("rarbot-deploy: method %s, policy %s, %d steps per episode\n",
                o.method.method.c_str(), r.policy_->policy().Name().c_str(),
                o.method.policy.max_steps);
  }
  return r;
}

void Runner::ConfigureFor(const RobotInfo& info, const std::string& label, const DeployOptions& o) {
  // The workspace box: --workspace, else the driver's; a real arm without one is refused.
  SafetyLimits limits =
      LimitsForRobot(runtime_ ? runtime_->config().safety : policy_->safety(), info);
  if (!o.workspace.empty()) {
    limits.workspace_min = Vec3(o.workspace[0], o.workspace[1], o.workspace[2]);
    limits.workspace_max = Vec3(o.workspace[3], o.workspace[4], o.workspace[5]);
  } else if (!(info.workspace_min && info.workspace_max)) {
    throw std::invalid_argument("robot " + label + " (driver '" + info.driver +
                                "') states no workspace box: pass --workspace xmin ymin zmin "
                                "xmax ymax zmax (metres, world frame)");
  }
  // Blocking alignment moves run at the driver's own speed: it must not exceed the runtime's.
  if (info.max_linear_speed > limits.max_linear_speed ||
      info.max_angular_speed > limits.max_angular_speed)
    throw std::invalid_argument(
        "robot " + label + " moves at up to " + std::to_string(info.max_linear_speed) + " m/s, " +
        std::to_string(info.max_angular_speed) +
        " rad/s: above the runtime's limits (SafetyLimits.max_linear_speed " +
        std::to_string(limits.max_linear_speed) + " m/s, max_angular_speed " +
        std::to_string(limits.max_angular_speed) + " rad/s); lower the driver's speed");
  if (policy_) {
    policy_->SetSafetyLimits(limits);
    return;
  }
  runtime_->SetSafetyLimits(limits);
  RuntimeConfig robot_config = runtime_->config();
  CameraForRefinement(info, o.fovy_given, o.camera_xy_given, robot_config);
  runtime_->SetAlignConfig(robot_config.align);  // the refinement's camera: this driver's
}

EpisodeRecord Runner::RunEpisode(Robot& robot, int index, std::uint64_t seed,
                                 const JudgedEpisodeOptions& options) {
  if (runtime_) return RunJudgedEpisode(*runtime_, robot, index, seed, options);
  return RunJudgedEpisode([this](Robot& r, int e) { return policy_->RunEpisode(r, e); }, robot,
                          index, seed, options);
}

}  // namespace rarbot::deploy
