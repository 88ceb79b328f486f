#include "test_support.h"

#include <cstdlib>
#include <random>

namespace rarbot::testing {

TempDir::TempDir() {
  std::random_device rd;
  std::mt19937_64 gen(rd());
  for (;;) {
    auto candidate = std::filesystem::temp_directory_path() /
                     ("rarbot-test-" + std::to_string(gen() % 100000000ULL));
    if (std::filesystem::create_directory(candidate)) {
      path_ = candidate;
      return;
    }
  }
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

std::filesystem::path SourceDir() {
  if (const char* dir = std::getenv("RARBOT_SOURCE_DIR")) return dir;
  return std::filesystem::current_path();
}

std::string PythonExecutable() {
  if (const char* py = std::getenv("RARBOT_PYTHON"); py && *py) return py;
  auto venv = SourceDir() / ".venv" / "bin" / "python";
  if (std::filesystem::exists(venv)) return venv.string();
  return "python3";
}

int RunCommand(const std::string& command) { return std::system(command.c_str()); }

}  // namespace rarbot::testing
