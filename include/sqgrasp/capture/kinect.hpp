// The kinect FrameSource: a Kinect v1 through libfreenect (Debian libfreenect-dev), or a
// recording replayed by Debian's fakenect library in its place (reference.md section 2).
//
// The loop thread stays in charge: Next() polls freenect_process_events_timeout itself
// (each wait at most poll_timeout_ms, the whole call at most its timeout); libfreenect
// writes into two depth buffers (and two RGB buffers) allocated at Start() and handed
// over with freenect_set_depth_buffer, and Next() converts the newest complete frame
// (11-bit raw disparity, Burrus, raw_to_cloud.hpp) into the caller's cloud. A complete
// frame that a newer one replaced before Next() took it is counted in dropped_total.
// RGB, when configured, is the newest complete colour image at that moment (the RGB
// camera's own pixels, not registered to depth); no depth frame waits for it.
//
// Errors: no device at Start() is kNotFound with the line
//   kinect: no Kinect v1 found (freenect_num_devices = 0); is it plugged in, and is the
//   user in group plugdev?
// (one line). A device lost while running (a libusb error, or no depth frame for
// kStallSeconds) makes Next() return kDeviceLost, and the following calls retry opening
// it every reconnect_min_ms, doubling up to reconnect_max_ms, until it is back (the first
// frame then has `reconnected`). Over fakenect (detected because it lacks
// freenect_list_device_attributes) the end of the recording (its -1) is kEndOfStream; FAKENECT_PATH
// unset or without INDEX.txt is an error at Start() (fakenect would exit the process).
// Motor and LED are touched only when configured. Next() allocates nothing in sqgrasp's
// code; libfreenect's own USB handling (and fakenect's file reading) allocate inside it.
#pragma once

#include <cstdint>
#include <vector>

#include "sqgrasp/capture/capture_options.hpp"
#include "sqgrasp/capture/frame_source.hpp"
#include "sqgrasp/capture/raw_to_cloud.hpp"

namespace sqgrasp::capture {

class KinectSource final : public FrameSource {
 public:
  // No depth frame for this long while streaming: the device is taken as lost.
  static constexpr double kStallSeconds = 2.0;

  explicit KinectSource(KinectOptions options,
                        const Intrinsics& intrinsics = Intrinsics::KinectV1Depth());
  ~KinectSource() override;
  KinectSource(const KinectSource&) = delete;
  KinectSource& operator=(const KinectSource&) = delete;

  Status Start() override;
  FrameStatus Next(OrganizedCloud& cloud, FrameInfo& info, int timeout_ms) override;
  void Stop() override;
  const char* name() const override { return replay_ ? "kinect (fakenect replay)" : "kinect"; }

  bool replay() const { return replay_; }

  // libfreenect's callbacks (called from inside Next()).
  void OnDepth(std::uint32_t device_timestamp);
  void OnVideo();

 private:
  Status Open();
  void Close();
  void LoseDevice(const char* what, int code);

  KinectOptions options_;
  RawToCloudTable table_;
  bool replay_{false};
  void* context_{nullptr};  // freenect_context*
  void* device_{nullptr};   // freenect_device*
  std::vector<std::uint16_t> depth_[2];
  std::vector<std::uint8_t> video_[2];
  int depth_writing_{0};  // the buffer libfreenect fills now
  int depth_complete_{-1};
  bool depth_fresh_{false};
  std::uint32_t depth_timestamp_{0};
  int video_writing_{0};
  int video_complete_{-1};
  bool started_{false};
  bool lost_{false};
  bool ended_{false};
  bool reconnected_{false};
  double lost_retry_at_s_{0.0};
  int backoff_ms_{0};
  int reconnect_attempts_{0};
  double last_frame_s_{0.0};
  std::uint64_t delivered_{0};
  std::uint64_t dropped_{0};
  char note_[Status::kReasonCapacity]{};
};

}  // namespace sqgrasp::capture
