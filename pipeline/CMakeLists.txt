# A folder of scans -> joint, part meshes, axis overlay, labels, poses (`jointscan process`).
add_library(jointscan_pipeline
  src/background.cpp
  src/base_chain.cpp
  src/greedy_mesh.cpp
  src/html_report.cpp
  src/joint_estimate.cpp
  src/joint_refinement.cpp
  src/mesh.cpp
  src/model_export.cpp
  src/output_folder.cpp
  src/part_alignment.cpp
  src/part_tracking.cpp
  src/articulated_placement.cpp
  src/process.cpp
  src/progress.cpp
  src/report.cpp
  src/scan_folder.cpp
  src/scan_points.cpp
  src/working_sample.cpp
)
target_include_directories(jointscan_pipeline PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(jointscan_pipeline SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(jointscan_pipeline
  PUBLIC jointscan_segmentation jointscan_registration jointscan_estimation jointscan_io Eigen3::Eigen
  PRIVATE OpenMeshCore nlohmann_json::nlohmann_json ${PCL_SEARCH_LIBRARIES} ${PCL_KDTREE_LIBRARIES})
# Convex hulls of the part meshes for the robot models' inertials (qhull, as PCL uses it).
find_package(Qhull REQUIRED)
target_link_libraries(jointscan_pipeline PRIVATE Qhull::qhullcpp Qhull::qhull_r)

# report.html's viewer: the page template and three.js (npm, pinned by pipeline/viewer's
# package-lock.json) inlined into the library as two strings, so that the page needs no network.
set(JOINTSCAN_VIEWER_DIR ${CMAKE_CURRENT_SOURCE_DIR}/viewer)
set(JOINTSCAN_THREE_JS ${JOINTSCAN_VIEWER_DIR}/node_modules/three/build/three.module.min.js)
if(NOT EXISTS ${JOINTSCAN_THREE_JS})
  find_program(NPM npm)
  if(NPM)
    message(STATUS "three.js not installed: npm ci in ${JOINTSCAN_VIEWER_DIR}")
    execute_process(COMMAND ${NPM} ci --no-audit --no-fund WORKING_DIRECTORY ${JOINTSCAN_VIEWER_DIR}
                    RESULT_VARIABLE npm_result)
  endif()
  if(NOT EXISTS ${JOINTSCAN_THREE_JS})
    message(FATAL_ERROR "three.js is missing (${JOINTSCAN_THREE_JS}): run scripts/setup-deps.sh")
  endif()
endif()
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
             ${JOINTSCAN_VIEWER_DIR}/report_template.html ${JOINTSCAN_THREE_JS})
file(READ ${JOINTSCAN_VIEWER_DIR}/report_template.html JOINTSCAN_REPORT_TEMPLATE)
file(READ ${JOINTSCAN_THREE_JS} JOINTSCAN_THREE_MODULE)
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/report_viewer_assets.inc
     CONTENT "static const char kReportTemplate[] = R\"jsv(@JOINTSCAN_REPORT_TEMPLATE@)jsv\";\nstatic const char kThreeModule[] = R\"jsv(@JOINTSCAN_THREE_MODULE@)jsv\";\n"
     @ONLY)
target_include_directories(jointscan_pipeline PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
