# Rigid alignment of scans: robust M-estimator ICP (FLANN k-d trees, std::thread blocks) and
# global pre-alignment (PCL FPFH + RANSAC, instantiated in src/global_alignment.cpp only).
add_library(jointscan_registration
  src/robust_kernel.cpp
  src/local_geometry.cpp
  src/prepared_target.cpp
  src/robust_icp.cpp
  src/global_alignment.cpp
)
target_include_directories(jointscan_registration PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(jointscan_registration SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(jointscan_registration
  PUBLIC jointscan_io Eigen3::Eigen
  PRIVATE ${PCL_LIBRARIES} FLANN::FLANN Threads::Threads)
