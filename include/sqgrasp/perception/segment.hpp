// Object segmentation by region growing over the organized grid (the paper uses VCCS
// supervoxels + LCCP convexity, section "Segmentation"; this is the grid equivalent).
//
// Two steps, both allocation-free after construction:
//  1. MarkCandidates: the pixels that may belong to objects -- finite, within the
//     workspace's range from the camera, between min_height and max_height above the
//     support plane, over the support's footprint (its inlier hull plus a margin) or over
//     a part of the plane the camera does not see (the point's foot on the plane is
//     Unobserved: out of the image, or hidden behind the object itself; the table under an
//     object at the near edge of the view has no inliers to make a hull of, so their
//     absence says nothing), and within the arm's reach grown by its margin (when a reach
//     is configured).
//     Pixels from base_height to min_height (the objects' lowest centimetre, where the
//     table's noise also reaches) are marked as base band.
//  2. RunSegment, in five steps:
//     2a. Flood fill over 4-neighbours of candidates, first from pixels above the base
//        band (taking the base-band pixels they reach), then from the base-band pixels
//        left, which form "low" regions that survive only as contained parts (2c: the
//        floor inside a mug) and never merge by border; they grow by the depth step
//        alone (their normals, over a table band full of holes, are noise). In regions
//        from above, neighbours p, q join unless their depths differ by more than
//        max_depth_step * z, or the surface between them is concave as LCCP decides
//        it: with n_a, n_b, x_a, x_b taken convexity_offset_px
//        beyond p and q along the edge (the smoothed normals of both faces, not the blur
//        at the crease), a convex connection ((n_a - n_b).(x_a - x_b) > 0) always passes
//        (an object's own edges, even the fold of a mug's rim); otherwise it is cut when
//        angle(n_a, n_b) > concavity_tolerance (touching objects meet in such a valley)
//        or when the normals of p and q differ by more than max_normal_angle. When the
//        cloud has colour (has_rgb(); a source without colour leaves it black, and too dark
//        pixels have none), a connection is also cut where the mean chromaticities of the
//        3 x 3 candidates around those two pixels beyond the edge differ by more than
//        colour_edge and a weak geometric cue agrees: the depth jumps from p to q by more
//        than colour_weak_step * z beyond the slope on both sides, or the connection is a
//        valley bending more than colour_weak_bend_deg. Colour alone (print on a box, a
//        flush coplanar pair) cuts nothing; shading changes brightness, not chromaticity.
//        Side seams (side_seam_deg): a connection is also cut where the faces beyond both
//        ends are near vertical and one above the other, and their normals turn about the
//        vertical by more than side_seam_deg (with colour: and the colours there differ by
//        colour_edge). One vertical face keeps its normal along its height and two faces
//        of one box meet in a vertical edge; the sides of a box standing on a box turned
//        on it end in a horizontal line over the lower box's sides.
//     2b. Border merging, merge_passes rounds (one when the pairs of touching regions
//        overflow the adjacency table: a frame of speckle): a region joins the larger neighbour it
//        shares the longest border with (pixels up to merge_gap_px apart whose points
//        are within merge_gap) when it is under min_region_pixels (LCCP's small-segment
//        merge) or at most merge_part_fraction of that neighbour with a border of at
//        least merge_min_border_px (a handle cut off by concave junctions).
//     2c. Contained parts, given the support plane:
//        2c1. The part table: the regions of at least min_region_pixels, then the
//          base-band regions of at least min_low_part_pixels, at most kMaxParts of them
//          (the largest of a tier when it does not fit), each with its footprint on the
//          plane (the hull of its points), its lowest and highest point and its pixel
//          bounds. A group's footprint is the union of its parts' hulls (not their convex
//          hull, which would span the gap between a handle and a shaft), so chains of
//          parts find their object.
//        2c2. Smallest first, in rounds until nothing changes, a region joins a larger
//          one (a base-band region: any region grown from above, since a mug's floor seen
//          from above is larger than each arc of its rim; the one it lies deepest in, and
//          only its points inside that footprint count as its own footprint) when
//          - footprint containment: contained_share of its points lie inside the other's
//            footprint (plus merge_gap) and no higher than its top, or the other way
//            round (the inside of a mug in its outer wall, or the outer wall within the
//            inside's back wall and floor);
//          - framed in front: its outline is mostly framed by the other in front of it
//            and no higher (the inside seen from low, its floor hidden);
//          - touching half inside: touching_share of its points lie inside while the two
//            touch in 3-D (pixels up to merge_gap_px apart with points within merge_gap)
//            along merge_min_border_px pixels (a rim arc with the handle attached, which
//            sticks out of every hull);
//          - round joint footprint: their footprints together are round (the convex hull
//            of both, less a protrusion such as a handle, on one circle over
//            round_min_arc_deg and round_min_on_fraction of the perimeter) and
//            contained_share of its points lie inside that circle (or touching_share,
//            the rest a strip narrower than thin_part_width: a rim arc with the handle):
//            a mug's outer wall (the near half of its circle) and its inside (the far
//            half), which need not touch (the rim between them is a few noisy pixels).
//            Separate solids side by side make an oval, and a block beside a cylinder
//            lies outside its circle;
//          - thin part: it is narrower than thin_part_width (its footprint's min-area
//            rectangle), or what of it lies outside the other's footprint is, and it
//            touches the other along thin_min_border_px pixels: nothing that thin stands
//            alone next to an object (a screwdriver's shaft, cut off at the handle's end
//            face; a mug's handle, alone or grown together with a piece of the rim).
//          None of these rules joins two regions grown from above when one rests on the
//          other (stacked_apart): the lower one's highest point at most merge_gap above the
//          upper one's lowest, which is at least merge_gap above the plane, the upper one's
//          top at least stacked_min_height above the lower one's, and their mean
//          chromaticities more than stacked_colour apart (a cloud without colour: the
//          heights alone). Highest and lowest are quantiles (stacked_quantile) of the
//          heights of each group's parts grown from above: a few pixels of the lower box
//          that region growing gave the upper one, the depth noise of a far frame, or table
//          noise that joined as a base-band part would move the extremes by centimetres. A tin on a
//          can or a bowl in its holder lies as the inside of a mug does in its wall, inside the
//          footprint and no higher, but the inside reaches up to the rim; one object that region
//          growing cut across has one colour. Only regions within 10 pixels of each other in the
//          image are compared. Among several targets, containment ranks by its share, then the
//          rules above by how specific they are (round, touching half inside, framed); thin parts
//          go to the target they share most border with. Solids do not interpenetrate, so only a
//          part of the object can be inside its footprint.
//        2c3. Fragments: a small part beside an object (at most merge_part_fraction of
//          it) that joined nothing and floats more than fragment_base_height above the
//          plane is dropped.
//        2c4. Base-band pixels of merged low regions farther than low_part_margin outside
//          the hulls of their object's parts grown from above are dropped (table noise by
//          its foot).
//        The step's work is bounded (adversarial frames); at the bound it stops, the
//        merges so far stand, and merge_overflow says so.
//        2c5. Occluder join (occluder_join): two regions grown from above that one row or
//          column meets on both sides of a run of pixels all nearer than both by 2 cm
//          (or without depth, at most half of them; at most 80 pixels and 15 cm apart)
//          are bridged there; the bridge continues one surface when the normals a few
//          pixels inside each end bend by at most 60 degrees and each end lies on the
//          convex arc (a plane when the normals agree) through both that those normals
//          make, within 8 mm plus 5 % of the gap. A pair bridged by at least 6 lines,
//          70 % of them continuing one surface, is one object (an occluder in front
//          splits it into pieces that do not touch). Two objects side by side behind
//          the occluder show two faces at different depths or a valley between them.
//     2d. Region filter: regions still under min_region_pixels, low regions that joined
//        nothing, regions over max_region_pixels, reaching the workspace ceiling
//        (max_height), or whose centroid is not 1 cm inside the support's
//        footprint (a wall rising from the table's edge) nor over a part of the plane out
//        of view (step 1) are dropped; at most max_objects
//        are kept, the largest.
//     2e. Output: a label image (object index, -1 = none) and, per object, its pixel
//        indices in raster order and inclusive pixel bounds, ordered by decreasing size.
//
// Unorganized input (height 1): there is no grid to grow over; RunSegment answers with
// kInvalidArgument and the reason "segmentation needs an organized cloud". The pipeline
// then takes the candidates as one object (see pipeline.hpp).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/core/cloud.hpp"
#include "sqgrasp/perception/normals.hpp"
#include "sqgrasp/perception/plane.hpp"

