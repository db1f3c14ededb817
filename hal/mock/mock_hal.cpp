// The mock HAL (see mock_hal.hpp).
#include "mock/mock_hal.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace sqgrasp::hal {

MockHal::MockHal(const HalConfig& config, bool instant, std::size_t record_capacity,
                 std::int64_t transition_us)
    : config_(config), instant_(instant), transition_us_(transition_us), records_(record_capacity) {
  joints_.count = config.joints.count;
  targets_.count = config.joints.count;
  for (int j = 0; j < config.joints.count; ++j) {
    const double mid = 0.5 * (config.joints.position_min[j] + config.joints.position_max[j]);
    joints_.position[j] = targets_.position[j] = mid;
  }
  gripper_.present = config.gripper.node_id != 0;
  gripper_.opening = config.gripper.max_opening;
}

void MockHal::Log(CommandKind kind, bool accepted, const JointTargets* j, const GripperCommand* g) {
  Record r;
  r.kind = kind;
  r.time_us = now_us_;
  r.accepted = accepted;
  if (j != nullptr) r.joints = *j;
  if (g != nullptr) r.gripper = *g;
  r.mode = mode_;
  if (records_.size() == records_.capacity()) {
    Record dropped;
    records_.Pop(&dropped);  // keep the newest
  }
  records_.Push(r);
}

int MockHal::CountOf(CommandKind kind) const {
  int n = 0;
  for (std::size_t i = 0; i < records_.size(); ++i) n += records_[i].kind == kind;
  return n;
}

int MockHal::ReadFaults(Fault* out, int capacity) const {
  for (int i = 0; i < fault_count_ && i < capacity; ++i) out[i] = faults_[i];
  return fault_count_;
}

void MockHal::AddFault(int node, FaultKind kind, const char* text) {
  if (fault_count_ == kMaxFaults) return;
  Fault& f = faults_[fault_count_++];
  f.node = node;
  f.kind = kind;
  f.time_us = now_us_;
  std::snprintf(f.text, sizeof(f.text), "%s", text);
}

void MockHal::InjectFault(int node, FaultKind kind, const char* text) {
  AddFault(node, kind, text);
  state_ = pending_ = HalState::kFault;
  for (int j = 0; j < joints_.count; ++j) {
    joints_.enabled[j] = false;
    joints_.velocity[j] = 0.0;
    targets_.position[j] = joints_.position[j];  // stopped where it was
  }
  gripper_.enabled = false;
  gripper_.moving = false;
}

Status MockHal::Busy(const char* what) const {
  return Status::Error(StatusCode::kInvalidArgument, "cannot %s while %s", what, ToString(state_));
}

void MockHal::Begin(HalState via, HalState to, std::int64_t now_us) {
  state_ = via;
  pending_ = to;
  pending_at_us_ = now_us + transition_us_;
}

Status MockHal::Transition(CommandKind kind, HalState from_ok, HalState via, HalState to,
                           std::int64_t now_us, const char* what) {
  const bool ok = state_ == from_ok;
  const Status s = ok ? Status::Ok() : Busy(what);
  if (ok) Begin(via, to, now_us);
  Log(kind, ok, nullptr, nullptr);
  return s;
}

Status MockHal::Configure(std::int64_t now_us) {
  return Transition(CommandKind::kConfigure, HalState::kUnconfigured, HalState::kConfiguring,
                    HalState::kInactive, now_us, "configure");
}

Status MockHal::Activate(std::int64_t now_us) {
  return Transition(CommandKind::kActivate, HalState::kInactive, HalState::kActivating,
                    HalState::kActive, now_us, "activate");
}

Status MockHal::Deactivate(std::int64_t now_us) {
  return Transition(CommandKind::kDeactivate, HalState::kActive, HalState::kDeactivating,
                    HalState::kInactive, now_us, "deactivate");
}

Status MockHal::QuickStop(std::int64_t now_us) {
  const bool ok = state_ != HalState::kUnconfigured && state_ != HalState::kConfiguring;
  const Status s = ok ? Status::Ok() : Busy("quick stop");
  if (ok && state_ != HalState::kFault) {
    Begin(HalState::kDeactivating, HalState::kInactive, now_us);
    for (int j = 0; j < joints_.count; ++j) targets_.position[j] = joints_.position[j];
  }
  Log(CommandKind::kQuickStop, ok, nullptr, nullptr);
  return s;
}

Status MockHal::ResetFaults(std::int64_t now_us) {
  fault_count_ = 0;
  if (state_ == HalState::kFault) Begin(HalState::kDeactivating, HalState::kInactive, now_us);
  Log(CommandKind::kResetFaults, true, nullptr, nullptr);
  return Status::Ok();
}

Status MockHal::Shutdown(std::int64_t now_us) {
  (void)now_us;
  state_ = pending_ = HalState::kUnconfigured;
  for (int j = 0; j < joints_.count; ++j) joints_.enabled[j] = false;
  gripper_.enabled = false;
  Log(CommandKind::kShutdown, true, nullptr, nullptr);
  return Status::Ok();
}

