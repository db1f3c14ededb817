// Inverse kinematics: the UR closed form and damped least squares (see ik.hpp).
#include "sqgrasp/robot/ik.hpp"

#include <Eigen/Cholesky>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>

namespace sqgrasp::robot {

namespace {

// Below these the closed form's branches merge; reported as singular.
constexpr double kReportSin = 1e-4;       // |sin q5|, |sin q3|
constexpr double kReportShoulder = 1e-4;  // m, |r - d4|
// Below this sin q5 the wrist's q6 cannot be computed from the pose: taken from the seed.
constexpr double kWristDegenerate = 1e-10;
// How far outside the closed form's acos domains a pose may be and still be solved by
// clamping (rounding of a reachable pose), in the cosine's units.
constexpr double kDomainSlack = 1e-9;
// Damped least squares reports a singularity below this smallest singular value.
constexpr double kNearSingular = 1e-2;

double ClampUnit(double c) { return std::clamp(c, -1.0, 1.0); }

void PoseError(const RigidTransform& X_target, const RigidTransform& X,
               Eigen::Matrix<double, 6, 1>* e) {
  e->head<3>() = X_target.translation() - X.translation();
  const Eigen::AngleAxisd aa(X_target.linear() * X.linear().transpose());
  e->tail<3>() = aa.angle() * aa.axis();
}

double SmallestSingularValue(const Jacobian& J) {
  const Eigen::JacobiSVD<Jacobian> svd(J);
  return svd.singularValues()[kArmJoints - 1];
}

// The equivalent of q (mod 2 pi per joint) nearest `current` within the limits.
bool NearestEquivalent(const ArmModel& arm, const JointVector& q, const JointVector& current,
                       JointVector* out) {
  for (int j = 0; j < kArmJoints; ++j) {
    const double base = current[j] + WrapAngle(q[j] - current[j]);
    double best = std::numeric_limits<double>::quiet_NaN();
    for (const double shift : {0.0, -2.0 * kPi, 2.0 * kPi, -4.0 * kPi, 4.0 * kPi}) {
      const double v = base + shift;
      if (v < arm.position_min[j] || v > arm.position_max[j]) continue;
      if (!std::isfinite(best) || std::abs(v - current[j]) < std::abs(best - current[j])) best = v;
    }
    if (!std::isfinite(best)) return false;
    (*out)[j] = best;
  }
  return true;
}

void Measure(const ArmModel& arm, const RigidTransform& X_BG, IkResult* r) {
  Eigen::Matrix<double, 6, 1> e;
  PoseError(X_BG, GripperPose(arm, r->q), &e);
  r->position_error = e.head<3>().norm();
  r->angle_error = e.tail<3>().norm();
  Jacobian J;
  GripperJacobian(arm, r->q, &J);
  r->min_singular_value = SmallestSingularValue(J);
}

}  // namespace

double WrapAngle(double angle) {
  double w = std::remainder(angle, 2.0 * kPi);
  if (w <= -kPi) w += 2.0 * kPi;
  return w;
}

void SolveUrBranches(const ArmModel& arm, const RigidTransform& X_BG, const JointVector& seed,
                     IkBranches* out) {
  const ArmOptions& o = arm.options;
  out->count = 0;
  out->singular = kSingularNone;
  const RigidTransform T = X_BG * arm.X_6G.inverse();
  if (!T.matrix().allFinite()) return;
  const double d1 = o.d[0], a2 = o.a[1], a3 = o.a[2], d4 = o.d[3], d6 = o.d[5];
  (void)d1;
  const Eigen::Vector3d p = T.translation();
  const Eigen::Vector3d x6 = T.linear().col(0), y6 = T.linear().col(1), z6 = T.linear().col(2);
  const Eigen::Vector3d p5 = p - d6 * z6;
  const double r = std::hypot(p5.x(), p5.y());
  if (r < std::abs(d4) - kDomainSlack * std::max(1.0, r)) return;  // inside the shoulder's cylinder
  if (std::abs(r - std::abs(d4)) < kReportShoulder) out->singular |= kSingularShoulder;
  const double psi = std::atan2(p5.y(), p5.x());
  const double asin1 = r > 0.0 ? std::asin(ClampUnit(d4 / r)) : 0.0;
  const double theta1[2] = {psi + asin1, psi + kPi - asin1};

  for (int i = 0; i < 2; ++i) {
    const double s1 = std::sin(theta1[i]), c1 = std::cos(theta1[i]);
    const Eigen::Vector3d z1(s1, -c1, 0.0);
    const double c5_raw = (p.dot(z1) - d4) / d6;
    if (std::abs(c5_raw) > 1.0 + kDomainSlack) continue;
    const double acos5 = std::acos(ClampUnit(c5_raw));
    for (const double theta5 : {acos5, -acos5}) {
      const double s5 = std::sin(theta5);
      if (std::abs(s5) < kReportSin) out->singular |= kSingularWrist;
      double theta6 = seed[5] + o.theta_offset[5];
      if (std::abs(s5) >= kWristDegenerate) {
        theta6 = std::atan2(-y6.dot(z1) / s5, x6.dot(z1) / s5);
      }
      const RigidTransform X_14 = LinkTransform(o, 0, theta1[i] - o.theta_offset[0]).inverse() * T *
                                  LinkTransform(o, 5, theta6 - o.theta_offset[5]).inverse() *
                                  LinkTransform(o, 4, theta5 - o.theta_offset[4]).inverse();
      const double px = X_14.translation().x(), py = X_14.translation().y();
      const double theta234 = std::atan2(X_14.linear()(1, 0), X_14.linear()(0, 0));
      const double c3_raw = (px * px + py * py - a2 * a2 - a3 * a3) / (2.0 * a2 * a3);
      if (std::abs(c3_raw) > 1.0 + kDomainSlack) continue;
      const double acos3 = std::acos(ClampUnit(c3_raw));
      if (std::sin(acos3) < kReportSin) out->singular |= kSingularElbow;
      for (const double theta3 : {acos3, -acos3}) {
        const double theta2 =
            std::atan2(py, px) - std::atan2(a3 * std::sin(theta3), a2 + a3 * std::cos(theta3));
        const double theta4 = theta234 - theta2 - theta3;
        const double theta[kArmJoints] = {theta1[i], theta2, theta3, theta4, theta5, theta6};
        JointVector& q = out->q[out->count];
        for (int j = 0; j < kArmJoints; ++j) q[j] = WrapAngle(theta[j] - o.theta_offset[j]);
        if (q.allFinite()) ++out->count;
      }
    }
  }
}

Status SolveDls(const ArmModel& arm, const RigidTransform& X_BG, const JointVector& seed,
                const DlsOptions& options, IkResult* result) {
  JointVector q = seed.cwiseMax(arm.position_min).cwiseMin(arm.position_max);
  if (!q.allFinite() || !X_BG.matrix().allFinite()) {
    result->q = JointVector::Zero();
    return Status::Error(StatusCode::kInvalidArgument, "ik: seed or target not finite");
  }
  Eigen::Matrix<double, 6, 1> e;
  Jacobian J;
  int it = 0;
  for (; it < options.max_iterations; ++it) {
    PoseError(X_BG, GripperPose(arm, q), &e);
    if (e.head<3>().norm() <= options.position_tolerance &&
        e.tail<3>().norm() <= options.angle_tolerance) {
      break;
    }
    GripperJacobian(arm, q, &J);
    // Sugihara's damping (IEEE T-RO 2011): lambda = |e|^2 + a small bias, so steps are
    // damped far from the pose and near a singularity yet converge quadratically at it.
    const double lambda = e.squaredNorm() + options.damping * options.damping;
    const Eigen::Matrix<double, 6, 6> A =
        J.transpose() * J + lambda * Eigen::Matrix<double, 6, 6>::Identity();
    JointVector dq = A.ldlt().solve(J.transpose() * e);
    if (!dq.allFinite()) break;
    const double largest = dq.cwiseAbs().maxCoeff();
    if (largest > options.max_step) dq *= options.max_step / largest;
    q = (q + dq).cwiseMax(arm.position_min).cwiseMin(arm.position_max);
  }
  result->q = q;
  result->iterations = it;
  result->branch = -1;
  Measure(arm, X_BG, result);
  result->singular = result->min_singular_value < kNearSingular ? kSingularWrist : kSingularNone;
  if (result->position_error > std::max(options.position_tolerance, 1e-7) ||
      result->angle_error > std::max(options.angle_tolerance, 1e-7)) {
    return Status::Error(StatusCode::kNotConverged,
                         "ik: damped least squares ended %.2g m and %.2g rad from the pose after "
                         "%d iterations (smallest singular value %.2g)",
                         result->position_error, result->angle_error, it,
                         result->min_singular_value);
  }
  return Status::Ok();
}

Status SolveNearest(const ArmModel& arm, const RigidTransform& X_BG, const JointVector& current,
                    IkResult* result) {
  if (arm.options.solver == ArmOptions::Solver::kDls) {
    return SolveDls(arm, X_BG, current, DlsOptions{}, result);
  }
  IkBranches branches;
  SolveUrBranches(arm, X_BG, current, &branches);
  if (branches.count == 0) {
    result->q = current;
    return Status::Error(StatusCode::kNotFound, "ik: pose out of reach (no closed-form branch)");
  }
  double best = std::numeric_limits<double>::infinity();
  int in_limits = 0;
  for (int b = 0; b < branches.count; ++b) {
    JointVector q;
    if (!NearestEquivalent(arm, branches.q[b], current, &q)) continue;
    ++in_limits;
    const double dist = (q - current).squaredNorm();
    if (dist < best) {
      best = dist;
      result->q = q;
      result->branch = b;
    }
  }
  if (in_limits == 0) {
    result->q = current;
    return Status::Error(StatusCode::kNotFound,
                         "ik: %d branches reach the pose, none within limits", branches.count);
  }
  result->iterations = 0;
  result->singular = branches.singular;
  Measure(arm, X_BG, result);
  return Status::Ok();
}

int SolveAllWithinLimits(const ArmModel& arm, const RigidTransform& X_BG,
                         const JointVector& current, std::array<JointVector, kMaxIkBranches>* out) {
  if (arm.options.solver == ArmOptions::Solver::kDls) {
    IkResult r;
    if (!SolveDls(arm, X_BG, current, DlsOptions{}, &r).ok()) return 0;
    (*out)[0] = r.q;
    return 1;
  }
  IkBranches branches;
  SolveUrBranches(arm, X_BG, current, &branches);
  int n = 0;
  double dist[kMaxIkBranches];
  for (int b = 0; b < branches.count; ++b) {
    JointVector q;
    if (!NearestEquivalent(arm, branches.q[b], current, &q)) continue;
    const double d = (q - current).squaredNorm();
    int i = n++;
    for (; i > 0 && dist[i - 1] > d; --i) {  // insertion: nearest first
      dist[i] = dist[i - 1];
      (*out)[i] = (*out)[i - 1];
    }
    dist[i] = d;
    (*out)[i] = q;
  }
  return n;
}

}  // namespace sqgrasp::robot
