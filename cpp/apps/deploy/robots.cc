#include "robots.h"

#include <sstream>
#include <stdexcept>

#include "rarbot/plugin_robot.h"

#if defined(RARBOT_HAS_robot_grpc)
#include "rarbot/robot_grpc/grpc_robot.h"
#endif
#if defined(RARBOT_HAS_sim)
#include "rarbot/sim/catalog.h"
#include "rarbot/sim/renderer.h"
#include "rarbot/sim/world.h"
#endif

namespace rarbot::deploy {
namespace {

#if defined(RARBOT_HAS_sim)
std::vector<sim::ObjectSpec> SelectObjects(const sim::Catalog& catalog,
                                           const std::string& selection) {
  std::vector<sim::ObjectSpec> out;
  std::stringstream ss(selection);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) continue;
    if (item.rfind("split:", 0) == 0) {
      const std::string split = item.substr(6);
      if (split == "all") {
        for (const auto& o : catalog.objects()) out.push_back(o);
      } else {
        sim::CheckSplit(split);
        for (const auto& o : catalog.Split(split)) out.push_back(o);
      }
    } else {
      if (!catalog.Contains(item)) {
        std::string names;
        for (const auto& n : catalog.Names()) names += (names.empty() ? "" : ", ") + n;
        throw std::invalid_argument("--objects: unknown object '" + item +
                                    "' (expected one of: " + names + ")");
      }
      out.push_back(catalog.Get(item));
    }
  }
  if (out.empty()) throw std::invalid_argument("--objects '" + selection + "' selects no object");
  return out;
}
#endif

}  // namespace

std::vector<std::function<OpenedRobot()>> RobotOpeners(const RobotOptions& o) {
  std::vector<std::function<OpenedRobot()>> openers;
  const bool in_process_sim = o.url == "sim";
  if (!in_process_sim && o.objects != "split:all")
    throw std::invalid_argument(
        "--objects selects catalog objects of the simulator in process; "
        "--robot " +
        o.url + " serves its own scene");
  if (in_process_sim) {
#if defined(RARBOT_HAS_sim)
    const sim::Catalog catalog = sim::Catalog::Procedural(o.catalog_seed);
    std::vector<sim::ObjectSpec> selected = SelectObjects(catalog, o.objects);
    if (o.max_objects > 0 && static_cast<int>(selected.size()) > o.max_objects)
      selected.resize(static_cast<std::size_t>(o.max_objects));
    for (const sim::ObjectSpec& spec : selected) {
      openers.push_back([spec, margin = o.workspace_margin] {
        auto world = std::make_shared<sim::World>(spec);
        auto renderer = std::make_shared<sim::Renderer>(*world);
        sim::SimRobotConfig config;
        config.workspace_margin = margin;
        auto robot = std::make_shared<sim::SimRobot>(world, renderer, config);
        OpenedRobot opened{spec.name, robot};
        opened.sim = robot.get();
        return opened;
      });
    }
    return openers;
#else
    throw std::invalid_argument(
        "--robot sim: this rarbot-deploy was built without the simulator (RARBOT_WITH_SIM=OFF); "
        "use --robot grpc://HOST:PORT or --robot plugin:PATH.so");
#endif
  }
  if (o.url.rfind("grpc://", 0) == 0) {
#if defined(RARBOT_HAS_robot_grpc)
    const std::string address = GrpcAddressFromUrl(o.url);
    openers.push_back([address, url = o.url] {
      return OpenedRobot{url, std::make_shared<GrpcRobot>(address)};
    });
    return openers;
#else
    throw std::invalid_argument(
        "--robot " + o.url + ": this rarbot-deploy was built without gRPC (RARBOT_WITH_GRPC=OFF)");
#endif
  }
  if (o.url.rfind("plugin:", 0) == 0) {
    const std::string library = o.url.substr(7);
    if (library.empty())
      throw std::invalid_argument("--robot plugin:PATH.so: the library path is empty");
    openers.push_back([library, config = o.robot_config, url = o.url] {
      return OpenedRobot{url, LoadRobotPluginFromFiles(library, config)};
    });
    return openers;
  }
  throw std::invalid_argument("--robot '" + o.url +
                              "': expected sim, grpc://HOST:PORT or plugin:PATH.so");
}

std::string ConnectionError(Robot& robot) {
#if defined(RARBOT_HAS_robot_grpc)
  if (auto* remote = dynamic_cast<GrpcRobot*>(&robot)) return remote->connection_error();
#endif
  (void)robot;
  return {};
}

}  // namespace rarbot::deploy
