// Test plugin: all three symbols, but built for an ABI version this rarbot does not speak.
#include "rarbot/robot_plugin.h"

extern "C" RARBOT_PLUGIN_EXPORT int rarbot_robot_abi_version(void) {
  return RARBOT_ROBOT_ABI_VERSION + 41;
}
extern "C" RARBOT_PLUGIN_EXPORT rarbot::Robot* rarbot_robot_create(const char*, char* error,
                                                                   size_t size) {
  rarbot::plugin::WriteError("must never be called", error, size);
  return nullptr;
}
extern "C" RARBOT_PLUGIN_EXPORT void rarbot_robot_destroy(rarbot::Robot* robot) { delete robot; }
