# The one `jointscan` executable: main.cpp dispatches to one cmd_*.cpp per subcommand.
add_executable(jointscan
  main.cpp
  cli.cpp
  cmd_estimate.cpp
  cmd_montecarlo.cpp
)
target_compile_definitions(jointscan PRIVATE JOINTSCAN_VERSION="${PROJECT_VERSION}")
target_link_libraries(jointscan PRIVATE jointscan_estimation jointscan_io nlohmann_json::nlohmann_json)

# Benchmarks (Release build): speed targets are measured here, never in unit tests.
if(JOINTSCAN_BUILD_BENCHMARKS)
endif()
