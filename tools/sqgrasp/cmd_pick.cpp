// `sqgrasp pick`: perceives one frame and runs one pick-and-place (robot/pick.hpp) on the
// chosen HAL, one JSON line per state change (docs/output.md, "Pick").
#include <csignal>
#include <cstdio>
#include <ctime>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "arm_bus.hpp"
#include "canopen/canopen_hal.hpp"
#include "commands.hpp"
#include "pick_world.hpp"
#include "picture_output.hpp"
#include "sqgrasp/hal/transport_factory.hpp"
#include "sqgrasp/io/json.hpp"
#include "sqgrasp/io/pcd.hpp"
#include "sqgrasp/pipeline/pipeline.hpp"
#include "sqgrasp/runtime/loop.hpp"
#include "sqgrasp/sim/scene.hpp"

namespace sqgrasp::cli {

namespace {

const char kUsage[] =
    "usage: sqgrasp pick (--input FILE.pcd | --seed N [--objects K]) [--config FILE]\n"
    "                    [--hal mock|sim|config] [--sim-fault SPEC]\n"
    "                    [--png FILE [--png-rejected] [--png-timing] [--png-small]]\n"
    "\n"
    "Perceives one frame (a PCD file, or a synthetic scene of seed N with its ground truth)\n"
    "and runs one pick-and-place: choose a reachable, collision-free grasp, move, approach,\n"
    "close, check, lift, place, return home. The robot's base stands at arm.base, or on the\n"
    "detected table (arm.base_on_plane, and always for --seed) arm.base_offset beyond the\n"
    "objects. One JSON line per state change, then a result line.\n"
    "  --hal mock    the in-process mock HAL on a simulated clock (the default without\n"
    "                --config; with --config the default is config)\n"
    "  --hal sim     the CANopen master against the drive simulator on an in-process bus,\n"
    "                on a simulated clock\n"
    "  --hal config  the bus of the configuration's hal section in real time: with\n"
    "                hal.start_simulator (config/sim.yaml) the sqgrasp-drive-sim process on\n"
    "                the loopback UDP bus, else the real drives\n"
    "A simulated gripper closes on the scene's true shapes at the FK of the drives' joints\n"
    "(for a PCD file: on the fitted superquadrics); a real one reports what it holds.\n"
    "  --sim-fault SPEC  passed to the simulator process (sqgrasp hal --help lists them)\n"
    "Exit 0 placed, 3 nothing placed, 4 hardware fault or timeout, 2 usage or configuration,\n"
    "128 + N on signal N (after the safe state).\n";

volatile std::sig_atomic_t g_signal = 0;
void OnSignal(int s) { g_signal = s; }

std::int64_t MonotonicUs() { return runtime::MonotonicNs() / 1000; }

// Paces a loop that advances its time by whole SYNC periods to the wall clock: each
// period starts no earlier than its time, and a loop that fell behind by more than a
// period drops the backlog instead of sending SYNCs back to back (the drives take one
// target per SYNC and limit their speed in real time).
class RealTimePacer {
 public:
  explicit RealTimePacer(std::int64_t period_us) : period_us_(period_us) {}
  void WaitFor(std::int64_t now_us) {
    const std::int64_t wall = MonotonicUs();
    if (!started_) {
      offset_us_ = wall - now_us;
      started_ = true;
    }
    const std::int64_t due = offset_us_ + now_us;
    if (wall < due) {
      const timespec ts{static_cast<time_t>(due / 1000000),
                        static_cast<long>(due % 1000000) * 1000};
      while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR &&
             g_signal == 0) {
      }
    } else if (wall > due + period_us_) {
      offset_us_ = wall - now_us;
      ++dropped_;
    }
  }
  long dropped() const { return dropped_; }

