// bench_soak: the whole process of `sqgrasp run --config config/sim.yaml` (the same
// RunService: loop, arm, per-frame JSON lines, trace, log lines, snapshots) over many frames
// of varied synthetic scenes (a ring of 0 to 30 objects of every kind, an empty table, an
// all-NaN frame), the arm picking whenever it is idle on a simulated clock (one Kinect
// period of arm time per frame, so that motion does not run at wall-clock speed).
//
// Prints the frames, the heap allocations after warm-up (malloc, calloc, realloc and every
// operator new of the process, counted by tests/support/alloc_counter), the resident memory at the
// start of the measured frames, at the end and its maximum, the deadline misses per 10,000 frames,
// the picks attempted and placed, and the frames per second. Exits 1 when anything allocated after
// warm-up or the resident memory grew by more than --max-rss-growth-mb.
//
//   bench_soak [--frames N] [--ring K] [--config FILE] [--arm sim|mock] [--perceive]
//              [--snapshot-dir DIR] [--max-rss-growth-mb M]
#include <fcntl.h>
#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>
#include <string>

#include "alloc_counter.hpp"
#include "bench_common.hpp"
#include "run_service.hpp"
#include "sqgrasp/io/config_file.hpp"
#include "varied_ring.hpp"

namespace {

// Resident set size now, MiB (/proc/self/statm; no allocation).
double RssMiB() {
  char buf[128];
  const int fd = open("/proc/self/statm", O_RDONLY);
  if (fd < 0) return 0.0;
  const ssize_t n = read(fd, buf, sizeof(buf) - 1);
  close(fd);
  if (n <= 0) return 0.0;
  buf[n] = '\0';
  unsigned long size = 0, resident = 0;
  if (std::sscanf(buf, "%lu %lu", &size, &resident) != 2) return 0.0;
  return static_cast<double>(resident) * static_cast<double>(sysconf(_SC_PAGESIZE)) / 1048576.0;
}

double MaxRssMiB() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;
}

double CpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

