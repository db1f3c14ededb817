// The whole process of `sqgrasp run` in one (tools/sqgrasp/run_service.hpp): zero heap
// allocations after warm-up with config/sim.yaml's arm picking (the ranked request, the
// simulated world, the sequence, the CANopen master and the drive simulator's cycle), the
// per-frame lines, the trace, snapshots, log lines and sd_notify to a socket playing
// systemd; the order of the stop while the arm moves (mock HAL's command log); snapshots
// every N frames and on request, with a bounded count of files.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "cli_runner.hpp"
#include "mock/mock_hal.hpp"
#include "run_service.hpp"
#include "sanitizer.hpp"
#include "sqgrasp/io/config_file.hpp"
#include "sqgrasp/io/png.hpp"
#include "sqgrasp/sim/synthetic_source.hpp"
#include "varied_ring.hpp"

namespace sqgrasp::cli {
namespace {

const std::string kSource = SQGRASP_SOURCE_DIR;

// systemd's side of sd_notify: a datagram socket named by NOTIFY_SOCKET.
class NotifySocket {
 public:
  explicit NotifySocket(const std::string& path) : path_(path) {
    fd_ = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::snprintf(addr.sun_path, sizeof(addr.sun_path), "%s", path.c_str());
    unlink(path.c_str());
    ok_ = fd_ >= 0 && bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0;
    setenv("NOTIFY_SOCKET", path.c_str(), 1);
  }
  ~NotifySocket() {
    unsetenv("NOTIFY_SOCKET");
    unsetenv("WATCHDOG_USEC");
    if (fd_ >= 0) close(fd_);
    unlink(path_.c_str());
  }
  bool ok() const { return ok_; }
  // Reads every waiting message (no allocation): counts pings, STATUS and READY.
  void Drain() {
    char buf[512];
    ssize_t n = 0;
    while ((n = recv(fd_, buf, sizeof(buf) - 1, 0)) > 0) {
      buf[n] = '\0';
      if (std::strstr(buf, "WATCHDOG=1") != nullptr) ++pings;
      if (std::strstr(buf, "STATUS=frames") != nullptr) ++statuses;
      if (std::strstr(buf, "READY=1") != nullptr) ++ready;
    }
  }
  int pings{0};
  int statuses{0};
  int ready{0};

 private:
  std::string path_;
  int fd_{-1};
  bool ok_{false};
};

// Sends this test's stderr (the service's log lines) to a file while it lives.
class StderrTo {
 public:
  explicit StderrTo(const std::string& path) {
    std::fflush(stderr);
    saved_ = dup(STDERR_FILENO);
    const int fd = open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, STDERR_FILENO);
    close(fd);
  }
  ~StderrTo() {
    std::fflush(stderr);
    dup2(saved_, STDERR_FILENO);
    close(saved_);
  }

