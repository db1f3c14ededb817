// `sqgrasp`: the command-line front end. Dispatches to a subcommand and turns every
// error into one line on stderr with a documented exit code (see cli.hpp).
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "commands.hpp"

namespace sqgrasp::cli {
namespace {

constexpr Command kCommands[] = {
    {"version", "print the program version",
     [](Args& args) {
       if (!args.Parse({}, {})) {
         std::puts("usage: sqgrasp version");
         return kExitOk;
       }
       std::puts("sqgrasp 0.1.0");
       return kExitOk;
     }},
    {"demo", "the main job: the whole pipeline on the built-in demo scene", RunDemo},
    {"pick", "perceive one frame and run one pick-and-place on the arm", RunPick},
    {"run", "the per-frame loop as a service: capture, perceive, pick (JSON lines)", RunRun},
    {"latency", "per-stage latency of the loop, or of a trace of `run`", RunLatency},
    {"info", "describe a PCD file (size, encoding, fields, finite points, bounding box)", RunInfo},
    {"detect", "find the support plane and the objects on it, with poses (JSON)", RunDetect},
    {"fit", "fit a superquadric to a segmented cloud, or to each colour segment (JSON)", RunFit},
    {"hal", "CAN bus and CANopen drives: selftest of arm and gripper (JSON lines)", RunHal},
    {"scene", "render a synthetic Kinect frame of a cluttered table with ground truth", RunScene},
    {"capture", "take frames from the configured camera or recording (JSON lines)", RunCapture},
    {"record", "write a fakenect recording of synthetic scenes or PCD files", RunRecord},
};

void PrintUsage(std::FILE* out) {
  std::fputs(
      "usage: sqgrasp <command> [flags]   (sqgrasp <command> --help for its flags)\n\ncommands:\n",
      out);
  for (const Command& c : kCommands) std::fprintf(out, "  %-10s %s\n", c.name, c.summary);
}

}  // namespace
}  // namespace sqgrasp::cli

int main(int argc, char** argv) {
  using namespace sqgrasp::cli;
  if (argc < 2) {
    PrintUsage(stderr);
    return kExitUsage;
  }
  const std::string name = argv[1];
  if (name == "--help" || name == "-h" || name == "help") {
    PrintUsage(stdout);
    return kExitOk;
  }
  for (const Command& c : kCommands) {
    if (name != c.name) continue;
    Args args(name, std::vector<std::string>(argv + 2, argv + argc));
    try {
      return c.run(args);
    } catch (const UsageError& e) {
      std::fprintf(stderr, "sqgrasp %s: %s\n", c.name, e.what());
      return kExitUsage;
    } catch (const InputError& e) {
      std::fprintf(stderr, "sqgrasp %s: %s\n", c.name, e.what());
      return kExitUsage;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "sqgrasp %s: internal error: %s\n", c.name, e.what());
      return kExitInternal;
    }
  }
  std::fprintf(stderr, "sqgrasp: unknown command '%s' (see sqgrasp --help)\n", name.c_str());
  return kExitUsage;
}
