// A closed-loop policy exported by Python (the BC baseline, rarbot train-bc): TorchScript
// forward(rgb u8[B,H,W,3], depth f32[B,H,W]) -> (twist f32[B,6], gripper f32[B,1]), the twist in
// the end-effector frame (m/s, rad/s), preprocessing and de-normalisation inside. Loaded through
// its manifest (kind "policy", with policy.method and policy.dt, the control period it learnt).
#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include "rarbot/geometry.h"
#include "rarbot/image.h"
#include "rarbot/models/manifest.h"
#include "rarbot/models/model_options.h"

namespace rarbot {

class PolicyModel {
 public:
  // Throws ModelError naming the manifest and field: another kind (an aligner given as a
  // policy), inputs other than (uint8, float32), outputs other than float32 [B, 6] and [B, 1].
  static PolicyModel Load(const std::filesystem::path& dir, const ModelOptions& options = {});

  struct Action {
    Twist twist;
    double gripper = 0;
  };
  // Throws ModelError for an image of another size or non-finite depth, or outputs that are
  // not finite or have the wrong shape.
  Action Act(const RgbdImage& image) const;

  const ModelManifest& manifest() const;

 private:
  struct Impl;
  explicit PolicyModel(std::shared_ptr<Impl> impl);
  std::shared_ptr<Impl> impl_;
};

}  // namespace rarbot
