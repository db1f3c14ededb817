# Programs people run: the `sqgrasp` command, benchmarks, simulators.
add_executable(sqgrasp
  sqgrasp/main.cpp
  sqgrasp/cli.cpp
  sqgrasp/cmd_info.cpp
  sqgrasp/cmd_detect.cpp
  sqgrasp/cmd_fit.cpp
  sqgrasp/cmd_hal.cpp
  sqgrasp/cmd_scene.cpp
  sqgrasp/cmd_demo.cpp
)
target_link_libraries(sqgrasp PRIVATE sqgrasp_grasp_eval sqgrasp_perception sqgrasp_io sqgrasp_core
  sqgrasp_hal_transports sqgrasp_hal)

# The CiA 402 drive simulator on the loopback UDP bus; built next to sqgrasp, which
# starts it for config/sim.yaml.
add_executable(sqgrasp-drive-sim drive_sim/main.cpp)
target_link_libraries(sqgrasp-drive-sim PRIVATE sqgrasp_hal_sim sqgrasp_hal_udp sqgrasp_io)
# HAL benchmark: CanopenHal::Update per cycle against the simulator (README "Hardware").
add_executable(bench_hal bench_hal/bench_hal.cpp)
target_link_libraries(bench_hal PRIVATE sqgrasp_hal_sim sqgrasp_hal_inproc sqgrasp_hal)

# What every benchmark shares (its median, its flag parsing): header-only.
add_library(sqgrasp_bench_common INTERFACE)
target_include_directories(sqgrasp_bench_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/bench_common)

# The ground-truth grasp evaluator (true shapes of the synthetic scenes), used by
# bench_grasp and its test.
add_library(sqgrasp_grasp_eval STATIC grasp_eval/grasp_eval.cpp)
target_include_directories(sqgrasp_grasp_eval PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/grasp_eval)
target_link_libraries(sqgrasp_grasp_eval PUBLIC sqgrasp_grasp sqgrasp_scene sqgrasp_core)
add_executable(bench_grasp bench_grasp/bench_grasp.cpp)  # Table III: success on true shapes
target_link_libraries(bench_grasp PRIVATE sqgrasp_bench_common sqgrasp_grasp_eval sqgrasp_fit sqgrasp_perception sqgrasp_grasp sqgrasp_scene sqgrasp_core)

# Benchmarks: built with the project, never run by ctest. Run them by hand
# (see the README for the commands and the figures they printed).
# Perception benchmark: plane, segmentation IoU, pose errors and stage timing on synthetic
# Kinect scenes (README "Perception").
add_executable(bench_perception bench_perception/bench_perception.cpp)
target_link_libraries(bench_perception PRIVATE sqgrasp_bench_common sqgrasp_perception sqgrasp_scene sqgrasp_core)
# Worst-case frames: the whole Pipeline on adversarial inputs (README "Perception").
add_executable(bench_worst bench_worst/bench_worst.cpp)
target_link_libraries(bench_worst PRIVATE sqgrasp_bench_common sqgrasp_perception sqgrasp_core)
add_executable(bench_fit bench_fit/bench_fit.cpp)
target_link_libraries(bench_fit PRIVATE sqgrasp_bench_common sqgrasp_fit sqgrasp_perception sqgrasp_scene sqgrasp_core)
add_executable(bench_pcd bench_pcd/bench_pcd.cpp)  # PCD read/write times per encoding
target_link_libraries(bench_pcd PRIVATE sqgrasp_io sqgrasp_core)
target_compile_definitions(bench_pcd PRIVATE SQGRASP_DATA_DIR="${SQGRASP_DATA_DIR}")
add_executable(bench_scene bench_scene/bench_scene.cpp)  # synthetic Kinect: render time per frame, noise spread
target_link_libraries(bench_scene PRIVATE sqgrasp_scene sqgrasp_core)
