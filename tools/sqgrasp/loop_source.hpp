// The frame source of the configuration's capture section, started, for the per-frame loop
// of `sqgrasp run` and `sqgrasp latency`.
#pragma once

#include <memory>

#include "service.hpp"
#include "sqgrasp/capture/frame_source.hpp"
#include "sqgrasp/io/config.hpp"

namespace sqgrasp::cli {

// The source the capture section names, not started (`sqgrasp capture` and the loop).
std::unique_ptr<capture::FrameSource> MakeFrameSource(const Config& config);

// Opens and starts the configured source. A source that cannot start from its files or
// options is a UsageError; a missing or failing camera a HardwareError (exit 4).
std::unique_ptr<capture::FrameSource> StartFrameSource(const Config& config, Logger& log);

class HardwareError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace sqgrasp::cli