 private:
  int saved_{-1};
};

Config SimConfig() {
  Config c = io::LoadConfigFile(kSource + "/config/sim.yaml");
  c.pipeline.capacities.max_objects = 40;  // the crowded scenes of the ring
  c.loop.trace_records = 4096;
  return c;
}

std::FILE* NullFile() {
  static char buffer[1 << 16];
  std::FILE* f = std::fopen("/dev/null", "w");
  if (f != nullptr) std::setvbuf(f, buffer, _IOFBF, sizeof(buffer));
  return f;
}

TEST(ServiceTest, WholeRunProcessAllocatesNothingWithTheArmPickingAndTheServiceManager) {
  Config config = SimConfig();  // synthetic frames, the drive simulator in process, pause
  const std::string snapshots = testing::TempDir() + "/alloc-snapshots";
  std::filesystem::create_directories(snapshots);
  config.loop.snapshot_every = 2;
  config.loop.snapshot_dir = snapshots;
  config.loop.snapshot_max_files = 4;
  NotifySocket systemd(testing::TempDir() + "/alloc-notify.sock");
  ASSERT_TRUE(systemd.ok());
  setenv("WATCHDOG_USEC", "50000", 1);  // a ping every 10 ms: sd_notify runs often
  const StderrTo log_file(testing::TempDir() + "/alloc-log.txt");

  // Under ASan (rendering a scene of the ring costs seconds of CPU there) a ring of 12,
  // the arm three Kinect periods per frame and 300 counted frames: still several picks,
  // snapshots and watchdog pings while counting; Release runs 24 scenes and 1000 frames.
  const int ring = testing::UnderSanitizer() ? 12 : 24;
  const std::uint64_t counted_frames = testing::UnderSanitizer() ? 300 : 1000;
  VariedRingSource source(ring, 100);
  ASSERT_TRUE(source.Start().ok()) << source.Start().reason();
  Logger log(runtime::LogLevel::kDebug);  // every log line of the arm, too
  std::FILE* report = NullFile();
  std::FILE* trace = std::fopen("/dev/null", "w");
  static char trace_buffer[1 << 16];
  std::setvbuf(trace, trace_buffer, _IOFBF, sizeof(trace_buffer));
  RunOutputs outputs;
  outputs.report = report;
  outputs.json = true;
  outputs.trace = trace;
  outputs.window = 4096;
  // The arm moves a Kinect period per frame (three under ASan).
  outputs.simulated_arm_period_us = testing::UnderSanitizer() ? 100000 : 33333;
  RunService service(config, &source, &log, outputs);
  ASSERT_NE(service.arm(), nullptr);

  // Warm-up: the ring once round and one whole pick.
  int steps = 0;
  while (steps < 20000 && (service.reported() < static_cast<std::uint64_t>(2 * ring) ||
                           service.arm()->picks_started() < 1 || !service.arm()->idle())) {
    service.Step();
    systemd.Drain();
    ++steps;
  }
  ASSERT_GE(service.arm()->picks_started(), 1) << "no pick in the warm-up";
  const int picks_before = service.arm()->picks_started();
  const int snapshots_before = service.snapshots().written();
  const int pings_before = systemd.pings;
  const std::uint64_t frames_before = service.reported();

  const testing::AllocationScope scope;
  while (service.reported() < frames_before + counted_frames) {
    service.Step();
    systemd.Drain();
  }
  const std::size_t allocations = scope.count();

  EXPECT_EQ(allocations, 0u);
  EXPECT_GE(service.arm()->picks_started() - picks_before, 2) << "picks during the counted frames";
  EXPECT_GT(service.snapshots().written(), snapshots_before);
  EXPECT_GT(systemd.pings, pings_before);
  EXPECT_EQ(systemd.ready, 1);
  EXPECT_GT(systemd.statuses, 0);
  service.Finish("frames", 0);
  EXPECT_TRUE(service.settled_at_finish());
  std::fclose(report);
  std::fclose(trace);
  // The snapshot folder holds at most loop.snapshot_max_files files.
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(snapshots)) files += e.is_regular_file();
  EXPECT_EQ(files, 4);
}

TEST(ServiceTest, StopWhileTheArmCarriesQuickStopsFirstKeepsTheObjectAndFlushesTheTrace) {
  Config config = SimConfig();
  config.loop.arm = runtime::ArmKind::kMock;  // the mock HAL records every command
  config.capture.synthetic.rate_hz = 0.0;
  auto source = std::make_unique<SyntheticSource>(config.capture.synthetic, config.scene,
                                                  config.sensor, config.pipeline.camera.intrinsics);
  ASSERT_TRUE(source->Start().ok());
  const StderrTo log_file(testing::TempDir() + "/stop-log.txt");
  Logger log(runtime::LogLevel::kInfo);
  const std::string trace_path = testing::TempDir() + "/stop-trace.csv";
  std::FILE* trace = std::fopen(trace_path.c_str(), "w");
  std::fputs(runtime::kTraceHeader, trace);
  RunOutputs outputs;
  outputs.trace = trace;
  outputs.simulated_arm_period_us = 33333;
  RunService service(config, source.get(), &log, outputs);
  const PickActuator* arm = service.arm();
  ASSERT_NE(arm, nullptr);
  // Until the arm carries an object away (lift or to_place: closed on it and held).
  int steps = 0;
  while (steps < 5000 && arm->pick_state() != robot::PickState::kLift &&
         arm->pick_state() != robot::PickState::kToPlace) {
    service.Step();
    ++steps;
  }
  ASSERT_TRUE(arm->pick_state() == robot::PickState::kLift ||
              arm->pick_state() == robot::PickState::kToPlace)
      << "no held object within " << steps << " frames";
  const std::uint64_t last_frame = service.loop().report().frame_index;
  const hal::MockHal& mock = *arm->mock();
  hal::GripperState held;
  mock.ReadGripperState(&held);
  ASSERT_TRUE(held.contact);

  service.Finish("signal", 0);  // what SIGTERM does
  std::fclose(trace);
  EXPECT_TRUE(service.settled_at_finish());

  // The commands after the stop, in order: the first is the quick stop; after it no joint
  // target and no gripper command (the fingers stay closed on the object); the drives end
  // disabled at standstill (their brakes holding).
  std::vector<hal::MockHal::Record> after;  // the newest records, oldest first
  for (std::size_t i = 0; i < mock.records().size(); ++i) after.push_back(mock.records()[i]);
  int quick_stop_at = -1;
  for (int i = static_cast<int>(after.size()) - 1; i >= 0; --i) {
    if (after[i].kind == hal::MockHal::CommandKind::kQuickStop) {
      quick_stop_at = i;
      break;
    }
  }
  ASSERT_GE(quick_stop_at, 1) << "no quick stop";
  EXPECT_TRUE(after[quick_stop_at].accepted);
  for (int i = 0; i < quick_stop_at; ++i) {
    EXPECT_NE(after[i].kind, hal::MockHal::CommandKind::kDeactivate) << "disabled before the stop";
    EXPECT_NE(after[i].kind, hal::MockHal::CommandKind::kShutdown);
  }
  for (std::size_t i = quick_stop_at + 1; i < after.size(); ++i) {
    EXPECT_NE(after[i].kind, hal::MockHal::CommandKind::kJointTargets) << "moved after the stop";
    EXPECT_NE(after[i].kind, hal::MockHal::CommandKind::kGripper) << "gripper after the stop";
  }
  EXPECT_EQ(after[quick_stop_at - 1].kind, hal::MockHal::CommandKind::kJointTargets)
      << "the arm was moving when it was stopped";
  hal::GripperState gs;
  mock.ReadGripperState(&gs);
  EXPECT_TRUE(gs.contact) << "the held object was let go";
  EXPECT_EQ(mock.state(), hal::HalState::kInactive);
  hal::JointStates js;
  mock.ReadJointStates(&js);
  for (int j = 0; j < js.count; ++j) {
    EXPECT_FALSE(js.enabled[j]) << "joint " << j;
    EXPECT_EQ(js.velocity[j], 0.0) << "joint " << j;
  }
  EXPECT_EQ(arm->pick_state(), robot::PickState::kSafeStopped);
  // The trace holds the last frame's records (flushed at the stop).
  const std::string text = testing::Slurp(trace_path);
  EXPECT_NE(text.find("\n" + std::to_string(last_frame) + ",frame,"), std::string::npos);
}

