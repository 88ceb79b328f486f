// Internal to rarbot_models: one network's forward, through the TorchScript artefact or the
// manifest's compiled backend (an AOTInductor package, for the batch it was compiled for), with
// the batch-1 input tensors allocated once at load and reused by every forward.
#pragma once

#include <torch/script.h>

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "rarbot/image.h"
#include "rarbot/models/manifest.h"
#include "rarbot/models/model_options.h"

namespace torch::inductor {
class AOTIModelPackageLoader;
}

namespace rarbot::models_internal {

// Sets LibTorch's intra-op threads (process-wide) when n > 0 and it differs from the current
// setting: set once per process in practice, so a second model's Load neither resets the pool
// nor logs LibTorch's warning about changing it after parallel work started.
void SetIntraOpThreads(int n);

class Runner {
 public:
  // Loads the artefact (and the backend when the manifest names one and options.use_backend).
  // `images` is the number of RGB-D images a forward takes (encoder, policy: 1; aligner: 2).
  Runner(const ModelManifest& m, const ModelOptions& options, int images);
  ~Runner();
  Runner(const Runner&) = delete;
  Runner& operator=(const Runner&) = delete;

  // One forward on single images (batch 1): copies them into the tensors allocated at load and
  // runs the backend (or the TorchScript). Serialised by a mutex (the tensors are shared).
  // Returns the outputs (one tensor, or the elements of a tuple).
  std::vector<torch::Tensor> RunOne(const std::vector<const RgbdImage*>& images) const;
  // A batch through TorchScript: inputs (rgb, depth) per image slot, stacked by the caller.
  std::vector<torch::Tensor> RunBatch(std::vector<c10::IValue> inputs) const;

  // "torchscript" or "aoti": what RunOne runs.
  const char* BackendName() const { return aoti_ ? "aoti" : "torchscript"; }

 private:
  std::vector<torch::Tensor> Outputs(const c10::IValue& out) const;

  std::string artifact_;  // paths for error messages
  std::string backend_artifact_;
  std::string schema_error_;  // why forward's arguments do not fit the kind (empty: they do)
  mutable torch::jit::script::Module module_;  // forward() is not const in LibTorch
  mutable std::unique_ptr<torch::jit::Method> forward_;
  std::unique_ptr<torch::inductor::AOTIModelPackageLoader> aoti_;
  mutable std::mutex mutex_;                   // guards the reused inputs below
  mutable std::vector<torch::Tensor> inputs_;  // rgb u8[1,H,W,3], depth f32[1,H,W] per image
  mutable std::vector<c10::IValue> stack_;     // TorchScript's argument stack, capacity kept
};

}  // namespace rarbot::models_internal
