# The GoogleTest suite. One executable per test file; benchmarks are not here.
find_package(GTest REQUIRED)
include(GoogleTest)

add_library(sqgrasp_alloc_counter STATIC alloc_counter.cpp)
target_include_directories(sqgrasp_alloc_counter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

# sqgrasp_test(<name> <libraries...>): tests/<name>.cpp -> executable <name>.
function(sqgrasp_test name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN} sqgrasp_alloc_counter GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    SQGRASP_DATA_DIR="${SQGRASP_DATA_DIR}"
    SQGRASP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SQGRASP_BINARY="$<TARGET_FILE:sqgrasp>")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

# One line per test file, added with the stage it tests.
sqgrasp_test(config_test sqgrasp_io sqgrasp_core)
sqgrasp_test(json_test sqgrasp_io sqgrasp_core)
sqgrasp_test(cloud_test sqgrasp_core)
sqgrasp_test(pcd_test sqgrasp_io sqgrasp_core liblzf::liblzf)
sqgrasp_test(ply_test sqgrasp_io sqgrasp_core)
sqgrasp_test(info_cli_test sqgrasp_io sqgrasp_core)
add_dependencies(info_cli_test sqgrasp)  # runs the command it tests
sqgrasp_test(superquadric_test sqgrasp_core)
sqgrasp_test(fit_test sqgrasp_fit sqgrasp_core)
sqgrasp_test(contacts_test sqgrasp_grasp sqgrasp_core)
sqgrasp_test(grasp_test sqgrasp_grasp sqgrasp_core)
sqgrasp_test(grasp_eval_test sqgrasp_grasp_eval sqgrasp_perception sqgrasp_grasp sqgrasp_scene sqgrasp_core)
sqgrasp_test(fit_cli_test sqgrasp_io sqgrasp_core)
add_dependencies(fit_cli_test sqgrasp)  # runs the command it tests
sqgrasp_test(shapes_test sqgrasp_scene sqgrasp_core)
sqgrasp_test(kinect_test sqgrasp_scene sqgrasp_core)
sqgrasp_test(png_test sqgrasp_io sqgrasp_core)
sqgrasp_test(scene_test sqgrasp_scene sqgrasp_core)
sqgrasp_test(scene_cli_test sqgrasp_io sqgrasp_scene sqgrasp_core)
add_dependencies(scene_cli_test sqgrasp)  # runs the command it tests
sqgrasp_test(demo_cli_test)
add_dependencies(demo_cli_test sqgrasp)  # runs the command it tests
# The hardware abstraction layer: transports, CANopen, the master against the simulator.
sqgrasp_test(hal_can_test sqgrasp_hal_socketcan sqgrasp_hal_udp sqgrasp_hal_inproc sqgrasp_hal)
sqgrasp_test(hal_sdo_test sqgrasp_hal_sim sqgrasp_hal_inproc sqgrasp_hal)
sqgrasp_test(hal_canopen_test sqgrasp_hal_sim sqgrasp_hal_inproc sqgrasp_hal)
sqgrasp_test(hal_mock_test sqgrasp_hal_mock sqgrasp_hal)
sqgrasp_test(hal_config_test sqgrasp_io sqgrasp_core)
sqgrasp_test(hal_transports_test sqgrasp_hal_transports sqgrasp_hal)
# Across processes: the master here, sqgrasp-drive-sim (and sqgrasp) as separate programs.
sqgrasp_test(hal_udp_sim_test sqgrasp_hal_udp sqgrasp_hal)
target_compile_definitions(hal_udp_sim_test PRIVATE
  SQGRASP_DRIVE_SIM="$<TARGET_FILE:sqgrasp-drive-sim>")
add_dependencies(hal_udp_sim_test sqgrasp-drive-sim)
sqgrasp_test(hal_selftest_test sqgrasp_hal)
target_compile_definitions(hal_selftest_test PRIVATE
  SQGRASP_DRIVE_SIM="$<TARGET_FILE:sqgrasp-drive-sim>")
add_dependencies(hal_selftest_test sqgrasp sqgrasp-drive-sim)
# The selftest as the README runs it, against the simulator (config/sim.yaml). Its
# margins are those of config/sim.yaml (documented there), so under ctest -j it
# counts as the two processes it is and does not share its cores with other tests.
add_test(NAME hal_selftest_sim
  COMMAND sqgrasp hal --config ${PROJECT_SOURCE_DIR}/config/sim.yaml selftest)
set_tests_properties(hal_selftest_sim PROPERTIES TIMEOUT 120 PROCESSORS 2)
sqgrasp_test(plane_test sqgrasp_perception sqgrasp_core)
sqgrasp_test(pipeline_test sqgrasp_perception sqgrasp_io sqgrasp_core)
sqgrasp_test(normals_test sqgrasp_perception sqgrasp_core)
sqgrasp_test(segment_test sqgrasp_perception sqgrasp_scene sqgrasp_core)
sqgrasp_test(outliers_test sqgrasp_perception sqgrasp_core)
sqgrasp_test(pose_test sqgrasp_perception sqgrasp_core)
sqgrasp_test(mirror_test sqgrasp_perception sqgrasp_core)
