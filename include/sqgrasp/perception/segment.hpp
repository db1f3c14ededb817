// Object segmentation by region growing over the organized grid (the paper uses VCCS
// supervoxels + LCCP convexity, section "Segmentation"; this is the grid equivalent).
//
// Two steps, both allocation-free after construction:
//  1. MarkCandidates: the pixels that may belong to objects -- finite, within the
//     workspace's range from the camera, between min_height and max_height above the
//     support plane, and over the support's footprint (its inlier hull plus a margin).
//     Pixels from base_height to min_height (the objects' lowest centimetre, where the
//     table's noise also reaches) are marked as base band.
//  2. RunSegment:
//     a. Flood fill over 4-neighbours of candidates, first from pixels above the base
//        band (taking the base-band pixels they reach), then from the base-band pixels
//        left, which form "low" regions that survive only as contained parts (c: the
//        floor inside a mug) and never merge by border; they grow by the depth step
//        alone (their normals, over a table band full of holes, are noise). In regions
//        from above, neighbours p, q join unless their depths differ by more than
//        max_depth_step * z, or the surface between them is concave as LCCP decides
//        it: with n_a, n_b, x_a, x_b taken convexity_offset_px
//        beyond p and q along the edge (the smoothed normals of both faces, not the blur
//        at the crease), a convex connection ((n_a - n_b).(x_a - x_b) > 0) always passes
//        (an object's own edges, even the fold of a mug's rim); otherwise it is cut when
//        angle(n_a, n_b) > concavity_tolerance (touching objects meet in such a valley)
//        or when the normals of p and q differ by more than max_normal_angle.
//     b. Border merging, merge_passes rounds: a region joins the larger neighbour it
//        shares the longest border with (pixels up to merge_gap_px apart whose points
//        are within merge_gap) when it is under min_region_pixels (LCCP's small-segment
//        merge) or at most merge_part_fraction of that neighbour with a border of at
//        least merge_min_border_px (a handle cut off by concave junctions).
//     c. Contained parts, over regions of at least min_region_pixels (and base-band
//        regions of at least min_low_part_pixels), smallest first, in rounds until
//        nothing changes. A group's footprint is the union of its parts' hulls on the
//        plane (not their convex hull, which would span the gap between a handle and a
//        shaft), so chains of parts find their object. A region joins a larger one (a
//        base-band region: any region grown from above, since a mug's floor seen from
//        above is larger than each arc of its rim; the one it lies deepest in, and only
//        its points inside that footprint count as its own footprint) when
//          - contained_share of its points lie inside the other's footprint hull (plus
//            merge_gap) and no higher than its top, or the other way round (the inside of
//            a mug in its outer wall, or the outer wall within the inside's back wall and
//            floor), or touching_share of them while the two touch in 3-D (pixels up to
//            merge_gap_px apart with points within merge_gap) along merge_min_border_px
//            pixels (a rim arc with the handle attached, which sticks out of every hull);
//          - its outline is mostly framed by the other in front of it and no higher (the
//            inside seen from low, its floor hidden);
//          - their footprints together are round (the hull of both, less a
//            protrusion such as a handle, on one circle over round_min_arc_deg and
//            round_min_on_fraction of the perimeter) and contained_share of its points
//            lie inside that circle (or touching_share, the rest a strip narrower than
//            thin_part_width: a rim arc with the handle): a mug's outer wall (the near
//            half of its circle) and its inside (the far half), which need not touch
//            (the rim between them is a few noisy pixels). Separate solids side by side
//            make an oval, and a block beside a cylinder lies outside its circle;
//          - it is narrower than thin_part_width (its footprint's min-area rectangle), or
//            what of it lies outside the other's footprint is, and it touches the other
//            along thin_min_border_px pixels: nothing that thin stands alone next to an
//            object (a screwdriver's shaft, cut off at the handle's end face; a mug's
//            handle, alone or grown together with a piece of the rim).
//        Only regions within 10 pixels of each other in the image are compared. Among
//        several targets, containment ranks by its share, then the rules above by how
//        specific they are (round, touching half inside, framed); thin parts go to the
//        target they share most border with. Solids do not interpenetrate, so only a
//        part of the object can be inside its footprint. A small part beside an object
//        that joins nothing and floats more than fragment_base_height above the plane is
//        dropped as a fragment. Base-band pixels of merged low regions farther than
//        low_part_margin outside the hulls of their object's parts grown from above are
//        dropped (table noise by its foot).
//     d. Regions over max_region_pixels, reaching the workspace ceiling (max_height), or
//        whose centroid is not 1 cm inside the support's footprint (a wall rising from
//        the table's edge) are dropped; at most max_objects are kept, the largest.
//
// Output: a label image (object index, -1 = none) and, per object, its pixel indices in
// raster order and inclusive pixel bounds, ordered by decreasing size.
//
// Unorganized input (height 1): there is no grid to grow over; RunSegment answers with
// kInvalidArgument and the reason "segmentation needs an organized cloud". The pipeline
// then takes the candidates as one object (see pipeline.hpp).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "sqgrasp/core/cloud.hpp"
#include "sqgrasp/perception/normals.hpp"
#include "sqgrasp/perception/plane.hpp"
#include "sqgrasp/base/status.hpp"

