// Test plugin: a factory that throws. {"message_length": N} makes the message N characters long
// (the loader's error buffer must truncate it safely); {"throw": "int"} throws a non-exception.
#include <memory>
#include <stdexcept>
#include <string>

#include "rarbot/robot_plugin.h"

namespace {

std::unique_ptr<rarbot::Robot> Throw(const nlohmann::json& config) {
  if (config.value("throw", std::string()) == "int") throw 42;
  if (config.contains("message_length"))
    throw std::runtime_error(std::string(config.at("message_length").get<std::size_t>(), 'x'));
  if (config.value("return_null", false)) return nullptr;
  throw std::runtime_error("cannot reach the arm at 10.0.0.7: connection refused");
}

}  // namespace

RARBOT_DEFINE_ROBOT_PLUGIN(Throw);
