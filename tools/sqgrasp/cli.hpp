// Shared command-line plumbing of the `sqgrasp` subcommands.
//
// Every subcommand is `int Run<Name>(Args&)`, listed in main.cpp. It throws
// UsageError for bad flags or values, and InputError for unreadable or malformed
// input; main() turns either into one line on stderr and exit code 2. Exit code 4 is
// reserved for hardware faults, 1 for unexpected internal errors.
#pragma once

#include <initializer_list>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "sqgrasp/io/config.hpp"
#include "sqgrasp/io/pcd.hpp"
#include "sqgrasp/io/ply.hpp"
#include "sqgrasp/pipeline/pipeline.hpp"

namespace sqgrasp::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitInternal = 1;
inline constexpr int kExitUsage = 2;
inline constexpr int kExitFault = 4;

class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Flags of one subcommand: "--name value", "--name=value" and boolean "--name".
// Declare each flag before Parse(); anything undeclared is a UsageError.
class Args {
 public:
  Args(std::string command, std::vector<std::string> argv)
      : command_(std::move(command)), argv_(std::move(argv)) {}

  const std::string& command() const { return command_; }

  // Parses argv against the declared flags. Returns false when --help was given
  // (the caller prints its usage and exits 0).
  bool Parse(std::initializer_list<const char*> value_flags,
             std::initializer_list<const char*> bool_flags, int max_positional = 0);

  bool Has(const std::string& flag) const;
  std::optional<std::string> Get(const std::string& flag) const;
  std::string Require(const std::string& flag) const;
  const std::vector<std::string>& positional() const { return positional_; }

  // Typed values; a malformed or out-of-range value is a UsageError naming the flag.
  double GetDouble(const std::string& flag, double fallback, double lo, double hi) const;
  long GetInt(const std::string& flag, long fallback, long lo, long hi) const;
  // "on" | "off" (also true/false, 1/0).
  bool GetOnOff(const std::string& flag, bool fallback) const;
  // Comma-separated numbers, exactly `count` of them, each finite and in [lo, hi].
  std::vector<double> GetList(const std::string& flag, int count, double lo, double hi) const;

 private:
  std::string command_;
  std::vector<std::string> argv_;
  std::vector<std::pair<std::string, std::string>> values_;
  std::vector<std::string> positional_;
};

// Text for a one-line message, always single-quoted, control bytes escaped (io::ShownPath).
std::string Quoted(std::string_view text);

// Refuses a malformed `--sim-fault` SPEC (the simulator's --fault syntax) as a UsageError
// before anything is started: overcurrent:NODE[:STATE], silent-heartbeat:NODE[:MS],
// no-sdo:NODE, gripper-empty; NODE 1..127, STATE a CiA 402 state name, MS 0..3600000.
void CheckSimFaultSpec(const std::string& spec);

// Loads --config FILE when given, else the built-in defaults (equal to
// config/sqgrasp.yaml). Configuration errors become a UsageError line.
Config LoadConfigOrDefault(const Args& args);

// Reads a whole file; throws InputError naming it when it cannot be read.
std::string ReadFile(const std::string& path);
// Writes a whole file (creating nothing but the file); throws InputError on failure.
void WriteFile(const std::string& path, const std::string& bytes);
// The pipeline for these options; invalid options become a UsageError line
// "configuration: ...".
std::unique_ptr<Pipeline> MakePipeline(const PipelineOptions& options);
// Reads a PCD file; throws InputError with the reader's line (file and problem) on failure.
// The header is read first: more than `max_points` points is refused before the data are
// read, naming `capacity` (the configuration keys that set max_points) when given.
io::PcdData ReadPcd(const std::string& path, std::size_t max_points = io::kMaxPcdPoints,
                    const char* capacity = nullptr);
// The points a frame may have: capacities.frame_width x frame_height.
std::size_t FramePoints(const Capacities& capacities);
// Writes a binary PLY file; throws InputError with the writer's line on failure.
void WritePly(const std::string& path, const io::PlyData& ply);

}  // namespace sqgrasp::cli
