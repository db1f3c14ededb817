// The pick-and-place state machine (see pick.hpp).
#include "sqgrasp/robot/pick.hpp"

#include <chrono>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>

#include "sqgrasp/robot/ik.hpp"

namespace sqgrasp::robot {

const char* ToString(PickState s) {
  switch (s) {
    case PickState::kIdle:
      return "idle";
    case PickState::kStartup:
      return "startup";
    case PickState::kPerceive:
      return "perceive";
    case PickState::kChoose:
      return "choose";
    case PickState::kToPregrasp:
      return "to_pregrasp";
    case PickState::kApproach:
      return "approach";
    case PickState::kClose:
      return "close";
    case PickState::kCheck:
      return "check";
    case PickState::kRetreat:
      return "retreat";
    case PickState::kLift:
      return "lift";
    case PickState::kToPlace:
      return "to_place";
    case PickState::kOpen:
      return "open";
    case PickState::kHome:
      return "home";
    case PickState::kPlaced:
      return "placed";
    case PickState::kNotPlaced:
      return "not_placed";
    case PickState::kSafeStopped:
      return "safe_stopped";
  }
  return "?";
}

Status PickOptions::Validate() const {
  if (max_attempts < 1)
    return Status::Error(StatusCode::kInvalidArgument, "pick: max_attempts < 1");
  if (!(grip_force > 0.0))
    return Status::Error(StatusCode::kInvalidArgument, "pick: grip_force <= 0");
  if (!(lift_height >= 0.0) || !(missed_opening >= 0.0) || !(width_tolerance >= 0.0) ||
      !(settle_tolerance > 0.0) || !(motion_timeout_margin > 0.0) || !(gripper_timeout > 0.0) ||
      !(hal_timeout > 0.0)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "pick: heights, tolerances and timeouts must be positive");
  }
  return Status::Ok();
}

PickSequence::PickSequence(const ArmModel& arm, const GripperOptions& gripper,
                           const MotionOptions& motion, const PickOptions& options, double period_s)
    : planner_(arm, gripper, motion, period_s),
      gripper_(gripper),
      options_(options),
      period_s_(period_s),
      to_pregrasp_(motion.max_points),
      approach_(motion.max_points),
      lift_(motion.max_points),
      to_place_(motion.max_points),
      scratch_(motion.max_points) {
  for (int j = 0; j < kArmJoints; ++j) {
    home_[j] = options.home_joints[j];
    place_[j] = options.place_joints[j];
  }
}

JointVector PickSequence::Actual() const {
  hal::JointStates js;
  hal_->ReadJointStates(&js);
  JointVector q = JointVector::Zero();
  for (int j = 0; j < kArmJoints && j < js.count; ++j) q[j] = js.position[j];
  return q;
}

void PickSequence::Enter(PickState s, std::int64_t now_us, const char* format, ...) {
  state_ = s;
  entered_us_ = now_us;
  const double timeout = s == PickState::kStartup ? options_.hal_timeout : options_.gripper_timeout;
  deadline_us_ = now_us + static_cast<std::int64_t>(timeout * 1e6);
  PickEvent e;
  e.state = s;
  e.time_us = now_us;
  e.candidate = candidate_;
  if (candidate_ >= 0) {
    e.object = request_.candidates[candidate_].object;
    e.grasp = request_.candidates[candidate_].grasp;
  }
  e.joints = Actual();
  va_list args;
  va_start(args, format);
  std::vsnprintf(e.detail, sizeof(e.detail), format, args);
  va_end(args);
  if (s == PickState::kPlaced || s == PickState::kNotPlaced || s == PickState::kSafeStopped) {
    summary_.final_state = s;
    std::snprintf(summary_.reason, sizeof(summary_.reason), "%s", e.detail);
  }
  if (observer_ != nullptr) observer_->OnState(e);
}

Status PickSequence::Start(const PickRequest& request, hal::ArmGripperHal* hal,
                           PickObserver* observer, std::int64_t now_us) {
  if (hal == nullptr || hal->joint_count() != kArmJoints) {
    return Status::Error(StatusCode::kInvalidArgument, "pick: the HAL must drive %d joints",
                         kArmJoints);
  }
  if (request.count < 0 || request.count > kMaxPickCandidates) {
    return Status::Error(StatusCode::kInvalidArgument, "pick: %d candidates", request.count);
  }
  request_ = request;
  hal_ = hal;
  observer_ = observer;
  summary_ = PickSummary{};
  candidate_ = -1;
  next_candidate_ = 0;
  stop_requested_ = false;
  gripper_sent_ = false;
  targets_.count = kArmJoints;
  Enter(PickState::kStartup, now_us, "HAL %s", hal::ToString(hal->state()));
  return Status::Ok();
}

