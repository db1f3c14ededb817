// The simulated world of the pick (see pick_world.hpp).
#include "pick_world.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace sqgrasp::cli {

Status ParkArm(hal::ArmGripperHal* hal, const hal::HalConfig& config,
               const robot::JointVector& joints, std::int64_t* now_us,
               const std::function<void(std::int64_t)>& tick,
               const std::function<const char*()>& abort) {
  const std::int64_t period = config.sync_period_us;
  const char* aborted = nullptr;
  auto wait = [&](hal::HalState goal, double seconds) {
    for (std::int64_t t = 0; t < static_cast<std::int64_t>(seconds * 1e6); t += period) {
      *now_us += period;
      if (tick) tick(*now_us);
      hal->Update(*now_us).IgnoreError();
      if (abort && (aborted = abort()) != nullptr) return false;
      if (hal->state() == goal && !hal->transition_pending()) return true;
      if (hal->state() == hal::HalState::kFault) return false;
    }
    return false;
  };
  if (hal->state() == hal::HalState::kUnconfigured) {
    if (Status s = hal->Configure(*now_us); !s.ok()) return s;
    if (!wait(hal::HalState::kInactive, 10.0)) {
      if (aborted) return Status::Error(StatusCode::kFault, "park: %s", aborted);
      return Status::Error(StatusCode::kTimeout, "park: the HAL did not configure");
    }
  }
  if (hal->state() == hal::HalState::kInactive) {
    if (Status s = hal->SetJointMode(hal::JointMode::kCyclicPosition, *now_us); !s.ok()) return s;
    if (Status s = hal->Activate(*now_us); !s.ok()) return s;
    if (!wait(hal::HalState::kActive, 10.0)) {
      if (aborted) return Status::Error(StatusCode::kFault, "park: %s", aborted);
      return Status::Error(StatusCode::kTimeout, "park: the HAL did not activate");
    }
  }
  hal::JointStates js;
  hal->ReadJointStates(&js);
  hal::JointTargets from, to;
  from.count = to.count = js.count;
  for (int j = 0; j < js.count; ++j) {
    from.position[j] = js.position[j];
    to.position[j] = j < robot::kArmJoints ? joints[j] : js.position[j];
  }
  hal::HalJointLimits slow = config.joints;
  for (int j = 0; j < slow.count; ++j) {
    slow.max_velocity[j] *= 0.5;
    slow.max_acceleration[j] *= 0.5;
  }
  const hal::MinimumJerkMove move(from, to, 0.5, slow);
  const int periods = static_cast<int>(std::ceil(move.duration() * 1e6 / period));
  hal::JointTargets targets;
  for (int i = 1; i <= periods + 50; ++i) {
    move.Sample(i * period * 1e-6, &targets);
    if (Status s = hal->SetJointTargets(targets); !s.ok()) return s;
    *now_us += period;
    if (tick) tick(*now_us);
    if (Status s = hal->Update(*now_us); !s.ok()) return s;
    if (abort && (aborted = abort()) != nullptr) {
      return Status::Error(StatusCode::kFault, "park: %s", aborted);
    }
  }
  return Status::Ok();
}

RigidTransform BaseOnSupportPlane(const FrameResult& result, double offset) {
  Eigen::Vector3d up = result.plane_F.n;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  int n = 0;
  for (int k = 0; k < result.object_count; ++k) {
    if (!result.objects[k].fit.status.ok()) continue;
    centre += result.objects[k].sq_F.X_FS.translation();
    ++n;
  }
  if (n > 0) centre /= n;
  centre -= result.plane_F.SignedDistance(centre) * up;  // onto the plane
  const Eigen::Vector3d camera_F = result.X_FC.translation();
  Eigen::Vector3d away = centre - camera_F;
  away -= away.dot(up) * up;
  if (away.norm() < 1e-9) away = FrameFromZX(up, Eigen::Vector3d::UnitX()).col(0);
  RigidTransform X_FB = RigidTransform::Identity();
  X_FB.linear() = FrameFromZX(up, away.normalized());
  X_FB.translation() = centre + offset * away.normalized();
  return X_FB;
}