namespace sqgrasp {

// Where objects may be: config section "workspace".
struct WorkspaceOptions {
  double min_height{0.012};  // above the support plane, m (below: the plane's own noise)
  // Pixels between base_height and min_height above the plane may join an object grown
  // from above (its lowest centimetre) but never start one: the table's noise reaches
  // min_height, the objects' bases go down to the table.
  double base_height{0.004};
  double max_height{0.5};         // above the support plane, m
  double min_range{0.2};          // distance from the camera centre, m
  double max_range{2.0};          // m
  bool require_footprint{true};   // only points over the support's inlier hull
  double footprint_margin{0.03};  // m added around that hull

  Status Validate() const;
};

struct SegmentOptions {
  double max_depth_step{0.015};          // |z_p - z_q| <= this * z between neighbours
  double max_normal_angle_deg{45.0};     // between neighbours' normals
  double concavity_tolerance_deg{15.0};  // concave connections steeper than this cut
  int convexity_offset_px{4};            // how far beyond the edge normals are compared
  int min_region_pixels{200};            // smaller regions merge into a neighbour or drop
  double merge_part_fraction{0.1};       // a region this small relative to a neighbour...
  int merge_min_border_px{4};            // ...sharing this much border joins it as a part
  int merge_passes{3};                   // rounds of merging (chains of parts)
  int merge_gap_px{3};      // pixels a row/column apart count as a shared border when...
  double merge_gap{0.015};  // ...their points are this close, m
  // A part (see merge_part_fraction) near a larger object that it does not fit inside is
  // dropped as a fragment when its lowest point is higher than this above the plane, m.
  double fragment_base_height{0.04};
  // A part whose points lie this much (share) inside a larger object's footprint hull on
  // the plane, and no higher, is part of it (the inside of a mug).
  double contained_share{0.8};
  // ...or this much inside while touching it in 3-D along merge_min_border_px pixels.
  double touching_share{0.5};
  // Regions grown from the base band (see WorkspaceOptions) this small or larger are
  // considered as contained parts (pieces of a mug's floor); smaller ones are dropped.
  int min_low_part_pixels{20};
  // Their pixels outside the footprint hull of the object they joined, by more than this
  // (m), are dropped (table noise beside an object's foot).
  double low_part_margin{0.005};
  // A part near a larger object joins it when the footprint hull of both together is
  // round (a body of revolution seen in two pieces: a mug's outer wall and its inside):
  // on one circle over this arc and this share of its perimeter, with contained_share of
  // the part inside the circle. 0 = off. More than the half circle one side of a round
  // body shows: at 180 bench_perception's under-segmentation rises (6 -> 8 segments).
  double round_min_arc_deg{200.0};
  double round_min_on_fraction{0.6};
  // A region whose footprint on the plane (or the part of it outside a larger object's
  // footprint) is narrower than this (m) cannot stand alone: it joins that object when
  // it touches it in 3-D along at least thin_min_border_px pixels (a screwdriver's shaft,
  // a mug's handle). 0 = off.
  double thin_part_width{0.015};
  int thin_min_border_px{2};
  int max_region_pixels{150000};  // larger regions are dropped (walls, clutter)