namespace sqgrasp {

// Where the arm can act, in the output frame F (the world W of camera.extrinsics; the
// camera frame when there are none): a box (axis-aligned in F) and/or a ball around the
// arm's base, both when both are on. Config section "workspace.reach"; off by default.
struct ReachOptions {
  bool box{false};  // the box is on
  Eigen::Vector3d box_min_F{Eigen::Vector3d::Zero()};
  Eigen::Vector3d box_max_F{Eigen::Vector3d::Zero()};
  double radius{0.0};                                 // the ball around centre_F, m; 0 = off
  Eigen::Vector3d centre_F{Eigen::Vector3d::Zero()};  // the arm's base (arm.base), F
  // Points farther than this beyond the reach are cropped before segmentation (m): an
  // object standing at the reach's edge keeps its points; only far clutter goes.
  double margin{0.1};

  bool enabled() const { return box || radius > 0.0; }
  // Whether p_F lies inside the reach grown by `grow` metres (true when it is off).
  bool Contains(const Eigen::Vector3d& p_F, double grow) const;
  Status Validate() const;
};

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
  // The arm's reach: candidates are only points within it grown by reach.margin; objects
  // whose centre lies outside it get no grasp (pipeline.hpp: out_of_reach).
  ReachOptions reach;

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
  // on one circle over this arc (deg) and this share of its perimeter, with contained_share
  // of the part inside the circle. 0 = off. More than the half circle one side of a round
  // body shows (a lower arc also joins pieces of separate objects).
  double round_min_arc_deg{200.0};
  double round_min_on_fraction{0.6};
  // A region whose footprint on the plane (or the part of it outside a larger object's
  // footprint) is narrower than this (m) cannot stand alone: it joins that object when
  // it touches it in 3-D along at least thin_min_border_px pixels (a screwdriver's shaft,
  // a mug's handle). 0 = off.
  double thin_part_width{0.015};
  int thin_min_border_px{2};
  int max_region_pixels{150000};  // larger regions are dropped (walls, clutter)
  // Step 2c's rules for parts grown from above do not join two regions one of which rests
  // on the other (a tin on a can, a bowl in its holder, a box on a box): all of the lower
  // one at most merge_gap above the upper one's lowest point (itself at least merge_gap
  // above the plane), the upper one's top at least stacked_min_height (m) above the lower
  // one's (not the inside of a mug, which reaches up to its rim, nor a cylinder's top face
  // cut from its side), and their mean chromaticities more than stacked_colour apart (one
  // object cut across by region growing has one colour; no colour: the heights alone).
  // The heights stacked_apart compares are quantiles of each region's heights above the
  // plane, not its extremes: the lower one's highest is the height this share of its points
  // lie above, the upper one's lowest the height this share lie below (a few pixels of the
  // lower box that region growing gave the upper one, or the depth noise of a far frame,
  // move the extremes by centimetres). 0 = the extremes.
  bool stacked_apart{true};
  double stacked_min_height{0.03};
  double stacked_colour{0.03};
  double stacked_quantile{0.05};
  // Side seams (step 2a, given the support plane): neighbours are cut where the faces
  // beyond them are both within 20 deg of vertical, one above the other (the step between
  // them mostly along the support normal), their normals turn about the vertical by more
  // than this (deg), and, in a cloud with colour (colour_edge on), their colours differ by
  // colour_edge: a box standing on a box turned on it, whose sides meet the lower box's
  // sides without a depth step or a valley. 0 = off.
  double side_seam_deg{15.0};
  // Pieces of one object split by an occluder in front join (step 2c5).
  bool occluder_join{true};
  // Colour edges (step 2a, clouds with colour): neighbours whose colours differ by more
  // than colour_edge in chromaticity (r and g over r + g + b, the same under any shading;
  // the 3 x 3 means a convexity_offset_px beyond each) are cut where a weak geometric cue
  // agrees: a depth step of more than colour_weak_step * z beyond the surfaces' slope, or a
  // valley bending more than colour_weak_bend_deg. 0 = off.
  double colour_edge{0.06};
  double colour_weak_step{0.004};
  double colour_weak_bend_deg{10.0};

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
  // Whether the camera cannot see the point p_C (camera frame) of `cloud`, the frame the
  // mask was made for: it lies behind the camera, projects outside the image, or its pixel
  // has no reading or one nearer by more than kHiddenDepth (m) or that share of its
  // distance (something in front hides it). The projection is the organized cloud's own
  // pinhole, fitted by MarkCandidates to its points and pixels (false when it has none:
  // unorganized input, too few points, or points that no pinhole explains within 0.5 px).
  bool Unobserved(const OrganizedCloud& cloud, const Eigen::Vector3d& p_C) const;
  static constexpr double kHiddenDepth = 0.02;

