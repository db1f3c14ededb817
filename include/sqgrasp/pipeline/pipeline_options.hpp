// The options of one frame's processing: the camera, the capacities every buffer is sized
// from, and each stage's own options struct (declared in its stage's header). The whole
// program's configuration (io/config.hpp) holds one of these; the core sees nothing else.
#pragma once

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/core/capacities.hpp"
#include "sqgrasp/fit/fitter.hpp"
#include "sqgrasp/grasp/gripper.hpp"
#include "sqgrasp/grasp/planner.hpp"
#include "sqgrasp/perception/mirror.hpp"
#include "sqgrasp/perception/normals.hpp"
#include "sqgrasp/perception/outliers.hpp"
#include "sqgrasp/perception/plane.hpp"
#include "sqgrasp/perception/pose.hpp"
#include "sqgrasp/perception/regions.hpp"
#include "sqgrasp/perception/segment.hpp"

namespace sqgrasp {

struct PipelineOptions {
  CameraConfig camera;
  Capacities capacities;
  // Perception.
  PlaneOptions plane;
  NormalsOptions normals;
  SegmentOptions segment;
  RegionOptions regions;  // the region pass after segmentation
  WorkspaceOptions workspace;
  OutlierOptions outliers;
  PoseOptions pose;
  MirrorOptions mirror;
  // Superquadric fitting.
  FitOptions fit;
  // Grasp synthesis.
  GripperOptions gripper;
  GraspOptions grasp;

  // Every stage's Validate() and the capacities' lower bounds; the first failure's reason.
  Status Validate() const;
};

}  // namespace sqgrasp
