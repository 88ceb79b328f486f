# One gtest binary per component; tests/cpp/<component>/foo_test.cc tests cpp/src/<component>/foo.cc.
include(GoogleTest)
add_library(rarbot_test_support STATIC support/test_support.cc)
target_include_directories(rarbot_test_support PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/support"
                           "${PROJECT_SOURCE_DIR}/cpp/include")
target_link_libraries(rarbot_test_support PUBLIC GTest::gtest Eigen3::Eigen PRIVATE rarbot_project_options)

rarbot_component_tests(geometry)
rarbot_component_tests(buffer)
rarbot_component_tests(robot)
rarbot_component_tests(sim)
rarbot_component_tests(models)
rarbot_component_tests(runtime DEPS $<$<TARGET_EXISTS:rarbot_sim>:rarbot_sim>)
