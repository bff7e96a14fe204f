# Poses -> joint. Eigen and Ceres only: this library knows nothing of point clouds.
add_library(jointscan_estimation
  src/paper_estimator.cpp
  src/pose_io.cpp
  src/pose_simulation.cpp
  src/montecarlo.cpp
  src/se3_residual.cpp
  src/joint_models.cpp
  src/crlb.cpp
  src/model_selection.cpp
  src/joint_simulation.cpp
  src/two_pose_joint.cpp
)
target_include_directories(jointscan_estimation PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(jointscan_estimation PUBLIC jointscan_core Eigen3::Eigen Ceres::ceres)
