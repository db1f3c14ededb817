// The synthetic FrameSource: the synthetic Kinect (scene.hpp) rendering a sequence of
// seeded scenes, with their exact ground truth for tests and benchmarks.
//
// Scene k (k = 0 .. frames - 1) is MakeScene with seed `seed + k`, the camera at a
// distance and elevation drawn uniformly from the configured ranges by a generator seeded
// with the same value; the sensor noise seed is the scene seed too. Start() renders every
// scene into a ring once, so rendering time never counts as capture latency; Next() copies
// the next slot into the caller's cloud (no allocation), paced at rate_hz, and ends after
// the last slot unless repeat.
#pragma once

#include <vector>

#include "sqgrasp/capture/capture_options.hpp"
#include "sqgrasp/capture/frame_source.hpp"
#include "sqgrasp/sim/ground_truth.hpp"
#include "sqgrasp/sim/scene.hpp"

namespace sqgrasp {

// One slot of the ring: the scene, its rendered frame and how it was made.
struct SyntheticFrame {
  Scene scene;
  SensorFrame frame;
  io::SceneProvenance provenance;
  SensorOptions sensor;
};

// Scene k of `options` rendered into `out` (its frame is sized here when needed).
// `base` gives the table and clutter area (its objects and kinds are replaced by the
// options'), `sensor` the defects used when options.noise.
Status RenderSyntheticFrame(const capture::SyntheticSourceOptions& options,
                            const SceneOptions& base, const SensorOptions& sensor,
                            const Intrinsics& intrinsics, int k, SyntheticFrame* out);

class SyntheticSource final : public capture::FrameSource {
 public:
  SyntheticSource(capture::SyntheticSourceOptions options, SceneOptions base, SensorOptions sensor,
                  Intrinsics intrinsics)
      : options_(options), base_(base), sensor_(sensor), intrinsics_(intrinsics) {}

  Status Start() override;
  capture::FrameStatus Next(OrganizedCloud& cloud, capture::FrameInfo& info,
                            int timeout_ms) override;
  void Stop() override {}
  const char* name() const override { return "synthetic"; }

  // The ring (valid after Start()); FrameInfo::source_index names the slot of a frame.
  const std::vector<SyntheticFrame>& ring() const { return ring_; }

 private:
  capture::SyntheticSourceOptions options_;
  SceneOptions base_;
  SensorOptions sensor_;
  Intrinsics intrinsics_;
  std::vector<SyntheticFrame> ring_;
  std::uint64_t delivered_{0};
  capture::FramePacer pacer_;
};

}  // namespace sqgrasp