 private:
  friend Status MarkCandidates(const WorkspaceOptions&, const OrganizedCloud&, const PlaneResult&,
                               CandidateMask*, const RigidTransform*);
  std::vector<std::uint8_t> mask_;
  int count_{0};
  int width_{0};
  int height_{0};
  bool has_projection_{false};  // u = fx x / z + cx, v = fy y / z + cy
  double fx_{0.0}, cx_{0.0}, fy_{0.0}, cy_{0.0};
};

// Fills `mask` for `cloud` over the found support plane `plane`. X_FC: the output frame
// the reach is given in (null: the camera frame).
Status MarkCandidates(const WorkspaceOptions& options, const OrganizedCloud& cloud,
                      const PlaneResult& plane, CandidateMask* mask,
                      const RigidTransform* X_FC = nullptr);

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
  int regions{0};            // regions grown before merging and filtering
  int merged_small{0};       // small regions merged into a neighbour
  int dropped_small{0};      // small regions with no neighbour to join
  int dropped_large{0};      // regions over max_region_pixels
  int dropped_over_cap{0};   // regions beyond max_objects
  int dropped_fragments{0};  // small floating pieces beside an object
  int dropped_tall{0};       // walls: regions reaching the ceiling or off the footprint
  int joined_occluded{0};    // pairs of pieces joined across an occluder (2c5)
  // A merge step hit a bound: more touching pairs than the adjacency table holds, more
  // parts than the contained-part merge has slots (the largest got them), or that merge's
  // work bound (adversarial frames; tools/bench/bench_worst.cpp). The segmentation stands, with
  // fewer merges than it might have made.
  bool merge_overflow{false};
};

