// The CANopen master (see canopen_hal.hpp for the sequence it runs).
#include "canopen/canopen_hal.hpp"

#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstring>

namespace sqgrasp::hal {
namespace {

using cia402::State;

constexpr int kMaxFramesPerUpdate = 512;
constexpr std::int64_t kBootRetryUs = 500000;

bool IsEnabled(State s) { return s == State::kOperationEnabled; }
bool IsPoweredDown(State s) {
  return s == State::kSwitchOnDisabled || s == State::kReadyToSwitchOn || s == State::kSwitchedOn ||
         s == State::kNotReadyToSwitchOn;
}
bool IsDownOrFault(State s) { return IsPoweredDown(s) || s == State::kFault; }
// Where a normal shutdown ends: no power stage, the brakes holding.
bool IsDisabledOrFault(State s) {
  return s == State::kSwitchOnDisabled || s == State::kNotReadyToSwitchOn || s == State::kFault;
}

std::int32_t ToCounts(double value, double counts_per_unit) {
  return static_cast<std::int32_t>(std::lround(value * counts_per_unit));
}

void NodeName(int joint, bool gripper, int id, char* out, std::size_t n) {
  if (gripper) {
    std::snprintf(out, n, "node %d (gripper)", id);
  } else {
    std::snprintf(out, n, "node %d (joint %d)", id, joint + 1);
  }
}

}  // namespace

const char* ToString(HalState s) {
  switch (s) {
    case HalState::kUnconfigured:
      return "unconfigured";
    case HalState::kConfiguring:
      return "configuring";
    case HalState::kInactive:
      return "inactive";
    case HalState::kActivating:
      return "activating";
    case HalState::kActive:
      return "active";
    case HalState::kDeactivating:
      return "deactivating";
    case HalState::kFault:
      return "fault";
  }
  return "unknown";
}

const char* ToString(FaultKind k) {
  switch (k) {
    case FaultKind::kBus:
      return "bus";
    case FaultKind::kBoot:
      return "boot";
    case FaultKind::kSdo:
      return "sdo";
    case FaultKind::kHeartbeatLost:
      return "heartbeat_lost";
    case FaultKind::kEmergency:
      return "emergency";
    case FaultKind::kDriveFault:
      return "drive_fault";
    case FaultKind::kStateTimeout:
      return "state_timeout";
    case FaultKind::kLimit:
      return "limit";
    case FaultKind::kNoObject:
      return "no_object";
    case FaultKind::kInjected:
      return "injected";
  }
  return "unknown";
}

const char* CanopenHal::ToString(NodePhase p) {
  switch (p) {
    case NodePhase::kOff:
      return "off";
    case NodePhase::kBooting:
      return "booting";
    case NodePhase::kScript:
      return "configuring";
    case NodePhase::kStarting:
      return "starting";
    case NodePhase::kReady:
      return "operational";
    case NodePhase::kLost:
      return "lost";
    case NodePhase::kFailed:
      return "failed";
  }
  return "unknown";
}

CanopenHal::CanopenHal(const HalConfig& config, CanTransport* bus) : config_(config), bus_(bus) {
  joint_count_ = config.joints.count < kMaxJoints ? config.joints.count : kMaxJoints;
  for (int j = 0; j < joint_count_; ++j) {
    Node& n = nodes_[node_count_++];
    n.id = config.joints.node_ids[j];
    n.joint = j;
    n.counts_per_unit = config.joints.counts_per_rad[j];
    n.sdo.Bind(bus, n.id);
  }
  if (config.gripper.node_id != 0) {
    Node& n = nodes_[node_count_++];
    n.id = config.gripper.node_id;
    n.gripper = true;
    n.counts_per_unit = config.gripper.counts_per_m;
    n.sdo.Bind(bus, n.id);
    gripper_ = &n;
  }
}

CanopenHal::Node* CanopenHal::NodeById(int id) {
  for (int i = 0; i < node_count_; ++i) {
    if (nodes_[i].id == id) return &nodes_[i];
  }
  return nullptr;
}

CanopenHal::NodeView CanopenHal::node(int i) const {
  const Node& n = nodes_[i];
  NodeView v;
  v.node_id = n.id;
  v.gripper = n.gripper;
  v.phase = n.phase;
  v.nmt_state = n.nmt_state;
  v.drive_state = cia402::DecodeStatusword(n.statusword);
  v.statusword = n.statusword;
  v.device_type = n.device_type;
  v.mode_display = n.mode_display;
  v.steps_done = n.step_pos;
  return v;
}

// ---- faults: the one way into the safe state, and the one way out of communication ----

bool CanopenHal::RecordFaultV(int node, FaultKind kind, std::uint16_t code, const char* format,
                              va_list args) {
  const Node* n = NodeById(node);
  Fault* slot = nullptr;
  // An EMCY explains a drive fault seen a moment earlier in the statusword: replace the
  // vaguer entry rather than list the same event twice.
  if (kind == FaultKind::kEmergency && n != nullptr && n->faulted) {
    for (int i = 0; i < fault_count_; ++i) {
      if (faults_[i].node == node && faults_[i].kind == FaultKind::kDriveFault) slot = &faults_[i];
    }
  }
  if (slot == nullptr) {
    if (fault_count_ == kMaxFaults) return false;  // the first faults are the causes; keep those
    slot = &faults_[fault_count_++];
  }
  slot->node = node;
  slot->kind = kind;
  slot->emcy_code = code;
  slot->time_us = now_us_;
  std::vsnprintf(slot->text, sizeof(slot->text), format, args);
  return true;
}

void CanopenHal::RecordFault(int node, FaultKind kind, std::uint16_t code, const char* format,
                             ...) {
  va_list args;
  va_start(args, format);
  (void)RecordFaultV(node, kind, code, format, args);
  va_end(args);
}

int CanopenHal::ReadFaults(Fault* out, int capacity) const {
  for (int i = 0; i < fault_count_ && i < capacity; ++i) out[i] = faults_[i];
  return fault_count_;
}

void CanopenHal::TripV(Node* node, NodeLoss loss, FaultKind kind, std::uint16_t code,
                       const char* format, va_list args) {
  if (RecordFaultV(node != nullptr ? node->id : 0, kind, code, format, args) && node != nullptr) {
    node->faulted = true;
  }
  EnterSafeState(node, loss);
}

void CanopenHal::Trip(Node* node, NodeLoss loss, FaultKind kind, std::uint16_t code,
                      const char* format, ...) {
  va_list args;
  va_start(args, format);
  TripV(node, loss, kind, code, format, args);
  va_end(args);
}

void CanopenHal::EnterSafeState(Node* node, NodeLoss loss) {
  if (node != nullptr && loss == NodeLoss::kLost) node->phase = NodePhase::kLost;
  if (node != nullptr && loss == NodeLoss::kFailed) node->phase = NodePhase::kFailed;
  if (state_ == HalState::kFault) return;
  // Stop every drive on its quick-stop ramp; a faulted drive is already stopping itself.
  SetGoalAll(cia402::Goal::kQuickStop);
  mode_change_ = false;
  shutting_down_ = false;
  state_ = HalState::kFault;
  stop_confirmed_ = false;
  stop_deadline_us_ = now_us_ + config_.state_timeout_ms * 1000LL;
}

void CanopenHal::TransportFailed(const char* format, ...) {
  // A broken transport fails every call: the first failure is reported, every one trips.
  if (bus_fault_reported_) {
    EnterSafeState(nullptr, NodeLoss::kNone);
    return;
  }
  bus_fault_reported_ = true;
  va_list args;
  va_start(args, format);
  TripV(nullptr, NodeLoss::kNone, FaultKind::kBus, 0, format, args);
  va_end(args);
}

void CanopenHal::DropCommunication(bool stop_nodes) {
  if (stop_nodes) Send(canopen::MakeNmt(canopen::kNmtStop, 0));
  communicating_ = false;
  shutting_down_ = false;
}

void CanopenHal::ReleaseNodes(bool abandon_transfers) {
  for (int i = 0; i < node_count_; ++i) {
    if (abandon_transfers) nodes_[i].sdo.Cancel();
    nodes_[i].phase = NodePhase::kOff;
  }
  state_ = HalState::kUnconfigured;
}

void CanopenHal::Send(const CanFrame& f) {
  const CanResult r = bus_->Send(f);
  if (r == CanResult::kOk || r == CanResult::kWouldBlock) return;
  TransportFailed("CAN send on %s failed: %s%s%s", bus_->name(), hal::ToString(r),
                  bus_->last_error()[0] ? ": " : "", bus_->last_error());
}

// ---- configuration script ----

void CanopenHal::AddStep(Node& n, std::uint16_t index, std::uint8_t sub, std::uint8_t size,
                         std::uint32_t value) {
  if (n.step_count == kMaxSteps) return;
  n.steps[n.step_count++] = Step{index, sub, size, value, 0};
}

void CanopenHal::AddCheck(Node& n, std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                          std::uint32_t mask) {
  if (n.step_count == kMaxSteps) return;
  n.steps[n.step_count++] = Step{index, sub, 0, value, mask};
}

void CanopenHal::AddPdoMapping(Node& n, std::uint16_t comm, std::uint16_t map, std::uint32_t cob,
                               const std::uint32_t* entries, int count) {
  // CiA 301's remapping procedure: a PDO may only be remapped while disabled and with its
  // mapping count at zero.
  using namespace canopen;
  AddStep(n, comm, kPdoCobId, 4, cob | kPdoDisabled);
  AddStep(n, comm, kPdoTransmissionType, 1,
          static_cast<std::uint32_t>(config_.pdo.transmission_type));
  AddStep(n, map, kPdoCount, 1, 0);
  for (int i = 0; i < count; ++i) {
    AddStep(n, map, static_cast<std::uint8_t>(i + 1), 4, entries[i]);
  }
  AddStep(n, map, kPdoCount, 1, static_cast<std::uint32_t>(count));
  AddStep(n, comm, kPdoCobId, 4, cob);
}

void CanopenHal::BuildConfigScript(Node& n) {
  using namespace cia402;
  using canopen::PdoEntry;
  n.step_count = 0;
  n.step_pos = 0;
  n.step_started = false;
  AddCheck(n, canopen::kDeviceType, 0, kDeviceProfile, canopen::kDeviceProfileMask);
  AddStep(n, canopen::kProducerHeartbeatTime, 0, 2,
          static_cast<std::uint32_t>(config_.heartbeat_producer_ms));
  AddStep(n, canopen::kConsumerHeartbeatTime, 1, 4,
          canopen::ConsumerHeartbeat(config_.master_node_id, config_.heartbeat_consumer_ms));
  // Losing the master (NMT stop, its heartbeat gone) quick-stops the drive itself.
  AddStep(n, kAbortConnectionOption, 0, 2, kAbortQuickStop);
  const std::uint32_t id = static_cast<std::uint32_t>(n.id);
  const int r = config_.pdo.command_rpdo - 1;
  const std::uint32_t rpdo[3] = {PdoEntry(kControlword, 0, 16), PdoEntry(kTargetPosition, 0, 32),
                                 PdoEntry(kMaxTorque, 0, 16)};
  AddPdoMapping(n, canopen::RpdoCommunication(r), canopen::RpdoMapping(r), canopen::kRpdo[r] + id,
                rpdo, n.gripper ? 3 : 2);
  const int t = config_.pdo.feedback_tpdo - 1;
  const std::uint32_t tpdo[2] = {PdoEntry(kStatusword, 0, 16), PdoEntry(kPositionActual, 0, 32)};
  // TPDOs: bit 30 set, no remote request (the master never sends one).
  AddPdoMapping(n, canopen::TpdoCommunication(t), canopen::TpdoMapping(t),
                canopen::kPdoNoRtr | (canopen::kTpdo[t] + id), tpdo, 2);
  if (config_.pdo.velocity_torque_tpdo != 0) {
    const int v = config_.pdo.velocity_torque_tpdo - 1;
    const std::uint32_t vt[2] = {PdoEntry(kVelocityActual, 0, 32), PdoEntry(kTorqueActual, 0, 16)};
    AddPdoMapping(n, canopen::TpdoCommunication(v), canopen::TpdoMapping(v),
                  canopen::kPdoNoRtr | (canopen::kTpdo[v] + id), vt, 2);
  }
  const std::int8_t mode = n.gripper ? kModeProfilePosition : kModeCyclicPosition;
  AddStep(n, kModesOfOperation, 0, 1, static_cast<std::uint8_t>(mode));
  AddCheck(n, kModesDisplay, 0, static_cast<std::uint8_t>(mode), 0xFF);
  // Interpolation period: value x 10^index seconds, in 100 us units when it fits a byte.
  const int period_us = config_.sync_period_us;
  if (period_us / 100 <= 255 && period_us % 100 == 0) {
    AddStep(n, kInterpolationPeriod, kInterpolationValue, 1,
            static_cast<std::uint32_t>(period_us / 100));
    AddStep(n, kInterpolationPeriod, kInterpolationExponent, 1, static_cast<std::uint8_t>(-4));
  } else {
    AddStep(n, kInterpolationPeriod, kInterpolationValue, 1,
            static_cast<std::uint32_t>(period_us / 1000));
    AddStep(n, kInterpolationPeriod, kInterpolationExponent, 1, static_cast<std::uint8_t>(-3));
  }
  double lo = 0.0, hi = 0.0, vel = 0.0, acc = 0.0, window = 0.0;
  if (n.gripper) {
    hi = config_.gripper.max_opening;
    vel = config_.gripper.speed;
    acc = config_.gripper.acceleration;
    window = config_.gripper.max_opening;  // a gripper stopped by an object lags by design
  } else {
    lo = config_.joints.position_min[n.joint];
    hi = config_.joints.position_max[n.joint];
    vel = config_.joints.max_velocity[n.joint];
    acc = config_.joints.max_acceleration[n.joint];
    window = config_.following_tolerance;
  }
  const double c = n.counts_per_unit;
  AddStep(n, kSoftwareLimits, kMinPositionLimit, 4, static_cast<std::uint32_t>(ToCounts(lo, c)));
  AddStep(n, kSoftwareLimits, kMaxPositionLimit, 4, static_cast<std::uint32_t>(ToCounts(hi, c)));
  AddStep(n, kFollowingErrorWindow, 0, 4, static_cast<std::uint32_t>(ToCounts(window, c)));
  AddStep(n, kProfileVelocity, 0, 4, static_cast<std::uint32_t>(ToCounts(vel, c)));
  AddStep(n, kProfileAcceleration, 0, 4, static_cast<std::uint32_t>(ToCounts(acc, c)));
  AddStep(n, kProfileDeceleration, 0, 4, static_cast<std::uint32_t>(ToCounts(acc, c)));
  AddStep(n, kQuickStopDeceleration, 0, 4, static_cast<std::uint32_t>(ToCounts(2.0 * acc, c)));
  if (n.gripper) {
    AddStep(n, kMaxTorque, 0, 2, n.max_torque);
  }
}

void CanopenHal::RunScript(Node& n) {
  char name[40];
  NodeName(n.joint, n.gripper, n.id, name, sizeof(name));
  for (int guard = 0; guard < 2 && n.step_pos < n.step_count; ++guard) {
    const Step& s = n.steps[n.step_pos];
    if (!n.step_started) {
      std::uint8_t bytes[4];
      PutU32(bytes, s.value);
      const Status st =
          s.size == 0 ? n.sdo.StartUpload(s.index, s.sub, now_us_, config_.sdo_timeout_ms * 1000LL)
                      : n.sdo.StartDownload(s.index, s.sub, bytes, s.size, now_us_,
                                            config_.sdo_timeout_ms * 1000LL);
      if (!st.ok()) {
        Trip(&n, NodeLoss::kFailed, FaultKind::kSdo, 0, "%s: %s", name, st.reason());
        return;
      }
      n.step_started = true;
      return;
    }
    if (n.sdo.busy()) return;
    if (n.sdo.state() == canopen::SdoClient::State::kFailed) {
      n.step_started = false;
      Trip(&n, NodeLoss::kFailed, FaultKind::kSdo, 0, "%s: %s", name, n.sdo.error());
      return;
    }
    if (s.size == 0) {
      const std::uint32_t got = n.sdo.value_u32();
      if (s.index == canopen::kDeviceType) n.device_type = got;
      if (s.index == cia402::kModesDisplay) n.mode_display = static_cast<std::int8_t>(got);
      if ((got & s.expect_mask) != (s.value & s.expect_mask)) {
        if (s.index == canopen::kDeviceType) {
          Trip(&n, NodeLoss::kFailed, FaultKind::kSdo, 0,
               "%s: device type 0x%08X is not a CiA 402 drive (profile %u)", name, got,
               got & canopen::kDeviceProfileMask);
        } else {
          Trip(&n, NodeLoss::kFailed, FaultKind::kSdo, 0,
               "%s: 0x%04X:%02X reads 0x%X, expected 0x%X", name, s.index, s.sub,
               got & s.expect_mask, s.value & s.expect_mask);
        }
        return;
      }
    }
    ++n.step_pos;
    n.step_started = false;
  }
}

// ---- per node ----

void CanopenHal::RunNode(Node& n) {
  char name[40];
  NodeName(n.joint, n.gripper, n.id, name, sizeof(name));
  n.sdo.Update(now_us_);
  switch (n.phase) {
    case NodePhase::kOff:
    case NodePhase::kLost:
    case NodePhase::kFailed:
      return;
    case NodePhase::kBooting:
      if (now_us_ >= n.phase_deadline_us) {
        Trip(&n, NodeLoss::kFailed, FaultKind::kBoot, 0,
             "%s: no boot-up message within %d ms of NMT reset communication (is it powered and "
             "on the bus?)",
             name, config_.boot_timeout_ms);
      } else if (now_us_ >= n.retry_us) {
        n.retry_us = now_us_ + kBootRetryUs;
        Send(canopen::MakeNmt(canopen::kNmtResetCommunication, n.id));
      }
      return;
    case NodePhase::kScript:
      RunScript(n);
      if (n.phase == NodePhase::kScript && n.step_pos == n.step_count) {
        n.phase = NodePhase::kStarting;
        n.phase_deadline_us = now_us_ + config_.boot_timeout_ms * 1000LL;
        n.last_heartbeat_us = now_us_;
        n.retry_us = now_us_;
      }
      return;
    case NodePhase::kStarting:
      if (now_us_ >= n.retry_us && now_us_ < n.phase_deadline_us) {
        n.retry_us = now_us_ + kBootRetryUs;  // an NMT command is unconfirmed; repeat it
        Send(canopen::MakeNmt(canopen::kNmtStart, n.id));
      }
      if (now_us_ >= n.phase_deadline_us) {
        Trip(&n, NodeLoss::kFailed, FaultKind::kBoot, 0,
             "%s: not operational within %d ms of NMT start (heartbeat says %s)", name,
             config_.boot_timeout_ms, canopen::NmtStateName(n.nmt_state));
      }
      return;
    case NodePhase::kReady:
      if (now_us_ - n.last_heartbeat_us > config_.heartbeat_consumer_ms * 1000LL) {
        Trip(&n, NodeLoss::kLost, FaultKind::kHeartbeatLost, 0,
             "%s: heartbeat lost, silent for %lld ms (limit %d ms)", name,
             static_cast<long long>((now_us_ - n.last_heartbeat_us) / 1000),
             config_.heartbeat_consumer_ms);
        return;
      }
      if (n.step_pos < n.step_count) RunScript(n);
      CheckDrive(n);
      return;
  }
}

void CanopenHal::CheckDrive(Node& n) {
  if (!n.feedback_seen) return;
  const State s = cia402::DecodeStatusword(n.statusword);
  char name[40];
  NodeName(n.joint, n.gripper, n.id, name, sizeof(name));
  // After a fault reset the feedback shows the fault for a SYNC or two more.
  const bool resetting = n.fault_reset > 0 || now_us_ < n.reset_grace_until_us;
  if ((s == State::kFault || s == State::kFaultReactionActive) && !n.faulted && !resetting) {
    Trip(&n, NodeLoss::kNone, FaultKind::kDriveFault, 0,
         "%s: drive in CiA 402 %s (statusword 0x%04X)", name, cia402::ToString(s), n.statusword);
  }
  if (s != State::kOperationEnabled) {
    HoldPosition(n);
    n.set_point = SetPoint::kIdle;
  }
  // Profile position set-point handshake: raise bit 4, wait for the acknowledge (bit 12),
  // drop bit 4, wait for the acknowledge to clear.
  switch (n.set_point) {
    case SetPoint::kIdle:
      if (n.set_point_pending && s == State::kOperationEnabled) {
        n.set_point = SetPoint::kHigh;
        n.set_point_pending = false;
        n.command_acked = false;
      }
      break;
    case SetPoint::kHigh:
      if (n.statusword & cia402::kSwSetPointAck) {
        n.set_point = SetPoint::kLow;
        n.command_acked = true;
      }
      break;
    case SetPoint::kLow:
      if (!(n.statusword & cia402::kSwSetPointAck)) n.set_point = SetPoint::kIdle;
      break;
  }
  if (n.gripper && n.expect_contact && n.command_acked && !n.no_object_reported &&
      n.set_point != SetPoint::kHigh && s == State::kOperationEnabled &&
      (n.statusword & cia402::kSwTargetReached) && !(n.statusword & cia402::kSwInternalLimit)) {
    n.no_object_reported = true;
    RecordFault(n.id, FaultKind::kNoObject, 0,
                "%s: closed to %.1f mm without touching anything (a grasp expected contact)", name,
                1000.0 * n.position / n.counts_per_unit);
  }
}

void CanopenHal::Dispatch(const CanFrame& f) {
  if (f.is_error()) {
    const char* what = (f.id & kCanErrorBusOff)    ? "CAN controller is bus-off"
                       : (f.id & kCanErrorPassive) ? "CAN controller is error passive"
                       : (f.id & kCanErrorTxTimeout)
                           ? "CAN transmit timed out (no node acknowledges?)"
                           : nullptr;
    if (what != nullptr) {
      Trip(nullptr, NodeLoss::kNone, FaultKind::kBus, 0, "%s: %s", bus_->name(), what);
    }
    return;
  }
  if (f.flags & (CanFrame::kExtended | CanFrame::kRemote)) return;
  const std::uint32_t function = f.id & canopen::kCobFunctionMask;
  const int id = static_cast<int>(f.id & canopen::kCobNodeMask);
  Node* n = NodeById(id);
  if (n == nullptr) return;
  char name[40];
  NodeName(n->joint, n->gripper, n->id, name, sizeof(name));
  if (function == canopen::kHeartbeat) {
    if (f.dlc < 1) return;
    const std::uint8_t st = f.data[0] & canopen::kHeartbeatStateMask;
    n->nmt_state = st;
    n->last_heartbeat_us = now_us_;
    if (n->phase == NodePhase::kBooting && st == canopen::kNmtBootUp) {
      BuildConfigScript(*n);
      n->phase = NodePhase::kScript;
    } else if (n->phase == NodePhase::kStarting && st == canopen::kNmtOperational) {
      n->phase = NodePhase::kReady;
    } else if (n->phase == NodePhase::kReady && st != canopen::kNmtOperational && !shutting_down_) {
      Trip(n, NodeLoss::kLost, FaultKind::kBoot, 0, "%s: left operational (heartbeat says %s)",
           name, canopen::NmtStateName(st));
    }
    return;
  }
  if (function == canopen::kSdoTx) {
    n->sdo.OnFrame(f, now_us_);
    return;
  }
  if (function == canopen::kEmcy) {
    canopen::Emcy e;
    if (!canopen::DecodeEmcy(f, &e) || e.code == 0) return;
    Trip(n, NodeLoss::kNone, FaultKind::kEmergency, e.code,
         "%s: EMCY 0x%04X %s (error register 0x%02X)", name, e.code, canopen::EmcyText(e.code),
         e.error_register);
    return;
  }
  const std::uint32_t fb = canopen::kTpdo[config_.pdo.feedback_tpdo - 1];
  if (function == fb && f.dlc >= 6) {
    n->statusword = GetU16(f.data);
    n->position = static_cast<std::int32_t>(GetU32(f.data + 2));
    n->feedback_seen = true;
    n->feedback_us = now_us_;
    n->feedback_sync = sync_count_;
    return;
  }
  if (config_.pdo.velocity_torque_tpdo != 0 &&
      function == canopen::kTpdo[config_.pdo.velocity_torque_tpdo - 1] && f.dlc >= 6) {
    n->velocity = static_cast<std::int32_t>(GetU32(f.data));
    n->torque = static_cast<std::int16_t>(GetU16(f.data + 4));
  }
}

void CanopenHal::SendCommands() {
  const std::uint32_t rpdo = canopen::kRpdo[config_.pdo.command_rpdo - 1];
  for (int i = 0; i < node_count_; ++i) {
    Node& n = nodes_[i];
    // A node whose heartbeat was lost may still hear, and one that failed a transfer after
    // its drive had been running (a mode change) still is: both get the quick stop too.
    const bool lost_stopping = CutOffButMayHear(n) && n.goal == cia402::Goal::kQuickStop;
    if (!lost_stopping &&
        (n.phase != NodePhase::kReady || n.nmt_state != canopen::kNmtOperational)) {
      continue;
    }
    const State s = cia402::DecodeStatusword(n.statusword);
    std::uint16_t cw = cia402::ControlwordToward(s, n.goal);
    if (n.fault_reset > 0) {
      cw = n.fault_reset == 2 ? cia402::kCwDisableVoltage : cia402::kCwFaultReset;
      --n.fault_reset;
      n.reset_grace_until_us = now_us_ + 4LL * config_.sync_period_us;
    }
    const bool profile = n.gripper || joint_mode_ == JointMode::kProfilePosition;
    if (profile && n.set_point == SetPoint::kHigh) {
      cw |= cia402::kCwNewSetPoint | cia402::kCwChangeImmediately;
    }
    CanFrame f;
    f.id = rpdo + static_cast<std::uint32_t>(n.id);
    PutU16(f.data, cw);
    PutU32(f.data + 2, static_cast<std::uint32_t>(n.target));
    f.dlc = 6;
    if (n.gripper) {
      PutU16(f.data + 6, n.max_torque);
      f.dlc = 8;
    }
    n.sent_target = n.target;
    n.sent_us = now_us_;
    Send(f);
  }
}

bool CanopenHal::AllDrives(bool (*pred)(State)) const {
  for (int i = 0; i < node_count_; ++i) {
    const Node& n = nodes_[i];
    if (n.phase != NodePhase::kReady || !n.feedback_seen || !Fresh(n)) return false;
    if (!pred(cia402::DecodeStatusword(n.statusword))) return false;
  }
  return true;
}

void CanopenHal::SetGoal(Node& n, cia402::Goal goal) {
  if (n.goal != goal) n.goal_sync = sync_count_ + 1;
  n.goal = goal;
}

void CanopenHal::SetGoalAll(cia402::Goal goal) {
  for (int i = 0; i < node_count_; ++i) SetGoal(nodes_[i], goal);
}

bool CanopenHal::transition_pending() const {
  return mode_change_ || state_ == HalState::kConfiguring || state_ == HalState::kActivating ||
         state_ == HalState::kDeactivating || (state_ == HalState::kFault && !stop_confirmed_);
}

void CanopenHal::UpdateLifecycle() {
  const bool late = now_us_ >= transition_deadline_us_;
  Node* waiting = nullptr;
  for (int i = 0; i < node_count_ && waiting == nullptr; ++i) {
    const State s = cia402::DecodeStatusword(nodes_[i].statusword);
    if (state_ == HalState::kActivating && !IsEnabled(s)) waiting = &nodes_[i];
    if (state_ == HalState::kDeactivating && !IsDownOrFault(s)) waiting = &nodes_[i];
  }
  if (state_ == HalState::kFault && !stop_confirmed_) {
    // Stopped: every drive still reachable shows, in feedback sampled after the quick stop
    // command, that it is not powering its motor any more.
    bool stopped = true;
    for (int i = 0; i < node_count_; ++i) {
      const Node& n = nodes_[i];
      // A node cut off (lost, failed) is judged while its feedback still comes.
      const bool heard =
          n.phase == NodePhase::kReady ||
          (CutOffButMayHear(n) && now_us_ - n.feedback_us <= 4LL * config_.sync_period_us);
      if (!heard || !n.feedback_seen) continue;
      const State s = cia402::DecodeStatusword(n.statusword);
      if (!Fresh(n) || s == State::kOperationEnabled || s == State::kQuickStopActive ||
          s == State::kFaultReactionActive) {
        stopped = false;
      }
    }
    if (stopped || now_us_ >= stop_deadline_us_ || !communicating_) stop_confirmed_ = true;
  }
  switch (state_) {
    case HalState::kConfiguring: {
      bool all_ready = true;
      for (int i = 0; i < node_count_; ++i) all_ready &= nodes_[i].phase == NodePhase::kReady;
      if (all_ready) {
        state_ = HalState::kInactive;
        joint_mode_ = JointMode::kCyclicPosition;
      }
      return;
    }
    case HalState::kActivating:
      if (AllDrives(IsEnabled)) {
        state_ = HalState::kActive;
        return;
      }
      break;
    case HalState::kDeactivating:
      if (AllDrives(shutting_down_ ? IsDisabledOrFault : IsPoweredDown)) {
        if (shutting_down_) {
          // A transfer of a mode change still under way times out on its own.
          DropCommunication(true);
          ReleaseNodes(false);
        } else {
          state_ = HalState::kInactive;
        }
        return;
      }
      break;
    default:
      break;
  }
  if (mode_change_) {
    bool done = true;
    for (int i = 0; i < node_count_; ++i) {
      if (!nodes_[i].gripper) done &= nodes_[i].step_pos == nodes_[i].step_count;
    }
    if (done) {
      joint_mode_ = pending_mode_;
      mode_change_ = false;
      for (int i = 0; i < node_count_; ++i) {
        if (!nodes_[i].gripper) HoldPosition(nodes_[i]);
      }
    }
  }
  if ((state_ == HalState::kActivating || state_ == HalState::kDeactivating) && late) {
    if (shutting_down_) {
      // Leaving anyway: the nodes are told to stop, and their heartbeat consumers will
      // stop the drives if this process goes away.
      DropCommunication(true);
    }
    char name[40] = "a node";
    State s = State::kNotReadyToSwitchOn;
    std::uint16_t sw = 0;
    if (waiting != nullptr) {
      NodeName(waiting->joint, waiting->gripper, waiting->id, name, sizeof(name));
      s = cia402::DecodeStatusword(waiting->statusword);
      sw = waiting->statusword;
    }
    Trip(waiting, NodeLoss::kNone, FaultKind::kStateTimeout, 0,
         "%s: did not reach %s within %d ms (in %s, statusword 0x%04X)", name,
         state_ == HalState::kActivating ? "operation enabled" : "a powered-down state",
         config_.state_timeout_ms, cia402::ToString(s), sw);
  }
}

// ---- the interface ----

Status CanopenHal::Busy(const char* what) const {
  return Status::Error(StatusCode::kInvalidArgument, "cannot %s while %s", what,
                       hal::ToString(state_));
}

Status CanopenHal::Configure(std::int64_t now_us) {
  if (state_ != HalState::kUnconfigured) return Busy("configure");
  now_us_ = now_us;
  fault_count_ = 0;
  bus_fault_reported_ = false;
  for (int i = 0; i < node_count_; ++i) {
    Node& n = nodes_[i];
    n.sdo.Cancel();
    n.phase = NodePhase::kBooting;
    n.phase_deadline_us = now_us + config_.boot_timeout_ms * 1000LL;
    n.retry_us = now_us;  // the first reset goes out in this Update
    n.step_count = n.step_pos = 0;
    n.nmt_state = 0xFF;
    n.feedback_seen = false;
    n.statusword = 0;
    SetGoal(n, cia402::Goal::kDisabled);
    n.faulted = false;
    n.fault_reset = 0;
    n.set_point = SetPoint::kIdle;
    n.set_point_pending = false;
    n.expect_contact = false;
    if (n.gripper) {
      n.max_torque = static_cast<std::uint16_t>(
          std::lround(1000.0 * config_.gripper.min_force / config_.gripper.rated_force));
    }
  }
  communicating_ = true;
  next_sync_us_ = now_us;
  next_heartbeat_us_ = now_us;
  state_ = HalState::kConfiguring;
  return Status::Ok();
}

Status CanopenHal::Activate(std::int64_t now_us) {
  if (state_ != HalState::kInactive) return Busy("activate");
  for (int i = 0; i < node_count_; ++i) {
    HoldPosition(nodes_[i]);
    SetGoal(nodes_[i], cia402::Goal::kEnabled);
  }
  transition_deadline_us_ = now_us + config_.state_timeout_ms * 1000LL;
  state_ = HalState::kActivating;
  return Status::Ok();
}

Status CanopenHal::Deactivate(std::int64_t now_us) {
  if (state_ != HalState::kActive && state_ != HalState::kActivating) return Busy("deactivate");
  SetGoalAll(cia402::Goal::kReady);
  transition_deadline_us_ = now_us + config_.state_timeout_ms * 1000LL;
  state_ = HalState::kDeactivating;
  return Status::Ok();
}

Status CanopenHal::QuickStop(std::int64_t now_us) {
  if (state_ == HalState::kUnconfigured || state_ == HalState::kConfiguring) {
    return Busy("quick stop");
  }
  SetGoalAll(cia402::Goal::kQuickStop);
  if (state_ != HalState::kFault) {
    transition_deadline_us_ = now_us + config_.state_timeout_ms * 1000LL;
    state_ = HalState::kDeactivating;
  }
  return Status::Ok();
}

Status CanopenHal::ResetFaults(std::int64_t now_us) {
  if (state_ != HalState::kFault) {
    // Only grasp outcomes can be recorded outside kFault; clearing them is all to do.
    fault_count_ = 0;
    return Status::Ok();
  }
  fault_count_ = 0;
  bus_fault_reported_ = false;
  bool lost = false;
  for (int i = 0; i < node_count_; ++i) {
    Node& n = nodes_[i];
    n.faulted = false;
    n.no_object_reported = false;
    n.expect_contact = false;
    if (n.phase != NodePhase::kReady) lost = true;
  }
  if (lost) {
    // The nodes still operational stop their drives by their heartbeat consumers.
    DropCommunication(false);
    ReleaseNodes(true);
    return Status::Ok();
  }
  for (int i = 0; i < node_count_; ++i) {
    Node& n = nodes_[i];
    const State s = cia402::DecodeStatusword(n.statusword);
    if (s == State::kFault || s == State::kFaultReactionActive) n.fault_reset = 2;
    SetGoal(n, cia402::Goal::kDisabled);
  }
  transition_deadline_us_ = now_us + config_.state_timeout_ms * 1000LL;
  state_ = HalState::kDeactivating;
  return Status::Ok();
}

Status CanopenHal::Shutdown(std::int64_t now_us) {
  if (state_ == HalState::kUnconfigured) return Status::Ok();
  bool any_ready = false;
  for (int i = 0; i < node_count_; ++i) any_ready |= nodes_[i].phase == NodePhase::kReady;
  if (!any_ready || state_ == HalState::kConfiguring) {
    DropCommunication(true);
    ReleaseNodes(true);
    return Status::Ok();
  }
  SetGoalAll(cia402::Goal::kDisabled);
  shutting_down_ = true;
  transition_deadline_us_ = now_us + config_.state_timeout_ms * 1000LL;
  state_ = HalState::kDeactivating;
  return Status::Ok();
}

Status CanopenHal::SetJointMode(JointMode mode, std::int64_t now_us) {
  (void)now_us;
  if (state_ != HalState::kInactive && state_ != HalState::kActive) return Busy("change mode");
  if (mode_change_) return Busy("change mode during a mode change");
  if (mode == joint_mode_) return Status::Ok();
  const std::int8_t m = mode == JointMode::kCyclicPosition ? cia402::kModeCyclicPosition
                                                           : cia402::kModeProfilePosition;
  for (int i = 0; i < node_count_; ++i) {
    Node& n = nodes_[i];
    if (n.gripper) continue;
    HoldPosition(n);
    n.step_count = n.step_pos = 0;
    n.step_started = false;
    AddStep(n, cia402::kModesOfOperation, 0, 1, static_cast<std::uint8_t>(m));
    AddCheck(n, cia402::kModesDisplay, 0, static_cast<std::uint8_t>(m), 0xFF);
  }
  pending_mode_ = mode;
  mode_change_ = true;
  return Status::Ok();
}

Status CanopenHal::SetJointTargets(const JointTargets& targets) {
  if (state_ != HalState::kActive) return Busy("move joints");
  if (mode_change_) return Busy("move joints during a mode change");
  if (targets.count != joint_count_) {
    return Status::Error(StatusCode::kInvalidArgument, "%d joint targets for %d joints",
                         targets.count, joint_count_);
  }
  const HalJointLimits& lim = config_.joints;
  const bool cyclic = joint_mode_ == JointMode::kCyclicPosition;
  // The drive applies targets one per SYNC; a step larger than the velocity limit allows
  // over the time until the next SYNC would be a jump.
  for (int j = 0; j < joint_count_; ++j) {
    const double q = targets.position[j];
    if (!std::isfinite(q) || q < lim.position_min[j] || q > lim.position_max[j]) {
      return Status::Error(StatusCode::kInvalidArgument,
                           "joint %d target %.4f rad outside [%.4f, %.4f]", j + 1, q,
                           lim.position_min[j], lim.position_max[j]);
    }
    if (cyclic) {
      const Node& n = nodes_[j];
      const double dt =
          std::fmax(static_cast<double>(next_sync_us_ - n.sent_us), config_.sync_period_us) * 1e-6;
      const double step = std::abs(q - n.sent_target / n.counts_per_unit);
      const double allowed = lim.max_velocity[j] * dt * 1.1 + 2.0 / n.counts_per_unit;
      if (step > allowed) {
        return Status::Error(StatusCode::kInvalidArgument,
                             "joint %d step %.4f rad in %.1f ms exceeds %.3f rad/s", j + 1, step,
                             dt * 1e3, lim.max_velocity[j]);
      }
    }
  }
  for (int j = 0; j < joint_count_; ++j) {
    Node& n = nodes_[j];
    n.target = ToCounts(targets.position[j], n.counts_per_unit);
    if (!cyclic) n.set_point_pending = true;
  }
  return Status::Ok();
}

Status CanopenHal::CommandGripper(const GripperCommand& command) {
  if (gripper_ == nullptr) {
    return Status::Error(StatusCode::kInvalidArgument, "no gripper configured");
  }
  if (state_ != HalState::kActive) return Busy("command the gripper");
  const HalGripperLimits& g = config_.gripper;
  if (!std::isfinite(command.opening) || command.opening < 0.0 || command.opening > g.max_opening) {
    return Status::Error(StatusCode::kInvalidArgument, "gripper opening %.4f m outside [0, %.4f]",
                         command.opening, g.max_opening);
  }
  if (!std::isfinite(command.force) || command.force < g.min_force || command.force > g.max_force) {
    return Status::Error(StatusCode::kInvalidArgument, "gripper force %.1f N outside [%.1f, %.1f]",
                         command.force, g.min_force, g.max_force);
  }
  Node& n = *gripper_;
  n.target = ToCounts(command.opening, n.counts_per_unit);
  n.max_torque = static_cast<std::uint16_t>(std::lround(1000.0 * command.force / g.rated_force));
  n.expect_contact = command.expect_contact;
  n.no_object_reported = false;
  n.command_acked = false;
  n.set_point_pending = true;
  return Status::Ok();
}

void CanopenHal::ReadJointStates(JointStates* out) const {
  out->count = joint_count_;
  out->stamp_us = 0;
  for (int j = 0; j < joint_count_; ++j) {
    const Node& n = nodes_[j];
    out->position[j] = n.position / n.counts_per_unit;
    out->velocity[j] = n.velocity / n.counts_per_unit;
    out->torque[j] = n.torque;
    const std::uint16_t sw = n.statusword;
    out->enabled[j] = cia402::DecodeStatusword(sw) == State::kOperationEnabled;
    out->target_reached[j] = (sw & cia402::kSwTargetReached) != 0;
    if (n.feedback_us > out->stamp_us) out->stamp_us = n.feedback_us;
  }
}

void CanopenHal::ReadGripperState(GripperState* out) const {
  *out = GripperState{};
  if (gripper_ == nullptr) return;
  const Node& n = *gripper_;
  out->present = true;
  out->enabled = cia402::DecodeStatusword(n.statusword) == State::kOperationEnabled;
  out->opening = n.position / n.counts_per_unit;
  out->force = std::abs(n.torque) * config_.gripper.rated_force / 1000.0;
  const bool settled = n.set_point == SetPoint::kIdle && !n.set_point_pending;
  out->reached = settled && (n.statusword & cia402::kSwTargetReached) != 0;
  out->contact = settled && !out->reached && (n.statusword & cia402::kSwInternalLimit) != 0;
  out->moving = out->enabled && !out->reached && !out->contact;
  out->stamp_us = n.feedback_us;
}

Status CanopenHal::Update(std::int64_t now_us) {
  now_us_ = now_us;
  CanFrame f;
  for (int i = 0; i < kMaxFramesPerUpdate; ++i) {
    const CanResult r = bus_->Receive(&f);
    if (r == CanResult::kEmpty) break;
    if (r != CanResult::kOk) {
      TransportFailed("CAN receive on %s failed: %s", bus_->name(), bus_->last_error());
      break;
    }
    Dispatch(f);
  }
  for (int i = 0; i < node_count_; ++i) RunNode(nodes_[i]);
  UpdateLifecycle();
  if (communicating_) {
    if (now_us_ >= next_heartbeat_us_) {
      Send(canopen::MakeHeartbeat(config_.master_node_id, canopen::kNmtOperational));
      next_heartbeat_us_ = now_us_ + config_.heartbeat_producer_ms * 1000LL;
    }
    if (now_us_ >= next_sync_us_) {
      Send(canopen::MakeSync());
      ++sync_count_;
      last_sync_us_ = now_us_;
      SendCommands();
      next_sync_us_ += config_.sync_period_us;
      if (next_sync_us_ <= now_us_) {
        // Called too late for one or more periods: keep the grid, skip the missed SYNCs.
        const std::int64_t missed = (now_us_ - next_sync_us_) / config_.sync_period_us + 1;
        late_syncs_ += static_cast<std::uint64_t>(missed);
        next_sync_us_ += missed * config_.sync_period_us;
      }
    }
  }
  if (state_ == HalState::kFault && fault_count_ > 0) {
    return Status::Error(StatusCode::kFault, "%s", faults_[0].text);
  }
  return Status::Ok();
}

}  // namespace sqgrasp::hal