void PickSequence::Stop(const char* why) {
  stop_requested_ = true;
  std::snprintf(stop_reason_, sizeof(stop_reason_), "%s", why);
}

void PickSequence::SafeStop(std::int64_t now_us, const char* why) {
  const hal::HalState hs = hal_->state();
  if (hs == hal::HalState::kActive || hs == hal::HalState::kActivating) {
    hal_->QuickStop(now_us).IgnoreError();
  }
  hal::GripperState gs;
  hal_->ReadGripperState(&gs);
  summary_.faulted = hs == hal::HalState::kFault;
  Enter(PickState::kSafeStopped, now_us, "%s; quick stop, drives disabled onto their brakes%s", why,
        gs.contact ? ", the held object kept" : "");
}

void PickSequence::StartTrajectory(Trajectory* t, std::int64_t now_us) {
  active_ = t;
  stream_index_ = 0;
  deadline_us_ = now_us + static_cast<std::int64_t>(
                              (t->size() * period_s_ + options_.motion_timeout_margin) * 1e6);
}

bool PickSequence::Stream(std::int64_t now_us) {
  (void)now_us;
  if (stream_index_ < active_->size()) {
    const JointVector& q = (*active_)[stream_index_++];
    // Last line of defence: nothing outside the limits or the box reaches a drive.
    const ArmModel& arm = planner_.arm();
    if (!arm.WithinLimits(q) || !arm.InSafetyBox(GripperPose(arm, q).translation())) {
      SafeStop(now_us, "a planned target left the joint limits or the safety box");
      return false;
    }
    for (int j = 0; j < kArmJoints; ++j) targets_.position[j] = q[j];
    if (const Status s = hal_->SetJointTargets(targets_); !s.ok()) {
      char why[200];
      std::snprintf(why, sizeof(why), "HAL refused a joint target: %.160s", s.reason());
      SafeStop(now_us, why);
    }
    return false;
  }
  if (active_->size() == 0) return true;
  return (Actual() - active_->back()).cwiseAbs().maxCoeff() <= options_.settle_tolerance;
}

namespace {

int Classify(const Status& s) {
  const char* r = s.reason();
  if (std::strstr(r, "IK") != nullptr || std::strstr(r, "reach") != nullptr) return 0;
  if (std::strstr(r, "limit") != nullptr || std::strstr(r, "jumps") != nullptr ||
      std::strstr(r, "periods") != nullptr) {
    return 2;
  }
  return 1;
}

}  // namespace

bool PickSequence::ChooseNext(std::int64_t now_us) {
  const JointVector start = Actual();
  while (next_candidate_ < request_.count) {
    const int c = next_candidate_++;
    const auto t0 = std::chrono::steady_clock::now();
    const PickCandidate& pc = request_.candidates[c];
    const Grasp& g = pc.grasp_B;
    const RigidTransform X_grasp = GraspFrame(g.position_F, g.approach_F, g.closing_F);
    RigidTransform X_pre = X_grasp;
    X_pre.translation() = g.pregrasp_F;
    CollisionScene scene = request_.scene;
    // Every IK branch of the pregrasp, nearest first: the nearest may sweep the arm low.
    std::array<JointVector, kMaxIkBranches> pre;
    const int branches = SolveAllWithinLimits(planner_.arm(), X_pre, start, &pre);
    Status s =
        Status::Error(StatusCode::kNotFound, "ik: no IK solution of the pregrasp within limits");
    for (int b = 0; b < branches; ++b) {
      scene.ignore = -1;
      s = planner_.PlanJointMove(start, pre[b], scene, g.opening, &to_pregrasp_);
      scene.ignore = pc.object;
      if (s.ok()) s = planner_.PlanLine(pre[b], X_grasp, scene, g.opening, &approach_);
      if (s.ok()) break;
    }
    scene.ignore = pc.object;
    if (s.ok()) {
      RigidTransform X_lift = X_grasp;
      X_lift.translation() += options_.lift_height * request_.up_B;
      s = planner_.PlanLine(approach_.back(), X_lift, scene, g.width, &lift_);
    }
    if (s.ok()) {
      const JointVector from = lift_.size() > 0 ? lift_.back() : approach_.back();
      s = planner_.PlanJointMove(from, place_, scene, g.width, &to_place_);
    }
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    summary_.planning_ms_total += ms;
    if (ms > summary_.planning_ms_max) summary_.planning_ms_max = ms;
    if (s.ok()) {
      candidate_ = c;
      ++summary_.attempts;
      Enter(PickState::kToPregrasp, now_us,
            "candidate %d (object %d, grasp %d) planned in %.2f ms: %d + %d + %d + %d periods", c,
            pc.object, pc.grasp, ms, to_pregrasp_.size(), approach_.size(), lift_.size(),
            to_place_.size());
      return true;
    }
    const int kind = Classify(s);
    summary_.failed_ik += kind == 0;
    summary_.failed_collision += kind == 1;
    summary_.failed_limits += kind == 2;
    if (observer_ != nullptr) {
      PickEvent e;
      e.state = PickState::kChoose;
      e.time_us = now_us;
      e.candidate = c;
      e.object = pc.object;
      e.grasp = pc.grasp;
      e.joints = start;
      std::snprintf(e.detail, sizeof(e.detail), "candidate %d rejected: %.160s", c, s.reason());
      observer_->OnState(e);
    }
  }
  return false;
}

