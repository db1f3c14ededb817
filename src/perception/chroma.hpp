// Private to the perception stages (segment.cpp, segment_parts.cpp, regions.cpp): the
// chromaticity their colour rules compare, r and g over r + g + b (the same under any
// shading).
#pragma once

#include <Eigen/Core>

#include "sqgrasp/core/cloud.hpp"

namespace sqgrasp {

// r + g + b below this: too dark for a chromaticity (and black: no colour at all).
inline constexpr int kMinChromaBrightness = 60;

// The mean chromaticity of the pixels pixel(0), ..., pixel(n - 1) of `cloud` bright enough
// to have one; false when none is or the cloud has no colour.
template <typename PixelAt>
bool MeanChromaOf(const OrganizedCloud& cloud, int n, PixelAt pixel, Eigen::Vector2f* chroma) {
  if (!cloud.has_rgb()) return false;
  double sr = 0.0, sg = 0.0;
  int count = 0;
  for (int j = 0; j < n; ++j) {
    const Rgb& c = cloud.rgb(static_cast<std::size_t>(pixel(j)));
    const int total = c.r + c.g + c.b;
    if (total < kMinChromaBrightness) continue;
    sr += static_cast<double>(c.r) / total;
    sg += static_cast<double>(c.g) / total;
    ++count;
  }
  if (count == 0) return false;
  *chroma = Eigen::Vector2f(static_cast<float>(sr / count), static_cast<float>(sg / count));
  return true;
}

}  // namespace sqgrasp
