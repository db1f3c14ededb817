// Rigid transforms named by frames, planes, and small rotation helpers.
//
// Naming (Drake's monogram notation): X_AB is the pose of frame B in frame A, so
// p_A = X_AB * p_B and X_AC = X_AB * X_BC compose visibly. R_AB is its rotation; its
// columns are B's axes expressed in A. Frames used here: W world (z up), C camera
// (x right, y down, z forward), O object (z = support normal, x = longer footprint
// side), S superquadric.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <numbers>

namespace sqgrasp {

inline constexpr double kPi = std::numbers::pi;

using RigidTransform = Eigen::Isometry3d;

// A plane n.p + d = 0 with |n| = 1. By convention n points towards the camera, so for
// a support plane it is "up" when no extrinsics are known.
struct Plane {
  Eigen::Vector3d n{0.0, 0.0, -1.0};
  double d{0.0};

  double SignedDistance(const Eigen::Vector3d& p) const { return n.dot(p) + d; }
  // Flips (n, d) so that the origin (the camera centre) is on the positive side.
  void OrientTowardsOrigin() {
    if (d < 0.0) {
      n = -n;
      d = -d;
    }
  }
};

// Angle in radians between two directions (need not be unit length); 0 for a zero vector.
double AngleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

// A rotation whose z column is `z` (unit) and whose x column is the projection of
// `x_hint` onto the plane orthogonal to z (any perpendicular when x_hint is parallel).
Eigen::Matrix3d FrameFromZX(const Eigen::Vector3d& z, const Eigen::Vector3d& x_hint);

// True when R is a rotation to within `tolerance` (R^T R = I, det = +1).
bool IsRotation(const Eigen::Matrix3d& R, double tolerance = 1e-6);

}  // namespace sqgrasp
