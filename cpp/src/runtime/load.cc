// Runtime::Load: the adapters to the TorchScript loaders and the memory buffer, compiled only
// when those components are part of the build.
#include "rarbot/runtime/runtime.h"

#include <stdexcept>

namespace rarbot::runtime {

std::unique_ptr<Runtime> Runtime::Load(const RuntimePaths& paths, RuntimeConfig config) {
  (void)config;
  throw std::runtime_error("Runtime::Load(" + paths.buffer.string() +
                           "): this build has no models/buffer components (rarbot_models, rarbot_buffer)");
}

}  // namespace rarbot::runtime
