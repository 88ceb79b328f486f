# Google Benchmark binaries: cpp/bench/<component>_bench.cc, built when the component exists.
# They print figures beside a reference measured in the same run; they never assert speed.
foreach(component geometry buffer sim runtime)
  set(_src "${CMAKE_CURRENT_SOURCE_DIR}/${component}_bench.cc")
  if(TARGET rarbot_${component} AND EXISTS "${_src}")
    add_executable(rarbot_${component}_bench "${_src}")
    target_link_libraries(rarbot_${component}_bench PRIVATE rarbot_${component} benchmark::benchmark
                          rarbot_project_options)
  endif()
endforeach()
