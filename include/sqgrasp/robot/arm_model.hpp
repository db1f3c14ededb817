// The 6-axis arm: standard Denavit-Hartenberg kinematics, limits, the tool (flange to the
// gripper frame G of grasp/gripper.hpp) and the base's pose in the world. Config section
// `arm`.
//
// Frames: W world (camera.extrinsics' frame, z up), B the robot base (DH frame 0), k the
// DH frame of link k (frame 6 = the flange), G the gripper frame of the grasp stage (TCP
// at the grasp `position`, z_G = approach, x_G = closing). Link k is placed by
//   X_{k-1,k} = Rz(theta_k) Tz(d_k) Tx(a_k) Rx(alpha_k),  theta_k = q_k + theta_offset_k.
// The defaults are the published UR5e kinematics (reference.md section 4) on generic
// CiA 402 drives: UR5e-shaped geometry, not a model of any real controller.
//
// Everything here is fixed-size and allocates nothing.
#pragma once

#include <Eigen/Core>
#include <array>

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/core/geometry.hpp"

namespace sqgrasp::robot {

inline constexpr int kArmJoints = 6;
using JointVector = Eigen::Matrix<double, kArmJoints, 1>;
using Jacobian = Eigen::Matrix<double, 6, kArmJoints>;  // rows: linear (3), angular (3)

// A pose as it is written in the configuration: x, y, z (m), then roll, pitch, yaw (rad),
// R = Rz(yaw) Ry(pitch) Rx(roll).
RigidTransform PoseFromXyzRpy(const std::array<double, 6>& xyz_rpy);

struct ArmOptions {
  std::array<double, kArmJoints> d{0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996};
  std::array<double, kArmJoints> a{0.0, -0.425, -0.3922, 0.0, 0.0, 0.0};
  std::array<double, kArmJoints> alpha{1.5707963267948966,  0.0, 0.0, 1.5707963267948966,
                                       -1.5707963267948966, 0.0};
  std::array<double, kArmJoints> theta_offset{};
  // Joint limits (rad, rad/s, rad/s^2); the elbow (joint 3) +-pi as in practice.
  std::array<double, kArmJoints> position_min{-6.283185, -6.283185, -3.141593,
                                              -6.283185, -6.283185, -6.283185};
  std::array<double, kArmJoints> position_max{6.283185, 6.283185, 3.141593,
                                              6.283185, 6.283185, 6.283185};
  std::array<double, kArmJoints> max_velocity{3.14, 3.14, 3.14, 3.14, 3.14, 3.14};
  std::array<double, kArmJoints> max_acceleration{10.0, 10.0, 10.0, 10.0, 10.0, 10.0};
  // X_6G: the gripper frame in the flange frame. Default: a parallel-jaw gripper whose TCP
  // is 0.15 m out along the flange z, closing along the flange x.
  std::array<double, 6> tool_xyz_rpy{0.0, 0.0, 0.15, 0.0, 0.0, 0.0};
  // X_WB: the base in the world frame (camera.extrinsics' W).
  std::array<double, 6> base_xyz_rpy{0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
  // For clouds whose camera pose is unknown: the base stands on the detected support plane,
  // base_offset metres beyond the objects' centre as seen from the camera (x_B pointing
  // away from the camera), instead of at base_xyz_rpy.
  bool base_on_plane{false};
  double base_offset{0.45};
  // The safety box, in B: no commanded tool (TCP) position leaves it (m).
  std::array<double, 3> safety_box_min{-0.95, -0.95, -0.05};
  std::array<double, 3> safety_box_max{0.95, 0.95, 1.10};
  // Link radii for the collision capsules (m): link k's capsule joins the origins of DH
  // frames k-1 and k (and the offset d_k), grown by this radius.
  std::array<double, kArmJoints> link_radius{0.075, 0.065, 0.055, 0.050, 0.050, 0.045};
  // "ur" (closed form, needs the UR geometry: a1 = a4 = a5 = a6 = 0, d2 = d3 = 0,
  // alpha = [pi/2, 0, 0, pi/2, -pi/2, 0]) or "dls" (damped least squares, any 6-axis arm).
  enum class Solver { kUr, kDls };
  Solver solver{Solver::kUr};

  Status Validate() const;
  // True when the DH parameters have the UR shape the closed form needs.
  bool HasUrGeometry() const;
};

// The arm as computed once from its options.
struct ArmModel {
  ArmOptions options;
  RigidTransform X_WB{RigidTransform::Identity()};
  RigidTransform X_6G{RigidTransform::Identity()};
  JointVector position_min{JointVector::Zero()};
  JointVector position_max{JointVector::Zero()};
  JointVector max_velocity{JointVector::Zero()};
  JointVector max_acceleration{JointVector::Zero()};
  Eigen::Vector3d safety_min_B{Eigen::Vector3d::Zero()};
  Eigen::Vector3d safety_max_B{Eigen::Vector3d::Zero()};

  static ArmModel FromOptions(const ArmOptions& options);
  bool WithinLimits(const JointVector& q, double tolerance = 0.0) const;
  bool InSafetyBox(const Eigen::Vector3d& p_B, double tolerance = 0.0) const;
};

// X_{k-1,k} of one DH link at joint value q_k.
RigidTransform LinkTransform(const ArmOptions& o, int k, double q);

// Every DH frame in B: frames[0] = identity (B), frames[k] = X_Bk (k = 1..6).
struct ArmFrames {
  std::array<RigidTransform, kArmJoints + 1> X_Bk;
  RigidTransform X_BG{RigidTransform::Identity()};  // the gripper frame
};
void ForwardKinematics(const ArmModel& arm, const JointVector& q, ArmFrames* frames);
// X_B6 (flange) and X_BG (gripper).
RigidTransform FlangePose(const ArmModel& arm, const JointVector& q);
RigidTransform GripperPose(const ArmModel& arm, const JointVector& q);

// The geometric Jacobian of the gripper frame's origin in B: [v; w] = J qdot.
void GripperJacobian(const ArmModel& arm, const JointVector& q, Jacobian* J);

// sqrt(det(J J^T)) (Yoshikawa's manipulability): 0 at a singularity.
double Manipulability(const Jacobian& J);

}  // namespace sqgrasp::robot
