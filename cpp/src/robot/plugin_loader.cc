// The robot plugin loader (rarbot/plugin_robot.h) over the C ABI of rarbot/robot_plugin.h.
#include <dlfcn.h>

#include <array>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

#include "rarbot/plugin_robot.h"
#include "rarbot/robot_plugin.h"

namespace rarbot {
namespace {

// The plugin's error buffer: long enough for an SDK's message with its context.
constexpr std::size_t kErrorBufferSize = 4096;

// (Appended, not "'" + string: GCC 12's -Wrestrict misfires on that operator+ at -O3.)
std::string Quoted(const std::filesystem::path& path) {
  std::string quoted(1, '\'');
  quoted += path.string();
  quoted += '\'';
  return quoted;
}

// dlclose on every exit until release() (the robot's deleter then owns the handle).
class LibraryHandle {
 public:
  explicit LibraryHandle(void* handle) : handle_(handle) {}
  ~LibraryHandle() {
    if (handle_ != nullptr) dlclose(handle_);
  }
  LibraryHandle(const LibraryHandle&) = delete;
  LibraryHandle& operator=(const LibraryHandle&) = delete;
  void* get() const { return handle_; }
  void* release() { return std::exchange(handle_, nullptr); }

 private:
  void* handle_;
};

// The symbol `name` of the plugin, or a runtime_error naming the library and the symbol.
void* Symbol(void* handle, const char* name, const std::filesystem::path& library) {
  dlerror();  // clear a stale error: a symbol's value may legitimately be null
  void* symbol = dlsym(handle, name);
  if (symbol == nullptr) {
    const char* why = dlerror();
    throw std::runtime_error("robot plugin " + Quoted(library) + ": missing symbol '" + name +
                             "' (" + (why != nullptr ? why : "its value is null") +
                             "); a plugin defines rarbot_robot_abi_version, rarbot_robot_create "
                             "and rarbot_robot_destroy with C linkage and default visibility "
                             "(RARBOT_DEFINE_ROBOT_PLUGIN in rarbot/robot_plugin.h does)");
  }
  return symbol;
}

// "{}" for empty text; otherwise the text, once it parsed (the plugin gets the text the user
// wrote, and a parse error here names `source`, which a plugin could not know).
std::string CheckedConfig(const std::string& config_json, const std::string& source) {
  if (config_json.find_first_not_of(" \t\r\n") == std::string::npos) return "{}";
  try {
    const nlohmann::json parsed = nlohmann::json::parse(config_json);
    if (!parsed.is_object())
      throw std::invalid_argument(source + " is a JSON " + parsed.type_name() +
                                  " (expected an object {...})");
  } catch (const nlohmann::json::parse_error& e) {
    throw std::invalid_argument(source + " is not valid JSON: " + e.what());
  }
  return config_json;
}

std::shared_ptr<Robot> Load(const std::filesystem::path& library, const std::string& config_json,
                            const std::string& config_source) {
  const std::string config =
      CheckedConfig(config_json, "robot plugin " + Quoted(library) + ": " + config_source);

  // A bare file name would make dlopen search the library path instead of the directory the
  // user named: "plugin:librobot.so" means ./librobot.so, as on a command line.
  std::filesystem::path open_path = library;
  if (!library.has_parent_path()) open_path = std::filesystem::path(".") / library;
  dlerror();
  LibraryHandle handle(dlopen(open_path.c_str(), RTLD_NOW | RTLD_LOCAL));
  if (handle.get() == nullptr) {
    const char* why = dlerror();
    throw std::runtime_error("robot plugin " + Quoted(library) +
                             ": dlopen failed: " + (why != nullptr ? why : "no message"));
  }

  const auto abi_version = reinterpret_cast<plugin::AbiVersionFunction>(
      Symbol(handle.get(), plugin::kAbiVersionSymbol, library));
  const auto create = reinterpret_cast<plugin::CreateFunction>(
      Symbol(handle.get(), plugin::kCreateSymbol, library));
  const auto destroy = reinterpret_cast<plugin::DestroyFunction>(
      Symbol(handle.get(), plugin::kDestroySymbol, library));

  const int version = abi_version();
  if (version != RARBOT_ROBOT_ABI_VERSION)
    throw std::runtime_error(
        "robot plugin " + Quoted(library) + ": ABI version " + std::to_string(version) +
        " (its rarbot_robot_abi_version), but this rarbot expects ABI version " +
        std::to_string(RARBOT_ROBOT_ABI_VERSION) +
        "; rebuild the plugin against this rarbot's rarbot/robot_plugin.h and rarbot/robot.h");

  std::array<char, kErrorBufferSize> error{};
  Robot* robot = nullptr;
  try {  // a plugin written without the macro may let an exception through its C function
    robot = create(config.c_str(), error.data(), error.size());
  } catch (const std::exception& e) {
    throw std::runtime_error("robot plugin " + Quoted(library) + ": rarbot_robot_create threw (" +
                             config_source + "): " + e.what());
  } catch (...) {
    throw std::runtime_error("robot plugin " + Quoted(library) + ": rarbot_robot_create threw " +
                             "an unknown exception (" + config_source + ")");
  }
  error.back() = '\0';  // whatever the plugin wrote, read no further than the buffer
  if (robot == nullptr) {
    const std::string message = error.data();
    throw std::runtime_error(
        "robot plugin " + Quoted(library) + ": rarbot_robot_create (" + config_source +
        ") returned no robot: " + (message.empty() ? "the plugin gave no error message" : message));
  }

  // The deleter runs the plugin's own delete (its allocator, its destructor code), then lets the
  // library go: the handle lives exactly as long as the robot.
  // (Should the control block's allocation fail, shared_ptr runs the deleter itself.)
  void* raw_handle = handle.release();
  return std::shared_ptr<Robot>(robot, [destroy, raw_handle](Robot* r) {
    destroy(r);
    dlclose(raw_handle);
  });
}

}  // namespace

std::shared_ptr<Robot> LoadRobotPlugin(const std::filesystem::path& library,
                                       const std::string& config_json) {
  return Load(library, config_json, "config");
}

std::shared_ptr<Robot> LoadRobotPluginFromFiles(const std::filesystem::path& library,
                                                const std::filesystem::path& config_json_path) {
  if (config_json_path.empty()) return Load(library, "{}", "config {}");
  std::ifstream in(config_json_path, std::ios::binary);
  if (!in || std::filesystem::is_directory(config_json_path))
    throw std::invalid_argument("robot plugin " + Quoted(library) + ": cannot read config file " +
                                Quoted(config_json_path));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad())
    throw std::invalid_argument("robot plugin " + Quoted(library) + ": error reading config file " +
                                Quoted(config_json_path));
  if (text.str().find_first_not_of(" \t\r\n") == std::string::npos)
    throw std::invalid_argument("robot plugin " + Quoted(library) + ": config file " +
                                Quoted(config_json_path) + " is empty (expected a JSON object)");
  return Load(library, text.str(), "config file " + Quoted(config_json_path));
}

}  // namespace rarbot
