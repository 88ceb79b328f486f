// The one header a robot driver plugin includes: an arm whose SDK is C++ (ur_rtde, libfranka,
// the xArm C++ SDK) runs its control loop inside rarbot-deploy as a shared library loaded with
// `--robot plugin:PATH.so --robot-config FILE.json` (rarbot/plugin_robot.h is the loader).
//
// A plugin exports three C-linkage symbols with default visibility:
//   int rarbot_robot_abi_version(void);        RARBOT_ROBOT_ABI_VERSION at the plugin's build
//   rarbot::Robot* rarbot_robot_create(const char* config_json, char* error_buffer,
//                                      size_t error_buffer_size);
//       a new robot from a JSON config text, or nullptr with a NUL-terminated message written
//       into error_buffer (truncated to error_buffer_size - 1 bytes); never throws
//   void rarbot_robot_destroy(rarbot::Robot*);  deletes what create returned; never throws
// RARBOT_DEFINE_ROBOT_PLUGIN(Factory) defines all three from one C++ function
//   std::unique_ptr<rarbot::Robot> Factory(const nlohmann::json& config);
// which may throw: every exception becomes create's error message. The config arrives parsed
// (the loader has already refused text that is not JSON, naming the file), so a factory reads
// fields with config.value("name", default) and needs no parser of its own; an empty config text
// is the empty object {}. Unknown keys are best refused (naming the key and the known ones), so
// that a typo in a config file is not silently ignored on an arm.
//
// What "ABI" means here. The names are C, but what crosses the boundary is a C++ object: the
// host calls rarbot::Robot's virtual functions and passes and receives robot.h's structs and
// std::string / std::vector / std::optional by value. A plugin therefore MUST be built
//   - against the same rarbot/robot.h (and geometry.h, image.h) as the host: the version below
//     catches a plugin built against another layout of them, nothing else does;
//   - with a C++ standard library compatible with the host's (in practice the same GCC's
//     libstdc++ with the same _GLIBCXX_USE_CXX11_ABI, linked as a shared library, not static),
//     so that std::string and the exception types mean the same on both sides.
// Exceptions thrown by the plugin's robot methods reach the host: throw std::exception
// subclasses (std::runtime_error, ...), whose type information libstdc++ provides to both
// sides; a plugin's own exception types would not be recognised by the host.
// The host is not linked with -rdynamic: a plugin links (statically, built with -fPIC) the rarbot
// libraries whose non-inline functions it calls, e.g. rarbot_robot for ValidatePose4 and
// CheckObservation, and its SDK. Export the three symbols only: compile with
// -fvisibility=hidden and link with a version script "{ global: rarbot_robot_abi_version;
// rarbot_robot_create; rarbot_robot_destroy; local: *; };" (plus -Wl,--exclude-libs,ALL), so
// that none of its copies of library and inline code (rarbot, Eigen, nlohmann_json, the SDK, even
// libstdc++'s template instances, which -fvisibility does not hide) collide with the host's, and
// dlclose really unloads it. cmake/RarbotRobotPlugin.cmake's rarbot_robot_plugin() does all this;
// check with `nm -D --defined-only libmy_robot.so`.
//
// RARBOT_ROBOT_ABI_VERSION: bump it whenever rarbot::Robot's virtual table (a method added,
// removed, reordered or given another signature) or a struct in robot.h / geometry.h / image.h
// that crosses the boundary (MoveResult, RobotInfo, CameraModel, TaskOutcome, RgbdImage, Pose4,
// Twist, EpisodeControl, GripperState) changes. The loader refuses a plugin of another version
// naming both. 2: Robot::gripper_state() (retrieval by the robot's state). 3:
// RobotInfo::max_yaw_turn (collection within the wrist's reach).
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <exception>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "rarbot/robot.h"

#define RARBOT_ROBOT_ABI_VERSION 3

// Default visibility even when the plugin builds with -fvisibility=hidden.
#define RARBOT_PLUGIN_EXPORT __attribute__((visibility("default")))

