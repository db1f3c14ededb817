// The CANopen master in this process against sqgrasp-drive-sim in another, over the
// loopback UDP bus with ephemeral ports (so parallel runs do not collide), in real time:
// the main path (boot, configure, enable, a CSP move, the gripper's grip force, disable,
// stop) and the injected faults ending in a safe, reported state within bounded time.
//
// Two programs on the wall clock cannot share a simulated one (the same scenarios run on
// a simulated clock in hal_canopen_test), so these tests are made immune to a loaded
// machine (ctest -j, other work) the other way: every wait is for an event, with a
// deadline far beyond its normal time that only a failure reaches, and every protocol
// timeout that a descheduled process could trip is set well above any scheduling delay.
// Each margin says why it is what it is.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <ctime>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "canopen/canopen_hal.hpp"
#include "sqgrasp/hal/trajectory.hpp"
#include "udp/udp_can.hpp"

extern char** environ;

namespace sqgrasp::hal {
namespace {

std::int64_t NowUs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000 + ts.tv_nsec / 1000;
}

class SimProcess {
 public:
  SimProcess(int peer_port, const std::vector<std::string>& extra) {
    // The simulator's own limit only ends a process the test lost; it is above the
    // longest test even if every deadline below ran out (about 120 s).
    std::vector<std::string> args = {SQGRASP_DRIVE_SIM, "--peer-port", std::to_string(peer_port),
                                     "--max-runtime", "180"};
    args.insert(args.end(), extra.begin(), extra.end());
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid_, SQGRASP_DRIVE_SIM, nullptr, nullptr, argv.data(), environ) != 0) {
      pid_ = -1;
    }
  }
  ~SimProcess() {
    if (pid_ <= 0) return;
    kill(pid_, SIGTERM);
    waitpid(pid_, nullptr, 0);
  }
  bool started() const { return pid_ > 0; }

 private:
  pid_t pid_{-1};
};

class HalUdpSimTest : public ::testing::Test {
 protected:
  // Protocol timeouts. Either process may go unscheduled for a while on a loaded machine
  // (tens of milliseconds is common, a few hundred possible); each timeout below is at
  // least ten times a 200 ms stall, and still short enough for the fault tests to see the
  // timeout they inject well within their deadlines.
  static constexpr int kHeartbeatConsumerMs = 3000;  // nodes' heartbeats come every 100 ms
  static constexpr int kSdoTimeoutMs = 2000;         // a reply normally takes < 2 ms
  static constexpr int kStateTimeoutMs = 5000;       // a CiA 402 transition takes ~3 SYNCs
  static constexpr int kBootTimeoutMs = 10000;       // includes the simulator's start-up

  // Event deadlines: each is well above the longest time the awaited event may take
  // within its protocol timeouts (the events themselves come within a second), so only
  // a failure runs into one.
  static constexpr std::int64_t kConfigureUs = 45'000'000;   // 2 x (boot + SDO + start: 22 s)
  static constexpr std::int64_t kTransitionUs = 15'000'000;  // 3 x the state timeout
  static constexpr std::int64_t kFaultUs = 15'000'000;       // 5 x the heartbeat timeout

  void Start(const std::vector<std::string>& sim_args) {
    config_.transport = "udp";
    config_.heartbeat_consumer_ms = kHeartbeatConsumerMs;
    config_.sdo_timeout_ms = kSdoTimeoutMs;
    config_.state_timeout_ms = kStateTimeoutMs;
    config_.boot_timeout_ms = kBootTimeoutMs;
    ASSERT_TRUE(bus_.Open(0, 0).ok());
    sim_ = std::make_unique<SimProcess>(bus_.local_port(), sim_args);
    ASSERT_TRUE(sim_->started());
    hal_ = std::make_unique<CanopenHal>(config_, &bus_);
  }

  // Steps the master until `done` (checked after every Update) or `limit_us` of wall
  // time. The 0.5 ms sleep keeps the master well inside its 4 ms SYNC period.
  bool RunUntil(const std::function<bool()>& done, std::int64_t limit_us,
                const std::function<void(std::int64_t)>& before = nullptr) {
    const std::int64_t end = NowUs() + limit_us;
    while (NowUs() < end) {
      const std::int64_t now = NowUs();
      if (before) before(now);
      (void)hal_->Update(now);
      if (done()) return true;
      usleep(500);
    }
    return done();
  }

  std::string FirstFault() const {
    Fault f[4];
    return hal_->ReadFaults(f, 4) > 0 ? std::string(f[0].text) : std::string();
  }

  bool Configure() {
    if (!hal_->Configure(NowUs()).ok()) return false;
    RunUntil([&] { return hal_->state() != HalState::kConfiguring; }, kConfigureUs);
    return hal_->state() == HalState::kInactive;
  }

  bool Activate() {
    if (!hal_->Activate(NowUs()).ok()) return false;
    RunUntil([&] { return hal_->state() != HalState::kActivating; }, kTransitionUs);
    return hal_->state() == HalState::kActive;
  }

  HalConfig config_;
  UdpCanTransport bus_;
  std::unique_ptr<SimProcess> sim_;
  std::unique_ptr<CanopenHal> hal_;
};

