# One gtest binary per component; tests/cpp/<component>/foo_test.cc tests cpp/src/<component>/foo.cc.
include(GoogleTest)
add_library(rarbot_test_support STATIC support/test_support.cc)
target_include_directories(rarbot_test_support PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/support"
                           "${PROJECT_SOURCE_DIR}/cpp/include")
target_link_libraries(rarbot_test_support PUBLIC GTest::gtest Eigen3::Eigen PRIVATE rarbot_project_options)

rarbot_component_tests(geometry)
rarbot_component_tests(buffer)
rarbot_component_tests(robot)
rarbot_component_tests(robot_grpc)
# The plugin loader's tests load tiny plugins built from robot/plugins/*.cc (and the sim plugin,
# when built); their paths reach the test as compile definitions.
if(TARGET rarbot_robot_tests)
  include(RarbotRobotPlugin)
  foreach(_plugin trivial wrong_abi missing_destroy throwing)
    set(_exports "")
    if(_plugin STREQUAL "trivial")  # its counters, read by the test through its own dlopen
      set(_exports rarbot_test_created_count rarbot_test_destroyed_count)
    endif()
    rarbot_robot_plugin(rarbot_test_${_plugin}_plugin SOURCES robot/plugins/${_plugin}_plugin.cc
                        DEPS rarbot_robot EXPORTS ${_exports})
    add_dependencies(rarbot_robot_tests rarbot_test_${_plugin}_plugin)
    string(TOUPPER ${_plugin} _upper)
    target_compile_definitions(rarbot_robot_tests PRIVATE
      "RARBOT_TEST_${_upper}_PLUGIN=\"$<TARGET_FILE:rarbot_test_${_plugin}_plugin>\"")
  endforeach()
  if(TARGET rarbot_sim_robot)
    add_dependencies(rarbot_robot_tests rarbot_sim_robot)
    target_compile_definitions(rarbot_robot_tests PRIVATE
      "RARBOT_SIM_ROBOT_PLUGIN=\"$<TARGET_FILE:rarbot_sim_robot>\"")
  endif()
endif()
rarbot_component_tests(sim)
rarbot_component_tests(models)
rarbot_component_tests(runtime DEPS $<$<TARGET_EXISTS:rarbot_sim>:rarbot_sim>)
