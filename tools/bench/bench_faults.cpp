// The fault matrix (issue 18, fault_matrix.hpp) as a table: each row's fault, the safe
// outcome it ended in against the expected one, the time from the injection to the fault
// being reported and to the safe state (simulated time on the in-process bus; the wall
// clock for the simulator process over UDP), and the joint and gripper targets commanded
// outside the limits out of those checked.
// Usage: bench_faults [ROW...]  (default: every row). Exit 1 when a row failed a check.
#include <unistd.h>

#include <climits>
#include <cstdio>
#include <string>

#include "fault_matrix.hpp"

int main(int argc, char** argv) {
  using namespace sqgrasp::faults;
  RunContext context;
  char exe[PATH_MAX] = {};
  const ssize_t n = ::readlink("/proc/self/exe", exe, sizeof(exe) - 1);
  std::string dir = n > 0 ? std::string(exe, static_cast<std::size_t>(n)) : std::string(".");
  dir = dir.substr(0, dir.rfind('/'));
  context.drive_sim_path = dir + "/sqgrasp-drive-sim";
  std::vector<const Row*> rows;
  for (int i = 1; i < argc; ++i) {
    const Row* r = FindRow(argv[i]);
    if (r == nullptr) {
      std::fprintf(stderr, "bench_faults: no row '%s'\n", argv[i]);
      return 2;
    }
    rows.push_back(r);
  }
  if (rows.empty()) {
    for (const Row& r : Rows()) rows.push_back(&r);
  }
  std::printf("%-32s %-14s %-14s %-11s %10s %10s %10s %14s\n", "row", "expected", "outcome",
              "clock", "detect ms", "safe ms", "bound ms", "outside/checked");
  int failed = 0;
  for (const Row* r : rows) {
    const RowResult res = r->run(context);
    const bool ok = res.failed.empty() && res.outcome == r->expected && res.reached_safe &&
                    (res.safe_ms < 0 || res.bound_ms <= 0 || res.safe_ms <= res.bound_ms);
    failed += !ok;
    char detect[16] = "-", safe[16] = "-", bound[16] = "-";
    if (res.detect_ms >= 0) std::snprintf(detect, sizeof(detect), "%.1f", res.detect_ms);
    if (res.safe_ms >= 0) std::snprintf(safe, sizeof(safe), "%.1f", res.safe_ms);
    if (res.bound_ms > 0) std::snprintf(bound, sizeof(bound), "%.0f", res.bound_ms);
    std::printf("%-32s %-14s %-14s %-11s %10s %10s %10s %7ld/%-7ld %s\n", r->name, r->expected,
                res.outcome.c_str(), r->clock, detect, safe, bound, res.outside_limits,
                res.targets_checked, ok ? "ok" : ("FAILED: " + res.failed).c_str());
    std::printf("    %s: %s\n", r->fault, res.note.c_str());
  }
  std::printf("%zu rows, %d failed\n", rows.size(), failed);
  return failed == 0 ? 0 : 1;
}