TEST_F(HalUdpSimTest, BringUpMoveGripAndStopAcrossProcesses) {
  Start({"--object-width", "0.04"});
  ASSERT_TRUE(Configure()) << FirstFault();
  ASSERT_TRUE(Activate()) << FirstFault();
  JointStates js;
  hal_->ReadJointStates(&js);
  JointTargets from{};
  from.count = 6;
  for (int j = 0; j < 6; ++j) from.position[j] = js.position[j];
  JointTargets to = from;
  to.position[1] += 0.1;
  to.position[4] -= 0.1;
  const MinimumJerkMove move(from, to, 0.3, config_.joints);
  // One target per SYNC: trajectory time is the SYNC count times the period.
  const std::uint64_t syncs0 = hal_->sync_count();
  auto time = [&] { return (hal_->sync_count() - syncs0 + 1) * config_.sync_period_us * 1e-6; };
  Status refused;
  // Time advances with the SYNCs the master sends, so a stalled master delays the move
  // but never makes it jump; the last 0.1 s (25 SYNCs) hold the final target. The
  // deadline is 15 x those 0.4 s.
  ASSERT_TRUE(RunUntil([&] { return time() > move.duration() + 0.1; }, 6'000'000,
                       [&](std::int64_t) {
                         JointTargets t;
                         move.Sample(time(), &t);
                         if (Status s = hal_->SetJointTargets(t); !s.ok()) refused = s;
                       }));
  EXPECT_TRUE(refused.ok()) << refused.reason();
  // The drives report the last target two SYNCs after it was sent, later when the
  // simulator was descheduled: wait for the feedback, not for a fixed time.
  auto arrived = [&] {
    hal_->ReadJointStates(&js);
    return std::abs(js.position[1] - to.position[1]) < 1e-4 &&
           std::abs(js.position[4] - to.position[4]) < 1e-4;
  };
  RunUntil(arrived, kTransitionUs);
  EXPECT_NEAR(js.position[1], to.position[1], 1e-4);
  EXPECT_NEAR(js.position[4], to.position[4], 1e-4);
  EXPECT_EQ(hal_->state(), HalState::kActive) << FirstFault();
  ASSERT_TRUE(hal_->CommandGripper({0.0, 100.0, true}).ok());
  GripperState g;
  // 45 mm at 0.15 m/s is 0.3 s; the deadline is 30 x that.
  RunUntil(
      [&] {
        hal_->ReadGripperState(&g);
        return g.contact;
      },
      10'000'000);
  EXPECT_TRUE(g.contact);
  EXPECT_NEAR(g.opening, 0.04, 1e-5);
  EXPECT_NEAR(g.force, 100.0, 0.2);  // 426 per mille of 235 N
  ASSERT_TRUE(hal_->Deactivate(NowUs()).ok());
  EXPECT_TRUE(RunUntil([&] { return hal_->state() == HalState::kInactive; }, kTransitionUs));
  ASSERT_TRUE(hal_->Shutdown(NowUs()).ok());
  EXPECT_TRUE(RunUntil([&] { return hal_->state() == HalState::kUnconfigured; }, kTransitionUs));
}

TEST_F(HalUdpSimTest, OverCurrentAcrossProcessesStopsTheArm) {
  Start({"--fault", "overcurrent:3:operation_enabled"});
  ASSERT_TRUE(Configure()) << FirstFault();
  (void)hal_->Activate(NowUs());
  ASSERT_TRUE(RunUntil([&] { return hal_->state() == HalState::kFault; }, kTransitionUs));
  EXPECT_NE(FirstFault().find("node 3 (joint 3): EMCY 0x2310 over-current"), std::string::npos)
      << FirstFault();
  // The others leave operation enabled (quick stop), as their feedback shows.
  JointStates js;
  ASSERT_TRUE(RunUntil(
      [&] {
        hal_->ReadJointStates(&js);
        for (int j = 0; j < 6; ++j) {
          if (js.enabled[j]) return false;
        }
        return true;
      },
      kTransitionUs));
}

TEST_F(HalUdpSimTest, SilentHeartbeatAcrossProcesses) {
  // Node 2 falls silent 200 ms after it became operational. The other nodes become
  // operational within milliseconds of it (the same script, run in parallel), far inside
  // the 3 s the master waits before it calls node 2 lost, so Configure completes first.
  Start({"--fault", "silent-heartbeat:2:200"});
  ASSERT_TRUE(Configure()) << FirstFault();
  ASSERT_TRUE(RunUntil([&] { return hal_->state() == HalState::kFault; }, kFaultUs));
  Fault f[4];
  ASSERT_GE(hal_->ReadFaults(f, 4), 1);
  EXPECT_EQ(f[0].kind, FaultKind::kHeartbeatLost);
  EXPECT_EQ(f[0].node, 2);
}

TEST_F(HalUdpSimTest, NoSdoReplyAcrossProcesses) {
  Start({"--fault", "no-sdo:5"});
  EXPECT_FALSE(Configure());
  Fault f[4];
  ASSERT_GE(hal_->ReadFaults(f, 4), 1);
  EXPECT_EQ(f[0].kind, FaultKind::kSdo);
  EXPECT_EQ(f[0].node, 5);
  EXPECT_NE(std::string(f[0].text).find("timed out"), std::string::npos) << f[0].text;
}

}  // namespace
}  // namespace sqgrasp::hal
