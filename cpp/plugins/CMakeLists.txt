# Robot driver plugins (rarbot/robot_plugin.h), loaded at run time by rarbot::LoadRobotPlugin;
# each exports only its three factory symbols (cmake/RarbotRobotPlugin.cmake).
include(RarbotRobotPlugin)

# The simulated arm, the reference plugin: <build>/plugins/librarbot_sim_robot.so.
# -z nodelete: dlclose leaves it mapped, because MuJoCo's GL function table and the renderer's
# process-wide GL context (renderer.h) live for the process, not for one robot; a later load in
# the same process finds them as they were.
rarbot_robot_plugin(rarbot_sim_robot SOURCES sim_robot_plugin.cc DEPS rarbot_sim
                    LINK_OPTIONS -Wl,-z,nodelete)
install(TARGETS rarbot_sim_robot LIBRARY DESTINATION lib/rarbot/plugins)
