// Model artefacts produced once by Python (python -m rarbot.align.fixtures) and shared by every
// test process of rarbot_models_tests: ctest runs each test in its own process, so the fixtures
// live in a directory keyed by the generating sources' timestamps, guarded by flock.
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "test_support.h"

namespace rarbot::testing {

inline std::filesystem::path ModelFixtures() {
  static const std::filesystem::path dir = [] {
    namespace fs = std::filesystem;
    const fs::path src = SourceDir();
    std::uint64_t key = 1469598103934665603ULL;
    for (const char* f :
         {"fixtures.py", "model.py", "export.py", "train.py", "dataset.py", "config.py",
          "backbones.py", "checkpoint.py", "synthetic.py", "augment.py", "frames.py"}) {
      std::error_code ec;
      const auto t = fs::last_write_time(src / "python/rarbot/align" / f, ec);
      const auto n = ec ? 0 : static_cast<std::uint64_t>(t.time_since_epoch().count());
      key = (key ^ n) * 1099511628211ULL;
    }
    const fs::path out = fs::temp_directory_path() /
                         ("rarbot-models-fixtures-" + std::to_string(key % 1000000007ULL));
    const std::string cmd =
        "flock '" + out.string() + ".lock' sh -c \"test -f '" + (out / "fixtures.json").string() +
        "' || PYTHONPATH='" + (src / "python").string() + "' '" + PythonExecutable() +
        "' -m rarbot.align.fixtures '" + out.string() + "' >'" + out.string() + ".log' 2>&1\"";
    const int rc = RunCommand(cmd);
    if (rc != 0 || !fs::exists(out / "fixtures.json"))
      ADD_FAILURE() << "fixture generation failed (rc " << rc << "): " << cmd << "\nsee "
                    << out.string() << ".log";
    return out;
  }();
  return dir;
}

template <typename T>
std::vector<T> ReadRaw(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary | std::ios::ate);
  EXPECT_TRUE(in.good()) << file;
  const auto bytes = static_cast<size_t>(in.tellg());
  std::vector<T> v(bytes / sizeof(T));
  in.seekg(0);
  in.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(v.size() * sizeof(T)));
  return v;
}

}  // namespace rarbot::testing
