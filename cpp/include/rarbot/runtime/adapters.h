// Adapters from the runtime's narrow interfaces to the real components: the TorchScript loaders
// (rarbot/models) and the memory buffer (rarbot/buffer), implemented in cpp/src/runtime/load.cc.
// The runtime's core (servo loop, index, safety) uses only the interfaces, so its tests run on
// stand-ins (tests/cpp/runtime/test_robot.h).
#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include "rarbot/runtime/index_config.h"
#include "rarbot/runtime/interfaces.h"
#include "rarbot/runtime/memory.h"

namespace rarbot {
class AlignmentModel;
class EncoderModel;
class MemoryBuffer;
}  // namespace rarbot

namespace rarbot::runtime {

// The alignment TorchScript (models/<name>/), loaded by rarbot::AlignmentModel.
std::shared_ptr<AlignmentPredictor> LoadAlignmentPredictor(const std::filesystem::path& dir,
                                                           int intra_op_threads = 0);
// The encoder TorchScript (models/<name>/), loaded by rarbot::EncoderModel.
std::shared_ptr<Encoder> LoadEncoder(const std::filesystem::path& dir, int intra_op_threads = 0);

// Reads the buffer's demonstrations (bottleneck + trajectory, no observations) and the feature
// store of (encoder_name, weights_hash) into a Memory with the configured index (exact cosine by
// default) over the observation features (rows tagged with their demo). Throws naming the
// buffer and the missing feature key (listing the available ones) when the encoder's features
// are absent. demos_per_object > 0 keeps only the first N demonstrations of each object (the
// buffer's order; RuntimeConfig::demos_per_object, which Runtime::Load passes); 0 keeps all.
Memory LoadMemory(const std::filesystem::path& buffer_dir, const std::string& encoder_name,
                  const std::string& weights_hash, const IndexConfig& index = {},
                  int demos_per_object = 0);

}  // namespace rarbot::runtime
