# rarbot_component(NAME DEPS ...): static library rarbot_NAME from cpp/src/NAME/*.cc.
# rarbot_component_tests(NAME DEPS ...): gtest binary rarbot_NAME_tests from tests/cpp/NAME/*_test.cc.
set(RARBOT_COMPONENTS "" CACHE INTERNAL "")

function(rarbot_component name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  file(GLOB _srcs CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/cpp/src/${name}/*.cc")
  if(NOT _srcs)
    return()
  endif()
  add_library(rarbot_${name} STATIC ${_srcs})
  add_library(rarbot::${name} ALIAS rarbot_${name})
  target_include_directories(rarbot_${name} PUBLIC "${PROJECT_SOURCE_DIR}/cpp/include")
  target_link_libraries(rarbot_${name} PUBLIC ${ARG_DEPS} PRIVATE rarbot_project_options)
  target_compile_definitions(rarbot_${name} PUBLIC RARBOT_HAS_${name}=1)
  set(RARBOT_COMPONENTS ${RARBOT_COMPONENTS} ${name} CACHE INTERNAL "")
endfunction()

function(rarbot_component_tests name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  if(NOT TARGET rarbot_${name})
    return()
  endif()
  file(GLOB _srcs CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/tests/cpp/${name}/*_test.cc")
  if(NOT _srcs)
    return()
  endif()
  add_executable(rarbot_${name}_tests ${_srcs})
  target_link_libraries(rarbot_${name}_tests PRIVATE rarbot_${name} rarbot_test_support ${ARG_DEPS}
                        GTest::gtest GTest::gmock GTest::gtest_main rarbot_project_options)
  gtest_discover_tests(rarbot_${name}_tests
    WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}"
    PROPERTIES ENVIRONMENT "RARBOT_SOURCE_DIR=${PROJECT_SOURCE_DIR};RARBOT_PYTHON=${Python_EXECUTABLE}"
    DISCOVERY_TIMEOUT 60)
endfunction()
