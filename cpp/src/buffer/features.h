// Encoder feature files: <buffer>/features/<encoder>@<hash12>.h5, one group per demonstration
// with obs f32[I, D] and bottleneck f32[D]; rewritten whole (atomically) when demos are added.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "rarbot/buffer.h"

namespace rarbot::features {

struct DemoFeatures {
  std::vector<float> obs;         // I x D
  std::vector<float> bottleneck;  // D
};

struct File {
  std::string encoder, weights_hash;
  int dim = 0;
  std::map<std::string, DemoFeatures> demos;
};

// Throws kInvalid for names that are not safe file-name parts.
void CheckKey(const std::string& encoder, const std::string& weights_hash);
std::filesystem::path PathFor(const std::filesystem::path& buffer_dir, const std::string& encoder,
                              const std::string& weights_hash);
std::vector<std::string> ListKeys(const std::filesystem::path& buffer_dir);

File Read(const std::filesystem::path& path);
// Writes to a temporary file and commits it over `path`.
void Write(const std::filesystem::path& path, const File& file);

}  // namespace rarbot::features
