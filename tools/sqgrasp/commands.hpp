// The subcommands of `sqgrasp`, one source file each (cmd_<name>.cpp).
#pragma once

#include "cli.hpp"

namespace sqgrasp::cli {

struct Command {
  const char* name;
  const char* summary;
  int (*run)(Args& args);
};

// Add a subcommand: declare it here, implement it in cmd_<name>.cpp, list it in
// main.cpp's kCommands and in tools/CMakeLists.txt.

int RunInfo(Args& args);    // cmd_info.cpp: describe a PCD file
int RunDetect(Args& args);  // cmd_detect.cpp: plane, objects, poses of one frame
int RunFit(Args& args);     // cmd_fit.cpp: superquadric of a segmented cloud (or of each colour)
int RunHal(Args& args);     // cmd_hal.cpp: bring the CAN bus and the drives up (selftest)
int RunDemo(Args& args);    // cmd_demo.cpp: the main job on the built-in demo scene
int RunScene(Args& args);   // cmd_scene.cpp: synthetic Kinect frame with ground truth
int RunPick(Args& args);    // cmd_pick.cpp: perceive one frame, run one pick-and-place

// Capture (issue 12).
int RunCapture(Args& args);  // cmd_capture.cpp: take frames from the configured source
int RunRecord(Args& args);   // cmd_record.cpp: write a fakenect recording

// The per-frame loop (issue 13).
int RunRun(Args& args);      // cmd_run.cpp: the loop as a service
int RunLatency(Args& args);  // cmd_latency.cpp: per-stage latency of the loop or of a trace

}  // namespace sqgrasp::cli
