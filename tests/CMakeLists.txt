# GoogleTest suite, run by ctest. Tests that need JOINTSCAN_SHARED_DATA_DIR skip when it is absent.
find_package(GTest REQUIRED)
include(GoogleTest)

# jointscan_test(NAME SOURCES... LIBS...): one test executable, its cases discovered by ctest.
function(jointscan_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    JOINTSCAN_SHARED_DATA_DIR="${JOINTSCAN_SHARED_DATA_DIR}"
    JOINTSCAN_TESTDATA_DIR="${CMAKE_SOURCE_DIR}/testdata"
    JOINTSCAN_EXE="$<TARGET_FILE:jointscan>")
  add_dependencies(${name} jointscan)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

jointscan_test(test_rotation SOURCES test_rotation.cpp LIBS jointscan_estimation)
jointscan_test(test_estimation SOURCES test_estimation.cpp LIBS jointscan_estimation)
jointscan_test(test_estimation_kitchen SOURCES test_estimation_kitchen.cpp LIBS jointscan_estimation)
jointscan_test(test_pose_io SOURCES test_pose_io.cpp LIBS jointscan_estimation)
jointscan_test(test_cli_estimate SOURCES test_cli_estimate.cpp LIBS jointscan_estimation nlohmann_json::nlohmann_json)
jointscan_test(test_ply SOURCES test_ply.cpp LIBS jointscan_io)
jointscan_test(test_simulation SOURCES test_simulation.cpp LIBS jointscan_simulation)
jointscan_test(test_simulation_objects SOURCES test_simulation_objects.cpp LIBS jointscan_simulation nlohmann_json::nlohmann_json)
jointscan_test(test_simulation_sources SOURCES test_simulation_sources.cpp LIBS jointscan_simulation jointscan_io)
jointscan_test(test_process_score SOURCES test_process_score.cpp LIBS jointscan_simulation nlohmann_json::nlohmann_json)
jointscan_test(test_cli_simulate SOURCES test_cli_simulate.cpp LIBS jointscan_io nlohmann_json::nlohmann_json)
jointscan_test(test_segmentation SOURCES test_segmentation.cpp LIBS jointscan_segmentation jointscan_simulation)
jointscan_test(test_pipeline SOURCES test_pipeline.cpp LIBS jointscan_pipeline)
target_include_directories(test_pipeline PRIVATE ${CMAKE_SOURCE_DIR}/pipeline/src)
jointscan_test(test_joint_estimate SOURCES test_joint_estimate.cpp LIBS jointscan_pipeline)
# Also the articulated placement, internal to the pipeline library.
jointscan_test(test_joint_refinement SOURCES test_joint_refinement.cpp LIBS jointscan_pipeline jointscan_simulation)
target_include_directories(test_joint_refinement PRIVATE ${CMAKE_SOURCE_DIR}/pipeline/src)
jointscan_test(test_cli_process SOURCES test_cli_process.cpp LIBS jointscan_io jointscan_estimation jointscan_simulation nlohmann_json::nlohmann_json
  jointscan_pipeline)
jointscan_test(test_registration SOURCES test_registration.cpp LIBS jointscan_registration jointscan_io)
jointscan_test(test_cli_register SOURCES test_cli_register.cpp LIBS jointscan_io jointscan_estimation nlohmann_json::nlohmann_json)
jointscan_test(test_ml SOURCES test_ml.cpp LIBS jointscan_estimation)
jointscan_test(test_joint_types SOURCES test_joint_types.cpp LIBS jointscan_estimation)
# The hand-derived Jacobians against finite differences: reaches the libraries' internal headers.
jointscan_test(test_gradients SOURCES test_gradients.cpp LIBS jointscan_pipeline)
target_include_directories(test_gradients PRIVATE
  ${CMAKE_SOURCE_DIR}/estimation/src ${CMAKE_SOURCE_DIR}/registration/src ${CMAKE_SOURCE_DIR}/pipeline/src)

# The robot models checked by the formats' own libraries (urdfdom, MuJoCo), when installed
# (scripts/setup-deps.sh installs them).
find_package(urdfdom QUIET)
find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h)
find_library(MUJOCO_LIBRARY mujoco)
if(urdfdom_FOUND AND MUJOCO_INCLUDE_DIR AND MUJOCO_LIBRARY)
  jointscan_test(test_robot_models SOURCES test_robot_models.cpp
    LIBS jointscan_io nlohmann_json::nlohmann_json ${urdfdom_LIBRARIES} ${MUJOCO_LIBRARY})
  target_include_directories(test_robot_models SYSTEM PRIVATE ${urdfdom_INCLUDE_DIRS} ${MUJOCO_INCLUDE_DIR})
else()
  message(STATUS "urdfdom or MuJoCo not found: test_robot_models not built (scripts/setup-deps.sh)")
endif()

# report.html in headless Chromium (skips when /usr/bin/chromium is absent); PNG screenshots
# read with libpng.
find_package(PNG REQUIRED)
jointscan_test(test_report_html SOURCES test_report_html.cpp LIBS nlohmann_json::nlohmann_json PNG::PNG)
jointscan_test(test_two_pose_joint SOURCES test_two_pose_joint.cpp LIBS jointscan_estimation)
