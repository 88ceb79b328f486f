// Shared gtest fixtures and helpers for every component's tests.
#pragma once

#include <filesystem>
#include <string>

namespace rarbot::testing {

// A fresh directory under the system temp dir, removed when the object goes out of scope.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

// Root of the source tree (RARBOT_SOURCE_DIR, set by ctest; else the working directory).
std::filesystem::path SourceDir();

// The Python interpreter of the project's venv (RARBOT_PYTHON, set by ctest), for tests that
// need an artefact produced by Python (TorchScript modules, h5py-written files).
std::string PythonExecutable();

// Runs a shell command, returns its exit status.
int RunCommand(const std::string& command);

}  // namespace rarbot::testing
