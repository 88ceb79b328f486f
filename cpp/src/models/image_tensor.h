// Internal to rarbot_models: RgbdImage <-> torch tensors, input checks shared by the models.
#pragma once

#include <ATen/Parallel.h>
#include <torch/script.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "rarbot/image.h"
#include "rarbot/models/manifest.h"

namespace rarbot::models_internal {

// Throws ModelError unless `img` has the manifest's image size, consistent buffers and finite
// depth.
inline void CheckImage(const RgbdImage& img, const ModelManifest& m, const std::string& what) {
  const std::string where = m.file.string() + ": " + what + ": ";
  if (img.height != m.image_height || img.width != m.image_width)
    throw ModelError(where + "image size " + std::to_string(img.height) + "x" +
                     std::to_string(img.width) + ", expected " + std::to_string(m.image_height) +
                     "x" + std::to_string(m.image_width) + " (manifest image_size)");
  const size_t n = static_cast<size_t>(img.height) * img.width;
  if (img.rgb.size() != n * 3)
    throw ModelError(where + "rgb has " + std::to_string(img.rgb.size()) +
                     " bytes, expected H*W*3 = " + std::to_string(n * 3));
  if (img.depth.size() != n)
    throw ModelError(where + "depth has " + std::to_string(img.depth.size()) +
                     " values, expected H*W = " + std::to_string(n));
  for (size_t i = 0; i < n; ++i)
    if (!std::isfinite(img.depth[i]))
      throw ModelError(where + "depth[" + std::to_string(i) +
                       "] is not finite (NaN or Inf); expected metres");
}

// Stacks images into rgb u8[B,H,W,3] and depth f32[B,H,W] (copies; the images may be
// temporaries). For batches: a single image goes through Runner::RunOne's reused tensors.
inline std::pair<torch::Tensor, torch::Tensor> ToTensors(
    const std::vector<const RgbdImage*>& imgs) {
  const int64_t b = static_cast<int64_t>(imgs.size());
  const int64_t h = imgs.front()->height, w = imgs.front()->width;
  auto rgb = torch::empty({b, h, w, 3}, torch::kUInt8);
  auto depth = torch::empty({b, h, w}, torch::kFloat32);
  for (int64_t i = 0; i < b; ++i) {
    std::memcpy(rgb[i].data_ptr<uint8_t>(), imgs[i]->rgb.data(), imgs[i]->rgb.size());
    std::memcpy(depth[i].data_ptr<float>(), imgs[i]->depth.data(),
                imgs[i]->depth.size() * sizeof(float));
  }
  return {rgb, depth};
}

// Checks a model output: float32 [B, cols], finite. Reads the values in place (no tensor
// operations, so no allocation for a contiguous output).
inline torch::Tensor CheckOutput(const torch::Tensor& out, const ModelManifest& m, int64_t batch,
                                 int64_t cols) {
  auto t = out.contiguous();
  if (t.scalar_type() != torch::kFloat32 || t.dim() != 2 || t.size(0) != batch ||
      (cols > 0 && t.size(1) != cols))
    throw ModelError(m.ArtifactPath().string() + ": forward() returned " +
                     std::string(c10::toString(t.scalar_type())) + " of shape " +
                     c10::str(t.sizes()) + ", expected float32 [" + std::to_string(batch) + ", " +
                     (cols > 0 ? std::to_string(cols) : std::string("D")) + "]");
  const float* p = t.data_ptr<float>();
  for (int64_t i = 0, n = t.numel(); i < n; ++i)
    if (!std::isfinite(p[i]))
      throw ModelError(m.ArtifactPath().string() + ": forward() returned non-finite values");
  return t;
}

// Checks the manifest's tensor specs against the runtime contract: dtypes in order.
inline void CheckSpecs(const ModelManifest& m, const std::vector<std::string>& input_dtypes) {
  if (m.inputs.size() != input_dtypes.size())
    throw ModelError(m.file.string() + ": field 'inputs': " + std::to_string(m.inputs.size()) +
                     " inputs, expected " + std::to_string(input_dtypes.size()) + " for kind \"" +
                     m.kind + "\"");
  for (size_t i = 0; i < input_dtypes.size(); ++i)
    if (m.inputs[i].dtype != input_dtypes[i])
      throw ModelError(m.file.string() + ": field 'inputs[" + std::to_string(i) +
                       "].dtype': expected \"" + input_dtypes[i] + "\", got \"" +
                       m.inputs[i].dtype + "\"");
  if (m.outputs.size() != 1 || m.outputs[0].dtype != "float32")
    throw ModelError(m.file.string() + ": field 'outputs': expected one float32 output");
}

}  // namespace rarbot::models_internal
