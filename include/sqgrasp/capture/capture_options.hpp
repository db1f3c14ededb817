// The `capture` configuration section: which FrameSource to open and each source's keys
// (config/sqgrasp.yaml documents every key). Plain data, defaults in class.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "sqgrasp/base/status.hpp"

namespace sqgrasp::capture {

enum class SourceKind : std::uint8_t { kKinect, kPcd, kSynthetic };
const char* ToString(SourceKind kind);

// A Kinect v1 through libfreenect (kinect.hpp).
struct KinectOptions {
  int device_index{0};  // used when serial is empty
  std::string serial;   // camera serial number; empty = open by index
  bool rgb{false};      // also stream RGB (the depth frame never waits for it)
  // Motor and LED are left alone unless configured: set_tilt with tilt_deg in [-30, 30]
  // degrees; led 0..6 (libfreenect's freenect_led_options: off, green, red, yellow, blink
  // green, -, blink red-yellow), -1 = leave alone.
  bool set_tilt{false};
  double tilt_deg{0.0};
  int led{-1};
  int poll_timeout_ms{50};  // one freenect_process_events_timeout call waits at most this
  // After the device is lost: retry every reconnect_min_ms, doubling up to
  // reconnect_max_ms.
  int reconnect_min_ms{250};
  int reconnect_max_ms{4000};
  Status Validate() const;
};

// A sequence of PCD files (pcd_source.hpp).
struct PcdSourceOptions {
  // Files in this order; a folder (its *.pcd files, sorted by name); or a glob pattern
  // (`*` and `?` in the file name part, sorted). Exactly one of files / folder / glob.
  std::vector<std::string> files;
  std::string folder;
  std::string glob;
  double rate_hz{0.0};  // 0 = as fast as the caller asks
  bool repeat{false};   // start again after the last file instead of ending
  // Files whose total size fits are loaded once at start; otherwise each is read per frame
  // into a fixed buffer.
  int memory_budget_mb{512};
  Status Validate() const;
};

// The synthetic Kinect (sim/synthetic_source.hpp): scenes seed, seed + 1, ... pre-rendered
// into a ring at start.
struct SyntheticSourceOptions {
  std::uint64_t seed{1};
  int frames{8};               // scenes in the ring
  int objects{5};              // per scene
  std::uint32_t kinds{0xffu};  // bit set of sim's KindBit(kind); 0xff = all eight
  double distance_min{0.8};    // camera to table centre, metres
  double distance_max{1.0};
  double elevation_min_deg{40.0};  // above the table plane
  double elevation_max_deg{60.0};
  bool noise{true};      // every sensor defect of the `sensor` section, else none
  double rate_hz{30.0};  // 0 = as fast as the caller asks
  bool repeat{true};     // go round the ring again, else end after `frames`
  Status Validate() const;
};

struct CaptureOptions {
  SourceKind source{SourceKind::kSynthetic};
  KinectOptions kinect;
  PcdSourceOptions pcd;
  SyntheticSourceOptions synthetic;
  Status Validate() const;
};

}  // namespace sqgrasp::capture
