# The GoogleTest suite, one folder per layer (as include/sqgrasp/ and src/), one
# executable per test file; benchmarks are not here. support/: what the tests share (the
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

# sqgrasp_test(<folder/name> <libraries...>): tests/<folder>/<name>.cpp -> executable <name>.
function(sqgrasp_test path)
  get_filename_component(name ${path} NAME)
  get_filename_component(dir ${path} DIRECTORY)
  add_executable(${name} ${path}.cpp)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/${dir})
  target_link_libraries(${name} PRIVATE ${ARGN} sqgrasp_alloc_counter GTest::gtest GTest::gtest_main)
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
    SQGRASP_BINARY="$<TARGET_FILE:sqgrasp>")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

# The layering: every #include follows the README's "who may use whom".
sqgrasp_test(layout_test)

# core
sqgrasp_test(core/cloud_test sqgrasp_core)
sqgrasp_test(core/geometry2d_test sqgrasp_core)

# io: files and the configuration
sqgrasp_test(io/config_test sqgrasp_config)
sqgrasp_test(io/json_test sqgrasp_io)
sqgrasp_test(io/pcd_test sqgrasp_io liblzf::liblzf)
sqgrasp_test(io/ply_test sqgrasp_io)
sqgrasp_test(io/png_test sqgrasp_io)

# capture
sqgrasp_test(capture/kinect_depth_test sqgrasp_capture)
sqgrasp_test(capture/raw_to_cloud_test sqgrasp_capture)
sqgrasp_test(capture/pcd_source_test sqgrasp_capture)
sqgrasp_test(capture/synthetic_source_test sqgrasp_config)
# Through Debian's fakenect (libfreenect0.5) in place of libfreenect: its folder from dpkg.
execute_process(COMMAND dpkg -L libfreenect0.5 OUTPUT_VARIABLE _libfreenect_files
  ERROR_QUIET OUTPUT_STRIP_TRAILING_WHITESPACE)
string(REGEX MATCH "[^\n]*/fakenect/libfreenect\\.so\\.0\\.5" _fakenect_lib
  "${_libfreenect_files}")
get_filename_component(SQGRASP_FAKENECT_DIR "${_fakenect_lib}" DIRECTORY)
# `sqgrasp record` -> `sqgrasp capture` over fakenect, the pcd and synthetic sources, the
# missing device with the real libfreenect.
sqgrasp_test(capture/capture_cli_test sqgrasp_config)
target_compile_definitions(capture_cli_test PRIVATE SQGRASP_FAKENECT_DIR="${SQGRASP_FAKENECT_DIR}")
add_dependencies(capture_cli_test sqgrasp)
# The kinect source in process, over fakenect (the test writes its own recordings).
add_executable(kinect_source_test capture/kinect_source_test.cpp)
target_include_directories(kinect_source_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/capture)
target_link_libraries(kinect_source_test PRIVATE sqgrasp_capture_kinect sqgrasp_alloc_counter
  GTest::gtest GTest::gtest_main)
gtest_discover_tests(kinect_source_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 60
  ENVIRONMENT "LD_LIBRARY_PATH=${SQGRASP_FAKENECT_DIR}")

# perception
sqgrasp_test(perception/plane_test sqgrasp_perception)
sqgrasp_test(perception/normals_test sqgrasp_perception)
sqgrasp_test(perception/segment_test sqgrasp_kinect_scene)
sqgrasp_test(perception/regions_test sqgrasp_kinect_scene)
sqgrasp_test(perception/outliers_test sqgrasp_perception)
sqgrasp_test(perception/pose_test sqgrasp_perception)
sqgrasp_test(perception/mirror_test sqgrasp_perception)

# fit
sqgrasp_test(fit/superquadric_test sqgrasp_fit)
sqgrasp_test(fit/fitter_test sqgrasp_fit)

# grasp
sqgrasp_test(grasp/contacts_test sqgrasp_grasp)
sqgrasp_test(grasp/planner_test sqgrasp_grasp)

# pipeline
sqgrasp_test(pipeline/pipeline_test sqgrasp_config)

# runtime: the per-frame loop
sqgrasp_test(runtime/trace_test sqgrasp_runtime)
sqgrasp_test(runtime/loop_test sqgrasp_runtime sqgrasp_sim sqgrasp_service)
# bench_worst's adversarial frames (tools/bench/worst_frames.hpp); the varied ring comes from
# tools/sqgrasp/varied_ring.hpp (sqgrasp_service), as the soak's and the service's.
target_include_directories(loop_test PRIVATE ${PROJECT_SOURCE_DIR}/tools/bench)
# Bad scenes (issue 18) through the pipeline and the loop.
sqgrasp_test(runtime/bad_scene_test sqgrasp_runtime sqgrasp_sim)
# The whole process of `sqgrasp run` in one (tools/sqgrasp/run_service.hpp and its arm).
sqgrasp_test(runtime/service_test sqgrasp_service)
target_include_directories(service_test PRIVATE ${PROJECT_SOURCE_DIR}/hal
  ${CMAKE_CURRENT_SOURCE_DIR}/support)
# The soak's short version (issue 18; the long one by hand: README "Soak"): 3000 frames of the
# whole process, no heap allocation after warm-up and flat resident memory, else exit 1.
add_test(NAME soak_short COMMAND bench_soak --frames 3000)
set_tests_properties(soak_short PROPERTIES TIMEOUT 600)

# draw: the primitives, and the overlay of a frame (with io's allocation-free PNG writer)
sqgrasp_test(draw/image_test sqgrasp_draw)
sqgrasp_test(draw/overlay_test sqgrasp_draw sqgrasp_io sqgrasp_config sqgrasp_sim)

