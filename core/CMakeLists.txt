# What every library uses, at the bottom of the dependency chain (docs/architecture.md): the
# error types, the thread helper, rotations and rigid poses, the robust kernels, the
# nearest-neighbour search of 3-D points. Eigen and the standard library only.
add_library(jointscan_core
  src/kd_tree.cpp
  src/robust_kernel.cpp
  src/rotation.cpp
)
target_include_directories(jointscan_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(jointscan_core PUBLIC Eigen3::Eigen Threads::Threads)
