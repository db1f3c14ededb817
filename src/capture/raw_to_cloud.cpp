// The raw-disparity-to-cloud tables of raw_to_cloud.hpp.
#include "sqgrasp/capture/raw_to_cloud.hpp"

#include "sqgrasp/capture/kinect_depth.hpp"

namespace sqgrasp::capture {

RawToCloudTable::RawToCloudTable(const Intrinsics& intrinsics, double min_range, double max_range)
    : width_(intrinsics.width),
      height_(intrinsics.height),
      depth_(kTableSize, 0.0f),
      ray_x_(static_cast<std::size_t>(intrinsics.width)),
      ray_y_(static_cast<std::size_t>(intrinsics.height)) {
  for (int raw = 0; raw < kTableSize; ++raw) {
    const double z = kinect::DepthFromRaw(static_cast<std::uint16_t>(raw));
    const bool in_range =
        z > 0.0 && (min_range <= 0.0 || z >= min_range) && (max_range <= 0.0 || z <= max_range);
    depth_[static_cast<std::size_t>(raw)] = in_range ? static_cast<float>(z) : 0.0f;
  }
  for (int u = 0; u < width_; ++u) {
    ray_x_[static_cast<std::size_t>(u)] = static_cast<float>((u - intrinsics.cx) / intrinsics.fx);
  }
  for (int v = 0; v < height_; ++v) {
    ray_y_[static_cast<std::size_t>(v)] = static_cast<float>((v - intrinsics.cy) / intrinsics.fy);
  }
}

long RawToCloudTable::Convert(const std::uint16_t* raw, OrganizedCloud& cloud) const {
  // Every point is written below, so a cloud already of this shape skips Reset's clearing.
  if ((cloud.width() != width_ || cloud.height() != height_) && !cloud.Reset(width_, height_)) {
    return -1;
  }
  const Point3f nan = NanPoint();
  Point3f* out = cloud.data();
  long finite = 0;
  for (int v = 0; v < height_; ++v) {
    const float ry = ray_y_[static_cast<std::size_t>(v)];
    for (int u = 0; u < width_; ++u, ++raw, ++out) {
      const float z = *raw < kTableSize ? depth_[*raw] : 0.0f;
      if (z > 0.0f) {
        *out = Point3f(ray_x_[static_cast<std::size_t>(u)] * z, ry * z, z);
        ++finite;
      } else {
        *out = nan;
      }
    }
  }
  return finite;
}

}  // namespace sqgrasp::capture