void MakePickRequest(const FrameResult& result, const RigidTransform& X_BF,
                     robot::PickRequest* out) {
  robot::PickRequest& request = *out;
  request.count = 0;
  // The best kMaxPickCandidates grasps by score, kept sorted by insertion: a grasp goes
  // after every kept one of at least its score, so equal scores keep their visiting order
  // (as a stable sort would).
  struct Ranked {
    int object;
    int grasp;
    double score;
  };
  std::array<Ranked, robot::kMaxPickCandidates> ranked;
  int kept = 0;
  for (int k = 0; k < result.object_count; ++k) {
    const DetectedObject& o = result.objects[k];
    if (!o.fit.status.ok()) continue;
    for (int i = 0; i < o.grasps.count; ++i) {
      const double score = o.grasps.grasps[i].score;
      int at = kept;
      while (at > 0 && !(ranked[at - 1].score >= score)) --at;
      if (at >= robot::kMaxPickCandidates) continue;
      const int last = std::min(kept, robot::kMaxPickCandidates - 1);
      for (int m = last; m > at; --m) ranked[m] = ranked[m - 1];
      ranked[at] = {k, i, score};
      kept = std::min(kept + 1, robot::kMaxPickCandidates);
    }
  }
  for (int n = 0; n < kept; ++n) {
    const Ranked& r = ranked[n];
    robot::PickCandidate& c = request.candidates[request.count++];
    c.object = r.object;
    c.grasp = r.grasp;
    c.grasp_B = eval::TransformGrasp(X_BF, result.objects[r.object].grasps.grasps[r.grasp]);
  }
  robot::CollisionScene& scene = request.scene;
  scene.has_plane = result.plane.found;
  scene.support_B.n = X_BF.linear() * result.plane_F.n;
  scene.support_B.d = result.plane_F.d - scene.support_B.n.dot(X_BF.translation());
  for (int k = 0; k < result.object_count && k < robot::kMaxCollisionObjects; ++k) {
    scene.objects_B[k] = result.objects[k].sq_F;
    scene.objects_B[k].X_FS = X_BF * result.objects[k].sq_F.X_FS;
    if (!result.objects[k].fit.status.ok()) scene.objects_B[k].shape.a.setConstant(1e-4);
  }
  scene.count = std::min(result.object_count, robot::kMaxCollisionObjects);
  const Eigen::Vector3d up_F =
      result.output_in_world ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d(result.plane_F.n);
  request.up_B = X_BF.linear() * up_F;
}

robot::PickRequest MakePickRequest(const FrameResult& result, const RigidTransform& X_BF) {
  robot::PickRequest request;
  MakePickRequest(result, X_BF, &request);
  return request;
}

PickWorld::PickWorld(hal::MockHal* mock, const robot::ArmModel& arm, const GripperOptions& gripper,
                     const Scene* truth, std::vector<Superquadric> perceived_W)
    : PickWorld(
          mock, [mock](double width) { mock->SetGripperObject(width); }, arm, gripper, truth,
          std::move(perceived_W)) {}

PickWorld::PickWorld(hal::ArmGripperHal* inner, std::function<void(double)> set_object_width,
                     const robot::ArmModel& arm, const GripperOptions& gripper, const Scene* truth,
                     std::vector<Superquadric> perceived_W)
    : ForwardingHal(inner),
      set_object_width_(std::move(set_object_width)),
      arm_(arm),
      gripper_(gripper),
      truth_(truth),
      perceived_W_(std::move(perceived_W)),
      open_width_(gripper.max_opening) {}

void PickWorld::ResetPerceived(const robot::ArmModel& arm, const FrameResult& result) {
  arm_ = arm;
  truth_ = nullptr;
  perceived_W_.clear();
  for (int k = 0; k < result.object_count; ++k) {
    if (result.objects[k].fit.status.ok()) perceived_W_.push_back(result.objects[k].sq_F);
  }
  tip_offset_ = 0.0;
  open_width_ = gripper_.max_opening;
  closings_ = 0;
  held_ = false;
  evaluation_ = eval::EvalResult{};
}

Status PickWorld::CommandGripper(const hal::GripperCommand& command) {
  if (!command.expect_contact) {
    open_width_ = command.opening;
    return ForwardingHal::CommandGripper(command);
  }
  ++closings_;
  hal::JointStates js;
  ReadJointStates(&js);
  robot::JointVector q;
  for (int j = 0; j < robot::kArmJoints; ++j) q[j] = js.position[j];
  X_BG_closing_ = robot::GripperPose(arm_, q);
  const RigidTransform X_WG = arm_.X_WB * X_BG_closing_;
  Grasp g;
  g.position_F = X_WG.translation();
  g.approach_F = X_WG.linear().col(2);
  g.closing_F = X_WG.linear().col(0);
  g.pregrasp_F = g.position_F - gripper_.pregrasp_distance * g.approach_F;
  g.opening = open_width_;
  g.tip_offset = tip_offset_;
  double width = 0.0;
  held_ = false;
  if (truth_ != nullptr) {
    for (int k = 0; k < static_cast<int>(truth_->objects.size()) && !held_; ++k) {
      const eval::EvalResult e = eval::EvaluateGrasp(*truth_, k, gripper_, g);
      if (k == 0 || e.success) evaluation_ = e;
      if (e.success) {
        held_ = true;
        width = e.width;
      }
    }
  } else {
    for (const Superquadric& sq : perceived_W_) {
      const Eigen::Vector3d c_S = sq.X_FS.inverse() * g.position_F;
      if (InsideOutside(sq.shape, c_S) > 1.0) continue;
      const Eigen::Vector3d x_S = sq.X_FS.linear().transpose() * g.closing_F;
      double chord = 0.0;
      for (const double side : {-1.0, 1.0}) {
        double t = 0.0;
        while (t < 0.5 * gripper_.max_opening &&
               InsideOutside(sq.shape, c_S + side * t * x_S) <= 1.0) {
          t += 0.0005;
        }
        chord += t;
      }
      if (chord < open_width_) {
        held_ = true;
        width = chord;
        evaluation_ = eval::EvalResult{};
        evaluation_.success = true;
        evaluation_.width = chord;
      }
      break;
    }
  }
  set_object_width_(held_ ? width : 0.0);
  return ForwardingHal::CommandGripper(command);
}

}  // namespace sqgrasp::cli