bool PickSequence::Step(std::int64_t now_us) {
  if (state_ == PickState::kIdle || state_ == PickState::kPlaced ||
      state_ == PickState::kNotPlaced || state_ == PickState::kSafeStopped) {
    return false;
  }
  if (stop_requested_) {
    SafeStop(now_us, stop_reason_);
    return false;
  }
  if (hal_->state() == hal::HalState::kFault) {
    hal::Fault faults[hal::ArmGripperHal::kMaxFaults];
    const int n = hal_->ReadFaults(faults, hal::ArmGripperHal::kMaxFaults);
    char why[200] = "HAL fault";
    if (n > 0) {
      summary_.fault = faults[0].kind;
      std::snprintf(why, sizeof(why), "HAL fault %s on node %d: %s", hal::ToString(faults[0].kind),
                    faults[0].node, faults[0].text);
    }
    SafeStop(now_us, why);
    return false;
  }
  if (TimedOut(now_us)) {
    char why[120];
    std::snprintf(why, sizeof(why), "timeout in state %s after %.2f s", ToString(state_),
                  (now_us - entered_us_) * 1e-6);
    SafeStop(now_us, why);
    return false;
  }
  hal::GripperState gs;
  hal_->ReadGripperState(&gs);
  const Grasp* g = candidate_ >= 0 ? &request_.candidates[candidate_].grasp_B : nullptr;
  switch (state_) {
    case PickState::kStartup: {
      const hal::HalState hs = hal_->state();
      if (hal_->transition_pending()) break;
      if (hs == hal::HalState::kUnconfigured) {
        hal_->Configure(now_us).IgnoreError();
      } else if (hs == hal::HalState::kInactive) {
        if (hal_->joint_mode() != hal::JointMode::kCyclicPosition) {
          hal_->SetJointMode(hal::JointMode::kCyclicPosition, now_us).IgnoreError();
        } else {
          hal_->Activate(now_us).IgnoreError();
        }
      } else if (hs == hal::HalState::kActive) {
        const JointVector q = Actual();
        Status s =
            planner_.PlanJointMove(q, home_, request_.scene, gripper_.max_opening, &scratch_);
        if (!s.ok()) {
          char why[200];
          std::snprintf(why, sizeof(why), "cannot park the arm at home: %.150s", s.reason());
          SafeStop(now_us, why);
          break;
        }
        Enter(PickState::kPerceive, now_us, "%d grasp candidates; parking at home (%d periods)",
              request_.count, scratch_.size());
        StartTrajectory(&scratch_, now_us);
      }
      break;
    }
    case PickState::kPerceive:
      if (Stream(now_us) && state_ == PickState::kPerceive) {
        Enter(PickState::kChoose, now_us, "%d candidates in rank order", request_.count);
      }
      break;
    case PickState::kChoose:
      if (summary_.attempts >= options_.max_attempts || !ChooseNext(now_us)) {
        Enter(PickState::kNotPlaced, now_us,
              "nothing placed: %d candidates, %d failed IK, %d collision, %d limits; %d attempts, "
              "%d missed",
              request_.count, summary_.failed_ik, summary_.failed_collision, summary_.failed_limits,
              summary_.attempts, summary_.missed);
        break;
      }
      // Open to the chosen grasp's opening on the way to its pregrasp.
      hal_->CommandGripper(
              {request_.candidates[candidate_].grasp_B.opening, options_.grip_force, false})
          .IgnoreError();
      StartTrajectory(&to_pregrasp_, now_us);
      break;
    case PickState::kToPregrasp:
      if (Stream(now_us) && state_ == PickState::kToPregrasp) {
        Enter(PickState::kApproach, now_us, "straight line %.3f m", gripper_.pregrasp_distance);
        StartTrajectory(&approach_, now_us);
      }
      break;
    case PickState::kApproach:
      if (Stream(now_us) && state_ == PickState::kApproach) {
        Enter(PickState::kClose, now_us, "closing with %.0f N", options_.grip_force);
        hal_->CommandGripper({0.0, options_.grip_force, true}).IgnoreError();
      }
      break;
    case PickState::kClose:
      if (gs.contact || gs.reached) {
        Enter(PickState::kCheck, now_us, "gripper at %.1f mm, object %.1f mm wide",
              1e3 * gs.opening, 1e3 * g->width);
      }
      break;
    case PickState::kCheck: {
      const bool missed = gs.opening < options_.missed_opening;
      const bool loose = gs.opening > g->width + options_.width_tolerance;
      if (!missed && !loose) {
        Enter(PickState::kLift, now_us, "held at %.1f mm; lifting %.3f m", 1e3 * gs.opening,
              options_.lift_height);
        StartTrajectory(&lift_, now_us);
        break;
      }
      ++summary_.missed;
      hal_->ResetFaults(now_us).IgnoreError();  // the gripper's "closed on nothing"
      hal_->CommandGripper({g->opening, options_.grip_force, false}).IgnoreError();
      const RigidTransform X_grasp = GraspFrame(g->position_F, g->approach_F, g->closing_F);
      RigidTransform X_pre = X_grasp;
      X_pre.translation() = g->pregrasp_F;
      CollisionScene scene = request_.scene;
      scene.ignore = request_.candidates[candidate_].object;
      if (!planner_.PlanLine(Actual(), X_pre, scene, g->opening, &scratch_).ok()) {
        SafeStop(now_us, "missed grasp and no path back to the pregrasp");
        break;
      }
      Enter(PickState::kRetreat, now_us, "%s at %.1f mm (attempt %d of %d); retreating",
            missed ? "missed" : "not held", 1e3 * gs.opening, summary_.attempts,
            options_.max_attempts);
      StartTrajectory(&scratch_, now_us);
      break;
    }
    case PickState::kRetreat:
      if (Stream(now_us) && state_ == PickState::kRetreat) {
        Enter(PickState::kChoose, now_us, "next candidate");
      }
      break;
    case PickState::kLift:
      if (Stream(now_us) && state_ == PickState::kLift) {
        Enter(PickState::kToPlace, now_us, "joint move to the place pose");
        StartTrajectory(&to_place_, now_us);
      }
      break;
    case PickState::kToPlace:
      if (Stream(now_us) && state_ == PickState::kToPlace) {
        Enter(PickState::kOpen, now_us, "releasing");
        hal_->CommandGripper({g->opening, options_.grip_force, false}).IgnoreError();
      }
      break;
    case PickState::kOpen:
      if (gs.reached) {
        if (!planner_
                 .PlanJointMove(Actual(), home_, request_.scene, gripper_.max_opening, &scratch_)
                 .ok()) {
          SafeStop(now_us, "no path home from the place pose");
          break;
        }
        Enter(PickState::kHome, now_us, "returning home (%d periods)", scratch_.size());
        StartTrajectory(&scratch_, now_us);
      }
      break;
    case PickState::kHome:
      if (Stream(now_us) && state_ == PickState::kHome) {
        Enter(PickState::kPlaced, now_us, "placed after %d attempts (%d missed)", summary_.attempts,
              summary_.missed);
      }
      break;
    default:
      break;
  }
  return state_ != PickState::kPlaced && state_ != PickState::kNotPlaced &&
         state_ != PickState::kSafeStopped;
}

}  // namespace sqgrasp::robot
