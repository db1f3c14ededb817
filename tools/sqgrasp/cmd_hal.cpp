// `sqgrasp hal --config FILE selftest`: brings the CAN bus up (starting the drive
// simulator when the configuration says so), boots and configures every CANopen node,
// enables each drive, moves each joint out by a small angle and back along a minimum-jerk
// trajectory in cyclic synchronous position mode, opens and closes the gripper, disables
// and stops. One JSON line per step; exit 0 when everything did as commanded, 4 on a
// fault (the line names the node and why), 2 on a usage or configuration error.
#include <signal.h>
#include <unistd.h>

#include <cmath>
#include <csignal>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <functional>
#include <string>
#include <vector>

#include "arm_bus.hpp"
#include "canopen/canopen_hal.hpp"
#include "commands.hpp"
#include "sqgrasp/hal/trajectory.hpp"
#include "sqgrasp/hal/transport_factory.hpp"
#include "sqgrasp/io/json.hpp"
#include "sqgrasp/runtime/loop.hpp"

namespace sqgrasp::cli {
namespace {

using namespace sqgrasp::hal;

constexpr const char* kUsage =
    "usage: sqgrasp hal [--config FILE] [--sim-fault SPEC] selftest\n"
    "\n"
    "Brings the CAN bus of the `hal` configuration section up, boots and configures every\n"
    "CANopen node, enables the drives, moves each joint by hal.selftest.joint_step and back\n"
    "in cyclic synchronous position mode, opens and closes the gripper, disables and stops.\n"
    "Prints one JSON line per step (see docs/output.md). Exit 0: all as commanded; 4: a\n"
    "fault (the line names the node and why), or a SYNC period the machine cannot keep\n"
    "(more than hal.selftest.max_missed_sync_share of the periods missed); 2: usage or\n"
    "configuration error (joint limits narrower than the step); 128 + N on signal N,\n"
    "after a quick stop through the HAL.\n"
    "\n"
    "  --config FILE     configuration (config/sim.yaml runs against the simulator)\n"
    "  --sim-fault SPEC  passed to the simulator sqgrasp starts: overcurrent:NODE[:STATE],\n"
    "                    overcurrent-after:NODE:MS, silent-heartbeat:NODE[:MS], no-sdo:NODE,\n"
    "                    gripper-empty, die:MS\n";

volatile std::sig_atomic_t g_signal = 0;
void OnSignal(int s) { g_signal = s; }

std::int64_t NowUs() { return runtime::MonotonicNs() / 1000; }

void Line(const char* step, int node, const char* state, bool ok, const std::string& detail) {
  io::JsonWriter w;
  w.BeginObject()
      .Field("schema", io::kSchema)
      .Field("step", step)
      .Field("node", node)
      .Field("state", state)
      .Field("ok", ok)
      .Field("detail", detail)
      .EndObject();
  std::fputs(w.str().c_str(), stdout);
  std::fputc('\n', stdout);
  std::fflush(stdout);
}

std::string Format(const char* format, ...) __attribute__((format(printf, 1, 2)));
std::string Format(const char* format, ...) {
  char buf[512];
  va_list args;
  va_start(args, format);
  std::vsnprintf(buf, sizeof(buf), format, args);
  va_end(args);
  return buf;
}

class Selftest {
 public:
  Selftest(const HalConfig& c, ArmBus& bench) : c_(c), bench_(bench), hal_(c, bench.transport()) {}

  int Run() {
    if (!Configure() || !Enable() || !MoveJoints() || !Gripper() || !Disable() || !Stop()) {
      if (signal_ != 0) return 128 + signal_;
      return config_error_ ? kExitUsage : kExitFault;
    }
    return kExitOk;
  }

 private:
  using Hook = std::function<bool(std::int64_t)>;  // false fails the step

  // Steps the bus and the HAL in real time until `done`, a fault, or `timeout_us`. `hook`
  // runs before each Update (to hand the next CSP target over).
  bool RunUntil(const std::function<bool()>& done, std::int64_t timeout_us,
                const Hook& hook = nullptr) {
    const std::int64_t end = NowUs() + timeout_us;
    for (;;) {
      const std::int64_t now = NowUs();
      bench_.Tick(now);
      if (hook && !hook(now)) return false;
      (void)hal_.Update(now);
      if (const std::string gone = bench_.SimulatorGone(); !gone.empty()) {
        simulator_gone_ = gone;
        return false;
      }
      if (done()) return true;
      if (hal_.state() == HalState::kFault) return false;
      // A signal ends every step but the safe end itself.
      if (g_signal != 0 && !stopping_) {
        signal_ = g_signal;
        return false;
      }
      if (now >= end) return false;
      ::usleep(500);
    }
  }

