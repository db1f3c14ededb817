// A FrameSource of varied synthetic scenes for the soak and the whole-process tests: a ring
// of pre-rendered frames of 0 to 30 objects of every kind (the synthetic Kinect, every
// sensor defect on), an empty table among them, and one all-NaN frame, cycled without
// pacing. Rendering is start-up (the constructor); Next copies a slot into the caller's
// cloud and allocates nothing.
#pragma once

#include <cstdint>
#include <vector>

#include "sqgrasp/capture/frame_source.hpp"
#include "sqgrasp/core/cloud.hpp"

namespace sqgrasp::cli {

class VariedRingSource final : public capture::FrameSource {
 public:
  // `size` >= 2 distinct frames: scene k of seed `seed` + k with the object count
  // kVariedCounts[k % 11], the last one all NaN. kInvalidArgument from Start when a scene
  // could not be rendered.
  VariedRingSource(int size, std::uint64_t seed);
  // A ring of the caller's frames, cycled the same way (objects(k) is -1: not known).
  explicit VariedRingSource(std::vector<OrganizedCloud> ring);

  Status Start() override { return status_; }
  capture::FrameStatus Next(OrganizedCloud& cloud, capture::FrameInfo& info,
                            int timeout_ms) override;
  void Stop() override {}
  const char* name() const override { return "varied ring"; }

  int size() const { return static_cast<int>(ring_.size()); }
  // The object count of slot k (0 for the all-NaN slot).
  int objects(int k) const { return objects_[static_cast<std::size_t>(k)]; }

 private:
  std::vector<OrganizedCloud> ring_;
  std::vector<int> objects_;
  std::uint64_t delivered_{0};
  Status status_;
};

inline constexpr int kVariedCounts[11] = {0, 1, 2, 3, 5, 8, 12, 20, 30, 4, 6};

// One scene of the ring: `objects` objects of every kind (more than 10: on the whole table
// top) from `seed`, through the synthetic Kinect with every sensor defect on.
Status RenderVariedScene(int objects, std::uint64_t seed, OrganizedCloud* cloud);

}  // namespace sqgrasp::cli