class SegmentRun;  // steps 2a, 2b, 2c5, 2d and 2e (src/perception/segment.cpp)

// Step 2c5's state along one row or column: the last pixel of a region from above (-1:
// none), its root, and the gap after it (pixels, those with depth, the farthest depth, m).
struct BridgeLine {
  int last{-1};
  int last_root{-1};
  int gap{0};
  int gap_finite{0};
  float gap_far{0.0f};
};
class ContainedPartMerge;  // step 2c (src/perception/segment_parts.hpp)

// Every buffer RunSegment uses, sized once for frames of up to max_width x max_height
// pixels and max_objects objects.
class SegmentWorkspace {
 public:
  SegmentWorkspace() = default;
  SegmentWorkspace(int max_width, int max_height, int max_objects);

 private:
  friend Status RunSegment(const SegmentOptions&, const SegmentInput&, SegmentWorkspace&,
                           SegmentResult*);
  friend class SegmentRun;
  friend class ContainedPartMerge;

  static constexpr int kMaxParts = 128;      // slots of the part table (step 2c)
  static constexpr int kPartHullBins = 64;   // columns a footprint hull is thinned to
  static constexpr int kPartSamples = 4096;  // points of a part a footprint is taken from
  static constexpr int kHullCap = 2 * kPartHullBins + 3;  // vertices of a footprint hull
  static constexpr int kContainPasses = 8;                // rounds of step 2c2 (chains of parts)

