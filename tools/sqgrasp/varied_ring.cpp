// The varied ring of synthetic frames (see varied_ring.hpp).
#include "varied_ring.hpp"

#include <algorithm>
#include <limits>
#include <utility>

#include "sqgrasp/sim/synthetic_source.hpp"

namespace sqgrasp::cli {

Status RenderVariedScene(int objects, std::uint64_t seed, OrganizedCloud* cloud) {
  capture::SyntheticSourceOptions o;
  o.seed = seed;
  o.objects = objects;
  SceneOptions base;
  if (objects > 10) {  // room for a crowd: the whole table top
    base.clutter_length = 1.0;
    base.clutter_width = 0.7;
    base.max_attempts = 4000;
  }
  SyntheticFrame frame;
  const Status s =
      RenderSyntheticFrame(o, base, SensorOptions{}, Intrinsics::KinectV1Depth(), 0, &frame);
  if (s.ok()) *cloud = std::move(frame.frame.cloud);
  return s;
}

VariedRingSource::VariedRingSource(int size, std::uint64_t seed) {
  size = std::max(size, 2);
  for (int k = 0; k + 1 < size; ++k) {
    const int objects = kVariedCounts[k % 11];
    OrganizedCloud cloud;
    const Status s = RenderVariedScene(objects, seed + static_cast<std::uint64_t>(k), &cloud);
    if (!s.ok()) {
      status_ = Status::Error(StatusCode::kInvalidArgument, "scene %d (%d objects): %s", k, objects,
                              s.reason());
      return;
    }
    ring_.push_back(std::move(cloud));
    objects_.push_back(objects);
  }
  OrganizedCloud nan = ring_.front();
  const float q = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t i = 0; i < nan.size(); ++i) nan[i] = Eigen::Vector3f(q, q, q);
  ring_.push_back(nan);
  objects_.push_back(0);
}

VariedRingSource::VariedRingSource(std::vector<OrganizedCloud> ring)
    : ring_(std::move(ring)), objects_(ring_.size(), -1) {}

capture::FrameStatus VariedRingSource::Next(OrganizedCloud& cloud, capture::FrameInfo& info,
                                            int /*timeout_ms*/) {
  if (ring_.empty()) return capture::FrameStatus::kEndOfStream;
  const std::size_t slot = delivered_ % ring_.size();
  const OrganizedCloud& from = ring_[slot];
  if (cloud.width() != from.width() || cloud.height() != from.height()) {
    if (!cloud.Reset(from.width(), from.height())) return capture::FrameStatus::kEndOfStream;
  }
  std::copy_n(from.data(), from.size(), cloud.data());
  info.frame_index = delivered_++;
  info.timestamp_s = capture::MonotonicSeconds();
  info.source_index = slot;
  capture::CountFinite(cloud, info);
  return capture::FrameStatus::kFrame;
}

}  // namespace sqgrasp::cli
