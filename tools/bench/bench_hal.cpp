// bench_hal: what the CANopen master costs per cycle. Six CiA 402 joints and a gripper
// (the drive simulator) on the in-process bus, CSP active, one Update per SYNC; prints
// the median and 99th percentile of CanopenHal::Update (with SetJointTargets) in
// microseconds of wall time, the frames per cycle, and how long configuration takes in
// simulated bus time (one SDO round trip per millisecond tick).
//
//   build/tools/bench_hal [cycles]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "canopen/canopen_hal.hpp"
#include "inproc/inproc_bus.hpp"
#include "sim/drive_sim.hpp"

int main(int argc, char** argv) {
  using namespace sqgrasp::hal;
  const int cycles = argc > 1 ? std::atoi(argv[1]) : 20000;
  HalConfig config;
  config.transport = "inproc";
  InprocBus bus(2, 8192);
  InprocBus::Endpoint* master = bus.Attach();
  DriveSim sim(bus.Attach());
  sim.AddNodesFromConfig(config, 0.0);
  CanopenHal hal(config, master);
  std::int64_t now = 0;
  auto step = [&](std::int64_t dt) {
    now += dt;
    sim.Update(now);
    (void)hal.Update(now);
  };
  (void)hal.Configure(now);
  const std::int64_t t_configure = now;
  while (hal.state() == HalState::kConfiguring && now < 10'000'000) step(1000);
  const double configure_ms = (now - t_configure) / 1000.0;
  (void)hal.Activate(now);
  while (hal.state() == HalState::kActivating && now < 20'000'000) step(1000);
  if (hal.state() != HalState::kActive) {
    std::fprintf(stderr, "bench_hal: could not activate (%s)\n", ToString(hal.state()));
    return 1;
  }
  JointStates js;
  hal.ReadJointStates(&js);
  JointTargets t{};
  t.count = js.count;
  for (int j = 0; j < js.count; ++j) t.position[j] = js.position[j];
  std::vector<double> us;
  us.reserve(static_cast<std::size_t>(cycles));
  const std::uint64_t frames0 = bus.frames_sent();
  for (int i = 0; i < cycles; ++i) {
    for (int j = 0; j < t.count; ++j) t.position[j] += 1e-5 * ((i / 500) % 2 ? -1 : 1);
    now += config.sync_period_us;
    sim.Update(now);
    const auto a = std::chrono::steady_clock::now();
    (void)hal.SetJointTargets(t);
    (void)hal.Update(now);
    const auto b = std::chrono::steady_clock::now();
    us.push_back(std::chrono::duration<double, std::micro>(b - a).count());
  }
  std::sort(us.begin(), us.end());
  std::printf("bench_hal: %d cycles, 6 joints + gripper, SYNC %d us\n", cycles,
              config.sync_period_us);
  std::printf("  Update + SetJointTargets: median %.2f us, p99 %.2f us, max %.2f us\n",
              us[us.size() / 2], us[us.size() * 99 / 100], us.back());
  std::printf("  frames on the bus per cycle: %.1f (SYNC, 7 RPDOs, 14 TPDOs, heartbeats)\n",
              static_cast<double>(bus.frames_sent() - frames0) / cycles);
  std::printf("  configuration of 7 nodes: %.0f ms of simulated bus time at 1 ms per tick\n",
              configure_ms);
  std::printf("  state at the end: %s\n", ToString(hal.state()));
  return hal.state() == HalState::kActive ? 0 : 1;
}
