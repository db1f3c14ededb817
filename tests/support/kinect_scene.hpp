// What the segmentation-level tests share: the perception stages up to segmentation, each
// workspace built once for 640x480 frames and 32 objects, and a table with objects seen by
// the synthetic Kinect (sim/scene.hpp) with the frame's ground truth.
#pragma once

#include <cstdint>

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/core/cloud.hpp"
#include "sqgrasp/perception/normals.hpp"
#include "sqgrasp/perception/plane.hpp"
#include "sqgrasp/perception/segment.hpp"
#include "sqgrasp/sim/scene.hpp"

namespace sqgrasp::testing {

// Plane -> candidates -> normals -> segment on one frame; the results stay in the fields.
struct SegmentStages {
  PlaneOptions plane_options;
  WorkspaceOptions workspace_options;
  NormalsOptions normals_options;
  SegmentOptions segment_options;
  PlaneWorkspace plane_ws{plane_options};
  CandidateMask mask{640 * 480};
  NormalsWorkspace normals_ws{normals_options, 640, 480};
  SegmentWorkspace segment_ws{640, 480, 32};
  PlaneResult plane;
  NormalsResult normals;
  SegmentResult segment;

  // The first failing stage's status, else the segmentation's.
  Status Run(const OrganizedCloud& cloud);
  // The segmentation's input for `cloud` after Run (to run it again).
  SegmentInput Input(const OrganizedCloud& cloud) const;
};

// A table with objects, seen by the synthetic Kinect; truth object k has label k + 1.
struct KinectScene {
  Scene scene;
  SensorFrame frame{Intrinsics::KinectV1Depth(), 8};

  // A shape with its lowest point `base` (m) above the table top, its bounding box centred
  // at (x, y) in the world frame, yawed by `yaw` (rad) about the world's z.
  void Add(ObjectKind kind, const Shape& shape, double x, double y, double yaw, double base = 0.0);
  // A box (superellipsoid with exponents 0.1) of half sizes `half` (m), placed as Add.
  void AddBox(const Eigen::Vector3d& half, double x, double y, double yaw, double base = 0.0);
  // Renders the frame from `distance` (m) to the table's top centre, `elevation_deg` above
  // it and `yaw_deg` around it, with `sensor` and noise seed `seed`.
  Status Render(double distance, double elevation_deg, double yaw_deg, const SensorOptions& sensor,
                std::uint64_t seed);
  // The IoU of the object of `s` that best matches truth object k, over pixels with depth.
  double BestIoU(const SegmentResult& s, int k) const;
};

// The mug the segmentation and region tests place (4 cm radius, 9.5 cm tall, a handle).
MugShape TestMug();

}  // namespace sqgrasp::testing
