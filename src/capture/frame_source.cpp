// FrameStatus names, the finite-pixel count of frame_source.hpp and the validity checks of
// capture_options.hpp.
#include "sqgrasp/capture/frame_source.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

#include "sqgrasp/capture/capture_options.hpp"

namespace sqgrasp::capture {

const char* ToString(FrameStatus status) {
  switch (status) {
    case FrameStatus::kFrame:
      return "frame";
    case FrameStatus::kNoFrameYet:
      return "no_frame_yet";
    case FrameStatus::kEndOfStream:
      return "end_of_stream";
    case FrameStatus::kDeviceLost:
      return "device_lost";
  }
  return "?";
}

const char* ToString(SourceKind kind) {
  switch (kind) {
    case SourceKind::kKinect:
      return "kinect";
    case SourceKind::kPcd:
      return "pcd";
    case SourceKind::kSynthetic:
      return "synthetic";
  }
  return "?";
}

double MonotonicSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

void FramePacer::Start(double rate_hz) {
  period_s_ = rate_hz > 0.0 ? 1.0 / rate_hz : 0.0;
  next_due_s_ = MonotonicSeconds();
}

bool FramePacer::WaitDue(int timeout_ms) {
  if (period_s_ <= 0.0) return true;
  const double now = MonotonicSeconds();
  const double wait = next_due_s_ - now;
  if (wait > 1e-3 * timeout_ms) {
    std::this_thread::sleep_for(std::chrono::duration<double>(1e-3 * timeout_ms));
    return false;
  }
  if (wait > 0.0) std::this_thread::sleep_for(std::chrono::duration<double>(wait));
  // A caller that fell behind does not get a burst of frames to catch up.
  next_due_s_ = std::max(next_due_s_, now - period_s_) + period_s_;
  return true;
}

void CountFinite(const OrganizedCloud& cloud, FrameInfo& info) {
  info.finite = cloud.CountFinite();
  info.mostly_missing =
      static_cast<double>(info.finite) < kMostlyMissingFinite * static_cast<double>(cloud.size());
}

Status KinectOptions::Validate() const {
  if (device_index < 0) return Status::Error(StatusCode::kInvalidArgument, "device_index: < 0");
  if (set_tilt && !(tilt_deg >= -30.0 && tilt_deg <= 30.0))
    return Status::Error(StatusCode::kInvalidArgument, "tilt_deg: outside [-30, 30]");
  if (led < -1 || led > 6) return Status::Error(StatusCode::kInvalidArgument, "led: outside -1..6");
  if (poll_timeout_ms < 1 || poll_timeout_ms > 1000)
    return Status::Error(StatusCode::kInvalidArgument, "poll_timeout_ms: outside 1..1000");
  if (reconnect_min_ms < 1 || reconnect_max_ms < reconnect_min_ms)
    return Status::Error(StatusCode::kInvalidArgument,
                         "reconnect_min_ms: must be >= 1 and <= reconnect_max_ms");
  return Status::Ok();
}

Status PcdSourceOptions::Validate() const {
  const int given = (files.empty() ? 0 : 1) + (folder.empty() ? 0 : 1) + (glob.empty() ? 0 : 1);
  if (given != 1)
    return Status::Error(StatusCode::kInvalidArgument,
                         "files: give exactly one of files, folder, glob (%d given)", given);
  if (!(rate_hz >= 0.0 && rate_hz <= 1000.0))
    return Status::Error(StatusCode::kInvalidArgument, "rate_hz: outside 0..1000");
  if (memory_budget_mb < 0)
    return Status::Error(StatusCode::kInvalidArgument, "memory_budget_mb: < 0");
  return Status::Ok();
}

Status SyntheticSourceOptions::Validate() const {
  if (frames < 1) return Status::Error(StatusCode::kInvalidArgument, "frames: < 1");
  if (objects < 0) return Status::Error(StatusCode::kInvalidArgument, "objects: < 0");
  if ((kinds & 0xffu) == 0)
    return Status::Error(StatusCode::kInvalidArgument, "kinds: no kind selected");
  if (!(distance_min >= 0.3 && distance_max <= 5.0 && distance_min <= distance_max))
    return Status::Error(StatusCode::kInvalidArgument,
                         "distance_min: need 0.3 <= distance_min <= distance_max <= 5");
  if (!(elevation_min_deg >= 5.0 && elevation_max_deg <= 90.0 &&
        elevation_min_deg <= elevation_max_deg))
    return Status::Error(StatusCode::kInvalidArgument,
                         "elevation_min_deg: need 5 <= elevation_min_deg <= "
                         "elevation_max_deg <= 90");
  if (!(rate_hz >= 0.0 && rate_hz <= 1000.0))
    return Status::Error(StatusCode::kInvalidArgument, "rate_hz: outside 0..1000");
  return Status::Ok();
}

Status CaptureOptions::Validate() const {
  switch (source) {
    case SourceKind::kKinect:
      return kinect.Validate();
    case SourceKind::kPcd:
      return pcd.Validate();
    case SourceKind::kSynthetic:
      return synthetic.Validate();
  }
  return Status::Ok();
}

}  // namespace sqgrasp::capture
