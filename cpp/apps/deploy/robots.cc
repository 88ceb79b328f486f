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
    // Catalog names, split:NAME, spec files and directories of specs (the resolver every
    // command's --objects shares).
    std::vector<sim::ObjectSpec> selected =
        sim::ResolveObjects(sim::SplitObjectList(o.objects), o.catalog_seed);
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
    GrpcRobotOptions grpc;
    grpc.query_deadline_s = o.query_deadline_s;
    grpc.observe_deadline_s = o.observe_deadline_s;
    grpc.motion_deadline_s = o.motion_deadline_s;
    grpc.twist_margin_s = o.twist_margin_s;
    ValidateGrpcRobotOptions(grpc);  // before any connection: a bad flag is named at once
    openers.push_back([address, url = o.url, grpc] {
      return OpenedRobot{url, std::make_shared<GrpcRobot>(address, grpc)};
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
