#include "rarbot/models/alignment_model.h"

#include "image_tensor.h"
#include "runner.h"

namespace rarbot {

struct AlignmentModel::Impl {
  ModelManifest manifest;
  std::unique_ptr<models_internal::Runner> runner;
  RgbdImage blank_goal;  // the goal inputs of a non-goal-conditioned model (ignored by it)

  // The goal a non-goal-conditioned model is given when the caller has none.
  const RgbdImage& Goal(const RgbdImage& goal) const {
    return !manifest.goal_conditioned && goal.empty() ? blank_goal : goal;
  }
};

AlignmentModel::AlignmentModel(std::shared_ptr<Impl> impl) : impl_(std::move(impl)) {}

AlignmentModel AlignmentModel::Load(const std::filesystem::path& dir, const ModelOptions& options) {
  auto impl = std::make_shared<Impl>();
  impl->manifest = ModelManifest::Load(dir);
  impl->manifest.RequireKind(kModelKindAlignment);
  models_internal::CheckSpecs(impl->manifest, {"uint8", "float32", "uint8", "float32"});
  if (options.verify_sha256) impl->manifest.VerifyArtifact();
  models_internal::SetIntraOpThreads(options.intra_op_threads);
  impl->runner = std::make_unique<models_internal::Runner>(impl->manifest, options, 2);
  if (!impl->manifest.goal_conditioned)
    impl->blank_goal = RgbdImage(impl->manifest.image_height, impl->manifest.image_width);
  return AlignmentModel(std::move(impl));
}

const ModelManifest& AlignmentModel::manifest() const { return impl_->manifest; }
const char* AlignmentModel::BackendName() const { return impl_->runner->BackendName(); }

std::vector<Pose4> AlignmentModel::PredictBatch(const std::vector<RgbdImage>& live,
                                                const std::vector<RgbdImage>& goal) const {
  const auto& m = impl_->manifest;
  if (live.empty() || live.size() != goal.size())
    throw ModelError(
        m.file.string() +
        ": PredictBatch: expected equal, non-zero numbers of live and goal images, got " +
        std::to_string(live.size()) + " and " + std::to_string(goal.size()));
  std::vector<const RgbdImage*> lp, gp;
  for (size_t i = 0; i < live.size(); ++i) {
    models_internal::CheckImage(live[i], m, "live image " + std::to_string(i));
    const RgbdImage& g = impl_->Goal(goal[i]);
    models_internal::CheckImage(g, m, "goal image " + std::to_string(i));
    lp.push_back(&live[i]);
    gp.push_back(&g);
  }
  auto [rgb_l, depth_l] = models_internal::ToTensors(lp);
  auto [rgb_g, depth_g] = models_internal::ToTensors(gp);
  const auto out = impl_->runner->RunBatch({rgb_l, depth_l, rgb_g, depth_g});
  if (out.size() != 1)
    throw ModelError(m.ArtifactPath().string() + ": forward() returned " +
                     std::to_string(out.size()) + " outputs, expected 1 (displacement)");
  auto t = models_internal::CheckOutput(out[0], m, static_cast<int64_t>(live.size()), 4);
  const float* p = t.data_ptr<float>();
  std::vector<Pose4> result(live.size());
  for (size_t i = 0; i < live.size(); ++i)
    result[i] = {p[4 * i], p[4 * i + 1], p[4 * i + 2], p[4 * i + 3]};
  return result;
}

Pose4 AlignmentModel::Predict(const RgbdImage& live, const RgbdImage& goal) const {
  const auto& m = impl_->manifest;
  models_internal::CheckImage(live, m, "live image");
  const RgbdImage& g = impl_->Goal(goal);
  models_internal::CheckImage(g, m, "goal image");
  const auto out = impl_->runner->RunOne({&live, &g});
  if (out.size() != 1)
    throw ModelError(m.ArtifactPath().string() + ": forward() returned " +
                     std::to_string(out.size()) + " outputs, expected 1 (displacement)");
  auto t = models_internal::CheckOutput(out[0], m, 1, 4);
  const float* p = t.data_ptr<float>();
  return {p[0], p[1], p[2], p[3]};
}

}  // namespace rarbot