# sim: the synthetic Kinect and the ground-truth grasp evaluator
sqgrasp_test(sim/shapes_test sqgrasp_sim)
sqgrasp_test(sim/scene_test sqgrasp_sim)
sqgrasp_test(sim/grasp_eval_test sqgrasp_config)

# robot: kinematics, motion, the pick sequence (mock HAL) and hardware in the loop
sqgrasp_test(robot/kinematics_test sqgrasp_robot)
sqgrasp_test(robot/motion_test sqgrasp_robot)
# The pick sequence over the mock HAL in the simulated world of `sqgrasp pick --hal mock`.
sqgrasp_test(robot/pick_sequence_test sqgrasp_robot sqgrasp_config sqgrasp_hal_mock)
target_sources(pick_sequence_test PRIVATE ${PROJECT_SOURCE_DIR}/tools/sqgrasp/pick_world.cpp)
target_include_directories(pick_sequence_test PRIVATE ${PROJECT_SOURCE_DIR}/tools/sqgrasp)
# Hardware in the loop: the pick over the CANopen master against the drive simulator.
sqgrasp_test(robot/hil_drive_sim_test sqgrasp_robot sqgrasp_config sqgrasp_hal_mock
  sqgrasp_hal_sim sqgrasp_hal_inproc)
target_sources(hil_drive_sim_test PRIVATE ${PROJECT_SOURCE_DIR}/tools/sqgrasp/pick_world.cpp)
target_include_directories(hil_drive_sim_test PRIVATE ${PROJECT_SOURCE_DIR}/tools/sqgrasp
  ${CMAKE_CURRENT_SOURCE_DIR}/hal)
# The fault matrix (issue 18): one test per row of tools/bench/fault_matrix.cpp, which
# bench_faults prints; the last row runs sqgrasp-drive-sim as a process.
sqgrasp_test(robot/fault_matrix_test sqgrasp_config sqgrasp_robot sqgrasp_runtime sqgrasp_sim
  sqgrasp_hal_mock sqgrasp_hal_sim sqgrasp_hal_inproc sqgrasp_hal_udp sqgrasp_hal)
target_sources(fault_matrix_test PRIVATE ${PROJECT_SOURCE_DIR}/tools/bench/fault_matrix.cpp
  ${PROJECT_SOURCE_DIR}/tools/sqgrasp/pick_world.cpp)
target_include_directories(fault_matrix_test PRIVATE ${PROJECT_SOURCE_DIR}/tools/bench
  ${PROJECT_SOURCE_DIR}/tools/sqgrasp)
target_compile_definitions(fault_matrix_test PRIVATE
  SQGRASP_DRIVE_SIM="$<TARGET_FILE:sqgrasp-drive-sim>")
add_dependencies(fault_matrix_test sqgrasp-drive-sim)
# `sqgrasp pick` as a process: the mock HAL, the shared cloud, the drive simulator.
sqgrasp_test(robot/pick_cli_test)
add_dependencies(pick_cli_test sqgrasp)
# Hardware in the loop across processes: `sqgrasp pick` against sqgrasp-drive-sim over UDP.
sqgrasp_test(robot/hil_udp_test)
add_dependencies(hil_udp_test sqgrasp sqgrasp-drive-sim)

# the `sqgrasp` command, run as a process
sqgrasp_test(cli/info_cli_test sqgrasp_io)
sqgrasp_test(cli/fit_cli_test sqgrasp_io)
sqgrasp_test(cli/scene_cli_test sqgrasp_config)
sqgrasp_test(cli/demo_cli_test)
# `sqgrasp run` and `sqgrasp latency`, and the service manager's side of Type=notify.
sqgrasp_test(cli/run_cli_test)
add_dependencies(run_cli_test sqgrasp)
sqgrasp_test(cli/bad_input_cli_test)
sqgrasp_test(cli/picture_cli_test sqgrasp_io)
sqgrasp_test(cli/detect_cli_test sqgrasp_io)
foreach(t info_cli_test fit_cli_test scene_cli_test demo_cli_test bad_input_cli_test
    picture_cli_test detect_cli_test)
  add_dependencies(${t} sqgrasp)  # runs the command it tests
endforeach()

# hal: transports, CANopen, the master against the simulator
sqgrasp_test(hal/hal_can_test sqgrasp_hal_socketcan sqgrasp_hal_udp sqgrasp_hal_inproc sqgrasp_hal)
sqgrasp_test(hal/hal_sdo_test sqgrasp_hal_sim sqgrasp_hal_inproc sqgrasp_hal)
sqgrasp_test(hal/hal_canopen_test sqgrasp_hal_sim sqgrasp_hal_inproc sqgrasp_hal)
sqgrasp_test(hal/hal_mock_test sqgrasp_hal_mock sqgrasp_hal)
sqgrasp_test(hal/hal_config_test sqgrasp_config)
sqgrasp_test(hal/hal_transports_test sqgrasp_hal_transports sqgrasp_hal)
# Across processes: the master here, sqgrasp-drive-sim (and sqgrasp) as separate programs.
sqgrasp_test(hal/hal_udp_sim_test sqgrasp_hal_udp sqgrasp_hal)
target_compile_definitions(hal_udp_sim_test PRIVATE
  SQGRASP_DRIVE_SIM="$<TARGET_FILE:sqgrasp-drive-sim>")
add_dependencies(hal_udp_sim_test sqgrasp-drive-sim)
sqgrasp_test(hal/hal_selftest_test sqgrasp_hal)
target_compile_definitions(hal_selftest_test PRIVATE
  SQGRASP_DRIVE_SIM="$<TARGET_FILE:sqgrasp-drive-sim>")
add_dependencies(hal_selftest_test sqgrasp sqgrasp-drive-sim)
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
