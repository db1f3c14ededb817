// The synthetic FrameSource of synthetic_source.hpp.
#include "sqgrasp/sim/synthetic_source.hpp"

#include <algorithm>

namespace sqgrasp {

Status RenderSyntheticFrame(const capture::SyntheticSourceOptions& options,
                            const SceneOptions& base, const SensorOptions& sensor,
                            const Intrinsics& intrinsics, int k, SyntheticFrame* out) {
  const std::uint64_t seed = options.seed + static_cast<std::uint64_t>(k);
  SplitMix64 rng(seed);
  CameraPose pose;
  pose.distance = rng.Uniform(options.distance_min, options.distance_max);
  pose.elevation_deg = rng.Uniform(options.elevation_min_deg, options.elevation_max_deg);
  SceneOptions scene_options = base;
  scene_options.objects = options.objects;
  scene_options.kinds = options.kinds & kAllObjectKinds;
  if (const Status s = MakeScene(scene_options, pose, seed, &out->scene); !s.ok()) return s;
  out->scene.intrinsics = intrinsics;
  out->sensor = options.noise ? sensor : SensorOptions::Ideal();
  out->provenance.seed = seed;
  out->provenance.kinds = scene_options.kinds;
  out->provenance.camera = pose;
  out->provenance.noise = options.noise;
  out->provenance.noise_seed = seed;
  const int max_objects = std::max(32, options.objects);
  if (out->frame.cloud.size() != static_cast<std::size_t>(intrinsics.width) * intrinsics.height ||
      static_cast<int>(out->frame.visible_pixels.size()) < max_objects) {
    out->frame = SensorFrame(intrinsics, max_objects);
  }
  SceneRenderer renderer(max_objects);
  return renderer.Render(out->scene, out->sensor, seed, &out->frame);
}

Status SyntheticSource::Start() {
  if (const Status s = options_.Validate(); !s.ok()) return s;
  ring_.clear();
  ring_.resize(static_cast<std::size_t>(options_.frames));
  for (int k = 0; k < options_.frames; ++k) {
    const Status s = RenderSyntheticFrame(options_, base_, sensor_, intrinsics_, k,
                                          &ring_[static_cast<std::size_t>(k)]);
    if (!s.ok()) {
      return Status::Error(s.code(), "synthetic: scene %d (seed %llu): %s", k,
                           static_cast<unsigned long long>(options_.seed + k), s.reason());
    }
  }
  delivered_ = 0;
  pacer_.Start(options_.rate_hz);
  return Status::Ok();
}

capture::FrameStatus SyntheticSource::Next(OrganizedCloud& cloud, capture::FrameInfo& info,
                                           int timeout_ms) {
  info.note = "";
  if (ring_.empty()) return capture::FrameStatus::kEndOfStream;
  if (!options_.repeat && delivered_ >= ring_.size()) return capture::FrameStatus::kEndOfStream;
  if (!pacer_.WaitDue(timeout_ms)) return capture::FrameStatus::kNoFrameYet;
  const std::size_t slot = static_cast<std::size_t>(delivered_ % ring_.size());
  const OrganizedCloud& from = ring_[slot].frame.cloud;
  if (cloud.width() != from.width() || cloud.height() != from.height()) {
    if (!cloud.Reset(from.width(), from.height())) return capture::FrameStatus::kEndOfStream;
  }
  std::copy_n(from.data(), from.size(), cloud.data());
  if (cloud.has_rgb()) {
    for (std::size_t i = 0; i < from.size(); ++i) cloud.rgb(i) = from.rgb(i);
  }
  info.frame_index = delivered_++;
  info.timestamp_s = capture::MonotonicSeconds();
  info.device_timestamp = 0;
  info.source_index = slot;
  info.dropped_total = 0;
  info.skipped_total = 0;
  info.has_rgb = cloud.has_rgb();
  info.reconnected = false;
  capture::CountFinite(cloud, info);
  return capture::FrameStatus::kFrame;
}

}  // namespace sqgrasp
