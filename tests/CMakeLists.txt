# GoogleTest suite, run by ctest. Tests that need ../shared/data skip when it is absent.
find_package(GTest REQUIRED)
include(GoogleTest)

# jointscan_test(NAME SOURCES... LIBS...): one test executable, its cases discovered by ctest.
function(jointscan_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    JOINTSCAN_SHARED_DATA_DIR="${JOINTSCAN_SHARED_DATA_DIR}"
    JOINTSCAN_TESTDATA_DIR="${CMAKE_SOURCE_DIR}/testdata"
    JOINTSCAN_EXE="$<TARGET_FILE:jointscan>")
  add_dependencies(${name} jointscan)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

jointscan_test(test_rotation SOURCES test_rotation.cpp LIBS jointscan_estimation)