Status MockHal::SetJointMode(JointMode mode, std::int64_t now_us) {
  (void)now_us;
  const bool ok = state_ == HalState::kInactive || state_ == HalState::kActive;
  const Status s = ok ? Status::Ok() : Busy("change mode");
  if (ok) mode_ = mode;
  Log(CommandKind::kSetJointMode, ok, nullptr, nullptr);
  return s;
}

Status MockHal::SetJointTargets(const JointTargets& targets) {
  Status s;
  if (fail_joint_targets_ > 0) {
    --fail_joint_targets_;
    s = Status::Error(StatusCode::kFault, "injected failure of SetJointTargets");
  } else if (state_ != HalState::kActive) {
    s = Busy("move joints");
  } else if (targets.count != joints_.count) {
    s = Status::Error(StatusCode::kInvalidArgument, "%d joint targets for %d joints", targets.count,
                      joints_.count);
  } else {
    for (int j = 0; j < targets.count && s.ok(); ++j) {
      const double q = targets.position[j];
      if (!std::isfinite(q) || q < config_.joints.position_min[j] ||
          q > config_.joints.position_max[j]) {
        s = Status::Error(StatusCode::kInvalidArgument,
                          "joint %d target %.4f rad outside [%.4f, %.4f]", j + 1, q,
                          config_.joints.position_min[j], config_.joints.position_max[j]);
      }
    }
  }
  if (s.ok()) targets_ = targets;
  Log(CommandKind::kJointTargets, s.ok(), &targets, nullptr);
  return s;
}

Status MockHal::CommandGripper(const GripperCommand& command) {
  const HalGripperLimits& g = config_.gripper;
  Status s;
  if (!gripper_.present) {
    s = Status::Error(StatusCode::kInvalidArgument, "no gripper configured");
  } else if (state_ != HalState::kActive) {
    s = Busy("command the gripper");
  } else if (!(command.opening >= 0.0 && command.opening <= g.max_opening)) {
    s = Status::Error(StatusCode::kInvalidArgument, "gripper opening %.4f m outside [0, %.4f]",
                      command.opening, g.max_opening);
  } else if (!(command.force >= g.min_force && command.force <= g.max_force)) {
    s = Status::Error(StatusCode::kInvalidArgument, "gripper force %.1f N outside [%.1f, %.1f]",
                      command.force, g.min_force, g.max_force);
  }
  if (s.ok()) {
    gripper_command_ = command;
    gripper_commanded_ = true;
    gripper_.reached = gripper_.contact = false;
  }
  Log(CommandKind::kGripper, s.ok(), nullptr, &command);
  return s;
}

Status MockHal::Update(std::int64_t now_us) {
  const double dt = std::max<std::int64_t>(0, now_us - now_us_) * 1e-6;
  now_us_ = now_us;
  if (pending_ != state_ && now_us >= pending_at_us_) state_ = pending_;
  const bool active = state_ == HalState::kActive;
  for (int j = 0; j < joints_.count; ++j) {
    joints_.enabled[j] = active;
    const double err = targets_.position[j] - joints_.position[j];
    double step = err;
    if (!active) step = 0.0;
    if (!instant_) {
      const double vmax = config_.joints.max_velocity[j];
      step = std::clamp(step, -vmax * dt, vmax * dt);
    }
    joints_.position[j] += step;
    joints_.velocity[j] = dt > 0 ? step / dt : 0.0;
    joints_.target_reached[j] = std::abs(targets_.position[j] - joints_.position[j]) < 1e-9;
  }
  joints_.stamp_us = now_us;
  gripper_.enabled = active && gripper_.present;
  gripper_.stamp_us = now_us;
  if (active && gripper_commanded_) {
    const double goal = gripper_command_.opening;
    const bool blocked =
        object_width_ > 0.0 && goal < object_width_ && gripper_.opening >= object_width_;
    const double stop = blocked ? object_width_ : goal;
    double step = stop - gripper_.opening;
    if (!instant_) {
      const double v = config_.gripper.speed;
      step = std::clamp(step, -v * dt, v * dt);
    }
    gripper_.opening += step;
    const bool arrived = std::abs(stop - gripper_.opening) < 1e-9;
    gripper_.contact = blocked && arrived;
    gripper_.reached = !blocked && arrived;
    gripper_.moving = !arrived;
    gripper_.force = gripper_.contact ? gripper_command_.force : 0.0;
    if (gripper_.reached && gripper_command_.expect_contact) {
      gripper_commanded_ = false;
      char text[120];
      std::snprintf(text, sizeof(text),
                    "gripper: closed to %.1f mm without touching anything (a grasp expected "
                    "contact)",
                    1000.0 * gripper_.opening);
      AddFault(config_.gripper.node_id, FaultKind::kNoObject, text);
    }
  }
  if (state_ == HalState::kFault && fault_count_ > 0) {
    return Status::Error(StatusCode::kFault, "%s", faults_[0].text);
  }
  return Status::Ok();
}

}  // namespace sqgrasp::hal