 private:
  std::int64_t period_us_;
  std::int64_t offset_us_{0};
  bool started_{false};
  long dropped_{0};
};

// A result line for the ends before the sequence ran.
void PrintResult(const char* outcome, int code, const std::string& detail) {
  io::JsonWriter w(0);
  w.BeginObject().Field("schema", io::kSchema).Field("state", "result");
  w.Field("outcome", outcome).Field("exit", code).Field("detail", detail);
  w.EndObject();
  std::printf("%s\n", w.str().c_str());
  std::fflush(stdout);
}

struct LineObserver final : robot::PickObserver {
  PickWorld* world{nullptr};
  const robot::PickRequest* request{nullptr};
  void OnState(const robot::PickEvent& e) override {
    if (e.state == robot::PickState::kClose && world != nullptr && e.candidate >= 0) {
      world->SetTipOffset(request->candidates[e.candidate].grasp_B.tip_offset);
    }
    io::JsonWriter w(0);
    w.BeginObject().Field("schema", io::kSchema).Field("state", robot::ToString(e.state));
    w.Field("timestamp", e.time_us * 1e-6);
    if (e.object >= 0) {
      w.Field("object", e.object).Field("grasp", e.grasp);
    } else {
      w.NullField("object").NullField("grasp");
    }
    w.Key("joints").BeginArray();
    for (int j = 0; j < robot::kArmJoints; ++j) w.Value(e.joints[j]);
    w.EndArray();
    w.Field("detail", e.detail);
    w.EndObject();
    std::printf("%s\n", w.str().c_str());
    std::fflush(stdout);
  }
};

}  // namespace

