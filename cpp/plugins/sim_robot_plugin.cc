// The reference robot plugin: the MuJoCo arm (sim::SimRobot) behind the C ABI of
// rarbot/robot_plugin.h, so that `rarbot-deploy --robot plugin:librarbot_sim_robot.so` and the
// plugin tests exercise the very path an SDK-backed driver takes.
//
// Config (JSON object; unknown keys are refused):
//   "object":       catalog object name, e.g. "mug_train_0" (sim::Catalog::Procedural)
//   "object_spec":  path of a user object spec file (sim::LoadUserObject), instead of "object"
//   "catalog_seed": seed of the procedural catalog (default 0)
//   "seed":         the first episode's placement seed (default 0); ResetEpisode picks others
//   "gl_backend":   "egl" or "osmesa" (default: RARBOT_GL, else EGL)
// The robot is the SimRobot itself, so episode_control() gives the simulator's ResetEpisode /
// JudgeEpisode: the same task predicate as in process.
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "rarbot/robot_plugin.h"
#include "rarbot/sim/catalog.h"
#include "rarbot/sim/renderer.h"
#include "rarbot/sim/sim_robot.h"
#include "rarbot/sim/world.h"

namespace {

const std::vector<std::string>& KnownKeys() {
  static const std::vector<std::string> keys = {"object", "object_spec", "catalog_seed", "seed",
                                                "gl_backend"};
  return keys;
}

std::string KnownKeysText() {
  std::string text;
  for (const std::string& key : KnownKeys()) text += (text.empty() ? "" : ", ") + key;
  return text;
}

[[noreturn]] void Refuse(const std::string& what) {
  throw std::invalid_argument("sim robot plugin config: " + what);
}

std::string StringField(const nlohmann::json& config, const std::string& key) {
  const nlohmann::json& value = config.at(key);
  if (!value.is_string() || value.get<std::string>().empty())
    Refuse("\"" + key + "\" = " + value.dump() + " (expected a non-empty string)");
  return value.get<std::string>();
}

std::uint64_t SeedField(const nlohmann::json& config, const std::string& key) {
  if (!config.contains(key)) return 0;
  const nlohmann::json& value = config.at(key);
  if (!value.is_number_unsigned() && !(value.is_number_integer() && value.get<long long>() >= 0))
    Refuse("\"" + key + "\" = " + value.dump() + " (expected an integer >= 0)");
  return value.get<std::uint64_t>();
}

std::unique_ptr<rarbot::Robot> MakeSimRobot(const nlohmann::json& config) {
  namespace sim = rarbot::sim;
  if (!config.is_object()) Refuse("expected a JSON object, got " + config.dump());
  for (const auto& item : config.items()) {
    bool known = false;
    for (const std::string& key : KnownKeys()) known = known || item.key() == key;
    if (!known) Refuse("unknown key \"" + item.key() + "\" (known keys: " + KnownKeysText() + ")");
  }
  const bool by_name = config.contains("object"), by_spec = config.contains("object_spec");
  if (by_name == by_spec)
    Refuse(by_name ? "give \"object\" or \"object_spec\", not both"
                   : "missing \"object\" (a catalog name such as \"mug_train_0\") or "
                     "\"object_spec\" (a user object spec file)");

  sim::ObjectSpec spec;
  if (by_name) {
    const sim::Catalog catalog = sim::Catalog::Procedural(SeedField(config, "catalog_seed"));
    spec = catalog.Get(StringField(config, "object"));  // unknown: names the closest ones
  } else {
    if (config.contains("catalog_seed"))
      Refuse("\"catalog_seed\" applies to \"object\" only, not to \"object_spec\"");
    spec = sim::LoadUserObject(StringField(config, "object_spec"));
  }
  const std::uint64_t seed = SeedField(config, "seed");

  auto world = std::make_shared<sim::World>(std::move(spec));
  auto renderer = config.contains("gl_backend")
                      ? std::make_shared<sim::Renderer>(
                            *world, sim::ParseGlBackend(StringField(config, "gl_backend")))
                      : std::make_shared<sim::Renderer>(*world);
  auto robot = std::make_unique<sim::SimRobot>(world, renderer);
  robot->ResetEpisode(seed);  // ready to observe, as a driver that has just connected
  return robot;
}

}  // namespace

RARBOT_DEFINE_ROBOT_PLUGIN(MakeSimRobot);
