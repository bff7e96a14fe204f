# Rigid alignment of scans: robust M-estimator ICP and global pre-alignment (FPFH + RANSAC),
# on core's 3-D k-d tree (FLANN only matches the 33-D features) and core's parallel_for. No
# PCL: its shared libraries (pcl_features alone carries > 100k symbol relocations) would cost
# every `jointscan` start ~50 ms.
add_library(jointscan_registration
  src/local_geometry.cpp
  src/prepared_target.cpp
  src/robust_icp.cpp
  src/global_alignment.cpp
)
target_include_directories(jointscan_registration PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(jointscan_registration
  PUBLIC jointscan_io Eigen3::Eigen
  PRIVATE FLANN::FLANN Threads::Threads)
