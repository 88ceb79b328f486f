#include "rarbot/models/encoder_model.h"

#include <c10/core/InferenceMode.h>
#include <torch/script.h>

#include <cstring>

#include "image_tensor.h"

namespace rarbot {

struct EncoderModel::Impl {
  ModelManifest manifest;
  mutable torch::jit::script::Module module;
};

EncoderModel::EncoderModel(std::shared_ptr<Impl> impl) : impl_(std::move(impl)) {}

EncoderModel EncoderModel::Load(const std::filesystem::path& dir, const ModelOptions& options) {
  auto impl = std::make_shared<Impl>();
  impl->manifest = ModelManifest::Load(dir);
  impl->manifest.RequireKind(kModelKindEncoder);
  models_internal::CheckSpecs(impl->manifest, {"uint8", "float32"});
  if (options.verify_sha256) impl->manifest.VerifyArtifact();
  if (options.intra_op_threads > 0) at::set_num_threads(options.intra_op_threads);
  impl->module = models_internal::LoadScript(impl->manifest);
  return EncoderModel(std::move(impl));
}

int EncoderModel::Dim() const { return impl_->manifest.encoder->dim; }
const std::string& EncoderModel::EncoderName() const { return impl_->manifest.encoder->name; }
const std::string& EncoderModel::WeightsHash() const {
  return impl_->manifest.encoder->weights_hash;
}
const ModelManifest& EncoderModel::manifest() const { return impl_->manifest; }

void EncoderModel::Encode(const RgbdImage& image, std::span<float> out) const {
  const auto& m = impl_->manifest;
  if (out.size() != static_cast<size_t>(Dim()))
    throw ModelError(m.file.string() + ": Encode: output buffer holds " +
                     std::to_string(out.size()) +
                     " floats, expected encoder.dim = " + std::to_string(Dim()));
  models_internal::CheckImage(image, m, "image");
  c10::InferenceMode guard;
  auto [rgb, depth] = models_internal::ToTensors({&image});
  c10::IValue result;
  try {
    result = impl_->module.forward({rgb, depth});
  } catch (const c10::Error& e) {
    throw ModelError(m.ArtifactPath().string() +
                     ": forward() failed: " + e.what_without_backtrace());
  }
  auto t = models_internal::CheckOutput(result, m, 1, Dim());
  std::memcpy(out.data(), t.data_ptr<float>(), out.size() * sizeof(float));
}

std::vector<float> EncoderModel::Encode(const RgbdImage& image) const {
  std::vector<float> out(static_cast<size_t>(Dim()));
  Encode(image, out);
  return out;
}

}  // namespace rarbot
