// Motion planning: profiles, Cartesian lines, limit and collision checks (see motion.hpp).
#include "sqgrasp/robot/motion.hpp"

#include <algorithm>
#include <cmath>

#include "sqgrasp/robot/ik.hpp"

namespace sqgrasp::robot {

Status MotionOptions::Validate() const {
  if (!(joint_speed_scale > 0.0 && joint_speed_scale <= 1.0)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "motion: joint_speed_scale must be in (0, 1]");
  }
  if (!(linear_speed > 0.0) || !(linear_acceleration > 0.0) || !(angular_speed > 0.0)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "motion: linear_speed, linear_acceleration and angular_speed must be > 0");
  }
  if (!(max_joint_step > 0.0) || !(check_step > 0.0) || !(collision_margin >= 0.0)) {
    return Status::Error(
        StatusCode::kInvalidArgument,
        "motion: max_joint_step and check_step must be > 0, collision_margin >= 0");
  }
  if (max_points < 16) {
    return Status::Error(StatusCode::kInvalidArgument, "motion: max_points must be at least 16");
  }
  return Status::Ok();
}

Trajectory::Trajectory(int capacity) : points_(static_cast<std::size_t>(std::max(capacity, 1))) {}

bool Trajectory::Push(const JointVector& q) {
  if (count_ == capacity()) return false;
  points_[count_++] = q;
  return true;
}

double TrapezoidDuration(double v, double a) {
  if (v * v >= a) return 2.0 * std::sqrt(1.0 / a);  // triangular: never reaches v
  return 1.0 / v + v / a;
}

double TrapezoidAt(double t, double v, double a) {
  const double T = TrapezoidDuration(v, a);
  if (t <= 0.0) return 0.0;
  if (t >= T) return 1.0;
  const double peak = std::min(v, std::sqrt(a));
  const double ta = peak / a;
  if (t < ta) return 0.5 * a * t * t;
  if (t > T - ta) {
    const double r = T - t;
    return 1.0 - 0.5 * a * r * r;
  }
  return 0.5 * a * ta * ta + peak * (t - ta);
}