  Status Validate() const;
};

// Mask values: object pixels may start a region (seed) or only join one (base band).
inline constexpr std::uint8_t kBaseCandidate = 1;
inline constexpr std::uint8_t kSeedCandidate = 2;

// The candidate mask of step 1, sized once.
class CandidateMask {
 public:
  CandidateMask() = default;
  explicit CandidateMask(int max_pixels) : mask_(static_cast<std::size_t>(max_pixels), 0) {}
  const std::uint8_t* data() const { return mask_.data(); }
  int count() const { return count_; }
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  friend Status MarkCandidates(const WorkspaceOptions&, const OrganizedCloud&, const PlaneResult&,
                               CandidateMask*);
  std::vector<std::uint8_t> mask_;
  int count_{0};
  int width_{0};
  int height_{0};
};

// Fills `mask` for `cloud` over the found support plane `plane`.
Status MarkCandidates(const WorkspaceOptions& options, const OrganizedCloud& cloud,
                      const PlaneResult& plane, CandidateMask* mask);

struct ObjectSpan {
  int offset{0};  // into SegmentResult::pixel_indices
  int count{0};
  std::array<int, 4> bbox_px{};  // u0, v0, u1, v1, inclusive
};

struct SegmentInput {
  const OrganizedCloud* cloud{nullptr};
  const CandidateMask* candidates{nullptr};
  const NormalsResult* normals{nullptr};
  const Plane* plane{nullptr};  // the support plane; enables the contained-part merge
  // WorkspaceOptions::max_height: regions reaching it (walls) are dropped; 0 = off.
  double ceiling{0.0};
  // The support's footprint: regions whose centroid is not inside it are dropped.
  const PlaneResult* support{nullptr};
};

struct SegmentResult {
  Status status;
  // Views into the workspace, valid until its next Run.
  const std::int32_t* labels{nullptr};         // width*height, object index or -1
  const std::int32_t* pixel_indices{nullptr};  // every object's pixels, object after object
  const ObjectSpan* objects{nullptr};
  int object_count{0};
  int candidate_pixels{0};
  int regions{0};              // regions grown before merging and filtering
  int merged_small{0};         // small regions merged into a neighbour
  int dropped_small{0};        // small regions with no neighbour to join
  int dropped_large{0};        // regions over max_region_pixels
  int dropped_over_cap{0};     // regions beyond max_objects
  int dropped_fragments{0};    // small floating pieces beside an object
  int dropped_tall{0};         // walls: regions reaching the ceiling or off the footprint
  // A merge step hit a bound: more touching pairs than the adjacency table holds, more
  // parts than the contained-part merge has slots (the largest got them), or that merge's
  // work bound (adversarial frames; tools/bench_worst). The segmentation stands, with
  // fewer merges than it might have made.
  bool merge_overflow{false};
};

class SegmentWorkspace {
 public:
  SegmentWorkspace() = default;
  SegmentWorkspace(int max_width, int max_height, int max_objects);

 private:
  friend Status RunSegment(const SegmentOptions&, const SegmentInput&, SegmentWorkspace&,
                           SegmentResult*);
  int max_pixels_{0};
  int max_objects_{0};
  std::vector<std::int32_t> labels_;  // during growing: region id; at the end: object index
  std::vector<std::int32_t> queue_;
  std::vector<std::int32_t> region_size_;
  std::vector<std::int32_t> region_offset_;
  void MergeContainedParts(const SegmentOptions& options, const SegmentInput& input, int regions,
                           SegmentResult* result);
  static constexpr int kMaxParts = 128;  // regions the contained-part merge considers
  static constexpr int kPartHullBins = 64;
  static constexpr int kPartSamples = 4096;
  static constexpr int kHullCap = 2 * kPartHullBins + 3;  // vertices of a part's footprint
  static constexpr int kContainPasses = 8;  // rounds of the contained-part merge (chains)
  std::array<int, kMaxParts> part_root_{};
  std::array<int, kMaxParts> part_count_{};
  std::array<int, kMaxParts> part_offset_{};
  std::array<std::array<int, 4>, kMaxParts> part_box_{};
  std::vector<std::int32_t> region_pixels_;  // pixels grouped by part
  std::vector<Eigen::Vector2d> part_projected_;
  std::vector<Eigen::Vector2d> part_extremes_;
  std::vector<Eigen::Vector2d> part_hulls_;  // kMaxParts own footprints, kHullCap vertices
  std::array<int, kMaxParts> part_hull_n_{};
  std::vector<Eigen::Vector2d> part_group_hulls_;  // hull of the group a slot heads
  std::array<int, kMaxParts> part_group_hull_n_{};
  std::array<float, kMaxParts> part_top_{};   // highest point above the plane, m
  std::array<float, kMaxParts> part_base_{};  // lowest
  std::array<int, kMaxParts> part_order_{};   // slots by increasing size
  std::array<int, kMaxParts> part_gid_{};     // root region of the group a slot is in
  std::array<std::array<double, 4>, kMaxParts> part_bounds_{};  // own hull's x0, y0, x1, y1
  std::vector<Eigen::Vector2d> clip_a_;       // 2 * kHullCap: hull union scratch
  std::vector<Eigen::Vector2d> clip_b_;
  std::vector<std::int32_t> original_size_;  // region sizes right after the flood fill
  std::vector<Eigen::Vector3f> region_sum_;  // sum of each final region's points
  std::vector<std::uint8_t> region_high_;    // grown from a pixel above min_height
  // Pixels of root r after merging (region_size_ may be zeroed for dropped fragments).
  double original_total(int r) const { return std::max(1, region_size_[r]); }
  std::vector<std::int32_t> best_target_;  // per merge pass: where a region goes
  std::vector<std::int32_t> best_border_;
  std::vector<std::uint64_t> pair_keys_;   // region adjacency hash (pairs of regions)
  std::vector<std::int32_t> pair_counts_;  // border length of each pair, pixels
  std::vector<std::int32_t> remap_;        // region -> final region (merges)
  std::vector<std::int32_t> order_;        // kept regions by decreasing size
  std::vector<std::int32_t> pixel_indices_;
  std::vector<ObjectSpan> objects_;
};

Status RunSegment(const SegmentOptions& options, const SegmentInput& input,
                  SegmentWorkspace& workspace, SegmentResult* result);

}  // namespace sqgrasp
