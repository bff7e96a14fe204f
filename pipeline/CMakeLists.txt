# A folder of scans -> joint, part meshes, axis overlay, labels, poses (`jointscan process`).
add_library(jointscan_pipeline
  src/background.cpp
  src/base_chain.cpp
  src/greedy_mesh.cpp
  src/joint_estimate.cpp
  src/joint_refinement.cpp
  src/mesh.cpp
  src/output_folder.cpp
  src/part_alignment.cpp
  src/part_tracking.cpp
  src/articulated_placement.cpp
  src/process.cpp
  src/progress.cpp
  src/report.cpp
  src/scan_folder.cpp
  src/scan_points.cpp
)
target_include_directories(jointscan_pipeline PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(jointscan_pipeline SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(jointscan_pipeline
  PUBLIC jointscan_segmentation jointscan_registration jointscan_estimation jointscan_io Eigen3::Eigen
  PRIVATE OpenMeshCore nlohmann_json::nlohmann_json ${PCL_SEARCH_LIBRARIES} ${PCL_KDTREE_LIBRARIES})
