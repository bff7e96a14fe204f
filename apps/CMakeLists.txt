# The one `jointscan` executable: main.cpp dispatches to one cmd_*.cpp per subcommand.
add_executable(jointscan
  main.cpp
  cli.cpp
  cmd_estimate.cpp
  cmd_montecarlo.cpp
  cmd_simulate.cpp
  cmd_process.cpp
  cmd_register.cpp
  cmd_export.cpp
)
target_compile_definitions(jointscan PRIVATE JOINTSCAN_VERSION="${PROJECT_VERSION}")
target_link_libraries(jointscan PRIVATE jointscan_estimation jointscan_io nlohmann_json::nlohmann_json)
target_link_libraries(jointscan PRIVATE jointscan_pipeline)
target_link_libraries(jointscan PRIVATE jointscan_simulation)
target_link_libraries(jointscan PRIVATE jointscan_registration)

# Benchmarks (Release build): speed targets are measured here, never in unit tests.
if(JOINTSCAN_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  # The paper's 9-condition simulation study, both methods (target: under 5 s).
  add_executable(bench_montecarlo bench_montecarlo.cpp)
  # 320 poses, all 7 joint types fitted and selected (target: under 50 ms).
  add_executable(bench_estimate bench_estimate.cpp)
  target_link_libraries(bench_estimate PRIVATE jointscan_estimation benchmark::benchmark)
  target_link_libraries(bench_montecarlo PRIVATE jointscan_estimation benchmark::benchmark)
  add_executable(bench_simulation bench_simulation.cpp)
  target_link_libraries(bench_simulation PRIVATE jointscan_simulation benchmark::benchmark)
  # Our robust ICP vs PCL's ICP on the real bunny scans (accuracy per pair).
  add_executable(bench_registration bench_registration.cpp)
  target_include_directories(bench_registration SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
  target_link_libraries(bench_registration PRIVATE jointscan_registration jointscan_io
    jointscan_estimation nlohmann_json::nlohmann_json ${PCL_LIBRARIES})
  target_compile_definitions(bench_registration PRIVATE
    JOINTSCAN_SHARED_DATA_DIR="${JOINTSCAN_SHARED_DATA_DIR}" JOINTSCAN_EXE="$<TARGET_FILE:jointscan>")
  add_dependencies(bench_registration jointscan)
  # The whole scan-to-joint pipeline on 8 simulated scans (target: at most 15 s on 2 cores).
  add_executable(bench_process bench_process.cpp)
  target_link_libraries(bench_process PRIVATE jointscan_pipeline jointscan_simulation benchmark::benchmark)
  # The segmentation's neighbour graph: core's k-d tree against PCL's KdTreeFLANN on testdata/pliers.
  add_executable(bench_neighbours bench_neighbours.cpp)
  target_include_directories(bench_neighbours SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
  target_link_libraries(bench_neighbours PRIVATE jointscan_io ${PCL_KDTREE_LIBRARIES})
  target_compile_definitions(bench_neighbours PRIVATE JOINTSCAN_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  # Stage table and peak RSS of process on sensor-sized sets, growth with points and scans (docs/testing.md).
  add_executable(bench_scale bench_scale.cpp)
  target_link_libraries(bench_scale PRIVATE jointscan_pipeline)
  target_compile_definitions(bench_scale PRIVATE JOINTSCAN_EXE="$<TARGET_FILE:jointscan>")
  add_dependencies(bench_scale jointscan)
  # How often the pipeline meets the acceptance figures (docs/testing.md) over seeds of the testdata simulations.
  # --matrix: objects x sensors x scenes x seeds (process_matrix.hpp).
  add_executable(bench_process_accuracy bench_process_accuracy.cpp process_matrix.cpp)
  target_link_libraries(bench_process_accuracy PRIVATE jointscan_simulation)
  target_compile_definitions(bench_process_accuracy PRIVATE JOINTSCAN_EXE="$<TARGET_FILE:jointscan>"
    JOINTSCAN_SHARED_DATA_DIR="${JOINTSCAN_SHARED_DATA_DIR}" JOINTSCAN_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_dependencies(bench_process_accuracy jointscan)
endif()
