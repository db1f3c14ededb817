// The whole configuration of the program, assembled at the edge: the pipeline's options
// (each stage's own struct, gathered in PipelineOptions), the hardware layer's, and the
// synthetic Kinect's. Plain structs with in-class defaults, one per YAML section.
//
// config/sqgrasp.yaml documents every key; io/config_file.hpp loads and validates it.
// Adding a section: its struct where its library is, a field here, its reader in
// src/io/config.cpp, and its keys with comments in config/sqgrasp.yaml.
#pragma once

// The capture section: which frame source, and each source's keys.
#include "sqgrasp/capture/capture_options.hpp"
// The hardware section (hal): plain data only, no CAN.
#include "sqgrasp/hal/hal_config.hpp"
// Sections camera, capacities, plane, normals, segment, workspace, outliers, pose, mirror,
// fit, gripper, grasp.
#include "sqgrasp/pipeline/pipeline_options.hpp"
// The arm, its motion and the pick sequence (sections arm, motion, pick).
#include "sqgrasp/robot/pick.hpp"
// The per-frame loop and its logging (sections loop, log).
#include "sqgrasp/runtime/loop.hpp"
// The synthetic Kinect (sections scene, scene_camera, sensor).
#include "sqgrasp/sim/scene.hpp"

namespace sqgrasp {

struct Config {
  // Everything one frame's processing needs (the core knows only this part).
  PipelineOptions pipeline;
  // The arm and gripper hardware (CAN transport, CANopen nodes, limits).
  hal::HalConfig hal;
  // The arm's kinematics, limits, tool, base pose and safety box; its motion planning; the
  // pick-and-place sequence (`sqgrasp pick`).
  robot::ArmOptions arm;
  robot::MotionOptions motion;
  robot::PickOptions pick;
  // The synthetic Kinect of `sqgrasp scene` and `demo`: what is on the table, where the
  // camera is, and the sensor's defects.
  SceneOptions scene;
  CameraPose scene_camera;
  SensorOptions sensor;
  // Where frames come from (`sqgrasp capture`, the per-frame loop).
  capture::CaptureOptions capture;
  // The per-frame loop of `sqgrasp run` and `sqgrasp latency`: deadline, arm, trace,
  // real-time settings; and the log level of its lines on stderr.
  runtime::LoopOptions loop;
  runtime::LogOptions log;
};

}  // namespace sqgrasp
