# The core: one static library per area, so that each area's tests link only what they
# need. All of them depend on Eigen only and know nothing of files, YAML, the command
# line, CAN or systemd. One source line per stage.

# Base types: status, clouds, transforms.
add_library(sqgrasp_core STATIC
  status.cpp
  cloud.cpp
  superquadric.cpp
)
target_include_directories(sqgrasp_core PUBLIC ${PROJECT_SOURCE_DIR}/include
  # config.hpp holds the HAL's HalConfig: header-only plain data, standard library only.
  ${PROJECT_SOURCE_DIR}/hal/include)
target_link_libraries(sqgrasp_core PUBLIC Eigen3::Eigen)

# (areas added by their issues below: sqgrasp_scene, sqgrasp_perception, sqgrasp_fit,
#  sqgrasp_grasp)

# Perception front end: support plane, normals, segmentation, outliers, pose, mirroring,
# and the per-frame pipeline that runs them.
add_library(sqgrasp_perception STATIC
  plane.cpp
  normals.cpp
  segment.cpp
  segment_parts.cpp
  outliers.cpp
  pose.cpp
  mirror.cpp
  pipeline.cpp
)
target_include_directories(sqgrasp_perception PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(sqgrasp_perception PUBLIC sqgrasp_fit sqgrasp_grasp sqgrasp_core)

# Grasp synthesis: Table I contacts, the gripper model, collision checks and ranking.
add_library(sqgrasp_grasp STATIC
  contacts.cpp
  gripper.cpp
  grasp.cpp
)
target_include_directories(sqgrasp_grasp PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(sqgrasp_grasp PUBLIC sqgrasp_core)

# Superquadric fitting: the Levenberg-Marquardt fitter.
add_library(sqgrasp_fit STATIC
  fit.cpp
)
target_include_directories(sqgrasp_fit PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(sqgrasp_fit PUBLIC sqgrasp_core)

# The synthetic Kinect: true shapes, cluttered table scenes, the ray-cast sensor model,
# and the Burrus disparity formula shared with the capture paths.
add_library(sqgrasp_scene STATIC
  kinect.cpp
  shapes.cpp
  scene.cpp
)
target_include_directories(sqgrasp_scene PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(sqgrasp_scene PUBLIC sqgrasp_core)

# The edges: file formats, JSON output, the YAML configuration.
add_library(sqgrasp_io STATIC
  io/json.cpp
  io/config_reader.cpp
  io/config.cpp
  io/file_bytes.cpp
  io/pcd.cpp
  io/ply.cpp
  io/png.cpp
  io/ground_truth.cpp
)
target_include_directories(sqgrasp_io PUBLIC ${PROJECT_SOURCE_DIR}/include)
# The config readers call the stages' own validation and names (fit, grasp, scene sections).
target_link_libraries(sqgrasp_io PUBLIC sqgrasp_core sqgrasp_fit sqgrasp_grasp sqgrasp_scene PRIVATE yaml-cpp PNG::PNG liblzf::liblzf)
