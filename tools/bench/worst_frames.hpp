// The adversarial frames of bench_worst, shared with the loop's deadline test: a flat table
// 1 m away seen straight down (640x480, fx = fy = 525, centre 319.5 / 239.5) and a height
// above it per pixel (NaN: no reading). Deterministic; header-only.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>

#include "sqgrasp/core/cloud.hpp"

namespace sqgrasp::bench {

inline constexpr int kWorstWidth = 640, kWorstHeight = 480;

// Height above the table of pixel (u, v) in metres, NaN for no reading.
using HeightFn = double (*)(int u, int v);

inline double Flat(int, int) { return 0.0; }
// 112 concentric square rings, 2 px wide, alternating 20 / 36 mm high.
inline double Rings(int u, int v) {
  const int r = std::max(std::abs(u - 320), std::abs(v - 240));
  if (r < 14 || r >= 238) return 0.0;
  return ((r - 14) / 2) % 2 ? 0.036 : 0.02;
}
// The same rings at three heights (20, 34.5, 49 mm): nested, not alternating.
inline double Steps(int u, int v) {
  const int r = std::max(std::abs(u - 320), std::abs(v - 240));
  if (r < 14 || r >= 238) return 0.0;
  return 0.02 + 0.0145 * (((r - 14) / 2) % 3);
}
// 16 px tiles alternating 20 / 36 mm.
inline double Checkerboard(int u, int v) {
  if (u <= 60 || u >= 580 || v <= 40 || v >= 440) return 0.0;
  return (u / 16 + v / 16) % 2 ? 0.02 : 0.036;
}
// Every pixel at a random height up to 5 cm (a fixed hash of the pixel).
inline double Speckle(int u, int v) {
  if (u <= 60 || u >= 580 || v <= 40 || v >= 440) return 0.0;
  std::uint64_t z = static_cast<std::uint64_t>(v) * kWorstWidth + static_cast<std::uint64_t>(u);
  z = (z + 0x9e3779b97f4a7c15ull) * 0xbf58476d1ce4e5b9ull;
  z ^= z >> 31;
  return 0.05 * static_cast<double>(z >> 11) * 0x1.0p-53;
}
inline double AllNan(int, int) { return std::numeric_limits<double>::quiet_NaN(); }

struct WorstFrame {
  const char* name;
  HeightFn height;
};
inline constexpr WorstFrame kWorstFrames[] = {{"table", Flat},      {"rings", Rings},
                                              {"steps", Steps},     {"checkerboard", Checkerboard},
                                              {"speckle", Speckle}, {"all NaN", AllNan}};

// Writes the frame of `height` into `cloud` (kWorstWidth x kWorstHeight, allocated by the
// caller); no allocation.
inline void FillWorstFrame(HeightFn height, OrganizedCloud* cloud) {
  constexpr double kF = 525.0, kCx = 319.5, kCy = 239.5, kTable = 1.0;
  for (int v = 0; v < kWorstHeight; ++v) {
    for (int u = 0; u < kWorstWidth; ++u) {
      const double z = kTable - height(u, v);
      cloud->at(u, v) =
          Eigen::Vector3f(static_cast<float>((u - kCx) / kF * z),
                          static_cast<float>((v - kCy) / kF * z), static_cast<float>(z));
    }
  }
}

}  // namespace sqgrasp::bench
