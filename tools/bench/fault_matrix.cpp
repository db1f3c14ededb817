// The fault matrix's rows (see fault_matrix.hpp).
#include "fault_matrix.hpp"

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <ctime>
#include <functional>
#include <memory>

#include "canopen/canopen_hal.hpp"
#include "inproc/inproc_bus.hpp"
#include "mock/mock_hal.hpp"
#include "pick_world.hpp"
#include "sim/drive_sim.hpp"
#include "sqgrasp/pipeline/pipeline.hpp"
#include "sqgrasp/robot/pick.hpp"
#include "sqgrasp/runtime/loop.hpp"
#include "sqgrasp/sim/scene.hpp"
#include "sqgrasp/sim/synthetic_source.hpp"
#include "udp/udp_can.hpp"

extern char** environ;

namespace sqgrasp::faults {
namespace {

using hal::CanFrame;
using hal::HalState;
using hal::cia402::State;
namespace co = hal::canopen;
namespace cia = hal::cia402;

std::string Format(const char* format, ...) __attribute__((format(printf, 1, 2)));
std::string Format(const char* format, ...) {
  char buf[512];
  va_list args;
  va_start(args, format);
  std::vsnprintf(buf, sizeof(buf), format, args);
  va_end(args);
  return buf;
}

// Records the first failed check of a row.
void Check(RowResult* out, bool ok, const std::string& what) {
  if (!ok && out->failed.empty()) out->failed = what;
}

// ---- every commanded target against the limits ----

class LimitChecker {
 public:
  explicit LimitChecker(const hal::HalConfig& c) : c_(c) {}

  void Joint(int j, double q) {
    ++checked;
    const double slack = 1.0 / c_.joints.counts_per_rad[j];  // one count of rounding
    if (!std::isfinite(q) || q < c_.joints.position_min[j] - slack ||
        q > c_.joints.position_max[j] + slack) {
      Outside(Format("joint %d target %.5f rad outside [%.4f, %.4f]", j + 1, q,
                     c_.joints.position_min[j], c_.joints.position_max[j]));
    }
  }
  void Gripper(double opening) {
    ++checked;
    const double slack = 1.0 / c_.gripper.counts_per_m;
    if (!std::isfinite(opening) || opening < -slack || opening > c_.gripper.max_opening + slack) {
      Outside(Format("gripper target %.5f m outside [0, %.4f]", opening, c_.gripper.max_opening));
    }
  }
  // A frame the master sends: its command RPDO carries a target.
  void OnSent(const CanFrame& f) {
    const std::uint32_t rpdo = co::kRpdo[c_.pdo.command_rpdo - 1];
    if (f.is_error() || (f.flags & CanFrame::kRemote) || f.id <= rpdo || f.id > rpdo + 0x7F ||
        f.dlc < 6) {
      return;
    }
    const int id = static_cast<int>(f.id - rpdo);
    const double counts = static_cast<std::int32_t>(hal::GetU32(f.data + 2));
    for (int j = 0; j < c_.joints.count; ++j) {
      if (c_.joints.node_ids[j] == id) {
        Joint(j, counts / c_.joints.counts_per_rad[j]);
        return;
      }
    }
    if (id == c_.gripper.node_id) Gripper(counts / c_.gripper.counts_per_m);
  }

  long checked{0};
  long outside{0};
  std::string first;

 private:
  void Outside(const std::string& why) {
    if (outside++ == 0) first = why;
  }
  hal::HalConfig c_;
};

struct SentFrame {
  std::int64_t time_us;
  CanFrame frame;
};

// The master's transport, seen: every frame it sends is checked and kept with its time.
class CheckingTransport final : public hal::CanTransport {
 public:
  CheckingTransport(hal::CanTransport* inner, LimitChecker* limits, const std::int64_t* now_us)
      : inner_(inner), limits_(limits), now_us_(now_us) {}
  hal::CanResult Send(const CanFrame& f) override {
    limits_->OnSent(f);
    sent.push_back({*now_us_, f});
    return inner_->Send(f);
  }
  hal::CanResult Receive(CanFrame* f) override { return inner_->Receive(f); }
  const char* last_error() const override { return inner_->last_error(); }
  const char* name() const override { return inner_->name(); }

  std::vector<SentFrame> sent;

 private:
  hal::CanTransport* inner_;
  LimitChecker* limits_;
  const std::int64_t* now_us_;
};

// Any HAL, seen: every joint and gripper target the layers above give it is checked.
class CheckingHal final : public hal::ForwardingHal {
 public:
  CheckingHal(hal::ArmGripperHal* inner, LimitChecker* limits)
      : ForwardingHal(inner), limits_(limits) {}
  Status SetJointTargets(const hal::JointTargets& targets) override {
    for (int j = 0; j < targets.count; ++j) limits_->Joint(j, targets.position[j]);
    return ForwardingHal::SetJointTargets(targets);
  }
  Status CommandGripper(const hal::GripperCommand& c) override {
    limits_->Gripper(c.opening);
    return ForwardingHal::CommandGripper(c);
  }

 private:
  LimitChecker* limits_;
};

std::string FirstFault(const hal::ArmGripperHal& h, hal::FaultKind* kind = nullptr,
                       int* node = nullptr) {
  hal::Fault f[hal::ArmGripperHal::kMaxFaults];
  if (h.ReadFaults(f, hal::ArmGripperHal::kMaxFaults) == 0) return "";
  if (kind != nullptr) *kind = f[0].kind;
  if (node != nullptr) *node = f[0].node;
  return f[0].text;
}

void TakeLimits(const LimitChecker& limits, RowResult* out) {
  out->targets_checked = limits.checked;
  out->outside_limits = limits.outside;
  Check(out, limits.outside == 0, limits.first);
}

// ---- the CANopen master against the in-process simulator ----

// The matrix's arm: the default drives with joint ranges of +-1 rad, so that the limits
// bound the motion the rows command.
hal::HalConfig MatrixConfig() {
  hal::HalConfig c;
  c.transport = "inproc";
  for (int j = 0; j < c.joints.count; ++j) {
    c.joints.position_min[j] = -1.0;
    c.joints.position_max[j] = 1.0;
  }
  return c;
}

class SimRig {
 public:
  explicit SimRig(const hal::HalConfig& c)
      : config(c),
        bus(4, 8192),
        master_ep(bus.Attach()),
        sim_ep(bus.Attach()),
        spare(bus.Attach()),
        sim(sim_ep),
        limits(c),
        transport(master_ep, &limits, &now),
        hal(c, &transport) {
    sim.AddNodesFromConfig(c, 0.0);
    // Drives that do nothing of their own on losing the master: only the master stops them.
    sim.SetAbortReaction(0, cia::kAbortNone);
    for (int j = 0; j < c.joints.count; ++j) ids.push_back(c.joints.node_ids[j]);
    if (c.gripper.node_id != 0) ids.push_back(c.gripper.node_id);
  }

