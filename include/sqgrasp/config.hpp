// The typed configuration: plain structs with in-class defaults, one per section.
//
// config/sqgrasp.yaml documents every key; io/config_file.hpp loads and validates it.
// Stage options live in their stage's header; this struct gathers them so the program
// holds one Config, read once at start. Adding a section: add its struct here (or
// include its stage header), its reader in src/io/config.cpp, and its keys with
// comments in config/sqgrasp.yaml.
#pragma once

#include "sqgrasp/cloud.hpp"
#include "sqgrasp/fit.hpp"
#include "sqgrasp/geometry.hpp"
#include "sqgrasp/grasp.hpp"  // sections gripper, grasp
// Perception stages' options (sections plane, normals, segment, workspace, outliers,
// pose, mirror).
#include "sqgrasp/mirror.hpp"
#include "sqgrasp/normals.hpp"
#include "sqgrasp/outliers.hpp"
#include "sqgrasp/plane.hpp"
#include "sqgrasp/pose.hpp"
#include "sqgrasp/segment.hpp"
// The hardware section (hal): plain data only, no CAN.
#include "sqgrasp/hal/hal_config.hpp"
// The synthetic Kinect (sections scene, sensor).
#include "sqgrasp/scene.hpp"

namespace sqgrasp {

struct CameraConfig {
  Intrinsics intrinsics{Intrinsics::KinectV1Depth()};
  // X_WC: the camera's pose in a world frame with z up. When absent, "up" is the
  // support-plane normal and outputs are in the camera frame.
  bool has_extrinsics{false};
  RigidTransform X_WC{RigidTransform::Identity()};
};

// Storage sized once at start from these; nothing on the per-frame path grows.
struct Capacities {
  int frame_width{640};
  int frame_height{480};
  int max_objects{32};
  int max_points_per_object{40000};
  int max_grasp_candidates{128};
};

struct Config {
  CameraConfig camera;
  Capacities capacities;
  // Perception.
  PlaneOptions plane;
  NormalsOptions normals;
  SegmentOptions segment;
  WorkspaceOptions workspace;
  OutlierOptions outliers;
  PoseOptions pose;
  MirrorOptions mirror;
  // Superquadric fitting.
  FitOptions fit;
  // Grasp synthesis.
  GripperOptions gripper;
  GraspOptions grasp;
  // The arm and gripper hardware (CAN transport, CANopen nodes, limits).
  hal::HalConfig hal;
  // The synthetic Kinect of `sqgrasp scene`: what is on the table, where the camera is,
  // and the sensor's defects.
  SceneOptions scene;
  CameraPose scene_camera;
  SensorOptions sensor;
};

}  // namespace sqgrasp