  int max_pixels_{0};
  int max_objects_{0};

  // Per pixel. labels_ holds two things, so that the label image needs no copy: in steps
  // 2a-2d the region a pixel grew into (negative: none), in step 2e its object index or -1.
  // Pixels that are not candidates hold -1 throughout (the passes of steps 2a-2e visit the
  // candidates alone, listed in candidates_).
  std::vector<std::int32_t> labels_;
  std::vector<std::int32_t> queue_;  // 2a: pixels the flood fill has yet to expand
  // The candidate pixels of the last run, in raster order (their labels are reset to -1
  // before the next run lists its own).
  std::vector<std::int32_t> candidates_;
  int candidate_count_{0};

  // Per region (a frame has at most one region per pixel).
  std::vector<std::int32_t> region_size_;       // pixels of a region while a root (2c3 drop: 0)
  std::vector<std::int32_t> original_size_;     // pixels right after 2a, less those 2c4 drops
  std::vector<std::uint8_t> region_high_;       // grown from a pixel above min_height
  std::vector<std::int32_t> remap_;             // the region it merged into (a root: itself)
  std::vector<std::int32_t> merge_target_;      // 2b: the neighbour it joins this round, or -1
  std::vector<std::int32_t> merge_border_px_;   // 2b: its border with that neighbour, pixels
  std::vector<std::int32_t> ceiling_pixels_;    // 2d: pixels near the workspace ceiling
  std::vector<Eigen::Vector3f> region_sum_;     // 2d: sum of a root region's points, m
  std::vector<std::int32_t> kept_regions_;      // 2d: the regions kept, by decreasing size
  std::vector<std::int32_t> object_of_region_;  // 2d-2e: object index of a kept root, or -1

  // 2b: the region adjacency table, open addressing over pairs of touching regions.
  std::vector<std::uint64_t> pair_keys_;    // the two regions of a pair (empty: ~0)
  std::vector<std::int32_t> pair_counts_;   // border length of each pair, pixels (2c5: lines)
  std::vector<std::int32_t> pair_support_;  // 2c5: lines of a pair that continue one surface
  std::vector<std::int32_t> pair_used_;     // the slots in use, in the order they were filled
  int pair_fill_{0};                        // how many
  // 2b: the pairs of touching regions of the first round and their border pixels; the
  // later rounds sum them by pair of roots instead of counting the pixels again.
  std::vector<std::int32_t> border_first_;
  std::vector<std::int32_t> border_second_;
  std::vector<std::int32_t> border_pixels_;
  int border_pairs_{0};
  std::vector<BridgeLine> bridge_columns_;  // 2c5: the state of each column
  std::vector<std::int32_t> bridge_root_;   // 2c5: per region, the root it bridges from or -1