int Usage() {
  std::fprintf(stderr,
               "usage: bench_soak [--frames N] [--ring K] [--config FILE] [--arm sim|mock] "
               "[--perceive] [--snapshot-dir DIR] [--max-rss-growth-mb M]\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace sqgrasp;
  using bench::ParseWhole;
  long frames = 100000;
  int ring = 24;
  std::string config_path = std::string(SQGRASP_SOURCE_DIR) + "/config/sim.yaml";
  std::string arm = "";
  std::string snapshot_dir;
  bool perceive = false;
  double max_growth_mb = 8.0;
  for (int i = 1; i < argc; ++i) {
    const bool more = i + 1 < argc;
    if (!std::strcmp(argv[i], "--frames") && more && ParseWhole(argv[i + 1], 1) > 0) {
      frames = ParseWhole(argv[++i], 1);
    } else if (!std::strcmp(argv[i], "--ring") && more && ParseWhole(argv[i + 1], 2) > 0) {
      ring = static_cast<int>(ParseWhole(argv[++i], 2));
    } else if (!std::strcmp(argv[i], "--config") && more) {
      config_path = argv[++i];
    } else if (!std::strcmp(argv[i], "--arm") && more) {
      arm = argv[++i];
      if (arm != "sim" && arm != "mock") return Usage();
    } else if (!std::strcmp(argv[i], "--snapshot-dir") && more) {
      snapshot_dir = argv[++i];
    } else if (!std::strcmp(argv[i], "--max-rss-growth-mb") && more) {
      max_growth_mb = std::atof(argv[++i]);
    } else if (!std::strcmp(argv[i], "--perceive")) {
      perceive = true;
    } else {
      return Usage();
    }
  }
  Config config;
  try {
    config = io::LoadConfigFile(config_path);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_soak: %s\n", e.what());
    return 2;
  }
  config.pipeline.capacities.max_objects = std::max(config.pipeline.capacities.max_objects, 40);
  if (arm == "mock") config.loop.arm = runtime::ArmKind::kMock;
  if (arm == "sim") config.loop.arm = runtime::ArmKind::kSim;
  if (config.loop.arm == runtime::ArmKind::kNone) config.loop.arm = runtime::ArmKind::kSim;
  if (perceive) config.loop.while_moving = runtime::WhileMoving::kPerceive;
  config.loop.trace_records = 4096;
  if (!snapshot_dir.empty()) {
    config.loop.snapshot_dir = snapshot_dir;
    config.loop.snapshot_every = 1000;
    config.loop.snapshot_max_files = 10;
  }
  config.log.level = runtime::LogLevel::kWarning;  // the notices of every miss: not here

  cli::VariedRingSource source(ring, 100);
  if (const Status s = source.Start(); !s.ok()) {
    std::fprintf(stderr, "bench_soak: %s\n", s.reason());
    return 2;
  }
  std::FILE* sink = std::fopen("/dev/null", "w");
  static char sink_buffer[1 << 16];
  std::setvbuf(sink, sink_buffer, _IOFBF, sizeof(sink_buffer));
  cli::Logger log(config.log.level);
  cli::RunOutputs outputs;
  outputs.report = sink;  // the per-frame JSON lines and the trace, written as `run` does
  outputs.json = true;
  outputs.trace = sink;
  outputs.window = 65536;
  outputs.simulated_arm_period_us = 33333;
  std::unique_ptr<cli::RunService> service;
  try {
    service = std::make_unique<cli::RunService>(config, &source, &log, outputs);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_soak: %s\n", e.what());
    return 2;
  }
  const cli::PickActuator* a = service->arm();
  std::printf(
      "bench_soak: %ld frames of a ring of %d varied synthetic scenes, arm %s on a "
      "simulated clock (33.3 ms per frame), while moving %s, deadline %.1f ms\n",
      frames, ring, config.loop.arm == runtime::ArmKind::kMock ? "mock HAL" : "drive simulator",
      config.loop.while_moving == runtime::WhileMoving::kPause ? "pause" : "perceive",
      config.loop.deadline_ms);
  std::fflush(stdout);

  // Warm-up: twice round the ring and one whole pick.
  long steps = 0;
  while (steps < 100000 && (service->reported() < static_cast<std::uint64_t>(2 * ring) ||
                            a->picks_started() < 1 || !a->idle())) {
    service->Step();
    ++steps;
  }
  const int picks0 = a->picks_started();
  const int placed0 = a->picks_placed();
  const int safe0 = a->safe_stops();
  const std::uint64_t frames0 = service->reported();
  const std::uint64_t misses0 = service->misses();
  const std::uint64_t perceived0 = service->loop().counters().perceived;
  const double rss_start = RssMiB();
  const double cpu0 = CpuSeconds();
  const auto wall0 = std::chrono::steady_clock::now();
  const std::size_t allocations0 = testing::AllocationCount();
  double rss_max = rss_start;
  std::uint64_t paused_misses = 0;  // frames paused for the arm over the deadline (wall clock)
  while (service->reported() < frames0 + static_cast<std::uint64_t>(frames)) {
    if (service->Step() == cli::RunEvent::kFrame) {
      const runtime::FrameReport& r = service->loop().report();
      paused_misses += r.paused && r.deadline_miss ? 1 : 0;
    }
    const std::uint64_t done = service->reported() - frames0;
    if (done % 1000 == 0 && done > 0) {
      const double rss = RssMiB();
      if (rss > rss_max) rss_max = rss;
      if (done % 10000 == 0) {
        char line[160];
        const int n = std::snprintf(
            line, sizeof(line), "  %llu frames, RSS %.1f MiB, %d picks, %.1f s wall\n",
            static_cast<unsigned long long>(done), rss, a->picks_started() - picks0,
            std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count());
        (void)!write(STDOUT_FILENO, line, static_cast<std::size_t>(n));
      }
    }
  }
  const std::size_t allocations = testing::AllocationCount() - allocations0;
  const double rss_end = RssMiB();
  if (rss_end > rss_max) rss_max = rss_end;
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  const double cpu = CpuSeconds() - cpu0;
  const std::uint64_t measured = service->reported() - frames0;
  const std::uint64_t misses = service->misses() - misses0;
  const std::uint64_t perceived = service->loop().counters().perceived - perceived0;
  const int picks = a->picks_started() - picks0;
  const int placed = a->picks_placed() - placed0;
  const int safe_stops = a->safe_stops() - safe0;
  service->Finish("frames", 0);

  std::printf("frames %llu (perceived %llu), warm-up %ld frames\n",
              static_cast<unsigned long long>(measured), static_cast<unsigned long long>(perceived),
              steps);
  std::printf("heap allocations after warm-up: %zu\n", allocations);
  std::printf("RSS: start %.1f MiB, end %.1f MiB, max %.1f MiB (peak of the process %.1f MiB)\n",
              rss_start, rss_end, rss_max, MaxRssMiB());
  const std::uint64_t perceived_misses = misses - paused_misses;
  std::printf(
      "deadline misses: %llu, %.1f per 10,000 frames; of the perceived frames %llu "
      "(%.1f per 10,000 perceived), of the frames paused for the arm %llu\n",
      static_cast<unsigned long long>(misses), 1e4 * static_cast<double>(misses) / measured,
      static_cast<unsigned long long>(perceived_misses),
      perceived > 0 ? 1e4 * static_cast<double>(perceived_misses) / perceived : 0.0,
      static_cast<unsigned long long>(paused_misses));
  std::printf("picks attempted %d, placed %d, ended in a safe stop %d%s\n", picks, placed,
              safe_stops, a->faulted() ? " (a HAL fault stopped the arm for good)" : "");
  std::printf("snapshots %d\n", service->snapshots().written());
  std::printf("speed: %.1f frames/s wall, %.2f ms CPU per frame (process CPU time)\n",
              measured / wall, 1e3 * cpu / static_cast<double>(measured));
  const bool grew = rss_max - rss_start > max_growth_mb;
  if (allocations > 0) std::printf("FAIL: %zu heap allocations after warm-up\n", allocations);
  if (grew) {
    std::printf("FAIL: resident memory grew by %.1f MiB (bound %.1f MiB)\n", rss_max - rss_start,
                max_growth_mb);
  }
  std::fclose(sink);
  return allocations > 0 || grew ? 1 : 0;
}
