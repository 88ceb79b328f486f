#include "rarbot/models/policy_model.h"

#include "image_tensor.h"
#include "runner.h"

namespace rarbot {

struct PolicyModel::Impl {
  ModelManifest manifest;
  std::unique_ptr<models_internal::Runner> runner;
};

PolicyModel::PolicyModel(std::shared_ptr<Impl> impl) : impl_(std::move(impl)) {}

namespace {
void CheckPolicySpecs(const ModelManifest& m) {
  const std::string where = m.file.string() + ": field ";
  if (m.inputs.size() != 2 || m.inputs[0].dtype != "uint8" || m.inputs[1].dtype != "float32")
    throw ModelError(where + "'inputs': expected (rgb uint8, depth float32) for kind \"policy\"");
  auto is = [](const TensorSpec& s, std::int64_t cols) {
    return s.dtype == "float32" && s.shape.size() == 2 && s.shape[1] == cols;
  };
  if (m.outputs.size() != 2 || !is(m.outputs[0], 6) || !is(m.outputs[1], 1))
    throw ModelError(where +
                     "'outputs': expected (twist float32 [B, 6], gripper float32 [B, 1]) for "
                     "kind \"policy\"");
}
}  // namespace

PolicyModel PolicyModel::Load(const std::filesystem::path& dir, const ModelOptions& options) {
  auto impl = std::make_shared<Impl>();
  impl->manifest = ModelManifest::Load(dir);
  impl->manifest.RequireKind(kModelKindPolicy);
  CheckPolicySpecs(impl->manifest);
  if (options.verify_sha256) impl->manifest.VerifyArtifact();
  models_internal::SetIntraOpThreads(options.intra_op_threads);
  impl->runner = std::make_unique<models_internal::Runner>(impl->manifest, options, 1);
  return PolicyModel(std::move(impl));
}

const ModelManifest& PolicyModel::manifest() const { return impl_->manifest; }

PolicyModel::Action PolicyModel::Act(const RgbdImage& image) const {
  const auto& m = impl_->manifest;
  models_internal::CheckImage(image, m, "image");
  const auto out = impl_->runner->RunOne({&image});
  if (out.size() != 2)
    throw ModelError(m.ArtifactPath().string() +
                     ": forward() returned no (twist, gripper) pair (expected kind \"policy\")");
  const torch::Tensor twist = models_internal::CheckOutput(out[0], m, 1, 6);
  const torch::Tensor grip = models_internal::CheckOutput(out[1], m, 1, 1);
  const float* t = twist.data_ptr<float>();
  Action a;
  a.twist.v = Vec3(t[0], t[1], t[2]);
  a.twist.w = Vec3(t[3], t[4], t[5]);
  a.gripper = grip.data_ptr<float>()[0];
  return a;
}

}  // namespace rarbot
