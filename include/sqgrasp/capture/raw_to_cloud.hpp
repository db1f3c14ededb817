// Raw Kinect v1 depth (11-bit disparity per pixel, kinect_depth.hpp) to an organized
// cloud, through tables computed once: depth of every raw value (Burrus, 2048 entries)
// and the ray of every pixel (x/z, y/z by the pinhole model of core/cloud.hpp). Per
// pixel this is one lookup and two multiplications.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "sqgrasp/core/cloud.hpp"

namespace sqgrasp::capture {

class RawToCloudTable {
 public:
  // Tables for `intrinsics` (width x height pixels). Raw values outside 0..2046 and
  // those without a positive depth give no reading; so do depths outside
  // [min_range, max_range] metres (0 = no limit).
  explicit RawToCloudTable(const Intrinsics& intrinsics, double min_range = 0.0,
                           double max_range = 0.0);

  int width() const { return width_; }
  int height() const { return height_; }
  // Depth (m) of a raw value, 0 for no reading.
  float DepthOf(std::uint16_t raw) const { return raw < kTableSize ? depth_[raw] : 0.0f; }

  // Fills `cloud` (reshaped to width x height; its capacity must hold them) from
  // width * height raw values in row-major order, the device's pixel order (not flipped).
  // Pixels without a reading become NaN. Returns the number of finite points, or -1 when
  // the cloud is too small. No allocation.
  long Convert(const std::uint16_t* raw, OrganizedCloud& cloud) const;

 private:
  static constexpr std::uint16_t kTableSize = 2048;
  int width_{0};
  int height_{0};
  std::vector<float> depth_;  // kTableSize entries
  std::vector<float> ray_x_;  // per column: (u - cx) / fx
  std::vector<float> ray_y_;  // per row: (v - cy) / fy
};

}  // namespace sqgrasp::capture
