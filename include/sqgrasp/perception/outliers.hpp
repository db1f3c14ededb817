// Per-object outlier removal on a fixed budget (the paper: "all the point clouds are
// processed through a series of outlier removal algorithms", section "Creating a mirrored
// surface"), and the object's point buffer that pose and mirroring then use.
//
// Two filters, both O(points) over a fixed-capacity voxel hash (no kd-tree):
//  1. density: a point whose 3x3x3 voxel neighbourhood (voxel_size cells) holds fewer than
//     min_neighbors points is a stray (flying pixels at depth edges, speckle);
//  2. detached clumps: voxels are joined 26-connected and only the component holding most
//     points is kept when others are smaller than keep_fraction of it (a stray blob of
//     another surface that the region growing let through a thin bridge).
// The budget: of an object with more pixels, `max_points` evenly spaced ones are looked at,
// and beside them the first and last pixel of each of its image rows (its silhouette, which
// the pose's hull is made of; at most as many again, and within the input's `max_visible`
// when it sets one; kept aside for the pose's hull, not in the cloud). So the cost per
// object, here and in pose, mirroring and the grasp planner's obstacle points (which see
// only the kept points), is bounded whatever its size.
// On a subset the density test scales with it: a point is dense when its neighbourhood
// holds min_neighbors x (subset / object) points of the subset, the whole object's density.
// The kept points are written, in the object's pixel order, into an ObjectCloud whose
// second half is left for mirroring.
#pragma once

#include <cstdint>
#include <vector>

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/core/cloud.hpp"

namespace sqgrasp {

struct OutlierOptions {
  bool enabled{true};
  double voxel_size{0.01};    // m
  int min_neighbors{6};       // points in the 27 voxels around a point, itself included
  double keep_fraction{0.2};  // components smaller than this share of the largest go
  int max_voxels{16384};      // hash capacity (power of two used internally)
  // The most points of one object looked at and kept (an even subset of a larger object;
  // 0: no bound but the cloud's capacity / 2). The median real object is about 6,000
  // pixels, a laptop-sized one 20,000.
  int max_points{8192};

  Status Validate() const;
};

struct OutlierInput {
  const OrganizedCloud* cloud{nullptr};
  const std::int32_t* indices{nullptr};  // the object's point indices in the cloud
  int count{0};
  int max_visible{0};  // budget: at most this many points are kept (0 = capacity / 2)
};

struct OutlierResult {
  Status status;
  int considered{0};        // points looked at (after the budget's subsampling)
  int removed_sparse{0};    // filter 1
  int removed_detached{0};  // filter 2
  int kept{0};              // into the object's cloud
  // Of a large object's subset, the kept silhouette pixels that are no even pick (see the
  // budget above), in the workspace (valid until its next call): the pose's hull takes them
  // beside the cloud; nothing else sees them (the pipeline's result keeps the count only).
  const Point3f* silhouette{nullptr};
  int silhouette_count{0};
};

class OutlierWorkspace {
 public:
  OutlierWorkspace() = default;
  // `max_points`: the most points one call will look at (further bounded by
  // options.max_points when that is set).
  OutlierWorkspace(const OutlierOptions& options, int max_points);

 private:
  friend Status RunOutliers(const OutlierOptions&, const OutlierInput&, OutlierWorkspace&,
                            ObjectCloud*, OutlierResult*);
  int Find(int cell);
  std::vector<std::uint64_t> keys_;       // hash slots: packed voxel coordinates
  std::vector<std::int32_t> counts_;      // points per slot
  std::vector<std::int32_t> neighbours_;  // points in the slot's 27-neighbourhood
  std::vector<std::int32_t> parent_;      // union-find over slots
  std::vector<std::int32_t> used_slots_;
  std::vector<std::int32_t> point_slot_;
  std::vector<std::int32_t> subset_;       // the pixels of the subset looked at (a large object)
  std::vector<std::uint8_t> subset_pick_;  // per subset pixel: an even pick (else silhouette)
  std::vector<Point3f> silhouette_;        // OutlierResult::silhouette
  std::vector<std::int32_t> component_points_;
  std::vector<std::uint8_t> verdict_;  // per slot: its points sparse, detached or kept
  // Per used voxel (used_slots_ order): the slots of its occupied 27-neighbourhood.
  std::vector<std::int32_t> neighbour_slots_;  // max_voxels x 27
  std::vector<std::int8_t> neighbour_count_;   // max_voxels
  int mask_{0};
  int max_points_{0};
};

// Fills `object` (visible = kept points, total = visible) from `input`.
Status RunOutliers(const OutlierOptions& options, const OutlierInput& input,
                   OutlierWorkspace& workspace, ObjectCloud* object, OutlierResult* result);

}  // namespace sqgrasp