extern "C" {
RARBOT_PLUGIN_EXPORT int rarbot_robot_abi_version(void);
RARBOT_PLUGIN_EXPORT rarbot::Robot* rarbot_robot_create(const char* config_json, char* error_buffer,
                                                        size_t error_buffer_size);
RARBOT_PLUGIN_EXPORT void rarbot_robot_destroy(rarbot::Robot* robot);
}

namespace rarbot::plugin {

// The factory symbols' signatures, for the loader's dlsym casts.
using AbiVersionFunction = int (*)();
using CreateFunction = Robot* (*)(const char*, char*, size_t);
using DestroyFunction = void (*)(Robot*);

inline constexpr const char* kAbiVersionSymbol = "rarbot_robot_abi_version";
inline constexpr const char* kCreateSymbol = "rarbot_robot_create";
inline constexpr const char* kDestroySymbol = "rarbot_robot_destroy";

// Copies `message` into `buffer` (at most size - 1 bytes, always NUL-terminated; nothing when
// buffer is null or size is 0). Never throws.
inline void WriteError(const char* message, char* buffer, size_t size) noexcept {
  if (buffer == nullptr || size == 0) return;
  // memcpy, not snprintf: truncation is intended, and GCC's -Wformat-truncation says otherwise.
  const size_t length = message != nullptr ? std::min(std::strlen(message), size - 1) : 0;
  if (length > 0) std::memcpy(buffer, message, length);
  buffer[length] = '\0';
}

// Body of rarbot_robot_create for RARBOT_DEFINE_ROBOT_PLUGIN: parses the config, runs the
// factory, turns every exception (and a null robot) into an error message.
template <typename Factory>
Robot* CreateRobot(Factory&& factory, const char* config_json, char* error_buffer,
                   size_t error_buffer_size) noexcept {
  WriteError("", error_buffer, error_buffer_size);
  try {
    const std::string text = config_json != nullptr ? config_json : "";
    const nlohmann::json config = text.find_first_not_of(" \t\r\n") == std::string::npos
                                      ? nlohmann::json::object()
                                      : nlohmann::json::parse(text);
    std::unique_ptr<Robot> robot = factory(config);
    if (!robot) {
      WriteError("the plugin's factory returned no robot", error_buffer, error_buffer_size);
      return nullptr;
    }
    return robot.release();
  } catch (const std::exception& e) {
    WriteError(e.what(), error_buffer, error_buffer_size);
  } catch (...) {
    WriteError("the plugin's factory threw an exception that is not a std::exception", error_buffer,
               error_buffer_size);
  }
  return nullptr;
}

}  // namespace rarbot::plugin

// Defines the three factory symbols from `FactoryFunction`, a function (or a callable object's
// name) std::unique_ptr<rarbot::Robot>(const nlohmann::json& config). Use once per plugin, at
// namespace scope in one .cc file.
#define RARBOT_DEFINE_ROBOT_PLUGIN(FactoryFunction)                                  \
  extern "C" RARBOT_PLUGIN_EXPORT int rarbot_robot_abi_version(void) {               \
    return RARBOT_ROBOT_ABI_VERSION;                                                 \
  }                                                                                  \
  extern "C" RARBOT_PLUGIN_EXPORT rarbot::Robot* rarbot_robot_create(                \
      const char* config_json, char* error_buffer, size_t error_buffer_size) {       \
    return ::rarbot::plugin::CreateRobot(FactoryFunction, config_json, error_buffer, \
                                         error_buffer_size);                         \
  }                                                                                  \
  extern "C" RARBOT_PLUGIN_EXPORT void rarbot_robot_destroy(rarbot::Robot* robot) {  \
    delete robot; /* destructors are noexcept: nothing unwinds into the host */      \
  }                                                                                  \
  static_assert(true, "RARBOT_DEFINE_ROBOT_PLUGIN needs a trailing semicolon")