  std::string NodeLabel(int node) const {
    if (node == c_.gripper.node_id && node != 0) return "gripper";
    for (int j = 0; j < c_.joints.count; ++j) {
      if (c_.joints.node_ids[j] == node) return "joint " + std::to_string(j + 1);
    }
    return "bus";
  }

  // Reports every recorded fault (or `why` when none was), brings the drives down and
  // stops; returns false for the caller to pass on.
  bool Fail(const char* step, const std::string& why) {
    stopping_ = true;
    Fault faults[ArmGripperHal::kMaxFaults];
    const int n = hal_.ReadFaults(faults, ArmGripperHal::kMaxFaults);
    if (signal_ != 0) {
      SafeEnd();
      Line(step, 0, "stopped", false,
           Format("signal %d: quick stop, drives disabled, nodes stopped; exit %d", signal_,
                  128 + signal_));
      return false;
    }
    if (!simulator_gone_.empty()) {
      Line(step, 0, "failed", false, simulator_gone_);
    } else if (n == 0) {
      Line(step, 0, ToString(hal_.state()), false, why);
    }
    for (int i = 0; i < n && i < ArmGripperHal::kMaxFaults; ++i) {
      Line(step, faults[i].node, ToString(faults[i].kind), false, faults[i].text);
    }
    SafeEnd();
    return false;
  }

  // Safe end: everything stopped and the nodes told to stop, each wait bounded.
  void SafeEnd() {
    (void)hal_.QuickStop(NowUs());
    RunUntil([&] { return !hal_.transition_pending(); }, c_.state_timeout_ms * 1000LL);
    (void)hal_.Shutdown(NowUs());
    RunUntil([&] { return hal_.state() == HalState::kUnconfigured; }, c_.state_timeout_ms * 1000LL);
    bench_.StopSimulator();
  }

  bool Configure() {
    (void)hal_.Configure(NowUs());
    const std::int64_t limit =
        2LL * c_.boot_timeout_ms * 1000 + CanopenHal::kMaxSteps * 2LL * c_.sdo_timeout_ms * 1000;
    if (!RunUntil([&] { return hal_.state() != HalState::kConfiguring; }, limit) ||
        hal_.state() != HalState::kInactive) {
      return Fail("configure", "configuration did not finish");
    }
    for (int i = 0; i < hal_.node_count(); ++i) {
      const CanopenHal::NodeView v = hal_.node(i);
      Line("configure", v.node_id, CanopenHal::ToString(v.phase), true,
           Format("%s: device type 0x%08X, mode %d, %d SDO writes and checks, PDOs mapped",
                  NodeLabel(v.node_id).c_str(), v.device_type, v.mode_display, v.steps_done));
    }
    return true;
  }

  bool Enable() {
    (void)hal_.Activate(NowUs());
    if (!RunUntil([&] { return hal_.state() == HalState::kActive; },
                  c_.state_timeout_ms * 1000LL + 500000)) {
      return Fail("enable", "drives did not reach operation enabled");
    }
    for (int i = 0; i < hal_.node_count(); ++i) {
      const CanopenHal::NodeView v = hal_.node(i);
      Line("enable", v.node_id, cia402::ToString(v.drive_state), true,
           Format("%s: statusword 0x%04X", NodeLabel(v.node_id).c_str(), v.statusword));
    }
    return true;
  }

