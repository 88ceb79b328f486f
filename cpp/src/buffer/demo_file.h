// One demonstration <-> one HDF5 file (the layout of buffer_schema.h; h5py writes the same).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include "rarbot/buffer.h"

namespace rarbot::demofile {

// What opening a buffer checks of each file without reading images.
struct Header {
  std::string object_id, object_class, task, split;
  int image_height = 0, image_width = 0;
  std::int64_t num_observations = 0, num_steps = 0;
  bool has_frames = false;              // trajectory/rgb and trajectory/depth, one per step
  std::int64_t num_approach_steps = 0;  // A of approach/ (0: no approach)
};

// Writes a validated demonstration to a new file `path` (fails if it exists). Every dataset is
// chunked (one chunk per image), by default with a Fletcher-32 checksum; gzip_level > 0 compresses
// images.
void Write(const std::filesystem::path& path, const Demonstration& demo,
           const WriteOptions& options = {});

// Checks format, schema version, required attributes, dtypes and shapes.
Header ReadHeader(const std::filesystem::path& path);

// Reads and validates a demonstration; observations=false skips the alignment data and the
// trajectory's and the approach's frames (not the approach's twists).
Demonstration Read(const std::filesystem::path& path, bool observations = true);

}  // namespace rarbot::demofile
