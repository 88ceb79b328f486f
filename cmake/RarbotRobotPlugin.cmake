# rarbot_robot_plugin(TARGET SOURCES ... [DEPS ...] [EXPORTS symbol ...] [LINK_OPTIONS ...]): a
# robot driver plugin (rarbot/robot_plugin.h) as a MODULE library lib<TARGET>.so in
# <build>/plugins/. A linker version script exports the three factory symbols (and EXPORTS)
# only: everything else, the static rarbot libraries it links, the inline code of Eigen and
# nlohmann_json and even libstdc++'s template instances (std:: is default visibility whatever
# -fvisibility says), becomes local. So the plugin's copy of that code never interposes on the
# host's or another plugin's, and it has no STB_GNU_UNIQUE symbols, which would make glibc keep
# it loaded after dlclose. Check: nm -D --defined-only <build>/plugins/lib<TARGET>.so.
set(RARBOT_PLUGIN_OUTPUT_DIR "${PROJECT_BINARY_DIR}/plugins")

function(rarbot_robot_plugin target)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;EXPORTS;LINK_OPTIONS" ${ARGN})
  add_library(${target} MODULE ${ARG_SOURCES})
  target_link_libraries(${target} PRIVATE ${ARG_DEPS} rarbot_project_options)
  target_include_directories(${target} PRIVATE "${PROJECT_SOURCE_DIR}/cpp/include")
  set(_symbols rarbot_robot_abi_version rarbot_robot_create rarbot_robot_destroy ${ARG_EXPORTS})
  list(JOIN _symbols "; " _global)
  set(_map "${CMAKE_CURRENT_BINARY_DIR}/${target}.map")
  file(WRITE "${_map}" "{\n  global: ${_global};\n  local: *;\n};\n")
  set_target_properties(${target} PROPERTIES
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON
    LIBRARY_OUTPUT_DIRECTORY "${RARBOT_PLUGIN_OUTPUT_DIR}"
    LINK_DEPENDS "${_map}")
  # -z defs: a symbol the plugin leaves unresolved fails its link here, not dlopen on the robot.
  target_link_options(${target} PRIVATE "-Wl,--version-script=${_map}" -Wl,--exclude-libs,ALL
                      -Wl,-z,defs ${ARG_LINK_OPTIONS})
endfunction()
