# Programs people run: the `sqgrasp` command (sqgrasp/), the benchmarks (bench/), the
# drive simulator (drive_sim/).
# The process of `sqgrasp run` (the loop with its arm, the service edge, snapshots) and the
# command-line helpers it uses, shared by the command, bench_soak and the tests that run the
# whole process in one (tests/runtime/service_test.cpp). service.cpp is the only code that
# links libsystemd (sd_notify).
# The headers from outside the project that most of these files include (Eigen's Core and
# Geometry, the standard library), compiled once into a precompiled header that every target
# here reuses: parsing them was about 40 % of compiling a command's file. Only headers from
# outside the project, so that editing one of its headers rebuilds only its includers.
option(SQGRASP_TOOLS_PCH "Compile the programs and benchmarks with one shared precompiled header" ON)
if(SQGRASP_TOOLS_PCH)
  add_library(sqgrasp_tools_pch OBJECT sqgrasp/tools_pch.cpp)
  target_link_libraries(sqgrasp_tools_pch PRIVATE Eigen3::Eigen)
  target_precompile_headers(sqgrasp_tools_pch PRIVATE
    <Eigen/Core> <Eigen/Geometry>
    <algorithm> <array> <chrono> <cmath> <cstdint> <cstdio> <cstdlib> <cstring> <filesystem>
    <functional> <limits> <map> <memory> <sstream> <stdexcept> <string> <vector>)
endif()
# sqgrasp_tools_target(<target>): the target compiles with that header.
function(sqgrasp_tools_target name)
  if(SQGRASP_TOOLS_PCH)
    target_link_libraries(${name} PRIVATE Eigen3::Eigen)
    target_precompile_headers(${name} REUSE_FROM sqgrasp_tools_pch)
  endif()
endfunction()

find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
# The simulated world of `sqgrasp pick --hal mock` (the mock HAL's arm, gripper and the true
# scene), compiled once for the command, bench_pick, bench_faults and the pick tests.
add_library(sqgrasp_pick_world STATIC sqgrasp/pick_world.cpp)
target_include_directories(sqgrasp_pick_world PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/sqgrasp)
target_link_libraries(sqgrasp_pick_world PUBLIC sqgrasp_pipeline sqgrasp_robot sqgrasp_sim
  sqgrasp_hal_mock sqgrasp_hal)
sqgrasp_tools_target(sqgrasp_pick_world)
add_library(sqgrasp_service STATIC
  sqgrasp/cli.cpp
  sqgrasp/run_arm.cpp
  sqgrasp/run_service.cpp
  sqgrasp/snapshot.cpp
  sqgrasp/varied_ring.cpp
  sqgrasp/loop_source.cpp
  sqgrasp/service.cpp
)
target_include_directories(sqgrasp_service PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/sqgrasp)
target_link_libraries(sqgrasp_service PUBLIC sqgrasp_pick_world sqgrasp_config sqgrasp_sim sqgrasp_draw
  sqgrasp_pipeline sqgrasp_io sqgrasp_core sqgrasp_robot sqgrasp_runtime sqgrasp_hal_transports
  sqgrasp_hal_mock sqgrasp_hal sqgrasp_capture_kinect PkgConfig::SYSTEMD)
sqgrasp_tools_target(sqgrasp_service)

add_executable(sqgrasp
  sqgrasp/main.cpp
  sqgrasp/cmd_info.cpp
  sqgrasp/cmd_detect.cpp
  sqgrasp/cmd_fit.cpp
  sqgrasp/cmd_hal.cpp
  sqgrasp/cmd_scene.cpp
  sqgrasp/cmd_demo.cpp
  sqgrasp/cmd_capture.cpp
  sqgrasp/cmd_record.cpp
  sqgrasp/cmd_pick.cpp
  sqgrasp/cmd_run.cpp
  sqgrasp/cmd_latency.cpp
  sqgrasp/arm_bus.cpp
  sqgrasp/picture_output.cpp
)
target_link_libraries(sqgrasp PRIVATE sqgrasp_service sqgrasp_config sqgrasp_sim sqgrasp_draw sqgrasp_pipeline
  sqgrasp_io sqgrasp_core sqgrasp_robot sqgrasp_runtime sqgrasp_hal_transports sqgrasp_hal_mock
  sqgrasp_hal sqgrasp_capture_kinect PkgConfig::SYSTEMD)
sqgrasp_tools_target(sqgrasp)

# The CiA 402 drive simulator on the loopback UDP bus (or a SocketCAN interface, vcan0 under
# tools/vcan-test); built next to sqgrasp, which starts it for config/sim.yaml.
add_executable(sqgrasp-drive-sim drive_sim/main.cpp)
target_link_libraries(sqgrasp-drive-sim PRIVATE sqgrasp_hal_sim sqgrasp_hal_udp
  sqgrasp_hal_socketcan sqgrasp_config)
sqgrasp_tools_target(sqgrasp-drive-sim)

