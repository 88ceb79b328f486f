// manifest.json of a buffer: read with full checks, written atomically.
#pragma once

#include <filesystem>
#include <optional>
#include <vector>

#include "rarbot/buffer.h"

namespace rarbot::manifest {

// Checks format, schema version and every entry (throws BufferError naming "demos[i].field").
std::vector<DemoEntry> Read(const std::filesystem::path& dir);
void Write(const std::filesystem::path& dir, const std::vector<DemoEntry>& entries);

// The index of "demo_00042" (42), or nullopt for any other name.
std::optional<long> DemoIndex(const std::string& name);
// "demo_00042".
std::string DemoName(long index);

}  // namespace rarbot::manifest
