// The two-finger parallel-jaw gripper: its dimensions (config section `gripper`) and its
// shape as boxes, for the collision checks of grasp synthesis and for the evaluator.
//
// Gripper frame G: origin at the tool centre point (the grasp `position`, midway between
// the contacts), z_G = approach (the direction the gripper moves in), x_G = closing (from
// finger 0 to finger 1), y_G = z_G x x_G. The fingertips lie `tip_offset` beyond the TCP
// along the approach; each finger is `finger_depth` long towards the palm; the palm sits
// behind the fingers. Defaults: a Robotiq 2F-85 class gripper (85 mm opening, fingers
// about 40 mm deep; reference.md section 4). The wrist and arm behind the palm are not
// modelled.
#pragma once

#include <Eigen/Core>

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/core/geometry.hpp"

namespace sqgrasp {

struct GripperOptions {
  double max_opening{0.085};        // w: largest distance between the finger pads, m
  double finger_depth{0.040};       // h: pad length from fingertip towards the palm, m
  double finger_width{0.022};       // finger extent along y_G, m
  double finger_thickness{0.010};   // finger extent along x_G (behind the pad), m
  double palm_length{0.130};        // palm extent along x_G, m (>= w + 2 thickness)
  double palm_width{0.060};         // palm extent along y_G, m
  double palm_height{0.080};        // palm extent along z_G (behind the fingers), m
  double clearance{0.030};          // opening = width + clearance (capped at w), m
  double pregrasp_distance{0.100};  // pregrasp = position - distance * approach, m
  // alpha: the largest angle between the approach and -up. 90 degrees allows side grasps;
  // an approach from below the table is never allowed.
  double max_approach_angle_rad{kPi / 2.0};

  Status Validate() const;
};

// An oriented box: centre c, axes R (columns), half extents.
struct OrientedBox {
  Eigen::Vector3d center{Eigen::Vector3d::Zero()};
  Eigen::Matrix3d R{Eigen::Matrix3d::Identity()};
  Eigen::Vector3d half{Eigen::Vector3d::Zero()};

  // Signed-distance-like test: true when p lies within the box grown by `margin`.
  bool Contains(const Eigen::Vector3d& p, double margin = 0.0) const {
    const Eigen::Vector3d q = (R.transpose() * (p - center)).cwiseAbs();
    return (q.array() <= half.array() + margin).all();
  }
  // Euclidean distance from p to the box (0 inside).
  double Distance(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d q = (R.transpose() * (p - center)).cwiseAbs() - half;
    return q.cwiseMax(0.0).norm();
  }
  // Lowest signed distance of the box above a plane (exact: the lowest corner).
  double LowestAbove(const Plane& plane) const {
    return plane.SignedDistance(center) - (R.transpose() * plane.n).cwiseAbs().dot(half);
  }
};

enum GripperPart { kFinger0 = 0, kFinger1 = 1, kPalm = 2, kGripperPartCount = 3 };

// The gripper's boxes in the frame F for a grasp pose X_FG (see above), finger opening
// `opening` (distance between the pads) and fingertip offset `tip_offset` along z_G.
// `sweep` extends every box backwards along -z_G by that length: the exact volume the box
// passes through on a straight approach from `sweep` metres back.
void GripperBoxes(const GripperOptions& g, const RigidTransform& X_FG, double opening,
                  double tip_offset, double sweep, OrientedBox boxes[kGripperPartCount]);

// X_FG from the grasp's position, approach and closing (orthonormalised: closing is made
// perpendicular to approach).
RigidTransform GraspFrame(const Eigen::Vector3d& position, const Eigen::Vector3d& approach,
                          const Eigen::Vector3d& closing);

}  // namespace sqgrasp