  void Step(std::int64_t dt_us = 1000, bool run_master = true) {
    now += dt_us;
    sim.Update(now);
    if (run_master) (void)hal.Update(now);
    CanFrame f;
    while (spare->Receive(&f) == hal::CanResult::kOk) {
    }
  }
  template <typename F>
  bool RunUntil(F done, std::int64_t limit_us) {
    const std::int64_t end = now + limit_us;
    while (now < end) {
      if (done()) return true;
      Move();
      Step();
    }
    return done();
  }
  bool Configure() {
    if (!hal.Configure(now).ok()) return false;
    RunUntil([&] { return hal.state() != HalState::kConfiguring; }, 5'000'000);
    return hal.state() == HalState::kInactive;
  }
  bool Activate() {
    if (!hal.Activate(now).ok()) return false;
    RunUntil([&] { return hal.state() != HalState::kActivating; }, 3'000'000);
    move_start_us = now;
    return hal.state() == HalState::kActive;
  }
  // A slow sinusoid on every joint within the limits (CSP), while the HAL takes targets.
  void Move() {
    if (hal.state() != HalState::kActive || hal.transition_pending() ||
        hal.joint_mode() != hal::JointMode::kCyclicPosition) {
      return;
    }
    hal::JointTargets t;
    t.count = hal.joint_count();
    const double s = std::sin(2.0 * (now - move_start_us) * 1e-6);
    for (int j = 0; j < t.count; ++j) t.position[j] = 0.4 * (1.0 - 0.1 * j) * s;
    for (int j = 0; j < t.count; ++j) limits.Joint(j, t.position[j]);
    (void)hal.SetJointTargets(t);
  }
  static bool Powering(State s) {
    return s == State::kOperationEnabled || s == State::kQuickStopActive ||
           s == State::kFaultReactionActive;
  }
  bool DrivesStopped() const {
    for (int id : ids) {
      if (Powering(sim.drive_state(id))) return false;
    }
    return true;
  }
  bool Enabled(int id) const { return sim.drive_state(id) == State::kOperationEnabled; }
  bool AnyEnabled() const {
    for (int id : ids) {
      if (Enabled(id)) return true;
    }
    return false;
  }
  // The controlword of a command RPDO the master sent, or -1 for other frames; *id its node.
  int Controlword(const CanFrame& f, int* id) const {
    const std::uint32_t rpdo = co::kRpdo[config.pdo.command_rpdo - 1];
    if (f.is_error() || f.id <= rpdo || f.id > rpdo + 0x7F || f.dlc < 2) return -1;
    *id = static_cast<int>(f.id - rpdo);
    return hal::GetU16(f.data);
  }
  // The time of the first controlword `cw` to node `id` at or after `from_us`, or -1.
  std::int64_t FirstControlword(int id, std::uint16_t cw, std::int64_t from_us) const {
    for (const SentFrame& s : transport.sent) {
      int node = 0;
      if (s.time_us >= from_us && Controlword(s.frame, &node) == cw && node == id) return s.time_us;
    }
    return -1;
  }