  bool MoveJoints() {
    const HalSelftest& t = c_.selftest;
    for (int j = 0; j < hal_.joint_count(); ++j) {
      JointStates js;
      hal_.ReadJointStates(&js);
      JointTargets start{};
      start.count = js.count;
      for (int k = 0; k < js.count; ++k) start.position[k] = js.position[k];
      JointTargets out = start;
      const bool up_fits = start.position[j] + t.joint_step <= c_.joints.position_max[j];
      const bool down_fits = start.position[j] - t.joint_step >= c_.joints.position_min[j];
      if (!up_fits && !down_fits) {
        config_error_ = true;
        return Fail("move", Format("configuration: joint %d at %.4f rad: hal.selftest.joint_step "
                                   "%.4f rad fits neither way inside its limits [%.4f, %.4f] rad",
                                   j + 1, start.position[j], t.joint_step,
                                   c_.joints.position_min[j], c_.joints.position_max[j]));
      }
      const double step = up_fits ? t.joint_step : -t.joint_step;
      out.position[j] += step;
      const MinimumJerkMove there(start, out, t.move_time, c_.joints);
      const MinimumJerkMove back(out, start, t.move_time, c_.joints);
      const double total = there.duration() + back.duration();
      const std::uint64_t syncs0 = hal_.sync_count();
      // Trajectory time advances one SYNC period per SYNC: the drives take one target per
      // SYNC, so a late cycle delays the move instead of making it jump.
      const double period = c_.sync_period_us * 1e-6;
      auto trajectory_time = [&] { return (hal_.sync_count() - syncs0 + 1) * period; };
      double peak = 0.0;
      std::string refused;
      auto hook = [&](std::int64_t) {
        const double s = trajectory_time();
        JointTargets target;
        if (s < there.duration()) {
          there.Sample(s, &target);
        } else {
          back.Sample(s - there.duration(), &target);
        }
        if (Status st = hal_.SetJointTargets(target); !st.ok()) {
          refused = st.reason();
          return false;
        }
        hal_.ReadJointStates(&js);
        peak = std::fmax(peak, std::abs(js.position[j] - start.position[j]));
        return true;
      };
      const bool moved = RunUntil([&] { return trajectory_time() > total + period; },
                                  static_cast<std::int64_t>(3 * total * 1e6) + 2000000, hook);
      if (!moved) return Fail("move", refused.empty() ? "the move did not finish" : refused);
      // Settle: the drives report the last target two SYNC periods after it was sent.
      double error = 0.0;
      RunUntil(
          [&] {
            hal_.ReadJointStates(&js);
            error = 0.0;
            for (int k = 0; k < js.count; ++k) {
              error = std::fmax(error, std::abs(js.position[k] - start.position[k]));
            }
            return error <= t.position_tolerance;
          },
          1000000);
      const bool ok =
          error <= t.position_tolerance && peak >= std::abs(step) - t.position_tolerance;
      const std::string detail = Format(
          "joint %d out %+.4f rad and back in %.2f s over %llu SYNC periods; peak %.4f rad, "
          "final error %.6f rad",
          j + 1, step, total, static_cast<unsigned long long>(hal_.sync_count() - syncs0), peak,
          error);
      if (!ok) return Fail("move", detail);
      Line("move", c_.joints.node_ids[j], "operation_enabled", true, detail);
    }
    return true;
  }

  bool GripperTo(const char* step, double opening) {
    const double force = c_.selftest.gripper_force;
    if (Status s = hal_.CommandGripper({opening, force, false}); !s.ok()) {
      return Fail(step, s.reason());
    }
    GripperState g;
    hal_.ReadGripperState(&g);
    const double limit_s = std::abs(g.opening - opening) / c_.gripper.speed + 2.0;
    const std::int64_t t0 = NowUs();
    const bool done = RunUntil(
        [&] {
          hal_.ReadGripperState(&g);
          return g.reached || g.contact;
        },
        static_cast<std::int64_t>(limit_s * 1e6));
    if (!done) {
      return Fail(step, Format("gripper did not arrive at %.1f mm within %.1f s (at %.1f mm)",
                               opening * 1e3, limit_s, g.opening * 1e3));
    }
    const std::string detail =
        g.contact ? Format("stopped by an object at %.1f mm with %.1f N (asked %.1f mm) in %.2f s",
                           g.opening * 1e3, g.force, opening * 1e3, (NowUs() - t0) * 1e-6)
                  : Format("at %.1f mm in %.2f s, force limit %.1f N", g.opening * 1e3,
                           (NowUs() - t0) * 1e-6, force);
    Line(step, c_.gripper.node_id, g.contact ? "holding" : "reached", true, detail);
    return true;
  }

  bool Gripper() {
    if (c_.gripper.node_id == 0) return true;
    return GripperTo("gripper_open", c_.selftest.gripper_open) &&
           GripperTo("gripper_close", c_.selftest.gripper_close);
  }

  bool Disable() {
    (void)hal_.Deactivate(NowUs());
    if (!RunUntil([&] { return hal_.state() == HalState::kInactive; },
                  c_.state_timeout_ms * 1000LL + 500000)) {
      return Fail("disable", "drives did not power down");
    }
    for (int i = 0; i < hal_.node_count(); ++i) {
      const CanopenHal::NodeView v = hal_.node(i);
      Line("disable", v.node_id, cia402::ToString(v.drive_state), true,
           Format("%s: statusword 0x%04X", NodeLabel(v.node_id).c_str(), v.statusword));
    }
    return true;
  }

