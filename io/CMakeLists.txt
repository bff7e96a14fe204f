# Files in and out, shared by every command: PLY point clouds and meshes, atomic writes.
# Below registration and simulation (both read or write PLY); no PCL here.
add_library(jointscan_io
  src/atomic_file.cpp
  src/ply.cpp
)
target_include_directories(jointscan_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(jointscan_io PUBLIC jointscan_core Eigen3::Eigen nlohmann_json::nlohmann_json)
