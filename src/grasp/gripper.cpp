// Gripper dimensions and box geometry (see gripper.hpp).
#include "sqgrasp/grasp/gripper.hpp"

#include <cmath>

namespace sqgrasp {

Status GripperOptions::Validate() const {
  const double values[] = {max_opening, finger_depth, finger_width, finger_thickness,
                           palm_length, palm_width,   palm_height};
  for (double v : values) {
    if (!(v > 0.0) || !std::isfinite(v)) {
      return Status::Error(StatusCode::kInvalidArgument, "gripper: dimensions must be > 0");
    }
  }
  if (palm_length < max_opening + 2.0 * finger_thickness - 1e-9) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "gripper: palm_length %.4f m is shorter than max_opening + 2 "
                         "finger_thickness = %.4f m",
                         palm_length, max_opening + 2.0 * finger_thickness);
  }
  if (!(clearance >= 0.0) || !(pregrasp_distance >= 0.0)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "gripper: clearance and pregrasp_distance must be >= 0");
  }
  if (!(max_approach_angle_rad >= 0.0 && max_approach_angle_rad <= kPi / 2.0 + 1e-9)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "gripper: the approach angle limit must be in [0, 90] degrees");
  }
  return Status::Ok();
}

RigidTransform GraspFrame(const Eigen::Vector3d& position, const Eigen::Vector3d& approach,
                          const Eigen::Vector3d& closing) {
  RigidTransform X = RigidTransform::Identity();
  const Eigen::Vector3d z = approach.normalized();
  Eigen::Vector3d x = closing - closing.dot(z) * z;
  x.normalize();
  X.linear().col(0) = x;
  X.linear().col(1) = z.cross(x);
  X.linear().col(2) = z;
  X.translation() = position;
  return X;
}

void GripperBoxes(const GripperOptions& g, const RigidTransform& X_FG, double opening,
                  double tip_offset, double sweep, OrientedBox boxes[kGripperPartCount]) {
  // Box extents in G, as [lo, hi] per axis; the sweep lowers z_lo.
  const double finger_z_hi = tip_offset;
  const double finger_z_lo = tip_offset - g.finger_depth;
  const double palm_z_hi = finger_z_lo;
  const double palm_z_lo = finger_z_lo - g.palm_height;
  const double x_in = 0.5 * opening, x_out = 0.5 * opening + g.finger_thickness;
  const double lo[kGripperPartCount][3] = {
      {-x_out, -0.5 * g.finger_width, finger_z_lo - sweep},
      {x_in, -0.5 * g.finger_width, finger_z_lo - sweep},
      {-0.5 * g.palm_length, -0.5 * g.palm_width, palm_z_lo - sweep}};
  const double hi[kGripperPartCount][3] = {{-x_in, 0.5 * g.finger_width, finger_z_hi},
                                           {x_out, 0.5 * g.finger_width, finger_z_hi},
                                           {0.5 * g.palm_length, 0.5 * g.palm_width, palm_z_hi}};
  for (int k = 0; k < kGripperPartCount; ++k) {
    const Eigen::Vector3d l(lo[k][0], lo[k][1], lo[k][2]), h(hi[k][0], hi[k][1], hi[k][2]);
    boxes[k].R = X_FG.linear();
    boxes[k].center = X_FG * (0.5 * (l + h));
    boxes[k].half = 0.5 * (h - l);
  }
}

}  // namespace sqgrasp