  bool Stop() {
    (void)hal_.Shutdown(NowUs());
    if (!RunUntil([&] { return hal_.state() == HalState::kUnconfigured; },
                  c_.state_timeout_ms * 1000LL + 500000)) {
      return Fail("stop", "nodes did not stop");
    }
    const std::uint64_t syncs = hal_.sync_count();
    const std::uint64_t late = hal_.late_syncs();
    bench_.StopSimulator();
    const double share =
        static_cast<double>(late) / static_cast<double>(syncs + late + (syncs == 0));
    const bool kept = share <= c_.selftest.max_missed_sync_share;
    Line("stop", 0, "stopped", kept,
         Format("NMT stop sent to all nodes; %llu SYNCs sent, %llu periods missed (%.1f %%)%s",
                static_cast<unsigned long long>(syncs), static_cast<unsigned long long>(late),
                100.0 * share,
                kept ? ""
                     : Format("; this machine cannot keep hal.sync_period_us %d us (more than "
                              "%.0f %% of the periods missed)",
                              c_.sync_period_us, 100.0 * c_.selftest.max_missed_sync_share)
                           .c_str()));
    return kept;
  }

  const HalConfig& c_;
  ArmBus& bench_;
  CanopenHal hal_;
  std::string simulator_gone_;
  int signal_{0};             // the signal that ended the selftest
  bool config_error_{false};  // the configuration does not fit the drives (exit 2)
  bool stopping_{false};      // in the safe end, which a signal does not interrupt
};

}  // namespace

int RunHal(Args& args) {
  if (!args.Parse({"--config", "--sim-fault"}, {}, 1)) {
    std::fputs(kUsage, stdout);
    return kExitOk;
  }
  if (args.positional().empty() || args.positional()[0] != "selftest") {
    throw UsageError(args.positional().empty() ? "missing action (selftest; see sqgrasp hal --help)"
                                               : "unknown action '" + args.positional()[0] +
                                                     "' (selftest; see sqgrasp hal --help)");
  }
  if (const auto f = args.Get("--sim-fault")) CheckSimFaultSpec(*f);
  const Config config = LoadConfigOrDefault(args);
  const HalConfig& c = config.hal;
  if (c.transport == "inproc" && !c.start_simulator) {
    throw UsageError(
        "hal.transport inproc needs hal.start_simulator: true (nothing else can join an "
        "in-process bus)");
  }
  for (int j = 0; j < c.joints.count; ++j) {
    const double range = c.joints.position_max[j] - c.joints.position_min[j];
    if (range < c.selftest.joint_step) {
      throw UsageError(
          Format("configuration: hal.joints: joint %d's limits [%.4f, %.4f] rad are "
                 "narrower than hal.selftest.joint_step %.4f rad",
                 j + 1, c.joints.position_min[j], c.joints.position_max[j], c.selftest.joint_step));
    }
  }
  std::vector<std::string> faults;
  if (const auto f = args.Get("--sim-fault")) {
    if (!c.start_simulator) throw UsageError("--sim-fault needs hal.start_simulator: true");
    faults.push_back(*f);
  }
  if (!faults.empty() && c.transport == "inproc") {
    throw UsageError("--sim-fault works with the simulator process (hal.transport udp)");
  }
  // A simulator that dies must not take us with it through SIGPIPE-like surprises; and a
  // write to a closed stdout is reported, not fatal.
  ::signal(SIGPIPE, SIG_IGN);
  ::signal(SIGINT, OnSignal);
  ::signal(SIGTERM, OnSignal);
  ArmBus bench;
  std::string detail;
  std::string why;
  if (!bench.Open(c, args.Get("--config").value_or(""), faults, &detail, &why)) {
    Line("bus", 0, "failed", false, why);
    std::fprintf(stderr, "sqgrasp hal: %s\n", why.c_str());
    return kExitFault;
  }
  Line("bus", 0, "open", true, detail);
  if (bench.simulator_pid() > 0) {
    Line("simulator", 0, "started", true,
         Format("pid %d: %s", static_cast<int>(bench.simulator_pid()),
                bench.simulator_path().c_str()));
  }
  Selftest test(c, bench);
  return test.Run();
}

}  // namespace sqgrasp::cli
