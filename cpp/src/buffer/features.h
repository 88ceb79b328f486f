// Encoder feature files: <buffer>/features/<encoder>@<hash12>.h5, one group per demonstration
// with obs f32[I, D] and bottleneck f32[D]; rewritten whole (atomically) when demos are added.
// Frame feature files (features/frames/<key>.h5) have the same root attributes and one
// frames f32[T, D] per demonstration group.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "rarbot/buffer.h"

namespace rarbot::features {

struct DemoFeatures {
  std::vector<float> obs;         // I x D; in a frame feature file the frames, T x D
  std::vector<float> bottleneck;  // D (empty in a frame feature file)
  std::vector<float> approach;    // frame feature file: the approach's frames, A x D, or empty
};

struct File {
  std::string encoder, weights_hash;
  int dim = 0;
  std::map<std::string, DemoFeatures> demos;
  bool frames = false;  // a frame feature file: groups hold `frames` only (read into obs)
};

// Throws kInvalid for names that are not safe file-name parts.
void CheckKey(const std::string& encoder, const std::string& weights_hash);
// frames=true: the frame feature directory / file / keys (features/frames/); false: features/.
std::filesystem::path DirFor(const std::filesystem::path& buffer_dir, bool frames);
std::filesystem::path PathFor(const std::filesystem::path& buffer_dir, const std::string& encoder,
                              const std::string& weights_hash, bool frames = false);
std::vector<std::string> ListKeys(const std::filesystem::path& buffer_dir, bool frames = false);

File Read(const std::filesystem::path& path, bool frames = false);
// Writes to a temporary file and commits it over `path`.
void Write(const std::filesystem::path& path, const File& file);

}  // namespace rarbot::features
