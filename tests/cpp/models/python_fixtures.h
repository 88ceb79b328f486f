// Model artefacts produced once by Python (python -m rarbot.testing.parity_fixtures) and shared by
// every test process of rarbot_models_tests: ctest runs each test in its own process, so the
// fixtures live in a directory keyed by the content of every Python source that can generate them
// (the whole rarbot package: a timestamp changes with a checkout, content only with an edit),
// guarded by flock.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "test_support.h"

namespace rarbot::testing {

// The output directory of `python -m <module> DIR`, generated once per content of the rarbot
// package; `tag` names the directory (rarbot-<tag>-fixtures-<key>).
inline std::filesystem::path PythonFixtures(const std::string& module, const std::string& tag) {
  namespace fs = std::filesystem;
  const fs::path src = SourceDir();
  // FNV-1a over the relative path and bytes of every .py file, in path order.
  std::vector<fs::path> inputs;
  for (const auto& e : fs::recursive_directory_iterator(src / "python/rarbot"))
    if (e.is_regular_file() && e.path().extension() == ".py") inputs.push_back(e.path());
  std::sort(inputs.begin(), inputs.end());
  std::uint64_t key = 1469598103934665603ULL;
  auto mix = [&key](const std::string& bytes) {
    for (unsigned char c : bytes) key = (key ^ c) * 1099511628211ULL;
  };
  for (const fs::path& f : inputs) {
    mix(fs::relative(f, src).string());
    std::ifstream in(f, std::ios::binary);
    mix(std::string(std::istreambuf_iterator<char>(in), {}));
  }
  const fs::path out =
      fs::temp_directory_path() / ("rarbot-" + tag + "-fixtures-" + std::to_string(key));
  const std::string cmd = "flock '" + out.string() + ".lock' sh -c \"test -f '" +
                          (out / "fixtures.json").string() + "' || PYTHONPATH='" +
                          (src / "python").string() + "' '" + PythonExecutable() + "' -m " +
                          module + " '" + out.string() + "' >'" + out.string() + ".log' 2>&1\"";
  const int rc = RunCommand(cmd);
  if (rc != 0 || !fs::exists(out / "fixtures.json"))
    ADD_FAILURE() << "fixture generation failed (rc " << rc << "): " << cmd << "\nsee "
                  << out.string() << ".log";
  return out;
}

inline std::filesystem::path ModelFixtures() {
  static const std::filesystem::path dir =
      PythonFixtures("rarbot.testing.parity_fixtures", "models");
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