namespace {

struct Capsule {
  Eigen::Vector3d p0{Eigen::Vector3d::Zero()};
  Eigen::Vector3d p1{Eigen::Vector3d::Zero()};
  double radius{0.0};
  int part{0};
};

constexpr int kMaxCapsules = 2 * kArmJoints + 4;
constexpr int kGripperPart = kArmJoints + 1;

double SegmentPointDistance(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                            const Eigen::Vector3d& p) {
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

// Signed distance-like measure of p to a superquadric: the radial distance outside,
// minus it inside.
double SuperquadricDistance(const Superquadric& sq, const Eigen::Vector3d& p_B) {
  const Eigen::Vector3d p_S = sq.X_FS.inverse() * p_B;
  const double d = RadialDistance(sq.shape, p_S);
  return InsideOutside(sq.shape, p_S) <= 1.0 ? -d : d;
}

}  // namespace

MotionPlanner::MotionPlanner(const ArmModel& arm, const GripperOptions& gripper,
                             const MotionOptions& options, double period_s)
    : arm_(arm), gripper_(gripper), options_(options), period_s_(period_s) {}

namespace {

int BuildCapsules(const ArmModel& arm, const GripperOptions& g, const JointVector& q,
                  double opening, Capsule* out) {
  ArmFrames f;
  ForwardKinematics(arm, q, &f);
  int n = 0;
  for (int k = 0; k < kArmJoints; ++k) {
    const Eigen::Vector3d o0 = f.X_Bk[k].translation();
    const Eigen::Vector3d mid = o0 + arm.options.d[k] * f.X_Bk[k].linear().col(2);
    const Eigen::Vector3d o1 = f.X_Bk[k + 1].translation();
    const double r = arm.options.link_radius[k];
    if ((mid - o0).norm() > 1e-6) out[n++] = {o0, mid, r, k + 1};
    if ((o1 - mid).norm() > 1e-6) out[n++] = {mid, o1, r, k + 1};
  }
  // The gripper: the wrist-to-palm column, the palm across the closing direction, two fingers.
  const Eigen::Vector3d x = f.X_BG.linear().col(0), z = f.X_BG.linear().col(2);
  const Eigen::Vector3d tcp = f.X_BG.translation();
  const Eigen::Vector3d palm = tcp - g.finger_depth * z;
  const double rp = 0.5 * g.palm_width;
  out[n++] = {f.X_Bk[kArmJoints].translation(), palm - rp * z, rp, kGripperPart};
  const double half = std::max(0.0, 0.5 * g.palm_length - rp);
  out[n++] = {palm - rp * z - half * x, palm - rp * z + half * x, rp, kGripperPart};
  const double rf = 0.5 * g.finger_thickness;
  for (const double side : {-1.0, 1.0}) {
    const Eigen::Vector3d base = palm + side * (0.5 * opening + rf) * x;
    out[n++] = {base, base + std::max(0.0, g.finger_depth - rf) * z, rf, kGripperPart};
  }
  return n;
}

}  // namespace

Status MotionPlanner::CheckConfiguration(const JointVector& q, const CollisionScene& scene,
                                         double opening, CollisionReport* report) const {
  *report = CollisionReport{};
  report->clearance = 1e9;
  if (!arm_.WithinLimits(q)) {
    return Status::Error(StatusCode::kInvalidArgument, "joints outside their limits");
  }
  const RigidTransform X_BG = GripperPose(arm_, q);
  if (!arm_.InSafetyBox(X_BG.translation())) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "TCP (%.3f, %.3f, %.3f) m outside the safety box", X_BG.translation().x(),
                         X_BG.translation().y(), X_BG.translation().z());
  }
  Capsule caps[kMaxCapsules];
  const int n = BuildCapsules(arm_, gripper_, q, opening, caps);
  const double spacing = 0.01;
  for (int c = 0; c < n; ++c) {
    const Capsule& cap = caps[c];
    // The gripper may come as close as the grasp planner allowed; the arm keeps the margin.
    const double margin = cap.part == kGripperPart ? 0.0 : options_.collision_margin;
    if (scene.has_plane && cap.part >= 2) {
      const double d =
          std::min(scene.support_B.SignedDistance(cap.p0), scene.support_B.SignedDistance(cap.p1)) -
          cap.radius;
      if (d < report->clearance) report->clearance = d;
      if (d < margin) {
        report->collides = true;
        report->part = cap.part;
        report->obstacle = -1;
        return Status::Error(StatusCode::kNotFound, "%s %d %.3f m from the support plane",
                             cap.part == kGripperPart ? "gripper" : "link",
                             cap.part == kGripperPart ? 0 : cap.part, d);
      }
    }
    for (int k = 0; k < scene.count; ++k) {
      if (k == scene.ignore) continue;
      const Superquadric& sq = scene.objects_B[k];
      const Eigen::Vector3d centre = sq.X_FS.translation();
      const double bound = sq.shape.a.norm();
      if (SegmentPointDistance(cap.p0, cap.p1, centre) > bound + cap.radius + margin + spacing) {
        continue;
      }
      const double len = (cap.p1 - cap.p0).norm();
      const int steps = std::max(1, static_cast<int>(std::ceil(len / spacing)));
      for (int s = 0; s <= steps; ++s) {
        const Eigen::Vector3d p = cap.p0 + (cap.p1 - cap.p0) * (static_cast<double>(s) / steps);
        const double d = SuperquadricDistance(sq, p) - cap.radius;
        if (d < report->clearance) report->clearance = d;
        if (d < margin) {
          report->collides = true;
          report->part = cap.part;
          report->obstacle = k;
          if (cap.part == kGripperPart) {
            return Status::Error(StatusCode::kNotFound, "gripper %.3f m from object %d", d, k);
          }
          return Status::Error(StatusCode::kNotFound, "link %d %.3f m from object %d", cap.part, d,
                               k);
        }
      }
    }
  }
  return Status::Ok();
}

