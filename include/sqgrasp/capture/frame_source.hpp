// FrameSource: where the per-frame loop gets its next depth frame, whichever camera or
// recording is behind it (kinect.hpp, pcd_source.hpp, sim/synthetic_source.hpp).
//
// Lifecycle: Start() once (it may allocate, open devices, read files, render), then
// Next() per frame into a caller-owned OrganizedCloud sized at start (640x480 for a
// Kinect v1: organized, camera frame C, x right, y down, z forward, metres, NaN where the
// pixel has no reading), then Stop(). Next() never throws and allocates nothing in
// sqgrasp's own code; every wait inside it has a bound (its timeout).
#pragma once

#include <cstddef>
#include <cstdint>

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/core/cloud.hpp"

namespace sqgrasp::capture {

enum class FrameStatus : std::uint8_t {
  kFrame,        // a new frame is in the cloud and the FrameInfo
  kNoFrameYet,   // nothing new within the timeout; call again
  kEndOfStream,  // a finite source (recording, file list without repeat) has ended cleanly
  kDeviceLost,   // the device went away; the source retries with a bounded backoff
};

const char* ToString(FrameStatus status);

// Fewer finite pixels than this share of the frame: FrameInfo::mostly_missing.
inline constexpr double kMostlyMissingFinite = 0.10;

// What the source knows about the frame it delivered (and about itself).
struct FrameInfo {
  std::uint64_t frame_index{0};  // frames delivered since Start(), from 0
  // Monotonic clock (std::chrono::steady_clock) when the frame was complete, seconds.
  double timestamp_s{0.0};
  // The device's own frame timestamp (Kinect: its tick counter; 0 when it has none).
  std::uint32_t device_timestamp{0};
  // Which recorded item it is: file index of a pcd source, ring slot of the synthetic
  // source, 0 for a camera.
  std::size_t source_index{0};
  std::uint64_t dropped_total{0};  // complete frames overwritten before Next() took them
  std::uint64_t skipped_total{0};  // unreadable files skipped (pcd source)
  std::size_t finite{0};           // pixels with a reading
  bool mostly_missing{false};      // finite < kMostlyMissingFinite of the pixels
  bool has_rgb{false};             // the cloud's colours belong to this frame
  bool reconnected{false};         // first frame after the device came back
  // A message for the operator about this call (a skipped file, a lost or regained
  // device), or empty. Points into the source's fixed buffer, valid until the next call.
  const char* note{""};
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  // Opens the device or reads the files; an error names what is wrong.
  virtual Status Start() = 0;
  // The next frame into `cloud` (its capacity must hold the source's width x height;
  // colours are written only when the cloud has them). Waits at most timeout_ms.
  virtual FrameStatus Next(OrganizedCloud& cloud, FrameInfo& info, int timeout_ms) = 0;
  virtual void Stop() = 0;
  // "kinect", "pcd", "synthetic" (plus detail such as "kinect (fakenect replay)").
  virtual const char* name() const = 0;
};

// std::chrono::steady_clock now, seconds (the clock of FrameInfo::timestamp_s).
double MonotonicSeconds();

// Paces a source at rate_hz (0 = no pacing): frame k is due at start + k / rate_hz.
class FramePacer {
 public:
  void Start(double rate_hz);
  // Sleeps until the next frame is due, at most timeout_ms; true when it is due (and
  // counts it), false when the timeout came first.
  bool WaitDue(int timeout_ms);

 private:
  double period_s_{0.0};
  double next_due_s_{0.0};
};

// Counts the finite pixels of a delivered frame and sets finite / mostly_missing.
void CountFinite(const OrganizedCloud& cloud, FrameInfo& info);

}  // namespace sqgrasp::capture
