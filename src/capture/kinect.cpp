// The kinect FrameSource of kinect.hpp: the only file that includes libfreenect.
#include "sqgrasp/capture/kinect.hpp"

#include <dlfcn.h>
#include <libfreenect.h>
#include <sys/time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <thread>

namespace sqgrasp::capture {
namespace {

constexpr int kWidth = 640;
constexpr int kHeight = 480;
constexpr const char* kNoDevice =
    "kinect: no Kinect v1 found (freenect_num_devices = 0); is it plugged in, and is the user in "
    "group plugdev?";

freenect_context* Ctx(void* p) { return static_cast<freenect_context*>(p); }
freenect_device* Dev(void* p) { return static_cast<freenect_device*>(p); }

void DepthCallback(freenect_device* dev, void* /*depth*/, std::uint32_t timestamp) {
  static_cast<KinectSource*>(freenect_get_user(dev))->OnDepth(timestamp);
}

void VideoCallback(freenect_device* dev, void* /*rgb*/, std::uint32_t /*timestamp*/) {
  static_cast<KinectSource*>(freenect_get_user(dev))->OnVideo();
}

// Debian's fakenect does not export freenect_list_device_attributes; the real library does.
bool RunningOverFakenect() {
  return dlsym(RTLD_DEFAULT, "freenect_list_device_attributes") == nullptr;
}

void SleepSeconds(double s) {
  if (s > 0.0) std::this_thread::sleep_for(std::chrono::duration<double>(s));
}

}  // namespace

KinectSource::KinectSource(KinectOptions options, const Intrinsics& intrinsics)
    : options_(std::move(options)), table_(intrinsics) {}

KinectSource::~KinectSource() { Stop(); }

Status KinectSource::Start() {
  if (const Status s = options_.Validate(); !s.ok()) return s;
  if (table_.width() != kWidth || table_.height() != kHeight)
    return Status::Error(StatusCode::kInvalidArgument,
                         "kinect: the camera intrinsics must be 640x480 (got %dx%d)",
                         table_.width(), table_.height());
  replay_ = RunningOverFakenect();
  if (replay_) {
    // fakenect exits the process on either; say so instead.
    const char* path = std::getenv("FAKENECT_PATH");
    if (path == nullptr || *path == '\0')
      return Status::Error(StatusCode::kInvalidArgument,
                           "kinect: running over fakenect but FAKENECT_PATH is not set");
    std::error_code ec;
    if (!std::filesystem::is_regular_file(std::filesystem::path(path) / "INDEX.txt", ec))
      return Status::Error(StatusCode::kInvalidArgument, "%s: no INDEX.txt (FAKENECT_PATH)", path);
  }
  for (auto& b : depth_) b.assign(static_cast<std::size_t>(kWidth) * kHeight, 0);
  if (options_.rgb) {
    for (auto& b : video_) b.assign(static_cast<std::size_t>(kWidth) * kHeight * 3, 0);
  }
  delivered_ = 0;
  dropped_ = 0;
  ended_ = false;
  lost_ = false;
  const Status s = Open();
  if (!s.ok()) return s;
  started_ = true;
  return Status::Ok();
}

Status KinectSource::Open() {
  freenect_context* ctx = nullptr;
  if (const int r = freenect_init(&ctx, nullptr); r < 0 || ctx == nullptr)
    return Status::Error(StatusCode::kFault,
                         "kinect: freenect_init failed (%d): no USB access on this machine?", r);
  context_ = ctx;
  int subdevices = FREENECT_DEVICE_CAMERA;
  if (options_.set_tilt || options_.led >= 0) subdevices |= FREENECT_DEVICE_MOTOR;
  freenect_select_subdevices(ctx, static_cast<freenect_device_flags>(subdevices));
  const int count = freenect_num_devices(ctx);
  if (count <= 0) {
    Close();
    return Status::Error(StatusCode::kNotFound, "%s", kNoDevice);
  }
  freenect_device* dev = nullptr;
  const int opened =
      options_.serial.empty()
          ? freenect_open_device(ctx, &dev, options_.device_index)
          : freenect_open_device_by_camera_serial(ctx, &dev, options_.serial.c_str());
  if (opened < 0 || dev == nullptr) {
    Close();
    if (options_.serial.empty())
      return Status::Error(StatusCode::kNotFound,
                           "kinect: cannot open device %d of %d (freenect_open_device = %d); "
                           "is the user in group plugdev?",
                           options_.device_index, count, opened);
    return Status::Error(StatusCode::kNotFound,
                         "kinect: no Kinect with serial %s among %d (error %d)",
                         options_.serial.c_str(), count, opened);
  }
  device_ = dev;
  freenect_set_user(dev, this);
  if (options_.set_tilt) (void)freenect_set_tilt_degs(dev, options_.tilt_deg);
  if (options_.led >= 0)
    (void)freenect_set_led(dev, static_cast<freenect_led_options>(options_.led));

  depth_writing_ = 0;
  depth_complete_ = -1;
  depth_fresh_ = false;
  freenect_set_depth_callback(dev, DepthCallback);
  if (freenect_set_depth_mode(
          dev, freenect_find_depth_mode(FREENECT_RESOLUTION_MEDIUM, FREENECT_DEPTH_11BIT)) < 0 ||
      freenect_set_depth_buffer(dev, depth_[0].data()) < 0 || freenect_start_depth(dev) < 0) {
    Close();
    return Status::Error(StatusCode::kFault, "kinect: cannot start the depth stream");
  }
  if (options_.rgb) {
    video_writing_ = 0;
    video_complete_ = -1;
    freenect_set_video_callback(dev, VideoCallback);
    if (freenect_set_video_mode(
            dev, freenect_find_video_mode(FREENECT_RESOLUTION_MEDIUM, FREENECT_VIDEO_RGB)) < 0 ||
        freenect_set_video_buffer(dev, video_[0].data()) < 0 || freenect_start_video(dev) < 0) {
      Close();
      return Status::Error(StatusCode::kFault, "kinect: cannot start the RGB stream");
    }
  }
  last_frame_s_ = MonotonicSeconds();
  return Status::Ok();
}

void KinectSource::Close() {
  if (device_ != nullptr) {
    // On a device that is gone these fail; there is nothing more to do about it.
    (void)freenect_stop_depth(Dev(device_));
    if (options_.rgb) (void)freenect_stop_video(Dev(device_));
    (void)freenect_close_device(Dev(device_));
    device_ = nullptr;
  }
  if (context_ != nullptr) {
    (void)freenect_shutdown(Ctx(context_));
    context_ = nullptr;
  }
}

void KinectSource::Stop() {
  Close();
  started_ = false;
}

void KinectSource::OnDepth(std::uint32_t device_timestamp) {
  if (depth_fresh_) ++dropped_;  // the previous complete frame was never taken
  depth_complete_ = depth_writing_;
  depth_fresh_ = true;
  depth_timestamp_ = device_timestamp;
  depth_writing_ = 1 - depth_writing_;
  (void)freenect_set_depth_buffer(Dev(device_), depth_[depth_writing_].data());
}

void KinectSource::OnVideo() {
  video_complete_ = video_writing_;
  video_writing_ = 1 - video_writing_;
  (void)freenect_set_video_buffer(Dev(device_), video_[video_writing_].data());
}

void KinectSource::LoseDevice(const char* what, int code) {
  std::snprintf(note_, sizeof(note_), "kinect: device lost (%s, %d); retrying", what, code);
  Close();
  lost_ = true;
  backoff_ms_ = options_.reconnect_min_ms;
  reconnect_attempts_ = 0;
  lost_retry_at_s_ = MonotonicSeconds() + 1e-3 * backoff_ms_;
}

FrameStatus KinectSource::Next(OrganizedCloud& cloud, FrameInfo& info, int timeout_ms) {
  note_[0] = '\0';
  info.note = note_;
  info.dropped_total = dropped_;
  if (!started_ || ended_) return FrameStatus::kEndOfStream;
  const double deadline = MonotonicSeconds() + 1e-3 * std::max(timeout_ms, 0);
  if (lost_) {
    const double now = MonotonicSeconds();
    if (now < lost_retry_at_s_) {
      SleepSeconds(std::min(lost_retry_at_s_, deadline) - now);
      if (MonotonicSeconds() < lost_retry_at_s_) return FrameStatus::kDeviceLost;
    }
    ++reconnect_attempts_;
    if (const Status s = Open(); !s.ok()) {
      backoff_ms_ = std::min(2 * backoff_ms_, options_.reconnect_max_ms);
      lost_retry_at_s_ = MonotonicSeconds() + 1e-3 * backoff_ms_;
      return FrameStatus::kDeviceLost;
    }
    lost_ = false;
    reconnected_ = true;
    std::snprintf(note_, sizeof(note_), "kinect: device back after %d attempts",
                  reconnect_attempts_);
  }
  while (!depth_fresh_) {
    const double remaining = deadline - MonotonicSeconds();
    if (remaining <= 0.0) break;
    const double wait = std::min(remaining, 1e-3 * options_.poll_timeout_ms);
    timeval tv{};
    tv.tv_sec = static_cast<time_t>(wait);
    tv.tv_usec = static_cast<suseconds_t>((wait - static_cast<double>(tv.tv_sec)) * 1e6);
    const int r = freenect_process_events_timeout(Ctx(context_), &tv);
    if (r < 0) {
      if (replay_ && r == -1) {
        ended_ = true;  // fakenect: no more lines in INDEX.txt
        return FrameStatus::kEndOfStream;
      }
      LoseDevice("freenect_process_events", r);
      return FrameStatus::kDeviceLost;
    }
  }
  if (!depth_fresh_) {
    if (MonotonicSeconds() - last_frame_s_ > kStallSeconds) {
      LoseDevice("no depth frame for 2 s", 0);
      return FrameStatus::kDeviceLost;
    }
    return FrameStatus::kNoFrameYet;
  }
  depth_fresh_ = false;
  last_frame_s_ = MonotonicSeconds();
  const std::uint16_t* raw = depth_[depth_complete_].data();
  if (table_.Convert(raw, cloud) < 0) {
    std::snprintf(note_, sizeof(note_), "kinect: the cloud holds %zu points, a frame has %d",
                  cloud.capacity(), kWidth * kHeight);
    return FrameStatus::kNoFrameYet;
  }
  info.has_rgb = false;
  if (options_.rgb && cloud.has_rgb() && video_complete_ >= 0) {
    const std::uint8_t* rgb = video_[video_complete_].data();
    for (std::size_t i = 0; i < cloud.size(); ++i, rgb += 3)
      cloud.rgb(i) = Rgb{rgb[0], rgb[1], rgb[2]};
    info.has_rgb = true;
  }
  info.frame_index = delivered_++;
  info.timestamp_s = last_frame_s_;
  info.device_timestamp = depth_timestamp_;
  info.source_index = 0;
  info.dropped_total = dropped_;
  info.skipped_total = 0;
  info.reconnected = reconnected_;
  reconnected_ = false;
  CountFinite(cloud, info);
  return FrameStatus::kFrame;
}

}  // namespace sqgrasp::capture
