// What the runtime's two memories (Memory: LoadMemory in load.cc; FrameMemory: LoadFrameMemory
// in policy_load.cc) read from a memory buffer the same way: which of its demonstrations are in
// the memory, and each one's identity, trajectory and checked attributes.
#pragma once

#include <filesystem>
#include <set>
#include <string>

#include "rarbot/buffer.h"
#include "rarbot/runtime/memory.h"

namespace rarbot::runtime {

// The names of the first `demos_per_object` demonstrations of each object in the buffer's order
// (RuntimeConfig::demos_per_object; 0: all); the others are not in the memory.
std::set<std::string> DemosInMemory(const MemoryBuffer& buffer, int demos_per_object);

// The memory's Demo of demonstration `name` (read without observations): identity, bottleneck
// pose, trajectory and the attributes rotational_symmetry and catalog_seed, range-checked
// (std::invalid_argument naming <buffer>/<name>, the attribute and what was expected). The
// bottleneck image is left to the caller: only the retrieval memory keeps it.
Demo DemoFromBuffer(const std::filesystem::path& buffer_dir, const std::string& name,
                    const Demonstration& d);

}  // namespace rarbot::runtime
