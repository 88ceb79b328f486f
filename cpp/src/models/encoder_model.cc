#include "rarbot/models/encoder_model.h"

#include <cstring>

#include "image_tensor.h"
#include "runner.h"

namespace rarbot {

struct EncoderModel::Impl {
  ModelManifest manifest;
  std::unique_ptr<models_internal::Runner> runner;
};

EncoderModel::EncoderModel(std::shared_ptr<Impl> impl) : impl_(std::move(impl)) {}

EncoderModel EncoderModel::Load(const std::filesystem::path& dir, const ModelOptions& options) {
  auto impl = std::make_shared<Impl>();
  impl->manifest = ModelManifest::Load(dir);
  impl->manifest.RequireKind(kModelKindEncoder);
  models_internal::CheckSpecs(impl->manifest, {"uint8", "float32"});
  if (options.verify_sha256) impl->manifest.VerifyArtifact();
  models_internal::SetIntraOpThreads(options.intra_op_threads);
  impl->runner = std::make_unique<models_internal::Runner>(impl->manifest, options, 1);
  return EncoderModel(std::move(impl));
}

int EncoderModel::Dim() const { return impl_->manifest.encoder->dim; }
const std::string& EncoderModel::EncoderName() const { return impl_->manifest.encoder->name; }
const std::string& EncoderModel::WeightsHash() const {
  return impl_->manifest.encoder->weights_hash;
}
const ModelManifest& EncoderModel::manifest() const { return impl_->manifest; }
const char* EncoderModel::BackendName() const { return impl_->runner->BackendName(); }

void EncoderModel::Encode(const RgbdImage& image, std::span<float> out) const {
  const auto& m = impl_->manifest;
  if (out.size() != static_cast<size_t>(Dim()))
    throw ModelError(m.file.string() + ": Encode: output buffer holds " +
                     std::to_string(out.size()) +
                     " floats, expected encoder.dim = " + std::to_string(Dim()));
  models_internal::CheckImage(image, m, "image");
  const auto result = impl_->runner->RunOne({&image});
  if (result.size() != 1)
    throw ModelError(m.ArtifactPath().string() + ": forward() returned " +
                     std::to_string(result.size()) + " outputs, expected 1 (features)");
  auto t = models_internal::CheckOutput(result[0], m, 1, Dim());
  std::memcpy(out.data(), t.data_ptr<float>(), out.size() * sizeof(float));
}

std::vector<float> EncoderModel::Encode(const RgbdImage& image) const {
  std::vector<float> out(static_cast<size_t>(Dim()));
  Encode(image, out);
  return out;
}

}  // namespace rarbot
