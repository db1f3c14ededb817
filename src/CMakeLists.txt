# The libraries, one per layer (folders of include/sqgrasp/ and src/, mirrored by tests/),
# so that each layer's tests link only what they test. Who may use whom: README
# "Architecture"; tests/layout_test.cpp checks the includes against it.
set(SQGRASP_INCLUDE ${PROJECT_SOURCE_DIR}/include)

# base: what the core and the hardware layer share (Status). Standard library only.
add_library(sqgrasp_base STATIC base/status.cpp)
target_include_directories(sqgrasp_base PUBLIC $<BUILD_INTERFACE:${SQGRASP_INCLUDE}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)

# core: clouds, frames and transforms, 2-D geometry, capacities, the seeded generator.
# Eigen only.
add_library(sqgrasp_core STATIC
  core/cloud.cpp
  core/geometry2d.cpp
)
target_link_libraries(sqgrasp_core PUBLIC sqgrasp_base Eigen3::Eigen)

# perception: support plane, normals, segmentation, outliers, pose, mirroring.
add_library(sqgrasp_perception STATIC
  perception/plane.cpp
  perception/normals.cpp
  perception/segment.cpp
  perception/segment_parts.cpp
  perception/regions.cpp
  perception/outliers.cpp
  perception/pose.cpp
  perception/mirror.cpp
)
target_link_libraries(sqgrasp_perception PUBLIC sqgrasp_core)
# The plane's band tests, the normals' per-pixel loops and the candidate mask's band test
# vectorise under GCC's dynamic cost model (-O2 alone takes only the "very cheap" loops);
# element-wise only, no reassociation, so the same results.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(perception/plane.cpp perception/normals.cpp perception/segment.cpp PROPERTIES
    COMPILE_OPTIONS "-fvect-cost-model=dynamic")
endif()

# fit: the superquadric model and the Levenberg-Marquardt fitter.
add_library(sqgrasp_fit STATIC
  fit/superquadric.cpp
  fit/fitter.cpp
)
target_link_libraries(sqgrasp_fit PUBLIC sqgrasp_core)
# The fitter's log/exp loops vectorise through glibc's libmvec (fitter.cpp, ComputeLogs):
# `omp simd` pragmas only (no OpenMP runtime), and no errno from the math functions.
# -fno-trapping-math: the guarded divisions of ComputeRows (x / max(|x|, tiny)) may be
# evaluated in both arms; without it GCC splits them into branches and leaves the loop
# scalar. The fitter reads no floating-point exception flags: the same results.
set_source_files_properties(fit/fitter.cpp PROPERTIES COMPILE_OPTIONS
  "-fopenmp-simd;-fno-math-errno;-fno-trapping-math")

# grasp: the gripper model, Table I contacts, the planner (Algorithm 1, collisions, ranking).
add_library(sqgrasp_grasp STATIC
  grasp/gripper.cpp
  grasp/contacts.cpp
  grasp/planner.cpp
)
target_link_libraries(sqgrasp_grasp PUBLIC sqgrasp_fit sqgrasp_core)

# pipeline: one frame through the stages above, workspaces owned once.
add_library(sqgrasp_pipeline STATIC pipeline/pipeline.cpp)
target_link_libraries(sqgrasp_pipeline PUBLIC sqgrasp_perception sqgrasp_fit sqgrasp_grasp
  sqgrasp_core)

# draw: pictures of a frame: image, lines, circles, polygons, the bitmap font, projection, and
# the overlay of a frame's result (plane, objects, superquadric outlines, grippers).
add_library(sqgrasp_draw STATIC
  draw/image.cpp
  draw/overlay.cpp
)
target_link_libraries(sqgrasp_draw PUBLIC sqgrasp_pipeline sqgrasp_grasp sqgrasp_fit sqgrasp_core)

# robot: the arm's kinematics (DH, FK, IK), motion planning and the pick-and-place sequence
# over the HAL interface. Eigen and the HAL's interfaces only.
add_library(sqgrasp_robot STATIC
  robot/arm_model.cpp
  robot/ik.cpp
  robot/motion.cpp
  robot/pick.cpp
)
target_link_libraries(sqgrasp_robot PUBLIC sqgrasp_grasp sqgrasp_fit sqgrasp_core sqgrasp_hal)

# capture: where frames come from: the Kinect v1 raw-disparity model (Burrus), the
# FrameSource interface, the raw-to-cloud table, the pcd source.
add_library(sqgrasp_capture STATIC
  capture/kinect_depth.cpp
  capture/frame_source.cpp
  capture/raw_to_cloud.cpp
  capture/pcd_source.cpp
  capture/fakenect_recording.cpp
)
target_link_libraries(sqgrasp_capture PUBLIC sqgrasp_core sqgrasp_io)

# capture_kinect: the Kinect v1 source over libfreenect (Debian libfreenect-dev), apart so
# that only what opens a camera links libfreenect.
find_package(PkgConfig REQUIRED)
pkg_check_modules(FREENECT REQUIRED IMPORTED_TARGET libfreenect)
add_library(sqgrasp_capture_kinect STATIC capture/kinect.cpp)
target_link_libraries(sqgrasp_capture_kinect PUBLIC sqgrasp_capture PRIVATE PkgConfig::FREENECT
  ${CMAKE_DL_LIBS})

# io: file formats (PCD, PLY, PNG) and JSON output. The only place that knows files.
add_library(sqgrasp_io STATIC
  io/json.cpp
  io/file_bytes.cpp
  io/pcd.cpp
  io/ply.cpp
  io/png.cpp
)
target_link_libraries(sqgrasp_io PUBLIC sqgrasp_core PRIVATE PNG::PNG liblzf::liblzf)

# sim: the test bed: true shapes, cluttered scenes, the synthetic Kinect, the ground-truth
# grasp evaluator and the scene's ground-truth file. Linked by the demo, the benchmarks
# and the tests.
add_library(sqgrasp_sim STATIC
  sim/shapes.cpp
  sim/scene.cpp
  sim/grasp_eval.cpp
  sim/ground_truth.cpp
  sim/synthetic_source.cpp
)
target_link_libraries(sqgrasp_sim PUBLIC sqgrasp_capture sqgrasp_grasp sqgrasp_fit sqgrasp_core
  sqgrasp_io)

# runtime: the per-frame loop (capture -> pipeline -> decision -> arm), its trace ring and
# latency statistics. Knows no files, signals or service manager.
add_library(sqgrasp_runtime STATIC
  runtime/trace.cpp
  runtime/loop.cpp
)
target_link_libraries(sqgrasp_runtime PUBLIC sqgrasp_pipeline sqgrasp_capture sqgrasp_core)

# config: the whole configuration assembled at the edge (YAML), validated by each
# library's own options.
add_library(sqgrasp_config STATIC
  io/config_reader.cpp
  io/config.cpp
)
target_link_libraries(sqgrasp_config PUBLIC sqgrasp_pipeline sqgrasp_sim sqgrasp_hal sqgrasp_robot
  sqgrasp_runtime PRIVATE yaml-cpp)
