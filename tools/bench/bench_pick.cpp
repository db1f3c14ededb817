// Pick-and-place over many synthetic clutter scenes, the gripper closing on the true shapes
// (tools/sqgrasp/pick_world.hpp): picks attempted, placed, retries (missed closings), no
// reachable grasp, faults; planning time per pick (every candidate planned, retries
// included; median, max). On the mock HAL, or (sim) the CANopen master against the drive
// simulator on the in-process bus, both on a simulated clock.
// Usage: bench_pick [SCENES] [OBJECTS] [mock|sim]  (defaults 50, 5, mock).
#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "canopen/canopen_hal.hpp"
#include "pick_world.hpp"
#include "sqgrasp/hal/transport_factory.hpp"
#include "sqgrasp/pipeline/pipeline.hpp"
#include "sqgrasp/robot/pick.hpp"
#include "sqgrasp/sim/scene.hpp"

using namespace sqgrasp;

namespace {

struct TipObserver final : robot::PickObserver {
  cli::PickWorld* world{nullptr};
  const robot::PickRequest* request{nullptr};
  void OnState(const robot::PickEvent& e) override {
    if (e.state == robot::PickState::kClose && e.candidate >= 0) {
      world->SetTipOffset(request->candidates[e.candidate].grasp_B.tip_offset);
    }
  }
};

}  // namespace

int main(int argc, char** argv) {
  const long scenes = argc > 1 ? bench::ParseWhole(argv[1], 1) : 50;
  const long objects = argc > 2 ? bench::ParseWhole(argv[2], 1) : 5;
  const std::string hal_kind = argc > 3 ? argv[3] : "mock";
  if (scenes < 0 || objects < 0 || objects > 10 || argc > 4 ||
      (hal_kind != "mock" && hal_kind != "sim")) {
    std::fprintf(stderr, "usage: bench_pick [SCENES] [OBJECTS (1-10)] [mock|sim]\n");
    return 2;
  }
  int attempted = 0, placed = 0, not_placed = 0, unreachable = 0, faults = 0, missed = 0;
  int retried = 0;
  int park_failed = 0;
  std::vector<double> planning_ms;
  hal::HalConfig hal_config;
  hal_config.transport = "inproc";
  hal_config.start_simulator = true;
  for (long seed = 1; seed <= scenes; ++seed) {
    Scene scene;
    SceneOptions so;
    so.objects = static_cast<int>(objects);
    if (!MakeScene(so, CameraPose{}, static_cast<std::uint64_t>(seed), &scene).ok()) continue;
    SceneRenderer renderer(static_cast<int>(scene.objects.size()));
    SensorFrame frame(scene.intrinsics, static_cast<int>(scene.objects.size()));
    if (!renderer.Render(scene, SensorOptions{}, static_cast<std::uint64_t>(seed), &frame).ok()) {
      continue;
    }
    PipelineOptions po;
    po.camera.has_extrinsics = true;
    po.camera.X_WC = scene.X_WC;
    Pipeline pipeline(po);
    FrameResult result = pipeline.MakeResult();
    if (!pipeline.ProcessFrame(frame.cloud, &result).ok() || !result.plane.found) continue;
    robot::ArmModel arm = robot::ArmModel::FromOptions(robot::ArmOptions{});
    arm.X_WB = cli::BaseOnSupportPlane(result, robot::ArmOptions{}.base_offset);
    const robot::PickRequest request = cli::MakePickRequest(result, arm.X_WB.inverse());
    std::unique_ptr<hal::MockHal> mock;
    std::unique_ptr<hal::ConfiguredBus> bus;
    std::unique_ptr<hal::CanopenHal> canopen;
    std::unique_ptr<cli::PickWorld> world_ptr;
    if (hal_kind == "mock") {
      mock = std::make_unique<hal::MockHal>(hal_config, false, 64);
      world_ptr = std::make_unique<cli::PickWorld>(mock.get(), arm, po.gripper, &scene,
                                                   std::vector<Superquadric>{});
    } else {
      bus = std::make_unique<hal::ConfiguredBus>();
      if (!bus->Open(hal_config).ok()) return 4;
      canopen = std::make_unique<hal::CanopenHal>(hal_config, bus->transport());
      hal::ConfiguredBus* b = bus.get();
      world_ptr = std::make_unique<cli::PickWorld>(
          canopen.get(), [b](double width) { b->SetSimulatedGripperObject(width); }, arm,
          po.gripper, &scene, std::vector<Superquadric>{});
    }
    cli::PickWorld& world = *world_ptr;
    const std::function<void(std::int64_t)> tick = [&bus](std::int64_t t) {
      if (bus) bus->Tick(t);
    };
    robot::JointVector home;
    const robot::PickOptions pick;
    for (int j = 0; j < robot::kArmJoints; ++j) home[j] = pick.home_joints[j];
    std::int64_t now = 0;
    if (!cli::ParkArm(&world, hal_config, home, &now, tick).ok()) {
      ++park_failed;
      continue;
    }
    robot::PickSequence seq(arm, po.gripper, robot::MotionOptions{}, pick,
                            hal_config.sync_period_us * 1e-6);
    TipObserver observer;
    observer.world = &world;
    observer.request = &request;
    if (!seq.Start(request, &world, &observer, now).ok()) continue;
    ++attempted;
    for (int i = 0; i < 200000; ++i) {
      now += hal_config.sync_period_us;
      tick(now);
      world.Update(now).IgnoreError();
      if (!seq.Step(now)) break;
    }
    const robot::PickSummary& s = seq.summary();
    placed += s.final_state == robot::PickState::kPlaced;
    not_placed += s.final_state == robot::PickState::kNotPlaced;
    unreachable += s.final_state == robot::PickState::kNotPlaced && s.attempts == 0;
    faults += s.final_state == robot::PickState::kSafeStopped;
    missed += s.missed;
    retried += s.missed > 0;
    planning_ms.push_back(s.planning_ms_total);
  }
  double max_ms = 0.0;
  for (double v : planning_ms) max_ms = std::max(max_ms, v);
  std::printf(
      "bench_pick: %ld scenes of %ld objects, %s, gripper on the true shapes\n", scenes, objects,
      hal_kind == "mock" ? "mock HAL" : "CANopen master + drive simulator on the in-process bus");
  if (park_failed > 0) std::printf("arm could not be parked in %d scenes\n", park_failed);
  std::printf("picks attempted %d, placed %d, not placed %d (no reachable grasp %d), faults %d\n",
              attempted, placed, not_placed, unreachable, faults);
  std::printf("missed closings %d (in %d picks that retried)\n", missed, retried);
  std::printf(
      "planning per pick (every candidate planned, retries included): median %.2f ms, max %.2f "
      "ms\n",
      bench::Median(planning_ms), max_ms);
  return 0;
}
