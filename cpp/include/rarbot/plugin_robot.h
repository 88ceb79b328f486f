// Loads a robot driver plugin (a shared library written against rarbot/robot_plugin.h) into this
// process: `rarbot-deploy --robot plugin:PATH.so --robot-config FILE.json`.
#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include "rarbot/robot.h"

namespace rarbot {

// dlopens `library` (RTLD_NOW | RTLD_LOCAL: every undefined symbol resolved now, none of the
// plugin's leaking into the process), checks its three factory symbols and ABI version and
// creates its robot from `config_json` (JSON text; empty means {}). The returned robot keeps the
// library loaded: its deleter calls the plugin's rarbot_robot_destroy, then dlclose. Each call
// creates a new robot; the library is loaded once (dlopen counts references). `library` is a
// path: a bare file name means that file in the working directory, never a search of the
// library path.
// Errors name the library's path and what went wrong:
//   std::invalid_argument  config_json is not JSON (parser's message and position);
//   std::runtime_error     dlopen failed (its message: file missing, not an ELF of this
//                          architecture, an unresolved symbol of the plugin), a factory symbol is
//                          missing (named), the ABI version differs (both numbers), or the
//                          plugin's create returned no robot (the plugin's own message).
std::shared_ptr<Robot> LoadRobotPlugin(const std::filesystem::path& library,
                                       const std::string& config_json = "{}");

// Same, with the config read from the JSON file `config_json_path` (empty path: {}). A file
// that cannot be read or is not JSON is refused naming the file (std::invalid_argument), and the
// plugin's create errors name it too.
std::shared_ptr<Robot> LoadRobotPluginFromFiles(const std::filesystem::path& library,
                                                const std::filesystem::path& config_json_path);

}  // namespace rarbot
