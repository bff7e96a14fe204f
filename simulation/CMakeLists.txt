find_package(urdfdom REQUIRED)  # liburdfdom-dev: URDF objects (urdf_object.cpp)

# Synthetic range scans of articulated objects with exact ground truth (tests, demos, planning).
# Depends on estimation (rotation helpers) and io (PLY) only, nothing of the pipeline (whose
# outputs process_score reads from their files, as a user would).
add_library(jointscan_simulation
  src/triangle_mesh.cpp
  src/ray_caster.cpp
  src/articulated_object.cpp
  src/builtin_objects.cpp
  src/range_sensor.cpp
  src/scan_session.cpp
  src/process_score.cpp
  src/urdf_object.cpp
  src/real_scan_session.cpp
)
target_include_directories(jointscan_simulation PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(jointscan_simulation
  PUBLIC jointscan_estimation jointscan_io Eigen3::Eigen
  PRIVATE OpenMeshCore nlohmann_json::nlohmann_json Threads::Threads urdfdom::urdfdom_model)
