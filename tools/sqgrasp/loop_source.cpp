// The configured FrameSource for the loop.
#include "loop_source.hpp"

#include <string>

#include "cli.hpp"
#include "sqgrasp/capture/kinect.hpp"
#include "sqgrasp/capture/pcd_source.hpp"
#include "sqgrasp/sim/synthetic_source.hpp"

namespace sqgrasp::cli {

std::unique_ptr<capture::FrameSource> MakeFrameSource(const Config& config) {
  const capture::CaptureOptions& options = config.capture;
  const Intrinsics& intrinsics = config.pipeline.camera.intrinsics;
  std::unique_ptr<capture::FrameSource> source;
  switch (options.source) {
    case capture::SourceKind::kKinect:
      source = std::make_unique<capture::KinectSource>(options.kinect, intrinsics);
      break;
    case capture::SourceKind::kPcd:
      source = std::make_unique<capture::PcdSource>(options.pcd);
      break;
    case capture::SourceKind::kSynthetic:
      source = std::make_unique<SyntheticSource>(options.synthetic, config.scene, config.sensor,
                                                 intrinsics);
      break;
  }
  return source;
}

std::unique_ptr<capture::FrameSource> StartFrameSource(const Config& config, Logger& log) {
  const capture::CaptureOptions& options = config.capture;
  if (const Status s = options.Validate(); !s.ok()) {
    throw UsageError(std::string("configuration: capture.") + s.reason());
  }
  std::unique_ptr<capture::FrameSource> source = MakeFrameSource(config);
  if (const Status s = source->Start(); !s.ok()) {
    const bool hardware =
        options.source == capture::SourceKind::kKinect && s.code() != StatusCode::kInvalidArgument;
    if (hardware) throw HardwareError(std::string(source->name()) + ": " + s.reason());
    throw UsageError(std::string(source->name()) + ": " + s.reason());
  }
  if (const auto* pcd = dynamic_cast<const capture::PcdSource*>(source.get())) {
    for (const std::string& w : pcd->start_warnings())
      log.Log(runtime::LogLevel::kWarning, "skipped %s", w.c_str());
  }
  return source;
}

}  // namespace sqgrasp::cli