Status MotionPlanner::CheckPath(const JointVector& from, const Trajectory& t,
                                const CollisionScene& scene, double opening,
                                const char* what) const {
  JointVector last_q = from;
  Eigen::Vector3d last_p = GripperPose(arm_, from).translation();
  CollisionReport report;
  for (int i = 0; i < t.size(); ++i) {
    const Eigen::Vector3d p = GripperPose(arm_, t[i]).translation();
    if (!arm_.InSafetyBox(p)) {
      return Status::Error(StatusCode::kNotFound,
                           "%s: TCP (%.3f, %.3f, %.3f) m leaves the safety box at period %d", what,
                           p.x(), p.y(), p.z(), i);
    }
    const bool due = i == t.size() - 1 || i == 0 ||
                     (t[i] - last_q).cwiseAbs().maxCoeff() >= options_.check_step ||
                     (p - last_p).norm() >= options_.check_step;
    if (!due) continue;
    if (const Status s = CheckConfiguration(t[i], scene, opening, &report); !s.ok()) {
      return Status::Error(StatusCode::kNotFound, "%s: %s at period %d of %d", what, s.reason(), i,
                           t.size());
    }
    last_q = t[i];
    last_p = p;
  }
  return Status::Ok();
}

Status MotionPlanner::PlanJointMove(const JointVector& from, const JointVector& to,
                                    const CollisionScene& scene, double opening,
                                    Trajectory* out) const {
  out->Clear();
  if (!arm_.WithinLimits(from) || !arm_.WithinLimits(to)) {
    return Status::Error(StatusCode::kInvalidArgument, "joint move: start or goal outside limits");
  }
  const JointVector delta = to - from;
  double v = 1e9, a = 1e9;
  for (int j = 0; j < kArmJoints; ++j) {
    const double d = std::abs(delta[j]);
    if (d < 1e-12) continue;
    v = std::min(v, options_.joint_speed_scale * arm_.max_velocity[j] / d);
    a = std::min(a, options_.joint_speed_scale * arm_.max_acceleration[j] / d);
  }
  if (v >= 1e9) {
    out->Push(to);
    return CheckPath(from, *out, scene, opening, "joint move");
  }
  const double T = TrapezoidDuration(v, a);
  const int periods = static_cast<int>(std::ceil(T / period_s_ - 1e-9));
  if (periods > out->capacity()) {
    return Status::Error(StatusCode::kCapacityExceeded,
                         "joint move: %.1f s needs %d periods, max_points is %d", T, periods,
                         out->capacity());
  }
  for (int i = 1; i <= periods; ++i) {
    (void)out->Push(from + TrapezoidAt(i * period_s_, v, a) * delta);
  }
  return CheckPath(from, *out, scene, opening, "joint move");
}

