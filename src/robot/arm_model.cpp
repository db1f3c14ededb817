// The arm model: DH forward kinematics and the geometric Jacobian (see arm_model.hpp).
#include "sqgrasp/robot/arm_model.hpp"

#include <Eigen/LU>
#include <cmath>

namespace sqgrasp::robot {

RigidTransform PoseFromXyzRpy(const std::array<double, 6>& v) {
  RigidTransform X = RigidTransform::Identity();
  X.linear() = (Eigen::AngleAxisd(v[5], Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(v[4], Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(v[3], Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  X.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  return X;
}

namespace {

bool AllFinite(const double* v, int n) {
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(v[i])) return false;
  }
  return true;
}

bool Near(double x, double y) { return std::abs(x - y) < 1e-9; }

}  // namespace

Status ArmOptions::Validate() const {
  for (const auto* v : {&d, &a, &alpha, &theta_offset, &position_min, &position_max, &max_velocity,
                        &max_acceleration, &link_radius}) {
    if (!AllFinite(v->data(), kArmJoints)) {
      return Status::Error(StatusCode::kInvalidArgument, "arm: a DH or limit value is not finite");
    }
  }
  for (int j = 0; j < kArmJoints; ++j) {
    if (!(position_min[j] < position_max[j])) {
      return Status::Error(StatusCode::kInvalidArgument,
                           "arm: joint %d position_min %.4f not below position_max %.4f", j + 1,
                           position_min[j], position_max[j]);
    }
    if (!(max_velocity[j] > 0.0) || !(max_acceleration[j] > 0.0)) {
      return Status::Error(StatusCode::kInvalidArgument,
                           "arm: joint %d max_velocity and max_acceleration must be > 0", j + 1);
    }
    if (link_radius[j] < 0.0) {
      return Status::Error(StatusCode::kInvalidArgument, "arm: link_radius %d is negative", j + 1);
    }
  }
  if (!AllFinite(tool_xyz_rpy.data(), 6) || !AllFinite(base_xyz_rpy.data(), 6)) {
    return Status::Error(StatusCode::kInvalidArgument, "arm: tool or base pose not finite");
  }
  for (int i = 0; i < 3; ++i) {
    if (!(safety_box_min[i] < safety_box_max[i])) {
      return Status::Error(StatusCode::kInvalidArgument,
                           "arm: safety_box_min[%d] %.3f not below safety_box_max[%d] %.3f", i,
                           safety_box_min[i], i, safety_box_max[i]);
    }
  }
  if (solver == Solver::kUr && !HasUrGeometry()) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "arm: solver ur needs a1 = a4 = a5 = a6 = 0, d2 = d3 = 0 and alpha = "
                         "[pi/2, 0, 0, pi/2, -pi/2, 0]; use solver dls for this arm");
  }
  return Status::Ok();
}

bool ArmOptions::HasUrGeometry() const {
  const double h = 0.5 * kPi;
  return Near(a[0], 0) && Near(a[3], 0) && Near(a[4], 0) && Near(a[5], 0) && Near(d[1], 0) &&
         Near(d[2], 0) && Near(alpha[0], h) && Near(alpha[1], 0) && Near(alpha[2], 0) &&
         Near(alpha[3], h) && Near(alpha[4], -h) && Near(alpha[5], 0) && std::abs(a[1]) > 1e-6 &&
         std::abs(a[2]) > 1e-6 && std::abs(d[5]) > 1e-6;
}

ArmModel ArmModel::FromOptions(const ArmOptions& o) {
  ArmModel m;
  m.options = o;
  m.X_WB = PoseFromXyzRpy(o.base_xyz_rpy);
  m.X_6G = PoseFromXyzRpy(o.tool_xyz_rpy);
  for (int j = 0; j < kArmJoints; ++j) {
    m.position_min[j] = o.position_min[j];
    m.position_max[j] = o.position_max[j];
    m.max_velocity[j] = o.max_velocity[j];
    m.max_acceleration[j] = o.max_acceleration[j];
  }
  for (int i = 0; i < 3; ++i) {
    m.safety_min_B[i] = o.safety_box_min[i];
    m.safety_max_B[i] = o.safety_box_max[i];
  }
  return m;
}

bool ArmModel::WithinLimits(const JointVector& q, double tolerance) const {
  for (int j = 0; j < kArmJoints; ++j) {
    if (!std::isfinite(q[j]) || q[j] < position_min[j] - tolerance ||
        q[j] > position_max[j] + tolerance) {
      return false;
    }
  }
  return true;
}

bool ArmModel::InSafetyBox(const Eigen::Vector3d& p_B, double tolerance) const {
  return p_B.allFinite() && (p_B.array() >= safety_min_B.array() - tolerance).all() &&
         (p_B.array() <= safety_max_B.array() + tolerance).all();
}

RigidTransform LinkTransform(const ArmOptions& o, int k, double q) {
  const double theta = q + o.theta_offset[k];
  const double ct = std::cos(theta), st = std::sin(theta);
  const double ca = std::cos(o.alpha[k]), sa = std::sin(o.alpha[k]);
  RigidTransform X = RigidTransform::Identity();
  X.matrix() << ct, -st * ca, st * sa, o.a[k] * ct,  //
      st, ct * ca, -ct * sa, o.a[k] * st,            //
      0.0, sa, ca, o.d[k],                           //
      0.0, 0.0, 0.0, 1.0;
  return X;
}

void ForwardKinematics(const ArmModel& arm, const JointVector& q, ArmFrames* f) {
  f->X_Bk[0] = RigidTransform::Identity();
  for (int k = 0; k < kArmJoints; ++k) {
    f->X_Bk[k + 1] = f->X_Bk[k] * LinkTransform(arm.options, k, q[k]);
  }
  f->X_BG = f->X_Bk[kArmJoints] * arm.X_6G;
}

RigidTransform FlangePose(const ArmModel& arm, const JointVector& q) {
  RigidTransform X = RigidTransform::Identity();
  for (int k = 0; k < kArmJoints; ++k) X = X * LinkTransform(arm.options, k, q[k]);
  return X;
}

RigidTransform GripperPose(const ArmModel& arm, const JointVector& q) {
  return FlangePose(arm, q) * arm.X_6G;
}

void GripperJacobian(const ArmModel& arm, const JointVector& q, Jacobian* J) {
  ArmFrames f;
  ForwardKinematics(arm, q, &f);
  const Eigen::Vector3d p = f.X_BG.translation();
  for (int k = 0; k < kArmJoints; ++k) {
    // Joint k + 1 turns about the z axis of DH frame k.
    const Eigen::Vector3d z = f.X_Bk[k].linear().col(2);
    const Eigen::Vector3d o = f.X_Bk[k].translation();
    J->block<3, 1>(0, k) = z.cross(p - o);
    J->block<3, 1>(3, k) = z;
  }
}

double Manipulability(const Jacobian& J) {
  const double det = (J * J.transpose()).determinant();
  return det > 0.0 ? std::sqrt(det) : 0.0;
}

}  // namespace sqgrasp::robot
