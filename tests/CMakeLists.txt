# The GoogleTest suite, one folder per layer (as include/sqgrasp/ and src/), one test file
# per stage and one executable per folder; benchmarks are not here. support/: what the tests share (the
# heap-allocation counter, the command runner, the segmentation tests' scenes).
find_package(GTest REQUIRED)
include(GoogleTest)

add_library(sqgrasp_alloc_counter STATIC support/alloc_counter.cpp)
target_include_directories(sqgrasp_alloc_counter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
# The segmentation tests' stages and synthetic-Kinect scenes (segment_test, regions_test).
add_library(sqgrasp_kinect_scene STATIC support/kinect_scene.cpp)
target_include_directories(sqgrasp_kinect_scene PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(sqgrasp_kinect_scene PUBLIC sqgrasp_perception sqgrasp_sim)

# The headers most test files include (GoogleTest, Eigen, the standard library), compiled
# once into a precompiled header that every test executable reuses: parsing them was about a
# fifth of compiling a test file (README "Sanitizers"). Only headers from outside the project,
# so that editing one of its headers rebuilds only the tests that include it.
option(SQGRASP_TEST_PCH "Compile the tests with one shared precompiled header" ON)
if(SQGRASP_TEST_PCH)
  add_library(sqgrasp_test_pch OBJECT support/test_pch.cpp)
  target_link_libraries(sqgrasp_test_pch PRIVATE GTest::gtest Eigen3::Eigen)
  target_precompile_headers(sqgrasp_test_pch PRIVATE
    <gtest/gtest.h> <Eigen/Core> <Eigen/Geometry>
    <algorithm> <cmath> <cstdint> <cstdio> <cstdlib> <cstring> <filesystem> <fstream>
    <map> <memory> <sstream> <string> <vector>)
endif()

# sqgrasp_tests(<executable> DIR <folder> FILES <names...> LIBS <libraries...>): one
# executable per room (tests/<folder>/<name>.cpp for each name), compiled as one unity
# source (SQGRASP_TEST_UNITY): the rooms' test files share most of their headers and
# template instantiations, which a unity source compiles once (about a third of the suite's
# compile time, README "Sanitizers"), and GoogleTest's main is linked 14 times instead of 57.
# ctest still runs every test case as its own process (gtest_discover_tests).
option(SQGRASP_TEST_UNITY "Compile each room's test files as one unity source" ON)
# SEPARATE <names...>: files of FILES compiled on their own, outside the unity source (their
# file-local helpers have the names of another file's).
function(sqgrasp_tests name)
  cmake_parse_arguments(T "" "DIR" "FILES;LIBS;SEPARATE" ${ARGN})
  set(sources)
  foreach(f ${T_FILES})
    list(APPEND sources ${T_DIR}/${f}.cpp)
  endforeach()
  add_executable(${name} ${sources})
  foreach(f ${T_SEPARATE})
    set_source_files_properties(${T_DIR}/${f}.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
  endforeach()
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/${T_DIR})
  target_link_libraries(${name} PRIVATE ${T_LIBS} sqgrasp_alloc_counter GTest::gtest GTest::gtest_main)
  if(SQGRASP_TEST_UNITY)
    set_target_properties(${name} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
  endif()
  if(SQGRASP_TEST_PCH)
    target_link_libraries(${name} PRIVATE Eigen3::Eigen)
    target_precompile_headers(${name} REUSE_FROM sqgrasp_test_pch)
    # With libstdc++ from the precompiled header, GCC 12 reports libstdc++'s own std::string
    # concatenation (`std::string(DIR) + "/x"` inlined into a test) as -Warray-bounds and
    # -Wstringop-overflow: false positives it does not report without the header (clang
    # reports neither).
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
      target_compile_options(${name} PRIVATE -Wno-array-bounds -Wno-stringop-overflow)
    endif()
  endif()
  target_compile_definitions(${name} PRIVATE
    SQGRASP_DATA_DIR="${SQGRASP_DATA_DIR}"
    SQGRASP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SQGRASP_BINARY="$<TARGET_FILE:sqgrasp>"
    SQGRASP_DRIVE_SIM="$<TARGET_FILE:sqgrasp-drive-sim>")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

# The layering: every #include follows the README's "who may use whom".
sqgrasp_tests(layout_test DIR . FILES layout_test)

sqgrasp_tests(core_tests DIR core FILES cloud_test geometry2d_test LIBS sqgrasp_core)

# io: files and the configuration
sqgrasp_tests(io_tests DIR io FILES config_test json_test pcd_test ply_test png_test
  LIBS sqgrasp_config sqgrasp_io liblzf::liblzf SEPARATE pcd_test)

# capture: the Kinect model, raw frames to clouds, the pcd and synthetic sources, and
# `sqgrasp record` -> `sqgrasp capture` over fakenect, the pcd and synthetic sources, the
# missing device with the real libfreenect (capture_cli_test).
# Debian's fakenect (libfreenect0.5) in place of libfreenect: its folder from dpkg.
execute_process(COMMAND dpkg -L libfreenect0.5 OUTPUT_VARIABLE _libfreenect_files
  ERROR_QUIET OUTPUT_STRIP_TRAILING_WHITESPACE)
string(REGEX MATCH "[^\n]*/fakenect/libfreenect\\.so\\.0\\.5" _fakenect_lib
  "${_libfreenect_files}")
get_filename_component(SQGRASP_FAKENECT_DIR "${_fakenect_lib}" DIRECTORY)
sqgrasp_tests(capture_tests DIR capture
  FILES kinect_depth_test raw_to_cloud_test pcd_source_test synthetic_source_test
    capture_cli_test
  LIBS sqgrasp_capture sqgrasp_config)
target_compile_definitions(capture_tests PRIVATE SQGRASP_FAKENECT_DIR="${SQGRASP_FAKENECT_DIR}")
add_dependencies(capture_tests sqgrasp)
# The kinect source in process, over fakenect (the test writes its own recordings): its own
# executable, because the whole process runs with fakenect in place of libfreenect.
add_executable(kinect_source_test capture/kinect_source_test.cpp)
target_include_directories(kinect_source_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/capture)
target_link_libraries(kinect_source_test PRIVATE sqgrasp_capture_kinect sqgrasp_alloc_counter
  GTest::gtest GTest::gtest_main)
gtest_discover_tests(kinect_source_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 60
  ENVIRONMENT "LD_LIBRARY_PATH=${SQGRASP_FAKENECT_DIR}")

# perception (segment_test and regions_test build their scenes with support/kinect_scene)
sqgrasp_tests(perception_tests DIR perception
  FILES plane_test normals_test segment_test regions_test outliers_test pose_test mirror_test
  LIBS sqgrasp_kinect_scene sqgrasp_perception SEPARATE regions_test)

sqgrasp_tests(fit_tests DIR fit FILES superquadric_test fitter_test LIBS sqgrasp_fit)

sqgrasp_tests(grasp_tests DIR grasp FILES contacts_test planner_test LIBS sqgrasp_grasp)

sqgrasp_tests(pipeline_tests DIR pipeline FILES pipeline_test LIBS sqgrasp_config)

# runtime: the per-frame loop, its trace, bad scenes (issue 18) through the pipeline and the
# loop, and the whole process of `sqgrasp run` in one (tools/sqgrasp/run_service.hpp and its
# arm). bench_worst's adversarial frames come from tools/bench/worst_frames.hpp; the varied
# ring from tools/sqgrasp/varied_ring.hpp (sqgrasp_service), as the soak's and the service's.
sqgrasp_tests(runtime_tests DIR runtime FILES trace_test loop_test bad_scene_test service_test
  LIBS sqgrasp_runtime sqgrasp_sim sqgrasp_service SEPARATE bad_scene_test)
target_include_directories(runtime_tests PRIVATE ${PROJECT_SOURCE_DIR}/tools/bench
  ${PROJECT_SOURCE_DIR}/hal ${CMAKE_CURRENT_SOURCE_DIR}/support)
# The soak's short version (issue 18; the long one by hand: README "Soak"): 3000 frames of the
# whole process, no heap allocation after warm-up and flat resident memory, else exit 1.
add_test(NAME soak_short COMMAND bench_soak --frames 3000)
set_tests_properties(soak_short PROPERTIES TIMEOUT 600)

# draw: the primitives, and the overlay of a frame (with io's allocation-free PNG writer)
sqgrasp_tests(draw_tests DIR draw FILES image_test overlay_test
  LIBS sqgrasp_draw sqgrasp_io sqgrasp_config sqgrasp_sim)

# sim: the synthetic Kinect and the ground-truth grasp evaluator
sqgrasp_tests(sim_tests DIR sim FILES shapes_test scene_test grasp_eval_test
  LIBS sqgrasp_sim sqgrasp_config)

# robot: kinematics, motion, the pick sequence over the mock HAL in the simulated world of
# `sqgrasp pick --hal mock`, hardware in the loop (the pick over the CANopen master against
# the drive simulator, in process and across processes over UDP), the fault matrix (issue 18:
# one test per row of tools/bench/fault_matrix.cpp, which bench_faults prints; the last row
# runs sqgrasp-drive-sim as a process), and `sqgrasp pick` as a process.
sqgrasp_tests(robot_tests DIR robot
  FILES kinematics_test motion_test pick_sequence_test hil_drive_sim_test fault_matrix_test
    pick_cli_test hil_udp_test
  LIBS sqgrasp_robot sqgrasp_config sqgrasp_pick_world sqgrasp_fault_matrix sqgrasp_hal_sim
    sqgrasp_hal_inproc
  SEPARATE hil_drive_sim_test)
target_include_directories(robot_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/hal)
add_dependencies(robot_tests sqgrasp sqgrasp-drive-sim)

# cli: the `sqgrasp` command, run as a process (`sqgrasp run` and `sqgrasp latency`, and the
# service manager's side of Type=notify, in run_cli_test)
sqgrasp_tests(cli_tests DIR cli
  FILES info_cli_test fit_cli_test scene_cli_test demo_cli_test run_cli_test bad_input_cli_test
    picture_cli_test detect_cli_test
  LIBS sqgrasp_io sqgrasp_config SEPARATE bad_input_cli_test)
add_dependencies(cli_tests sqgrasp)

# hal: transports, CANopen, the master against the simulator, and across processes: the
# master here, sqgrasp-drive-sim (and sqgrasp) as separate programs. tools/vcan-test runs
# its SocketCAN and transport tests (HalCanTest, HalTransportsTest) on vcan0 under qemu.
sqgrasp_tests(hal_tests DIR hal
  FILES hal_can_test hal_sdo_test hal_canopen_test hal_mock_test hal_config_test
    hal_transports_test hal_udp_sim_test hal_selftest_test
  LIBS sqgrasp_hal_socketcan sqgrasp_hal_udp sqgrasp_hal_inproc sqgrasp_hal_sim
    sqgrasp_hal_mock sqgrasp_hal_transports sqgrasp_config sqgrasp_hal)
add_dependencies(hal_tests sqgrasp sqgrasp-drive-sim)
# The selftest as the README runs it, against the simulator (config/sim.yaml).
add_test(NAME hal_selftest_sim
  COMMAND sqgrasp hal --config ${PROJECT_SOURCE_DIR}/config/sim.yaml selftest)
set_tests_properties(hal_selftest_sim PROPERTIES TIMEOUT 120 PROCESSORS 2)

# install: `cmake --install` into a temporary prefix, a program built against it with
# find_package(sqgrasp) and with pkg-config; the systemd unit through systemd-analyze
# verify against a staged install (skipped without systemd-analyze, failed in CI).
add_test(NAME install_consumer
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install/install_test.sh ${PROJECT_BINARY_DIR}
    ${PROJECT_SOURCE_DIR} ${CMAKE_CXX_COMPILER})
set_tests_properties(install_consumer PROPERTIES TIMEOUT 600 PROCESSORS 2)
add_test(NAME install_unit_verify
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install/unit_verify_test.sh ${PROJECT_BINARY_DIR})
set_tests_properties(install_unit_verify PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77)