  // 2c: the part table, one slot per region considered (at most kMaxParts). A group is
  // the slots whose regions merged, named by its root region.
  std::vector<std::int32_t> part_candidates_;  // 2c1: root regions of a tier (per region)
  std::vector<std::int32_t> slot_of_root_;     // 2c1: slot of a root region, or -1 (per region)
  std::vector<std::int32_t> part_pixels_;      // every slot's pixels, slot after slot
  // 2c2: per slot, listed when first needed, its pixels with a pixel of another group within
  // max(merge_gap_px, 1) along a row or column (groups only grow: the others never touch
  // anything else).
  std::vector<std::int32_t> part_rim_pixels_;
  std::array<int, kMaxParts> part_rim_offset_{};  // -1: not listed yet
  std::array<int, kMaxParts> part_rim_count_{};
  std::array<int, kMaxParts> part_root_{};                // the root region a slot holds
  std::array<int, kMaxParts> part_offset_{};              // its first pixel in part_pixels_
  std::array<int, kMaxParts> part_count_{};               // and how many
  std::array<std::array<int, 4>, kMaxParts> part_box_{};  // pixel bounds: u0, v0, u1, v1
  std::array<float, kMaxParts> part_top_{};               // highest point above the plane, m
  std::array<float, kMaxParts> part_base_{};              // lowest
  // The heights that segment.stacked_quantile of its points lie below (part_low_) and above
  // (part_high_), m; a group's are its slots' lowest and highest of them.
  std::array<float, kMaxParts> part_low_{};
  std::array<float, kMaxParts> part_high_{};
  std::array<int, kMaxParts> part_order_{};      // slots by increasing size
  std::array<int, kMaxParts> part_group_{};      // root region of the group a slot is in
  std::array<int, kMaxParts> group_first_{};     // first slot of the group a slot heads (-1: none)
  std::array<int, kMaxParts> part_next_{};       // next slot of the same group, by slot (-1: last)
  std::vector<Eigen::Vector2d> part_hulls_;      // own footprints, kHullCap vertices a slot, m
  std::array<int, kMaxParts> part_hull_size_{};  // vertices of each
  std::array<std::array<double, 4>, kMaxParts> part_bounds_{};  // own hull's x0, y0, x1, y1
  std::vector<double> part_edge_norms_;       // length of each own hull edge (vertex i to i + 1), m
  std::vector<Eigen::Vector2d> group_hulls_;  // convex hull of the group a slot heads, m
  std::array<int, kMaxParts> group_hull_size_{};
  // 2c2: the rules' last answer per pair of slots (part, target) and the versions of both
  // groups it saw; a slot's group version changes whenever the group does, so a pair whose
  // versions match would get the same answer, with the same work (see kMergeWork).
  struct RuleMemo {
    std::uint64_t part_version{0};
    std::uint64_t target_version{0};
    double answer{0.0};
    long work{0};
  };
  std::vector<RuleMemo> container_memo_;  // BestContainer's scores, kMaxParts x kMaxParts
  std::vector<RuleMemo> thin_memo_;       // BestThinTarget's borders (-1: not thin there)
  std::array<std::uint64_t, kMaxParts> group_version_{};
  std::uint64_t versions_{0};  // versions handed out so far, over every run: never reused
  // Scratch of the footprint geometry, on the plane (m).
  std::vector<Eigen::Vector2d> part_projected_;   // points of one part (kPartSamples)
  std::vector<float> part_heights_;               // their heights above the plane, m
  std::vector<Eigen::Vector2d> part_sampled_;     // the same points of the part last sampled
  std::vector<Eigen::Vector2d> part_extremes_;    // column extremes of points (ColumnExtremes2d)
  std::vector<Eigen::Vector2d> hull_points_;      // two hulls' vertices, to unite
  std::vector<Eigen::Vector2d> joint_hull_;       // the convex hull of both
  std::vector<Eigen::Vector2d> circle_vertices_;  // joint hull vertices on one circle
  std::vector<Eigen::Vector2d> outside_hull_;     // hull of a part's points outside a group

  // 2e: the output.
  std::vector<std::int32_t> pixel_indices_;
  std::vector<ObjectSpan> objects_;
};

Status RunSegment(const SegmentOptions& options, const SegmentInput& input,
                  SegmentWorkspace& workspace, SegmentResult* result);

}  // namespace sqgrasp