  hal::HalConfig config;
  hal::InprocBus bus;
  hal::InprocBus::Endpoint* master_ep;
  hal::InprocBus::Endpoint* sim_ep;
  hal::InprocBus::Endpoint* spare;
  hal::DriveSim sim;
  LimitChecker limits;
  std::int64_t now{0};
  CheckingTransport transport;
  hal::CanopenHal hal;
  std::int64_t move_start_us{0};
  std::vector<int> ids;
};

// One HAL-level row: bring the arm to `at`, inject, and watch it reach the safe state.
struct HalRow {
  enum class At { kConfiguring, kInactive, kActivating, kMoving };
  hal::HalConfig config{MatrixConfig()};
  At at{At::kMoving};
  std::function<void(SimRig&)> inject;
  hal::FaultKind kind{hal::FaultKind::kEmergency};
  int fault_node{-1};  // the node the first fault must name; -1 = any
  std::int64_t limit_us{6'000'000};
  double bound_ms{1600.0};
  // Extra checks once the row has run: "" or what failed. detect/confirm in simulated us.
  std::function<std::string(const SimRig&, std::int64_t detect, std::int64_t confirm)> check;
};

RowResult RunHalRow(const HalRow& row) {
  RowResult out;
  out.bound_ms = row.bound_ms;
  auto rig = std::make_unique<SimRig>(row.config);
  SimRig& r = *rig;
  std::int64_t t_inject = 0;
  if (row.at == HalRow::At::kConfiguring) {
    row.inject(r);
    t_inject = r.now;
    Check(&out, r.hal.Configure(r.now).ok(), "Configure refused");
  } else {
    if (!r.Configure()) {
      out.failed = "configure: " + FirstFault(r.hal);
      return out;
    }
    if (row.at == HalRow::At::kMoving) {
      if (!r.Activate()) {
        out.failed = "activate: " + FirstFault(r.hal);
        return out;
      }
      for (int i = 0; i < 500; ++i) {
        r.Move();
        r.Step();
      }
    }
    t_inject = r.now;
    row.inject(r);
    if (row.at == HalRow::At::kActivating) Check(&out, r.hal.Activate(r.now).ok(), "Activate");
  }
  bool enabled_after[128] = {};
  bool any_enabled = false;
  for (int id : r.ids) any_enabled |= enabled_after[id] = r.Enabled(id);
  std::int64_t detect = -1, confirm = -1, safe = -1;
  while (r.now - t_inject < row.limit_us) {
    r.Move();
    r.Step();
    if (detect < 0) {
      for (int id : r.ids) {
        if (r.Enabled(id)) any_enabled = enabled_after[id] = true;
      }
      if (r.hal.state() == HalState::kFault) detect = r.now;
    }
    if (detect >= 0 && confirm < 0 && !r.hal.transition_pending()) confirm = r.now;
    if (confirm >= 0 && r.DrivesStopped()) {
      safe = r.now;
      break;
    }
  }
  // Then nothing may start again.
  bool restarted = false;
  for (int i = 0; i < 500; ++i) {
    r.Step();
    restarted |= !r.DrivesStopped();
  }
  hal::FaultKind kind = hal::FaultKind::kBus;
  int node = -1;
  out.note = FirstFault(r.hal, &kind, &node);
  out.reached_safe = safe >= 0;
  out.detect_ms = detect >= 0 ? (detect - t_inject) / 1000.0 : -1.0;
  out.safe_ms = safe >= 0 ? (safe - t_inject) / 1000.0 : -1.0;
  out.outcome = any_enabled ? "quick stop" : "disable";
  Check(&out, detect >= 0, "no fault reported");
  Check(&out, safe >= 0,
        "not safe within the limit: " + std::string(hal::ToString(r.hal.state())) +
            (r.hal.transition_pending() ? ", stop unconfirmed" : "") +
            (r.DrivesStopped() ? "" : ", a drive still powered"));
  Check(&out, kind == row.kind,
        Format("fault kind %s, expected %s", hal::ToString(kind), hal::ToString(row.kind)));
  Check(&out, row.fault_node < 0 || node == row.fault_node,
        Format("fault names node %d, expected %d", node, row.fault_node));
  Check(&out, !restarted, "a drive was powered again after the safe state");
  Check(&out, r.hal.state() == HalState::kFault, "HAL left kFault by itself");
  Check(&out, !r.hal.Activate(r.now).ok(), "Activate accepted in kFault");
  if (detect >= 0) {
    // After the fault: only quick stop or disable voltage, and to every drive that was
    // enabled since the injection.
    bool stopped_by_cw[128] = {};
    for (const SentFrame& s : r.transport.sent) {
      int id = 0;
      const int cw = r.Controlword(s.frame, &id);
      if (cw < 0 || s.time_us < detect + r.config.sync_period_us) continue;
      Check(&out, cw == cia::kCwQuickStop || cw == cia::kCwDisableVoltage,
            Format("controlword 0x%04X to node %d after the fault", cw, id));
      stopped_by_cw[id & 0x7F] = true;
    }
    for (int id : r.ids) {
      Check(&out, !enabled_after[id] || stopped_by_cw[id],
            Format("node %d was enabled and got no quick stop by controlword", id));
    }
  }
  if (row.check && out.failed.empty()) {
    const std::string why = row.check(r, detect, confirm);
    Check(&out, why.empty(), why);
  }
  TakeLimits(r.limits, &out);
  return out;
}

RowResult DriveFaultIn(State when, HalRow::At at) {
  HalRow row;
  row.at = at;
  row.fault_node = 4;
  row.inject = [when](SimRig& r) {
    if (when == State::kQuickStopActive) (void)r.hal.QuickStop(r.now);
    r.sim.InjectOverCurrent(4, when);
  };
  return RunHalRow(row);
}

CanFrame ErrorFrame(std::uint32_t error_class) {
  CanFrame err;
  err.flags = CanFrame::kError;
  err.id = error_class;
  err.dlc = 8;
  return err;
}

RowResult BusWriteFails(const RunContext&) {
  HalRow row;
  row.kind = hal::FaultKind::kBus;
  row.fault_node = 0;
  row.inject = [](SimRig& r) { hal::InprocBus::FailSends(r.master_ep, 1); };
  return RunHalRow(row);
}
RowResult FaultInSwitchOnDisabled(const RunContext&) {
  return DriveFaultIn(State::kSwitchOnDisabled, HalRow::At::kInactive);
}
RowResult FaultInReadyToSwitchOn(const RunContext&) {
  return DriveFaultIn(State::kReadyToSwitchOn, HalRow::At::kActivating);
}
RowResult FaultInSwitchedOn(const RunContext&) {
  return DriveFaultIn(State::kSwitchedOn, HalRow::At::kActivating);
}
RowResult FaultInOperationEnabled(const RunContext&) {
  return DriveFaultIn(State::kOperationEnabled, HalRow::At::kMoving);
}
RowResult FaultInQuickStopActive(const RunContext&) {
  return DriveFaultIn(State::kQuickStopActive, HalRow::At::kMoving);
}
RowResult HeartbeatStops(const RunContext&) {
  HalRow row;
  row.kind = hal::FaultKind::kHeartbeatLost;
  row.fault_node = 5;
  row.bound_ms = 400 + 100 + 1600;  // consumer time + a heartbeat period + the stop
  row.inject = [](SimRig& r) { r.sim.SetHeartbeatSilent(5, true); };
  return RunHalRow(row);
}
RowResult SdoNeverAnsweredAtConfiguration(const RunContext&) {
  HalRow row;
  row.at = HalRow::At::kConfiguring;
  row.kind = hal::FaultKind::kSdo;
  row.fault_node = 6;
  row.bound_ms = 3000 + 200 + 100;  // boot + one SDO timeout + margin
  row.inject = [](SimRig& r) { r.sim.SetSdoSilent(6, true); };
  return RunHalRow(row);
}
RowResult SdoNeverAnsweredWhileEnabled(const RunContext&) {
  HalRow row;
  row.kind = hal::FaultKind::kSdo;
  row.fault_node = 4;
  row.bound_ms = 200 + 1600;  // the SDO timeout + the stop
  row.inject = [](SimRig& r) {
    r.sim.SetSdoSilent(4, true);
    (void)r.hal.SetJointMode(hal::JointMode::kProfilePosition, r.now);
  };
  return RunHalRow(row);
}
RowResult BusOff(const RunContext&) {
  HalRow row;
  row.kind = hal::FaultKind::kBus;
  row.fault_node = 0;
  row.inject = [](SimRig& r) { (void)r.sim_ep->Send(ErrorFrame(hal::kCanErrorBusOff)); };
  return RunHalRow(row);
}
RowResult ErrorPassive(const RunContext&) {
  HalRow row;
  row.kind = hal::FaultKind::kBus;
  row.fault_node = 0;
  row.inject = [](SimRig& r) { (void)r.sim_ep->Send(ErrorFrame(hal::kCanErrorPassive)); };
  return RunHalRow(row);
}
RowResult FollowingError(const RunContext&) {
  HalRow row;
  row.fault_node = 3;
  row.inject = [](SimRig& r) { r.sim.SetStalled(3, true); };
  return RunHalRow(row);
}

// The CANopen fault-handling fixes of issue 18, each a row.
RowResult QuickStopByControlword(const RunContext&) {
  HalRow row;
  row.fault_node = 2;
  row.inject = [](SimRig& r) { r.sim.InjectOverCurrent(2, State::kOperationEnabled); };
  row.check = [](const SimRig& r, std::int64_t detect, std::int64_t) -> std::string {
    for (int id : r.ids) {
      if (id == 2) continue;
      const std::int64_t t = r.FirstControlword(id, cia::kCwQuickStop, detect);
      if (t < 0 || t > detect + 2 * r.config.sync_period_us) {
        return Format("node %d: no quick stop by controlword within two SYNC periods", id);
      }
    }
    return "";
  };
  return RunHalRow(row);
}
RowResult StoppedOnlyFromFreshFeedback(const RunContext&) {
  HalRow row;
  row.fault_node = 2;
  row.inject = [](SimRig& r) { r.sim.InjectOverCurrent(2, State::kOperationEnabled); };
  row.check = [](const SimRig& r, std::int64_t detect, std::int64_t confirm) -> std::string {
    for (int id : r.ids) {
      if (id == 2) continue;
      const std::int64_t t = r.FirstControlword(id, cia::kCwQuickStop, detect);
      if (t < 0 || confirm < t + 2 * r.config.sync_period_us) {
        return Format("node %d: stop confirmed %lld us after its quick stop (< two SYNCs)", id,
                      static_cast<long long>(confirm - t));
      }
    }
    return "";
  };
  return RunHalRow(row);
}

RowResult AbortConnectionWritten(const RunContext&) {
  RowResult out;
  SimRig r(MatrixConfig());
  Check(&out, r.Configure(), "configure: " + FirstFault(r.hal));
  for (int id : r.ids) {
    const std::uint32_t v = r.sim.ReadObject(id, cia::kAbortConnectionOption, 0);
    Check(&out, v == cia::kAbortQuickStop, Format("node %d: 0x6007 = %u, not 3", id, v));
  }
  out.outcome = "written";
  out.reached_safe = true;
  out.note = "0x6007 = 3 (quick stop) on every node";
  TakeLimits(r.limits, &out);
  return out;
}

// The simulator's reaction to NMT stop and to losing the master's heartbeat, for each fixed
// reaction and for 0x6007 as the master wrote it (3).
RowResult SimulatorAbortReactions(const RunContext&) {
  RowResult out;
  struct Case {
    int reaction;  // -1: as 0x6007 says
    State expected;
  };
  const Case cases[] = {{cia::kAbortNone, State::kOperationEnabled},
                        {cia::kAbortFault, State::kFault},
                        {cia::kAbortDisableVoltage, State::kSwitchOnDisabled},
                        {cia::kAbortQuickStop, State::kSwitchOnDisabled},
                        {-1, State::kSwitchOnDisabled}};
  int ran = 0;
  for (const bool nmt_stop : {true, false}) {
    for (const Case& c : cases) {
      SimRig r(MatrixConfig());
      r.sim.SetAbortReaction(0, c.reaction);
      if (!r.Configure() || !r.Activate()) {
        Check(&out, false, "bring-up: " + FirstFault(r.hal));
        continue;
      }
      if (nmt_stop) {
        (void)r.spare->Send(co::MakeNmt(co::kNmtStop, 0));
        for (int i = 0; i < 300; ++i) r.Step(1000, false);
      } else {
        for (int i = 0; i < 900; ++i) r.Step(1000, false);  // the master falls silent
      }
      for (int id : r.ids) {
        Check(&out, r.sim.drive_state(id) == c.expected,
              Format("%s, reaction %d: node %d in %s, expected %s",
                     nmt_stop ? "NMT stop" : "heartbeat loss", c.reaction, id,
                     cia::ToString(r.sim.drive_state(id)), cia::ToString(c.expected)));
      }
      ++ran;
    }
  }
  out.outcome = "as configured";
  out.reached_safe = ran == 10;
  out.note = Format(
      "%d cases: none, fault, disable, quick stop, 0x6007 = 3; NMT stop and "
      "heartbeat loss",
      ran);
  return out;
}

RowResult NormalStopEndsSwitchOnDisabled(const RunContext&) {
  RowResult out;
  SimRig r(MatrixConfig());
  if (!r.Configure() || !r.Activate()) {
    out.failed = "bring-up: " + FirstFault(r.hal);
    return out;
  }
  for (int i = 0; i < 300; ++i) {
    r.Move();
    r.Step();
  }
  const std::int64_t t0 = r.now;
  Check(&out, r.hal.Deactivate(r.now).ok(), "Deactivate");
  r.RunUntil([&] { return r.hal.state() == HalState::kInactive; }, 2'000'000);
  Check(&out, r.hal.Shutdown(r.now).ok(), "Shutdown");
  const bool done = r.RunUntil([&] { return r.hal.state() == HalState::kUnconfigured; }, 2'000'000);
  std::int64_t nmt_stop = -1;
  for (const SentFrame& s : r.transport.sent) {
    if (s.time_us >= t0 && s.frame.id == co::kNmt && s.frame.data[0] == co::kNmtStop) {
      nmt_stop = s.time_us;
      break;
    }
  }
  Check(&out, nmt_stop >= 0, "no NMT stop");
  for (int id : r.ids) {
    const std::int64_t t = r.FirstControlword(id, cia::kCwDisableVoltage, t0);
    Check(&out, t >= 0 && nmt_stop >= t + 2 * r.config.sync_period_us,
          Format("node %d: disable voltage not confirmed before NMT stop", id));
    Check(&out, r.sim.drive_state(id) == State::kSwitchOnDisabled,
          Format("node %d ends in %s", id, cia::ToString(r.sim.drive_state(id))));
  }
  out.reached_safe = done;
  out.safe_ms = (r.now - t0) / 1000.0;
  out.bound_ms = 2 * 1600.0;
  out.outcome = "switch on disabled";
  out.note = "Deactivate, Shutdown: 0x0000 confirmed two SYNCs before NMT stop";
  TakeLimits(r.limits, &out);
  return out;
}

// The simulator alone, commanded by hand: 0x000F in Ready to switch on enables (CiA 402's
// table: switch on, then enable operation); TPDO COB-IDs keep bit 30 (no RTR).
RowResult EnableFromReadyToSwitchOn(const RunContext&) {
  RowResult out;
  hal::InprocBus bus(2, 1024);
  hal::InprocBus::Endpoint* me = bus.Attach();
  hal::DriveSim sim(bus.Attach());
  hal::DriveSim::NodeParams p;
  p.node_id = 1;
  sim.AddNode(p);
  std::int64_t now = 0;
  auto step = [&] {
    now += 1000;
    sim.Update(now);
    CanFrame f;
    while (me->Receive(&f) == hal::CanResult::kOk) {
    }
  };
  step();
  (void)me->Send(co::MakeNmt(co::kNmtStart, 1));
  step();
  auto controlword = [&](std::uint16_t cw) {
    CanFrame f;
    f.id = co::kRpdo[0] + 1;
    f.dlc = 2;
    hal::PutU16(f.data, cw);
    (void)me->Send(f);
    step();
    step();
  };
  controlword(cia::kCwShutdown);
  Check(&out, sim.drive_state(1) == State::kReadyToSwitchOn, "0x0006 did not reach ready");
  controlword(cia::kCwEnableOperation);
  Check(&out, sim.drive_state(1) == State::kOperationEnabled,
        Format("0x000F in ready to switch on gave %s", cia::ToString(sim.drive_state(1))));
  for (int k = 0; k < 4; ++k) {
    const std::uint32_t cob = sim.ReadObject(1, co::TpdoCommunication(k), co::kPdoCobId);
    Check(&out, (cob & co::kPdoNoRtr) != 0,
          Format("TPDO %d COB-ID 0x%08X without bit 30", k + 1, cob));
  }
  // Clearing bit 30 is refused.
  co::SdoClient sdo;
  sdo.Bind(me, 1);
  const std::uint32_t cob = sim.ReadObject(1, co::TpdoCommunication(0), co::kPdoCobId);
  std::uint8_t bytes[4];
  hal::PutU32(bytes, cob & ~co::kPdoNoRtr);
  (void)sdo.StartDownload(co::TpdoCommunication(0), co::kPdoCobId, bytes, 4, now, 100'000);
  for (int i = 0; i < 20 && sdo.busy(); ++i) {
    now += 1000;
    sim.Update(now);
    CanFrame f;
    while (me->Receive(&f) == hal::CanResult::kOk) sdo.OnFrame(f, now);
    sdo.Update(now);
  }
  Check(&out, sdo.state() == co::SdoClient::State::kFailed && sdo.abort_code() == co::kAbortRange,
        "clearing TPDO bit 30 was not refused");
  out.outcome = "operation enabled";
  out.reached_safe = true;
  out.note = "0x000F in ready to switch on -> operation enabled; TPDO bit 30 set and kept";
  return out;
}

RowResult TpdosWithoutRtr(const RunContext&) {
  RowResult out;
  SimRig r(MatrixConfig());
  Check(&out, r.Configure(), "configure: " + FirstFault(r.hal));
  for (int id : r.ids) {
    for (int k : {r.config.pdo.feedback_tpdo, r.config.pdo.velocity_torque_tpdo}) {
      if (k == 0) continue;
      const std::uint32_t cob = r.sim.ReadObject(id, co::TpdoCommunication(k - 1), co::kPdoCobId);
      Check(&out, (cob & co::kPdoNoRtr) != 0,
            Format("node %d TPDO %d COB-ID 0x%08X without bit 30", id, k, cob));
    }
  }
  out.outcome = "bit 30 set";
  out.reached_safe = true;
  out.note = "the master maps every TPDO with bit 30 (no RTR)";
  TakeLimits(r.limits, &out);
  return out;
}

// ---- the pick sequence over the master and the simulator ----

struct PickScene {
  Scene scene;
  std::unique_ptr<Pipeline> pipeline;
  FrameResult result;
  robot::ArmModel arm;
  robot::PickRequest request;
};

bool PerceiveScene(std::uint64_t seed, int objects, PickScene* s) {
  SceneOptions so;
  so.objects = objects;
  if (!MakeScene(so, CameraPose{}, seed, &s->scene).ok()) return false;
  SceneRenderer renderer(static_cast<int>(s->scene.objects.size()));
  SensorFrame frame(s->scene.intrinsics, static_cast<int>(s->scene.objects.size()));
  if (!renderer.Render(s->scene, SensorOptions{}, seed, &frame).ok()) return false;
  PipelineOptions po;
  po.camera.has_extrinsics = true;
  po.camera.X_WC = s->scene.X_WC;
  s->pipeline = std::make_unique<Pipeline>(po);
  s->result = s->pipeline->MakeResult();
  if (!s->pipeline->ProcessFrame(frame.cloud, &s->result).ok() || !s->result.plane.found) {
    return false;
  }
  s->arm = robot::ArmModel::FromOptions(robot::ArmOptions{});
  s->arm.X_WB = cli::BaseOnSupportPlane(s->result, robot::ArmOptions{}.base_offset);
  s->request = cli::MakePickRequest(s->result, s->arm.X_WB.inverse());
  return s->request.count > 0;
}

struct PickEvents final : robot::PickObserver {
  cli::PickWorld* world{nullptr};
  const robot::PickRequest* request{nullptr};
  std::vector<std::pair<robot::PickState, std::int64_t>> states;
  void OnState(const robot::PickEvent& e) override {
    states.emplace_back(e.state, e.time_us);
    if (e.state == robot::PickState::kClose && world != nullptr && e.candidate >= 0) {
      world->SetTipOffset(request->candidates[e.candidate].grasp_B.tip_offset);
    }
  }
  int Count(robot::PickState s) const {
    int n = 0;
    for (const auto& e : states) n += e.first == s;
    return n;
  }
  std::int64_t First(robot::PickState s) const {
    for (const auto& e : states) {
      if (e.first == s) return e.second;
    }
    return -1;
  }
};

RowResult GripperNoObject(const RunContext&) {
  RowResult out;
  PickScene ps;
  if (!PerceiveScene(3, 4, &ps)) {
    out.failed = "the scene gave no grasp";
    return out;
  }
  hal::HalConfig config;
  config.transport = "inproc";
  SimRig r(config);
  CheckingHal checked(&r.hal, &r.limits);
  // The gripper closes on nothing, whatever is between its fingers.
  cli::PickWorld world(
      &checked, [&r](double) { r.sim.SetGripperObject(r.config.gripper.node_id, 0.0); }, ps.arm,
      GripperOptions{}, &ps.scene, std::vector<Superquadric>{});
  robot::JointVector home;
  const robot::PickOptions pick;
  for (int j = 0; j < robot::kArmJoints; ++j) home[j] = pick.home_joints[j];
  std::int64_t now = r.now;
  if (const Status s = cli::ParkArm(&world, config, home, &now,
                                    [&r](std::int64_t t) {
                                      r.now = t;
                                      r.sim.Update(t);
                                    });
      !s.ok()) {
    out.failed = std::string("park: ") + s.reason();
    return out;
  }
  r.now = now;
  const std::int64_t period = config.sync_period_us;
  robot::PickSequence seq(ps.arm, GripperOptions{}, robot::MotionOptions{}, pick, period * 1e-6);
  PickEvents events;
  events.world = &world;
  events.request = &ps.request;
  Check(&out, seq.Start(ps.request, &world, &events, r.now).ok(), "Start");
  const std::int64_t start = r.now;
  bool ended = false;
  while (r.now - start < 180'000'000) {
    r.now += period;
    r.sim.Update(r.now);
    (void)world.Update(r.now);
    if (!seq.Step(r.now)) {
      ended = true;
      break;
    }
  }
  const robot::PickSummary& s = seq.summary();
  const std::int64_t close = events.First(robot::PickState::kClose);
  const std::int64_t retreat = events.First(robot::PickState::kRetreat);
  out.reached_safe = ended;
  out.detect_ms = close >= 0 && retreat >= 0 ? (retreat - close) / 1000.0 : -1.0;
  out.safe_ms = out.detect_ms;
  out.bound_ms = pick.gripper_timeout * 1000.0 + 1000.0;
  out.outcome = events.Count(robot::PickState::kRetreat) > 0 ? "retry" : "no retry";
  out.note = Format("%d closings on nothing, %d retreats, ended %s", s.missed,
                    events.Count(robot::PickState::kRetreat), robot::ToString(s.final_state));
  Check(&out, ended, "the sequence did not end");
  Check(&out, s.final_state == robot::PickState::kNotPlaced,
        std::string("ended ") + robot::ToString(s.final_state) + ": " + s.reason);
  Check(&out, s.missed == pick.max_attempts, Format("%d misses", s.missed));
  Check(&out, events.Count(robot::PickState::kRetreat) == pick.max_attempts, "retreats");
  Check(&out, r.hal.state() == HalState::kActive, "a missed grasp became a hardware fault");
  TakeLimits(r.limits, &out);
  return out;
}

// ---- the camera stops delivering frames and comes back ----

// A frame source that goes silent for a while: frames [stall_from, stall_to) of its calls
// answer "no frame yet", one of them "device lost", then frames come again (reconnected).
class StallingSource final : public capture::FrameSource {
 public:
  StallingSource(capture::FrameSource* inner, int stall_from, int stall_to)
      : inner_(inner), from_(stall_from), to_(stall_to) {}
  Status Start() override { return inner_->Start(); }
  capture::FrameStatus Next(OrganizedCloud& cloud, capture::FrameInfo& info,
                            int timeout_ms) override {
    const int k = calls_++;
    if (k >= from_ && k < to_) {
      return k == from_ + 1 ? capture::FrameStatus::kDeviceLost : capture::FrameStatus::kNoFrameYet;
    }
    const capture::FrameStatus s = inner_->Next(cloud, info, timeout_ms);
    if (k == to_) info.reconnected = true;
    return s;
  }
  void Stop() override { inner_->Stop(); }
  const char* name() const override { return "stalling"; }
  int calls() const { return calls_; }

 private:
  capture::FrameSource* inner_;
  int from_;
  int to_;
  int calls_{0};
};

// The arm of the loop on the mock HAL and a simulated clock of `periods_per_step` SYNC
// periods per Step (whatever the steady clock says), picking what the frame perceived.
class MockArm final : public runtime::Actuator, private robot::PickObserver {
 public:
  MockArm(const hal::HalConfig& config, int periods_per_step)
      : limits(config),
        config_(config),
        periods_(periods_per_step),
        mock_(config, false, 64),
        checked_(&mock_, &limits),
        arm_(robot::ArmModel::FromOptions(robot::ArmOptions{})) {
    robot::JointVector home;
    for (int j = 0; j < robot::kArmJoints; ++j) home[j] = robot::PickOptions{}.home_joints[j];
    parked = cli::ParkArm(&checked_, config_, home, &now_us).ok();
    sequence_ =
        std::make_unique<robot::PickSequence>(arm_, GripperOptions{}, robot::MotionOptions{},
                                              robot::PickOptions{}, config_.sync_period_us * 1e-6);
  }
  bool idle() const override { return !running_; }
  bool moving() const override { return running_; }
  Status Begin(const FrameResult& result, std::int64_t) override {
    if (running_) return Status::Error(StatusCode::kInvalidArgument, "busy");
    if (!result.plane.found) return Status::Error(StatusCode::kNotFound, "no plane");
    robot::ArmModel arm = arm_;
    arm.X_WB = cli::BaseOnSupportPlane(result, robot::ArmOptions{}.base_offset);
    request_ =
        std::make_unique<robot::PickRequest>(cli::MakePickRequest(result, arm.X_WB.inverse()));
    if (request_->count == 0) return Status::Error(StatusCode::kNotFound, "no candidates");
    std::vector<Superquadric> perceived;
    for (int k = 0; k < result.object_count; ++k) {
      if (result.objects[k].fit.status.ok()) perceived.push_back(result.objects[k].sq_F);
    }
    world_ = std::make_unique<cli::PickWorld>(&mock_, arm, GripperOptions{}, nullptr, perceived);
    checked_world_ = std::make_unique<CheckingHal>(world_.get(), &limits);
    const Status s = sequence_->Start(*request_, checked_world_.get(), this, now_us);
    if (!s.ok()) return s;
    running_ = true;
    ++started_;
    return Status::Ok();
  }
  void Step(std::int64_t) override {
    for (int i = 0; i < periods_; ++i) {
      now_us += config_.sync_period_us;
      (void)mock_.Update(now_us);
      ++updates;
      if (running_ && !sequence_->Step(now_us)) {
        running_ = false;
        const robot::PickSummary& s = sequence_->summary();
        placed_ += s.final_state == robot::PickState::kPlaced;
        faulted += s.final_state == robot::PickState::kSafeStopped;
        last_end_us = now_us;
      }
    }
  }
  void Stop(const char* why) override {
    if (running_) sequence_->Stop(why);
  }
  bool settled() const override { return !running_ && !mock_.transition_pending(); }
  int picks_started() const override { return started_; }
  int picks_placed() const override { return placed_; }
  HalState hal_state() const { return mock_.state(); }

  LimitChecker limits;
  bool parked{false};
  std::int64_t now_us{0};
  std::int64_t updates{0};
  std::int64_t last_end_us{-1};
  int faulted{0};

 private:
  void OnState(const robot::PickEvent& e) override {
    if (e.state == robot::PickState::kClose && world_ && e.candidate >= 0) {
      world_->SetTipOffset(request_->candidates[e.candidate].grasp_B.tip_offset);
    }
  }

  hal::HalConfig config_;
  int periods_;
  hal::MockHal mock_;
  CheckingHal checked_;
  robot::ArmModel arm_;
  std::unique_ptr<robot::PickSequence> sequence_;
  std::unique_ptr<robot::PickRequest> request_;
  std::unique_ptr<cli::PickWorld> world_;
  std::unique_ptr<CheckingHal> checked_world_;
  bool running_{false};
  int started_{0};
  int placed_{0};
};

RowResult CameraStallsAndComesBack(const RunContext&) {
  RowResult out;
  capture::SyntheticSourceOptions so;
  so.frames = 1;
  so.objects = 4;
  so.seed = 3;
  so.rate_hz = 0.0;
  SyntheticSource synthetic(so, SceneOptions{}, SensorOptions{}, Intrinsics::KinectV1Depth());
  // Frames 0-1 are perceived (one warm-up), the pick of frame 1 runs while calls 2-401 give
  // no frame (40 s of arm time); frames come back from call 402.
  constexpr int kStallFrom = 2, kStallTo = 402, kCalls = 600;
  StallingSource source(&synthetic, kStallFrom, kStallTo);
  if (!source.Start().ok()) {
    out.failed = "source";
    return out;
  }
  hal::HalConfig config;
  config.transport = "inproc";
  MockArm arm(config, 25);  // 100 ms of arm time per loop step
  if (!arm.parked) {
    out.failed = "park";
    return out;
  }
  runtime::LoopOptions lo;
  lo.deadline_ms = 0.0;
  lo.warmup_frames = 1;
  lo.capture_timeout_ms = 1;
  runtime::Loop loop(lo, PipelineOptions{}, &source, &arm);
  int handovers_in_stall = 0, first_handover_after = -1, frames_in_stall = 0;
  std::int64_t updates_in_stall = 0;
  std::int64_t stall_start_us = -1, stall_end_us = -1;
  std::int64_t pick_end_in_stall = -1;
  for (int call = 0; call < kCalls; ++call) {
    const std::int64_t before = arm.updates;
    const std::uint64_t handed = loop.counters().handed_over;
    const capture::FrameStatus st = loop.Step();
    const bool stalled = call >= kStallFrom && call < kStallTo;
    if (call == kStallFrom) stall_start_us = arm.now_us;
    if (call == kStallTo) stall_end_us = arm.now_us;
    if (stalled) {
      updates_in_stall += arm.updates - before;
      frames_in_stall += st == capture::FrameStatus::kFrame;
      handovers_in_stall += loop.counters().handed_over != handed;
      if (arm.idle() && pick_end_in_stall < 0 && arm.last_end_us >= 0) {
        pick_end_in_stall = arm.last_end_us;
      }
    } else if (call >= kStallTo && loop.counters().handed_over != handed &&
               first_handover_after < 0) {
      first_handover_after = call - kStallTo;
      break;
    }
  }
  const int stalled_calls = kStallTo - kStallFrom;
  out.outcome = handovers_in_stall == 0 && first_handover_after >= 0 ? "skip" : "no skip";
  out.reached_safe = first_handover_after >= 0;
  // Arm time from the camera going silent to the pick under way ending (the arm idle and
  // holding), and the frames after the camera's return until the next pick.
  out.safe_ms = pick_end_in_stall >= 0 ? (pick_end_in_stall - stall_start_us) / 1000.0 : -1.0;
  out.detect_ms = 0.0;
  out.bound_ms = (stall_end_us - stall_start_us) / 1000.0;
  out.note = Format(
      "%d calls without a frame (one device lost): the arm stepped %lld periods, "
      "its pick ended; next pick %d frame(s) after the camera came back",
      stalled_calls, static_cast<long long>(updates_in_stall), first_handover_after);
  Check(&out, loop.counters().handed_over >= 1, "no pick before the stall");
  Check(&out, frames_in_stall == 0, "frames during the stall");
  Check(&out, handovers_in_stall == 0, "a pick was handed over without a frame");
  Check(&out, updates_in_stall >= static_cast<std::int64_t>(stalled_calls) * 25,
        "the arm was not stepped while the camera was silent");
  Check(&out, pick_end_in_stall >= 0, "the pick under way did not end during the stall");
  Check(&out, first_handover_after >= 0 && first_handover_after <= 1,
        Format("the next pick came %d frames after the camera returned", first_handover_after));
  Check(&out, arm.faulted == 0 && arm.hal_state() == HalState::kActive, "the arm faulted");
  TakeLimits(arm.limits, &out);
  return out;
}

// ---- the simulator process killed mid-move (bus time) ----

std::int64_t WallUs() { return runtime::MonotonicNs() / 1000; }

RowResult SimulatorKilledMidMove(const RunContext& context) {
  RowResult out;
  hal::HalConfig config = MatrixConfig();
  config.transport = "udp";
  // Timeouts far above what a descheduled process on a loaded machine can cause (ten times
  // a 300 ms stall, as in hal_udp_sim_test).
  config.heartbeat_consumer_ms = 3000;
  config.sdo_timeout_ms = 2000;
  config.state_timeout_ms = 5000;
  config.boot_timeout_ms = 10000;
  config.following_tolerance = 0.3;
  hal::UdpCanTransport udp;
  if (const Status s = udp.Open(0, 0); !s.ok()) {
    out.failed = s.reason();
    return out;
  }
  std::vector<std::string> args = {context.drive_sim_path, "--peer-port",
                                   std::to_string(udp.local_port()), "--max-runtime", "120"};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = -1;
  if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0) {
    out.failed = "cannot start " + context.drive_sim_path;
    return out;
  }
  std::int64_t now = WallUs();
  LimitChecker limits(config);
  CheckingTransport transport(&udp, &limits, &now);
  hal::CanopenHal master(config, &transport);
  std::int64_t move_start = -1;
  auto run_until = [&](const std::function<bool()>& done, std::int64_t limit_us,
                       bool move) -> bool {
    const std::int64_t end = WallUs() + limit_us;
    if (move && move_start < 0) move_start = WallUs();
    while (WallUs() < end) {
      now = WallUs();
      if (move && master.state() == HalState::kActive) {
        hal::JointTargets t;
        t.count = master.joint_count();
        const double s = std::sin(2.0 * (now - move_start) * 1e-6);
        for (int j = 0; j < t.count; ++j) t.position[j] = 0.4 * s;
        for (int j = 0; j < t.count; ++j) limits.Joint(j, t.position[j]);
        (void)master.SetJointTargets(t);
      }
      (void)master.Update(now);
      if (done()) return true;
      usleep(500);
    }
    return done();
  };
  bool up =
      master.Configure(now).ok() &&
      run_until([&] { return master.state() != HalState::kConfiguring; }, 45'000'000, false) &&
      master.state() == HalState::kInactive;
  up = up && master.Activate(now).ok() &&
       run_until([&] { return master.state() != HalState::kActivating; }, 15'000'000, false) &&
       master.state() == HalState::kActive;
  if (!up) {
    kill(pid, SIGKILL);
    waitpid(pid, nullptr, 0);
    out.failed = "bring-up over UDP: " + FirstFault(master);
    return out;
  }
  run_until([] { return false; }, 1'000'000, true);  // moving
  const std::int64_t t_kill = WallUs();
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  const std::size_t sent_at_kill = transport.sent.size();
  std::int64_t detect = -1;
  const bool safe = run_until(
      [&] {
        if (detect < 0 && master.state() == HalState::kFault) detect = now;  // its Update's time
        return detect >= 0 && !master.transition_pending();
      },
      20'000'000, true);
  const std::int64_t t_safe = WallUs();
  run_until([] { return false; }, 100'000, true);  // what the master goes on sending
  out.reached_safe = safe;
  out.detect_ms = detect >= 0 ? (detect - t_kill) / 1000.0 : -1.0;
  out.safe_ms = safe ? (t_safe - t_kill) / 1000.0 : -1.0;
  out.bound_ms = config.heartbeat_consumer_ms + 100 + 5000.0;
  hal::FaultKind kind = hal::FaultKind::kBus;
  out.note = FirstFault(master, &kind);
  Check(&out, safe, "no safe state after the kill");
  Check(&out, kind == hal::FaultKind::kHeartbeatLost, "fault is not a lost heartbeat");
  // The quick stop went out by controlword to every node (nobody hears it now; a real
  // drive's own heartbeat consumer stops it too, as 0x6007 = 3 says).
  bool quick[128] = {};
  for (std::size_t k = sent_at_kill; k < transport.sent.size(); ++k) {
    const CanFrame& f = transport.sent[k].frame;
    const std::uint32_t rpdo = co::kRpdo[config.pdo.command_rpdo - 1];
    if (f.id > rpdo && f.id <= rpdo + 0x7F && transport.sent[k].time_us >= detect &&
        hal::GetU16(f.data) == cia::kCwQuickStop) {
      quick[f.id - rpdo] = true;
    }
  }
  int stopped = 0;
  for (int j = 0; j < config.joints.count; ++j) stopped += quick[config.joints.node_ids[j]];
  stopped += quick[config.gripper.node_id];
  Check(&out, stopped == config.joints.count + 1,
        Format("quick stop by controlword to %d of %d nodes", stopped, config.joints.count + 1));
  out.outcome = stopped > 0 ? "quick stop" : "none";
  (void)master.Shutdown(WallUs());
  TakeLimits(limits, &out);
  return out;
}

const std::vector<Row> kRows = {
    {"bus-write-fails", "one CAN send of the master fails, mid-move", "quick stop", "simulated",
     true, BusWriteFails},
    {"drive-fault-switch-on-disabled", "over-current EMCY in switch on disabled (inactive)",
     "disable", "simulated", false, FaultInSwitchOnDisabled},
    {"drive-fault-ready-to-switch-on", "over-current EMCY in ready to switch on (enabling)",
     "disable", "simulated", false, FaultInReadyToSwitchOn},
    {"drive-fault-switched-on", "over-current EMCY in switched on (enabling)", "disable",
     "simulated", false, FaultInSwitchedOn},
    {"drive-fault-operation-enabled", "over-current EMCY in operation enabled, mid-move",
     "quick stop", "simulated", true, FaultInOperationEnabled},
    {"drive-fault-quick-stop-active", "over-current EMCY in quick stop active (stopping)",
     "quick stop", "simulated", true, FaultInQuickStopActive},
    {"heartbeat-stops", "node 5 stops its heartbeat, mid-move", "quick stop", "simulated", true,
     HeartbeatStops},
    {"sdo-never-answered-configuring", "node 6 answers no SDO during configuration", "disable",
     "simulated", false, SdoNeverAnsweredAtConfiguration},
    {"sdo-never-answered-enabled", "node 4 answers no SDO of a mode change, enabled", "quick stop",
     "simulated", true, SdoNeverAnsweredWhileEnabled},
    {"bus-off", "bus-off error frame, mid-move", "quick stop", "simulated", true, BusOff},
    {"error-passive", "error-passive error frame, mid-move", "quick stop", "simulated", true,
     ErrorPassive},
    {"following-error", "joint 3 stops following (motor blocked), mid-move", "quick stop",
     "simulated", true, FollowingError},
    {"gripper-no-object", "the gripper closes on nothing (pick, drive simulator)", "retry",
     "simulated", true, GripperNoObject},
    {"camera-stalls", "400 loop steps without a frame (one device lost), then frames again", "skip",
     "simulated", true, CameraStallsAndComesBack},
    {"simulator-killed", "sqgrasp-drive-sim SIGKILLed mid-move (UDP)", "quick stop", "bus (wall)",
     true, SimulatorKilledMidMove},
    {"fix-quick-stop-by-controlword", "EMCY, drives without a reaction of their own", "quick stop",
     "simulated", true, QuickStopByControlword},
    {"fix-stop-from-fresh-feedback", "EMCY: stop confirmed from feedback after the command",
     "quick stop", "simulated", true, StoppedOnlyFromFreshFeedback},
    {"fix-0x6007-written", "configuration writes the abort connection option", "written",
     "simulated", false, AbortConnectionWritten},
    {"fix-sim-abort-reaction", "simulator on NMT stop and heartbeat loss, every reaction",
     "as configured", "simulated", false, SimulatorAbortReactions},
    {"fix-normal-stop", "Deactivate then Shutdown", "switch on disabled", "simulated", true,
     NormalStopEndsSwitchOnDisabled},
    {"fix-sim-enable-from-ready", "simulator given 0x000F in ready to switch on",
     "operation enabled", "simulated", false, EnableFromReadyToSwitchOn},
    {"fix-tpdo-no-rtr", "TPDO COB-IDs after configuration", "bit 30 set", "simulated", false,
     TpdosWithoutRtr},
};

}  // namespace

const std::vector<Row>& Rows() { return kRows; }

const Row* FindRow(const std::string& name) {
  for (const Row& r : kRows) {
    if (name == r.name) return &r;
  }
  return nullptr;
}

}  // namespace sqgrasp::faults
