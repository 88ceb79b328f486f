// The alignment network f_theta(o_live, o_b) -> d^E (paper Sec. III-C-2), loaded from a
// TorchScript artefact exported by `rarbot train-align` / `rarbot export-align`. Preprocessing
// and de-normalisation live inside the artefact, so Predict() returns metres and radians in the
// yaw frame of the live end-effector pose (see geometry.h).
#pragma once

#include <filesystem>
#include <memory>
#include <vector>

#include "rarbot/geometry.h"
#include "rarbot/image.h"
#include "rarbot/models/manifest.h"
#include "rarbot/models/model_options.h"

namespace rarbot {

class AlignmentModel {
 public:
  // Loads models/<name>/ (manifest.json + artefact). Throws ModelError naming the file and
  // field when the manifest is invalid, the kind is not "alignment", or the sha256 differs.
  static AlignmentModel Load(const std::filesystem::path& dir, const ModelOptions& options = {});

  // One live observation and the goal (bottleneck) observation, both image_size of the
  // manifest, finite depth. Throws ModelError on bad input or a non-finite output. A model
  // whose manifest says goal_conditioned false takes an empty goal (RgbdImage{}): its forward
  // ignores the goal inputs, which get a blank image of the manifest's size.
  Pose4 Predict(const RgbdImage& live, const RgbdImage& goal) const;
  // Batched: live[i] against goal[i].
  std::vector<Pose4> PredictBatch(const std::vector<RgbdImage>& live,
                                  const std::vector<RgbdImage>& goal) const;

  const ModelManifest& manifest() const;
  // What Predict runs: "aoti" (the manifest's backend) or "torchscript" (PredictBatch always
  // runs the TorchScript: the package is compiled for batch 1).
  const char* BackendName() const;
  bool GoalConditioned() const { return manifest().goal_conditioned; }

 private:
  struct Impl;
  explicit AlignmentModel(std::shared_ptr<Impl> impl);
  std::shared_ptr<Impl> impl_;  // torch stays out of this header
};

}  // namespace rarbot
