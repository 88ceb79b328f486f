// Test plugin: forgets rarbot_robot_destroy (the loader must refuse it before creating anything).
#include "rarbot/robot_plugin.h"

extern "C" RARBOT_PLUGIN_EXPORT int rarbot_robot_abi_version(void) {
  return RARBOT_ROBOT_ABI_VERSION;
}
extern "C" RARBOT_PLUGIN_EXPORT rarbot::Robot* rarbot_robot_create(const char*, char* error,
                                                                   size_t size) {
  rarbot::plugin::WriteError("must never be called", error, size);
  return nullptr;
}