# Benchmarks: built with the project, never run by ctest. Run them by hand (the README
# gives each command and the figures it printed). bench_common.hpp: what every benchmark
# shares (its median, its flag parsing).
add_library(sqgrasp_bench_common INTERFACE)
target_include_directories(sqgrasp_bench_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/bench)
function(sqgrasp_bench name)
  add_executable(${name} bench/${name}.cpp)
  target_link_libraries(${name} PRIVATE sqgrasp_bench_common ${ARGN})
  sqgrasp_tools_target(${name})
  # A sanitizer build times nothing worth printing: its benchmarks are built only on demand.
  if(SQGRASP_SANITIZE OR SQGRASP_FUZZ)
    set_target_properties(${name} PROPERTIES EXCLUDE_FROM_ALL ON)
  endif()
endfunction()
# Perception: plane, segmentation IoU, pose errors and stage timing on synthetic scenes.
sqgrasp_bench(bench_perception sqgrasp_config)
# Worst-case frames: the whole Pipeline on adversarial inputs.
sqgrasp_bench(bench_worst sqgrasp_config)
# Superquadric fitting: accuracy on the paper's Table II objects, speed, ablations.
sqgrasp_bench(bench_fit sqgrasp_config)
# Grasping: first-ranked grasp success on the true shapes (Table III).
sqgrasp_bench(bench_grasp sqgrasp_config)
# PCD read/write times per encoding.
sqgrasp_bench(bench_pcd sqgrasp_io)
target_compile_definitions(bench_pcd PRIVATE SQGRASP_DATA_DIR="${SQGRASP_DATA_DIR}")
# The synthetic Kinect: render time per frame, noise spread.
sqgrasp_bench(bench_scene sqgrasp_sim)
# HAL: CanopenHal::Update per cycle against the simulator.
sqgrasp_bench(bench_hal sqgrasp_hal_sim sqgrasp_hal_inproc sqgrasp_hal)
# Capture: raw Kinect frame -> organized cloud per 640x480 frame.
sqgrasp_bench(bench_capture sqgrasp_sim)
# Pick-and-place over synthetic clutter scenes on the mock HAL or the CANopen master
# against the in-process drive simulator (issue 14).
sqgrasp_bench(bench_pick sqgrasp_config sqgrasp_pick_world sqgrasp_hal_transports)
# The fault matrix (issue 18): each row's outcome, time to the safe state and targets
# outside the limits (bench/fault_matrix.cpp, compiled once for bench_faults and
# tests/robot/fault_matrix_test).
add_library(sqgrasp_fault_matrix STATIC bench/fault_matrix.cpp)
target_include_directories(sqgrasp_fault_matrix PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/bench)
target_link_libraries(sqgrasp_fault_matrix PUBLIC sqgrasp_config sqgrasp_pick_world
  sqgrasp_runtime sqgrasp_hal_sim sqgrasp_hal_inproc sqgrasp_hal_udp)
sqgrasp_tools_target(sqgrasp_fault_matrix)
sqgrasp_bench(bench_faults sqgrasp_fault_matrix)
add_dependencies(bench_faults sqgrasp-drive-sim)
# The whole Pipeline on the real Kinect clouds of ../shared/data (milk, mug, every mOSD scene).
sqgrasp_bench(bench_real sqgrasp_pipeline sqgrasp_io)
target_compile_definitions(bench_real PRIVATE SQGRASP_DATA_DIR="${SQGRASP_DATA_DIR}")
# The real clouds' sensor statistics against SceneRenderer at the same pose (issue 17).
sqgrasp_bench(bench_sensor sqgrasp_pipeline sqgrasp_sim sqgrasp_io)
target_compile_definitions(bench_sensor PRIVATE SQGRASP_DATA_DIR="${SQGRASP_DATA_DIR}")
# Every stage's median and max over the real clouds and synthetic clutter, the issue 15 targets.
sqgrasp_bench(bench_frames sqgrasp_pipeline sqgrasp_sim sqgrasp_io)
target_compile_definitions(bench_frames PRIVATE SQGRASP_DATA_DIR="${SQGRASP_DATA_DIR}")
# Soak (issue 18): the whole process of `sqgrasp run` over >= 100,000 varied synthetic frames,
# the arm picking on a simulated clock: heap allocations after warm-up, RSS, misses, picks.
sqgrasp_bench(bench_soak sqgrasp_service)
# The tests' counting allocator (malloc, calloc, realloc, every operator new of the process).
target_sources(bench_soak PRIVATE ${PROJECT_SOURCE_DIR}/tests/support/alloc_counter.cpp)
target_include_directories(bench_soak PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
target_compile_definitions(bench_soak PRIVATE SQGRASP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# sqgrasp against the usual PCL pipeline (issue 15), opt-in: needs Debian's libpcl-dev.
option(SQGRASP_BASELINE "Build tools/baseline/bench_baseline (needs libpcl-dev)" OFF)
if(SQGRASP_BASELINE)
  add_subdirectory(baseline)
endif()
