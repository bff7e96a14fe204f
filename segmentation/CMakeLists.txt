# Scans + base alignment -> base / moving / unassigned label per point (differencing with
# free-space visibility, evidence over all scan pairs, spatial regularisation by a minimum graph cut).
add_library(jointscan_segmentation
  src/background_planes.cpp
  src/graph_cut.cpp
  src/motion_segmentation.cpp
  src/view_depth_map.cpp
)
target_include_directories(jointscan_segmentation PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(jointscan_segmentation SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(jointscan_segmentation
  PUBLIC jointscan_registration Eigen3::Eigen Threads::Threads
  PRIVATE Boost::headers ${PCL_SAMPLE_CONSENSUS_LIBRARIES})
