// The fault matrix (issue 18): each row injects one fault through the mock HAL, the CANopen
// master against the drive simulator on the in-process bus (simulated clock), or the
// sqgrasp-drive-sim process over loopback UDP (bus time, the wall clock), and reports the
// safe outcome it ended in, the time it took to get there and every target commanded
// outside the limits. tests/robot/fault_matrix_test.cpp asserts each row; bench_faults
// prints the table.
//
// Every row checks every joint and gripper target the master puts on the bus (the command
// RPDO) or the pick sequence gives the HAL against the configured limits, and checks that
// after the fault nothing but quick stop or disable voltage is sent to any drive. The
// in-process rows run the simulator's drives with no reaction of their own to losing the
// master (0x6007 ignored, as a drive may do), so that only the master's controlwords stop
// them. Time to the safe state: from the injection until the HAL has reported the fault,
// confirmed the stop from feedback and every simulated drive is stopped (not in operation
// enabled, quick stop active or fault reaction active).
#pragma once

#include <string>
#include <vector>

namespace sqgrasp::faults {

struct RowResult {
  std::string outcome;       // "quick stop", "disable", "retry", "skip", "as configured", ...
  std::string failed;        // the first check of the row that did not hold; "" when all held
  bool reached_safe{false};  // the safe state came within the row's limit (no hang)
  double detect_ms{-1.0};    // injection -> the fault reported (-1: not measured)
  double safe_ms{-1.0};      // injection -> the safe state
  double bound_ms{0.0};      // what safe_ms must stay under
  long targets_checked{0};   // joint and gripper targets checked against the limits
  long outside_limits{0};    // ... of which outside them
  std::string note;          // the fault the HAL reported, or what the row saw
};

struct RunContext {
  std::string drive_sim_path;  // the sqgrasp-drive-sim program (the process rows)
};

struct Row {
  const char* name;      // the row's id, e.g. "bus-write-fails"
  const char* fault;     // what is injected, and through what
  const char* expected;  // the outcome the row must end in
  const char* clock;     // "simulated" or "bus (wall)"
  bool commands;         // the row moves the arm (targets_checked must be > 0)
  RowResult (*run)(const RunContext& context);
};

// Every row, in table order.
const std::vector<Row>& Rows();
// The row called `name`, or nullptr.
const Row* FindRow(const std::string& name);

}  // namespace sqgrasp::faults
