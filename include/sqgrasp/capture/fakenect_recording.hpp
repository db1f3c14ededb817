// Writes a folder that Debian's fakenect 0.5.3 replays in place of a Kinect
// (reference.md section 2; `sqgrasp record`).
//
// Frame k (from 0) is at time t_k = (k + 1) / 30 s and device timestamp k * 2000000 (the
// recorder's own choice: fakenect passes it through, nothing checks it). Its depth file is
// `d-<t_k, %.6f>-<timestamp>.pgm`: the line `P5 640 480 65535`, a newline, then 640x480
// raw 11-bit disparities as little-endian uint16 in the device's pixel order, exactly the
// device buffer. An RGB image, when given, is `r-<t_k - 1/60 s>-<timestamp>.ppm`
// (`P6 640 480 255`, then 640x480x3 bytes), listed before the depth file of the same
// frame, so a replayed depth frame finds its colour already there. INDEX.txt lists the files in
// that order, one name a line; Finish() writes it. Files INDEX.txt does not list (such as a
// ground_truth/ folder beside them) are ignored by fakenect.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "sqgrasp/core/cloud.hpp"
#include "sqgrasp/io/format_error.hpp"

namespace sqgrasp::capture {

inline constexpr int kRecordingWidth = 640;
inline constexpr int kRecordingHeight = 480;
inline constexpr double kRecordingFramePeriod = 1.0 / 30.0;

class FakenectRecordingWriter {
 public:
  // Creates `folder` when missing; throws io::FormatError "FOLDER: problem".
  explicit FakenectRecordingWriter(std::string folder);

  // Appends frame number frames() with 640 * 480 raw values (and optionally 640 * 480
  // colours). Throws io::FormatError naming the file on a write error.
  void Add(const std::uint16_t* raw, const Rgb* rgb = nullptr);
  // Writes INDEX.txt. Throws io::FormatError on a write error.
  void Finish();

  int frames() const { return frames_; }
  const std::string& folder() const { return folder_; }

 private:
  std::string folder_;
  std::vector<std::string> index_;
  int frames_{0};
};

// Raw disparity of a depth cloud (640x480): the nearest whole raw value of each pixel's z
// (kinect::RawFromDepth: round half to even), kNoReading for NaN and for depths outside
// the raw range.
void RawFromCloud(const OrganizedCloud& cloud, std::uint16_t* raw);

}  // namespace sqgrasp::capture
