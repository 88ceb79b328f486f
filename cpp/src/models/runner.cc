#include "runner.h"

#include <ATen/Parallel.h>
#include <c10/core/InferenceMode.h>
#include <dlfcn.h>
#include <torch/csrc/inductor/aoti_package/model_package_loader.h>

#include <cstring>

namespace rarbot::models_internal {

void SetIntraOpThreads(int n) {
  if (n > 0 && at::get_num_threads() != n) at::set_num_threads(n);
}

namespace {
// The packages' kernels link no torch library (export_aoti.PACKAGE_CONFIGS): their aoti_torch_*
// symbols resolve against the process's libtorch_cpu once it is global. An executable's own
// libraries are; a Python extension's (rarbot._core) are loaded locally, so re-open it global.
void MakeTorchCpuGlobal() {
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&at::get_num_threads), &info) && info.dli_fname)
    dlopen(info.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_GLOBAL);
}
}  // namespace

Runner::Runner(const ModelManifest& m, const ModelOptions& options, int images)
    : artifact_(m.ArtifactPath().string()) {
  try {
    module_ = torch::jit::load(artifact_, torch::kCPU);
    module_.eval();
    forward_ = std::make_unique<torch::jit::Method>(module_.get_method("forward"));
  } catch (const c10::Error& e) {
    throw ModelError(artifact_ + ": cannot load as TorchScript: " + e.what_without_backtrace());
  }
  if (m.backend && options.use_backend) {
    // Only AOTInductor is parsed (ModelManifest::Parse refuses other formats).
    backend_artifact_ = m.BackendPath().string();
    if (options.verify_sha256) m.VerifyBackend();
    if (m.backend->batch != 1)
      throw ModelError(m.file.string() + ": field 'backend.batch': expected 1 (the servo step's " +
                       "batch, which the runtime runs through the package), got " +
                       std::to_string(m.backend->batch));
    MakeTorchCpuGlobal();
    try {
      aoti_ = std::make_unique<torch::inductor::AOTIModelPackageLoader>(backend_artifact_);
    } catch (const std::exception& e) {
      throw ModelError(backend_artifact_ + ": cannot load as an AOTInductor package (field " +
                       "'backend' of " + m.file.string() + "): " + e.what());
    }
  }
  // The batch-1 inputs, allocated once: RunOne copies the images into them.
  for (int i = 0; i < images; ++i) {
    inputs_.push_back(torch::empty({1, m.image_height, m.image_width, 3}, torch::kUInt8));
    inputs_.push_back(torch::empty({1, m.image_height, m.image_width}, torch::kFloat32));
  }
  stack_.reserve(inputs_.size() + 2);  // + the module itself, which Method::run puts first
  // Method::run skips the argument checks of Module::forward (a wrong artefact would fail an
  // internal assert), so they are made once here and reported by every RunOne.
  const auto& args = forward_->function().getSchema().arguments();
  if (args.size() != inputs_.size() + 1) {
    schema_error_ = "forward() takes " + std::to_string(args.size() - 1) + " inputs, expected " +
                    std::to_string(inputs_.size()) + " for kind \"" + m.kind + "\"";
  } else {
    for (size_t i = 1; i < args.size(); ++i)
      if (!c10::TensorType::get()->isSubtypeOf(*args[i].type()))
        schema_error_ = "forward() input " + std::to_string(i - 1) + " is " +
                        args[i].type()->str() + ", expected a Tensor";
  }
}

Runner::~Runner() = default;

std::vector<torch::Tensor> Runner::Outputs(const c10::IValue& out) const {
  std::vector<torch::Tensor> result;
  if (out.isTensor()) {
    result.push_back(out.toTensor());
  } else if (out.isTuple()) {
    for (const auto& e : out.toTupleRef().elements()) {
      if (!e.isTensor()) throw ModelError(artifact_ + ": forward() returned a non-tensor element");
      result.push_back(e.toTensor());
    }
  } else {
    throw ModelError(artifact_ + ": forward() returned a non-tensor");
  }
  return result;
}

std::vector<torch::Tensor> Runner::RunOne(const std::vector<const RgbdImage*>& images) const {
  if (2 * images.size() != inputs_.size())
    throw ModelError(artifact_ + ": RunOne: " + std::to_string(images.size()) +
                     " images, expected " + std::to_string(inputs_.size() / 2));
  std::lock_guard lock(mutex_);
  for (size_t i = 0; i < images.size(); ++i) {
    std::memcpy(inputs_[2 * i].data_ptr<uint8_t>(), images[i]->rgb.data(), images[i]->rgb.size());
    std::memcpy(inputs_[2 * i + 1].data_ptr<float>(), images[i]->depth.data(),
                images[i]->depth.size() * sizeof(float));
  }
  c10::InferenceMode guard;
  if (aoti_) {
    try {
      return aoti_->run(inputs_);
    } catch (const std::exception& e) {
      throw ModelError(backend_artifact_ + ": AOTInductor run failed: " + e.what());
    }
  }
  if (!schema_error_.empty()) throw ModelError(artifact_ + ": " + schema_error_);
  stack_.clear();
  stack_.insert(stack_.end(), inputs_.begin(), inputs_.end());
  try {
    forward_->run(stack_);
  } catch (const c10::Error& e) {
    stack_.clear();
    throw ModelError(artifact_ + ": forward() failed: " + e.what_without_backtrace());
  } catch (const std::exception& e) {  // the interpreter's own errors (torch::jit::JITException)
    stack_.clear();
    throw ModelError(artifact_ + ": forward() failed: " + e.what());
  }
  auto out = Outputs(stack_.back());
  stack_.clear();  // drops the references to the outputs (the caller holds its own)
  return out;
}

std::vector<torch::Tensor> Runner::RunBatch(std::vector<c10::IValue> inputs) const {
  c10::InferenceMode guard;
  c10::IValue out;
  try {
    out = module_.forward(std::move(inputs));
  } catch (const c10::Error& e) {
    throw ModelError(artifact_ + ": forward() failed: " + e.what_without_backtrace());
  } catch (const std::exception& e) {
    throw ModelError(artifact_ + ": forward() failed: " + e.what());
  }
  return Outputs(out);
}

}  // namespace rarbot::models_internal