Status MotionPlanner::PlanLine(const JointVector& from, const RigidTransform& X_BG_goal,
                               const CollisionScene& scene, double opening, Trajectory* out) const {
  out->Clear();
  const RigidTransform X_start = GripperPose(arm_, from);
  const Eigen::Vector3d p0 = X_start.translation(), p1 = X_BG_goal.translation();
  const Eigen::Quaterniond r0(X_start.linear()), r1(X_BG_goal.linear());
  const double length = (p1 - p0).norm();
  const double angle = r0.angularDistance(r1);
  double v = 1e9, a = 1e9;
  if (length > 1e-9) {
    v = std::min(v, options_.linear_speed / length);
    a = std::min(a, options_.linear_acceleration / length);
  }
  if (angle > 1e-9) {
    v = std::min(v, options_.angular_speed / angle);
    a = std::min(a, 5.0 * options_.angular_speed / angle);
  }
  if (v >= 1e9) return Status::Ok();  // already there
  const double scale = options_.joint_speed_scale;
  for (int attempt = 0; attempt < 8; ++attempt) {
    out->Clear();
    const double T = TrapezoidDuration(v, a);
    const int periods = static_cast<int>(std::ceil(T / period_s_ - 1e-9));
    if (periods > out->capacity()) {
      return Status::Error(StatusCode::kCapacityExceeded,
                           "line: %.1f s needs %d periods, max_points is %d", T, periods,
                           out->capacity());
    }
    JointVector prev = from, prev_v = JointVector::Zero();
    double slow = 1.0;  // how much slower the line must be for every joint to keep its limits
    double worst_step = 0.0;
    int worst_joint = 0;
    for (int i = 1; i <= periods; ++i) {
      const double s = TrapezoidAt(i * period_s_, v, a);
      RigidTransform X = RigidTransform::Identity();
      X.linear() = r0.slerp(s, r1).toRotationMatrix();
      X.translation() = p0 + s * (p1 - p0);
      IkResult ik;
      if (const Status st = SolveNearest(arm_, X, prev, &ik); !st.ok()) {
        return Status::Error(StatusCode::kNotFound, "line: no IK at %.0f%% of the line: %s",
                             100.0 * s, st.reason());
      }
      const JointVector step = ik.q - prev;
      const JointVector vel = step / period_s_;
      const JointVector acc = (vel - prev_v) / period_s_;
      for (int j = 0; j < kArmJoints; ++j) {
        const double sv = std::abs(vel[j]) / (scale * arm_.max_velocity[j]);
        const double sa = std::sqrt(std::abs(acc[j]) / (scale * arm_.max_acceleration[j]));
        const double ss = std::abs(step[j]) / options_.max_joint_step;
        slow = std::max({slow, sv, sa, ss});
        if (std::abs(step[j]) > worst_step) {
          worst_step = std::abs(step[j]);
          worst_joint = j;
        }
      }
      (void)out->Push(ik.q);
      prev = ik.q;
      prev_v = vel;
    }
    if (slow <= 1.0) return CheckPath(from, *out, scene, opening, "line");
    if (slow > 50.0) {
      out->Clear();
      return Status::Error(StatusCode::kNotFound,
                           "line: joint %d jumps %.3f rad in one period (a singularity or a "
                           "branch change on the way)",
                           worst_joint + 1, worst_step);
    }
    const double f = slow * 1.05;
    v /= f;
    a /= f * f;
  }
  out->Clear();
  return Status::Error(StatusCode::kNotFound, "line: cannot keep the joint limits on this line");
}

Status MotionPlanner::CheckLimits(const JointVector& from, const Trajectory& t,
                                  double tolerance) const {
  JointVector prev = from, prev_v = JointVector::Zero();
  for (int i = 0; i <= t.size(); ++i) {
    const JointVector& q = i < t.size() ? t[i] : t.back();  // held after the end
    if (!arm_.WithinLimits(q)) {
      return Status::Error(StatusCode::kInvalidArgument, "period %d: joints outside limits", i);
    }
    if (!arm_.InSafetyBox(GripperPose(arm_, q).translation())) {
      return Status::Error(StatusCode::kInvalidArgument, "period %d: TCP outside the safety box",
                           i);
    }
    const JointVector vel = (q - prev) / period_s_;
    const JointVector acc = (vel - prev_v) / period_s_;
    for (int j = 0; j < kArmJoints; ++j) {
      if (std::abs(vel[j]) > arm_.max_velocity[j] * (1.0 + tolerance)) {
        return Status::Error(StatusCode::kInvalidArgument,
                             "period %d: joint %d at %.3f rad/s, limit %.3f", i, j + 1, vel[j],
                             arm_.max_velocity[j]);
      }
      if (std::abs(acc[j]) > arm_.max_acceleration[j] * (1.0 + tolerance)) {
        return Status::Error(StatusCode::kInvalidArgument,
                             "period %d: joint %d at %.3f rad/s^2, limit %.3f", i, j + 1, acc[j],
                             arm_.max_acceleration[j]);
      }
    }
    prev = q;
    prev_v = vel;
  }
  return Status::Ok();
}

}  // namespace sqgrasp::robot
