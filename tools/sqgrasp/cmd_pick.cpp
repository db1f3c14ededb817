// `sqgrasp pick`: perceives one frame and runs one pick-and-place (robot/pick.hpp) on the
// chosen HAL, one JSON line per state change (docs/output.md, "Pick").
#include <csignal>
#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "canopen/canopen_hal.hpp"
#include "commands.hpp"
#include "pick_world.hpp"
#include "picture_output.hpp"
#include "sqgrasp/hal/transport_factory.hpp"
#include "sqgrasp/io/json.hpp"
#include "sqgrasp/io/pcd.hpp"
#include "sqgrasp/pipeline/pipeline.hpp"
#include "sqgrasp/sim/scene.hpp"

namespace sqgrasp::cli {

namespace {

const char kUsage[] =
    "usage: sqgrasp pick (--input FILE.pcd | --seed N [--objects K]) [--config FILE]\n"
    "                    [--hal mock|sim]\n"
    "                    [--png FILE [--png-rejected] [--png-timing] [--png-small]]\n"
    "\n"
    "Perceives one frame (a PCD file, or a synthetic scene of seed N with its ground truth)\n"
    "and runs one pick-and-place: choose a reachable, collision-free grasp, move, approach,\n"
    "close, check, lift, place, return home. The robot's base stands at arm.base, or on the\n"
    "detected table (arm.base_on_plane, and always for --seed) arm.base_offset beyond the\n"
    "objects. One JSON line per state change, then a result\n"
    "line. --hal mock (default): the in-process mock HAL whose gripper closes on the scene's\n"
    "true shapes (or, for a PCD file, on the fitted superquadrics). --hal sim: the CANopen\n"
    "master against the drive simulator on an in-process bus (its gripper closes on\n"
    "nothing: every grasp is a miss).\n"
    "Exit 0 placed, 3 nothing placed, 4 hardware fault or timeout, 2 usage or configuration,\n"
    "128 + N on signal N (after the safe state).\n";

volatile std::sig_atomic_t g_signal = 0;
void OnSignal(int s) { g_signal = s; }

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
  if (!args.Parse({"--input", "--config", "--hal", "--seed", "--objects", "--png"},
                  {"--png-rejected", "--png-timing", "--png-small"})) {
    std::fputs(kUsage, stdout);
    std::fputs(kPictureUsage, stdout);
    return kExitOk;
  }
  Config config = LoadConfigOrDefault(args);
  const std::string hal_kind = args.Get("--hal").value_or("mock");
  if (hal_kind != "mock" && hal_kind != "sim") {
    throw UsageError("--hal: '" + hal_kind + "' is not one of mock, sim");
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
    cloud = ReadPcd(input).cloud;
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

  // The HAL.
  std::unique_ptr<hal::MockHal> mock;
  std::unique_ptr<PickWorld> world;
  std::unique_ptr<hal::ConfiguredBus> bus;
  std::unique_ptr<hal::CanopenHal> canopen;
  hal::ArmGripperHal* hal = nullptr;
  if (hal_kind == "mock") {
    mock = std::make_unique<hal::MockHal>(config.hal, false, 64);
    std::vector<Superquadric> perceived_F;
    for (int k = 0; k < result.object_count; ++k) {
      if (result.objects[k].fit.status.ok()) perceived_F.push_back(result.objects[k].sq_F);
    }
    world = std::make_unique<PickWorld>(mock.get(), arm, config.pipeline.gripper, scene.get(),
                                        perceived_F);
    hal = world.get();
  } else {
    hal::HalConfig hc = config.hal;
    hc.transport = "inproc";
    bus = std::make_unique<hal::ConfiguredBus>();
    if (const Status s = bus->Open(hc); !s.ok()) {
      throw UsageError(std::string("hal: ") + s.reason());
    }
    canopen = std::make_unique<hal::CanopenHal>(hc, bus->transport());
    hal = canopen.get();
  }
  const std::function<void(std::int64_t)> step_bus = [&](std::int64_t t) {
    if (bus) bus->Tick(t);
  };

  ::signal(SIGINT, OnSignal);
  ::signal(SIGTERM, OnSignal);
  const std::int64_t period = config.hal.sync_period_us;
  std::int64_t now = 0;
  robot::JointVector home;
  for (int j = 0; j < robot::kArmJoints; ++j) home[j] = config.pick.home_joints[j];
  // The mock and the simulator start mid-range: park at home first, as the arm is before
  // the camera takes the frame.
  if (const Status s = ParkArm(hal, config.hal, home, &now, step_bus); !s.ok()) {
    std::fprintf(stderr, "sqgrasp pick: cannot park the arm: %s\n", s.reason());
    return kExitFault;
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
    if (!sequence.Step(now)) break;
  }
  // Let the quick stop complete on the HAL before leaving.
  for (int i = 0; i < 500 && hal->transition_pending(); ++i) {
    now += period;
    step_bus(now);
    hal->Update(now).IgnoreError();
  }
  const robot::PickSummary& s = sequence.summary();
  int code = 4;
  if (s.final_state == robot::PickState::kPlaced) code = 0;
  if (s.final_state == robot::PickState::kNotPlaced) code = 3;
  if (signal_number != 0) code = 128 + signal_number;
  io::JsonWriter w(0);
  w.BeginObject().Field("schema", io::kSchema).Field("state", "result");
  w.Field("outcome", robot::ToString(s.final_state)).Field("exit", code);
  w.Field("candidates", request.count).Field("failed_ik", s.failed_ik);
  w.Field("failed_collision", s.failed_collision).Field("failed_limits", s.failed_limits);
  w.Field("attempts", s.attempts).Field("missed", s.missed);
  w.Field("planning_ms_max", s.planning_ms_max);
  w.Field("simulated_gripper",
          world ? (world->used_truth() ? "ground truth" : "perceived") : "drive simulator");
  w.Field("detail", s.reason);
  w.EndObject();
  std::printf("%s\n", w.str().c_str());
  return code;
}

}  // namespace sqgrasp::cli
