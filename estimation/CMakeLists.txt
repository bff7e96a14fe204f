# Poses -> joint. Eigen and Ceres only: this library knows nothing of point clouds.
add_library(jointscan_estimation
  src/rotation.cpp
)
target_include_directories(jointscan_estimation PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(jointscan_estimation PUBLIC Eigen3::Eigen Ceres::ceres)