int RunPick(Args& args) {
  if (!args.Parse({"--input", "--config", "--hal", "--seed", "--objects", "--sim-fault", "--png"},
                  {"--png-rejected", "--png-timing", "--png-small"})) {
    std::fputs(kUsage, stdout);
    std::fputs(kPictureUsage, stdout);
    return kExitOk;
  }
  Config config = LoadConfigOrDefault(args);
  const std::string hal_kind = args.Get("--hal").value_or(args.Has("--config") ? "config" : "mock");
  if (hal_kind != "mock" && hal_kind != "sim" && hal_kind != "config") {
    throw UsageError("--hal: '" + hal_kind + "' is not one of mock, sim, config");
  }
  std::vector<std::string> sim_faults;
  if (const auto f = args.Get("--sim-fault")) {
    if (hal_kind != "config" || config.hal.transport != "udp" || !config.hal.start_simulator) {
      throw UsageError(
          "--sim-fault works with the simulator process (--hal config, hal.transport udp, "
          "hal.start_simulator: true)");
    }
    sim_faults.push_back(*f);
  }
  if (hal_kind == "config" && config.hal.transport == "inproc" && !config.hal.start_simulator) {
    throw UsageError(
        "hal.transport inproc needs hal.start_simulator: true (nothing else can join an "
        "in-process bus)");
  }
  if (args.Has("--input") == args.Has("--seed")) {
    throw UsageError("give exactly one of --input FILE.pcd and --seed N");
  }
  if (config.hal.joints.count != robot::kArmJoints) {
    throw UsageError("configuration: hal.joints.count is " +
                     std::to_string(config.hal.joints.count) + ", the arm has 6 joints");
  }

  // Perceive.
  std::unique_ptr<Scene> scene;
  OrganizedCloud cloud;
  if (args.Has("--seed")) {
    const auto seed = static_cast<std::uint64_t>(args.GetInt("--seed", 1, 0, 1L << 40));
    SceneOptions options = config.scene;
    options.objects = static_cast<int>(args.GetInt("--objects", options.objects, 1, 10));
    scene = std::make_unique<Scene>();
    const Status placed = MakeScene(options, config.scene_camera, seed, scene.get());
    if (!placed.ok()) throw UsageError(std::string("cannot build the scene: ") + placed.reason());
    scene->intrinsics = config.pipeline.camera.intrinsics;
    config.pipeline.camera.has_extrinsics = true;
    config.pipeline.camera.X_WC = scene->X_WC;
    SceneRenderer renderer(static_cast<int>(scene->objects.size()));
    SensorFrame frame(scene->intrinsics, static_cast<int>(scene->objects.size()));
    const Status rendered = renderer.Render(*scene, config.sensor, seed, &frame);
    if (!rendered.ok()) throw UsageError(std::string("cannot render: ") + rendered.reason());
    cloud = frame.cloud;
  } else {
    const std::string input = args.Require("--input");
    cloud = ReadPcd(input, FramePoints(config.pipeline.capacities),
                    "capacities.frame_width x frame_height")
                .cloud;
  }
  const std::unique_ptr<Pipeline> pipeline = MakePipeline(config.pipeline);
  FrameResult result = pipeline->MakeResult();
  const Status perceived = pipeline->ProcessFrame(cloud, &result);
  if (perceived.code() == StatusCode::kInvalidArgument ||
      perceived.code() == StatusCode::kCapacityExceeded) {
    throw InputError(std::string("the frame does not fit the configuration: ") +
                     perceived.reason());
  }

  WritePictureIfAsked(args, cloud, result, config.pipeline, scene ? &scene->intrinsics : nullptr);

  // Where the robot stands, in the output frame F.
  robot::ArmModel arm = robot::ArmModel::FromOptions(config.arm);
  // A synthetic scene has no robot in it: its base always stands on the table.
  if (config.arm.base_on_plane || scene) {
    if (!result.plane.found) {
      std::printf(
          "{\"schema\":\"%s\",\"state\":\"result\",\"exit\":3,\"detail\":\"no support "
          "plane to stand the base on: %s\"}\n",
          io::kSchema, result.status.reason());
      return 3;
    }
    arm.X_WB = BaseOnSupportPlane(result, config.arm.base_offset);
  } else if (!result.output_in_world) {
    throw UsageError(
        "configuration: arm.base is a pose in the world frame but camera.extrinsics are not "
        "set; set them or arm.base_on_plane: true");
  }
  const robot::PickRequest request = MakePickRequest(result, arm.X_WB.inverse());

  // The HAL, and the simulated world around a simulated gripper.
  std::vector<Superquadric> perceived_F;
  for (int k = 0; k < result.object_count; ++k) {
    if (result.objects[k].fit.status.ok()) perceived_F.push_back(result.objects[k].sq_F);
  }
  std::unique_ptr<hal::MockHal> mock;
  std::unique_ptr<PickWorld> world;
  std::unique_ptr<ArmBus> bus;
  std::unique_ptr<hal::CanopenHal> canopen;
  hal::ArmGripperHal* hal = nullptr;
  hal::HalConfig hc = config.hal;
  if (hal_kind == "mock") {
    mock = std::make_unique<hal::MockHal>(config.hal, false, 64);
    world = std::make_unique<PickWorld>(mock.get(), arm, config.pipeline.gripper, scene.get(),
                                        perceived_F);
    hal = world.get();
  } else {
    if (hal_kind == "sim") {
      hc.transport = "inproc";
      hc.start_simulator = true;
      hc.frame_log.clear();
    }
    ::signal(SIGPIPE, SIG_IGN);
    bus = std::make_unique<ArmBus>();
    std::string detail;
    std::string why;
    if (!bus->Open(hc, args.Get("--config").value_or(""), sim_faults, &detail, &why)) {
      PrintResult("safe_stopped", kExitFault, "hal: " + why);
      std::fprintf(stderr, "sqgrasp pick: hal: %s\n", why.c_str());
      return kExitFault;
    }
    canopen = std::make_unique<hal::CanopenHal>(hc, bus->transport());
    hal = canopen.get();
    if (bus->simulated()) {
      ArmBus* b = bus.get();
      world = std::make_unique<PickWorld>(
          canopen.get(), [b](double width) { b->SetSimulatedGripperObject(width); }, arm,
          config.pipeline.gripper, scene.get(), perceived_F);
      hal = world.get();
    }
  }
  // The in-process bus runs on a simulated clock; a bus to another process or to real
  // drives in real time.
  std::unique_ptr<RealTimePacer> pacer;
  if (bus && hc.transport != "inproc") pacer = std::make_unique<RealTimePacer>(hc.sync_period_us);
  const std::function<void(std::int64_t)> step_bus = [&](std::int64_t t) {
    if (pacer) pacer->WaitFor(t);
    if (bus) bus->Tick(t);
  };
  std::string gone;
  char signal_text[40] = "";
  const std::function<const char*()> abort = [&]() -> const char* {
    if (g_signal != 0) {
      std::snprintf(signal_text, sizeof(signal_text), "signal %d", static_cast<int>(g_signal));
      return signal_text;
    }
    if (bus && gone.empty()) gone = bus->SimulatorGone();
    return gone.empty() ? nullptr : gone.c_str();
  };

  ::signal(SIGINT, OnSignal);
  ::signal(SIGTERM, OnSignal);
  const std::int64_t period = hc.sync_period_us;
  std::int64_t now = 0;
  // Brings the HAL to the safe state after a failed park: quick stop, bounded.
  auto settle = [&](int periods) {
    for (int i = 0; i < periods && hal->transition_pending(); ++i) {
      now += period;
      step_bus(now);
      hal->Update(now).IgnoreError();
    }
  };
  robot::JointVector home;
  for (int j = 0; j < robot::kArmJoints; ++j) home[j] = config.pick.home_joints[j];
  // The mock and the simulator start mid-range: park at home first, as the arm is before
  // the camera takes the frame.
  if (const Status s = ParkArm(hal, hc, home, &now, step_bus, abort); !s.ok()) {
    hal->QuickStop(now).IgnoreError();
    settle(static_cast<int>(hc.state_timeout_ms * 1000LL / period));
    const int code = g_signal != 0 ? 128 + static_cast<int>(g_signal) : kExitFault;
    hal::Fault faults[hal::ArmGripperHal::kMaxFaults];
    const int n = hal->ReadFaults(faults, hal::ArmGripperHal::kMaxFaults);
    std::string why = std::string("cannot park the arm: ") + s.reason();
    if (n > 0) {
      why += std::string("; HAL fault ") + hal::ToString(faults[0].kind) + " on node " +
             std::to_string(faults[0].node) + ": " + faults[0].text;
    }
    why += "; quick stop, drives disabled onto their brakes";
    PrintResult("safe_stopped", code, why);
    std::fprintf(stderr, "sqgrasp pick: %s\n", why.c_str());
    return code;
  }
  robot::PickSequence sequence(arm, config.pipeline.gripper, config.motion, config.pick,
                               period * 1e-6);
  LineObserver observer;
  observer.world = world.get();
  observer.request = &request;
  if (const Status s = sequence.Start(request, hal, &observer, now); !s.ok()) {
    throw UsageError(s.reason());
  }
  int signal_number = 0;
  const std::int64_t limit_us = now + 600LL * 1000000;
  while (now < limit_us) {
    now += period;
    step_bus(now);
    hal->Update(now).IgnoreError();
    if (g_signal != 0 && signal_number == 0) {
      signal_number = g_signal;
      char why[40];
      std::snprintf(why, sizeof(why), "signal %d", signal_number);
      sequence.Stop(why);
    }
    if (const char* why = abort(); why != nullptr && signal_number == 0) sequence.Stop(why);
    if (!sequence.Step(now)) break;
  }
  // Let the quick stop complete on the HAL before leaving.
  settle(500);
  const robot::PickSummary& s = sequence.summary();
  int code = 4;
  if (s.final_state == robot::PickState::kPlaced) code = 0;
  if (s.final_state == robot::PickState::kNotPlaced) code = 3;
  if (signal_number != 0) code = 128 + signal_number;
  if (g_signal != 0) code = 128 + static_cast<int>(g_signal);
  io::JsonWriter w(0);
  w.BeginObject().Field("schema", io::kSchema).Field("state", "result");
  w.Field("outcome", robot::ToString(s.final_state)).Field("exit", code);
  w.Field("candidates", request.count).Field("failed_ik", s.failed_ik);
  w.Field("failed_collision", s.failed_collision).Field("failed_limits", s.failed_limits);
  w.Field("attempts", s.attempts).Field("missed", s.missed);
  w.Field("planning_ms_max", s.planning_ms_max);
  w.Field("hal", hal_kind == "mock" ? "mock" : bus->simulated() ? "drive simulator" : "drives");
  w.Field("simulated_gripper",
          world ? (world->used_truth() ? "ground truth" : "perceived") : "none (real gripper)");
  w.Field("detail", s.reason);
  w.EndObject();
  std::printf("%s\n", w.str().c_str());
  return code;
}

}  // namespace sqgrasp::cli
