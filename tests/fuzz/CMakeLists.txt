# libFuzzer targets for the input readers (docs/robustness.md). Configured only with clang and
# -DJOINTSCAN_FUZZ=ON, in a build folder of their own (scripts/fuzz.sh makes build-fuzz/).
# Each target compiles just its reader's sources, instrumented for coverage and checked by
# AddressSanitizer and UBSan (any undefined behaviour aborts), instead of linking the
# project's libraries: the whole estimation library would triple the build of the CI smoke run.
set(JOINTSCAN_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer)

# jointscan_fuzzer(NAME SOURCES... LIBS...)
function(jointscan_fuzzer name)
  cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${F_SOURCES})
  target_compile_options(${name} PRIVATE ${JOINTSCAN_FUZZ_FLAGS})
  target_link_options(${name} PRIVATE ${JOINTSCAN_FUZZ_FLAGS})
  target_include_directories(${name} PRIVATE
    ${CMAKE_SOURCE_DIR}/core/include ${CMAKE_SOURCE_DIR}/estimation/include ${CMAKE_SOURCE_DIR}/io/include ${CMAKE_SOURCE_DIR}/simulation/include
    ${CMAKE_SOURCE_DIR}/pipeline/include)
  target_compile_definitions(${name} PRIVATE JOINTSCAN_VERSION="${PROJECT_VERSION}")
  target_link_libraries(${name} PRIVATE Eigen3::Eigen ${F_LIBS})
endfunction()

set(root ${CMAKE_SOURCE_DIR})
jointscan_fuzzer(fuzz_ply SOURCES fuzz_ply.cpp ${root}/io/src/ply.cpp ${root}/io/src/atomic_file.cpp)
jointscan_fuzzer(fuzz_pose SOURCES fuzz_pose.cpp ${root}/estimation/src/pose_io.cpp)
set(object_sources ${root}/simulation/src/articulated_object.cpp ${root}/simulation/src/builtin_objects.cpp
    ${root}/simulation/src/triangle_mesh.cpp ${root}/core/src/rotation.cpp)
jointscan_fuzzer(fuzz_object SOURCES fuzz_object.cpp ${object_sources}
  LIBS OpenMeshCore nlohmann_json::nlohmann_json)
# urdfdom itself (and its TinyXML) is the system's, not instrumented: the fuzzer sees its
# crashes, not its coverage.
find_package(urdfdom REQUIRED)
jointscan_fuzzer(fuzz_urdf SOURCES fuzz_urdf.cpp ${root}/simulation/src/urdf_object.cpp ${object_sources}
  LIBS OpenMeshCore nlohmann_json::nlohmann_json urdfdom::urdfdom_model)
jointscan_fuzzer(fuzz_report SOURCES fuzz_report.cpp ${root}/pipeline/src/report.cpp
  LIBS nlohmann_json::nlohmann_json)