TEST(ServiceTest, SnapshotsEveryNFramesAndOnRequestIntoABoundedFolder) {
  Config config = io::LoadConfigFile(kSource + "/config/sim-perception.yaml");
  config.capture.synthetic.rate_hz = 0.0;
  config.loop.warmup_frames = 0;
  const std::string dir = testing::TempDir() + "/snapshots";
  std::filesystem::create_directories(dir);
  config.loop.snapshot_every = 4;
  config.loop.snapshot_dir = dir;
  config.loop.snapshot_max_files = 3;
  auto source = std::make_unique<SyntheticSource>(config.capture.synthetic, config.scene,
                                                  config.sensor, config.pipeline.camera.intrinsics);
  ASSERT_TRUE(source->Start().ok());
  Logger log(runtime::LogLevel::kWarning);
  RunService service(config, source.get(), &log, RunOutputs{});
  std::vector<std::string> names;
  std::uint64_t cursor = 0;
  runtime::TraceRecord records[256];
  int snapshot_spans = 0;
  for (int f = 0; f < 20; ++f) {
    if (f == 9) service.RequestSnapshot();  // as SIGUSR1 does
    ASSERT_EQ(service.Step(), RunEvent::kFrame);
    std::size_t n = 0;
    while ((n = service.loop().trace().Read(&cursor, records, 256)) > 0) {
      for (std::size_t i = 0; i < n; ++i) {
        if (records[i].stage == runtime::TraceStage::kSnapshot) {
          ++snapshot_spans;
          EXPECT_GE(records[i].end_ns, records[i].start_ns);
        }
      }
    }
    if (names.empty() || names.back() != service.snapshots().last_path()) {
      if (*service.snapshots().last_path() != '\0')
        names.push_back(service.snapshots().last_path());
    }
  }
  // Frames 3, 7, 11, 15, 19 (every 4th) and 9 (the request): six snapshots, six spans.
  EXPECT_EQ(service.snapshots().written(), 6);
  EXPECT_EQ(snapshot_spans, 6);
  ASSERT_EQ(names.size(), 6u);
  EXPECT_EQ(names[1], dir + "/snapshot-0000000007.png");
  EXPECT_EQ(names[2], dir + "/snapshot-0000000009.png");
  // Only the three newest are kept.
  for (int i = 0; i < 3; ++i) EXPECT_FALSE(std::filesystem::exists(names[i])) << names[i];
  for (int i = 3; i < 6; ++i) {
    const io::PngImage png = io::ReadPngFile(names[i]);
    EXPECT_EQ(png.width, 640) << names[i];
    EXPECT_EQ(png.height, 480);
    EXPECT_EQ(png.channels, 3);
  }
  service.Finish("frames", 0);
}

}  // namespace
}  // namespace sqgrasp::cli
