// The sizes every buffer is allocated with at start, and the camera the frames come from.
// Nothing on the per-frame path grows beyond these.
#pragma once

#include "sqgrasp/core/cloud.hpp"
#include "sqgrasp/core/geometry.hpp"

namespace sqgrasp {

struct CameraConfig {
  Intrinsics intrinsics{Intrinsics::KinectV1Depth()};
  // X_WC: the camera's pose in a world frame with z up. When absent, "up" is the
  // support-plane normal and outputs are in the camera frame.
  bool has_extrinsics{false};
  RigidTransform X_WC{RigidTransform::Identity()};
};

// Storage sized once at start from these.
struct Capacities {
  int frame_width{640};
  int frame_height{480};
  int max_objects{32};
  int max_points_per_object{40000};
  int max_grasp_candidates{128};
  // The memory the storage above may take, MiB: a configuration whose capacities need more
  // is refused at start (io/config_file.hpp estimates the need).
  int memory_budget_mb{4096};
};

}  // namespace sqgrasp
