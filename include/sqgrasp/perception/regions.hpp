// Region pass after segmentation (segment.hpp): splits a segmented object that holds two
// objects, one standing on or beside the other, where region growing crossed a convex
// crease without a depth step (a box on a box; a tall box touching a lower one), and joins
// the pieces of an object that another object resting on it cuts apart (step 4).
//
// Per object of the segmentation, allocation-free after construction:
//  1. Tops: the object's pixels whose normal is within top_angle_deg of the support
//     normal face up; their heights above the support plane are binned (4 mm) and
//     smoothed over three bins. The upper top is the highest peak of at least
//     min_top_pixels; the lower top the largest peak at least min_step below it (and
//     min_step above the plane), with a
//     valley between the two under a fifth of the smaller peak (one slanted or curved
//     surface, a cone's side, has no valley). Each top is its up-facing pixels within
//     min_step / 2 of its peak.
//  2. Evidence that they are two objects: the upper object is the pixels higher than the
//     lower top by min_step / 2 (its top and sides), its footprint the hull of their points
//     on the plane. The lower top lies beside it, not under it (at least outside_share of
//     its pixels outside that footprint grown by margin: a mug's floor inside its walls
//     does not split), and it is no strip (the min-area rectangle of its footprint at
//     least min_top_width wide: the top of a handle or a screwdriver's shaft).
//  3. Split: the upper object is those pixels and, below them, the sides that continue
//     its faces: pixels within margin of its footprint's edge whose normal is within 20 deg
//     of horizontal and within 25 deg of the outward normal of the nearest footprint edge
//     (its vertical faces down to the support when it stands beside the lower one), but
//     not the lower top's own pixels. The lower object's sides under an overhang lie
//     farther inside; those that the footprint's edge crosses (the upper object turned on
//     the lower one) face another way; the rim of its top faces up: they stay the lower
//     object, with the rest. Both need min_object_pixels, else nothing changes. The lower
//     object is examined again (a third object beside it), at most max_splits times per
//     object.
//  4. Join under (join): an object lying or standing on another splits the lower one's
//     visible part into pieces around it (its concave contact line cuts the lower
//     object's top all round: a book under a box, a box under a book). An object C (after
//     the splits) whose lowest points (5th percentile of its heights above the plane) are
//     at least kJoinMinBase (1.5 cm) above the plane rests on something. A piece P is
//     under C when its highest points (95th percentile) are above kJoinMinBase and at
//     most join_tolerance above C's lowest; it touches C when at least kJoinBorderPx of
//     C's outline pixels meet it within kJoinReachPx (6) pixels in the image at a pixel of
//     P's top (within join_tolerance of its highest), the two points at most kJoinGap
//     (5 cm) apart across the plane (not in height: a tall C's top edge meets the book
//     beside it in the image). A group is a touching piece (the largest first) and the
//     touching pieces whose highest points agree with its own within join_tolerance and
//     whose mean chromaticities (r, g over r + g + b, over their pixels bright enough)
//     are within join_colour of its own (a cloud without colour: depth alone); the first
//     group of two or more pieces whose footprints' hull on the plane covers join_cover of
//     C's footprint (C lies on what they are pieces of) becomes one object. Two objects
//     of one height that C bridges are joined only when their colours agree too.
//  5. Output: the objects (at most the segmentation's max_objects, the largest kept),
//     ordered by decreasing size, their pixels in raster order, and the label image, in
//     the SegmentResult form. A frame without a split or a join leaves the
//     segmentation's result as it was.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/core/cloud.hpp"
#include "sqgrasp/perception/normals.hpp"
#include "sqgrasp/perception/plane.hpp"
#include "sqgrasp/perception/segment.hpp"

namespace sqgrasp {

// Config section "regions".
struct RegionOptions {
  bool enabled{true};
  double min_step{0.02};         // two tops at least this far apart in height, m
  double top_angle_deg{15.0};    // normals within this of the support normal face up
  int min_top_pixels{60};        // each top at least this many up-facing pixels
  double min_top_width{0.008};   // the lower top's footprint at least this wide, m
  double outside_share{0.5};     // share of the lower top outside the upper's footprint
  double margin{0.006};          // around the upper object's footprint edge, m
  int min_object_pixels{200};    // each side of a split at least this many pixels
  int max_splits{2};             // splits per segmented object
  bool join{true};               // step 4: pieces of an object under another become one
  double join_tolerance{0.015};  // the pieces' tops and the upper object's bottom agree, m
  double join_cover{0.5};        // share of the upper object's footprint over the pieces
  double join_colour{0.03};      // the pieces' mean chromaticities this close; 0 = depth alone

  Status Validate() const;
};

struct RegionInput {
  const OrganizedCloud* cloud{nullptr};
  const NormalsResult* normals{nullptr};
  const Plane* plane{nullptr};  // the support plane
};

struct RegionResult {
  Status status;
  int splits{0};        // objects split in two
  int joins{0};         // pieces joined to another piece of an object under another (step 4)
  int dropped_cap{0};   // objects beyond max_objects after the splits (the smallest)
  bool changed{false};  // the segmentation was rewritten (splits or joins > 0)
};

// Every buffer RunRegions uses, sized once for frames of up to max_width x max_height
// pixels and max_objects objects.
class RegionWorkspace {
 public:
  RegionWorkspace() = default;
  RegionWorkspace(int max_width, int max_height, int max_objects);

 private:
  friend Status RunRegions(const RegionOptions&, const RegionInput&, RegionWorkspace&,
                           SegmentResult*, RegionResult*);
  friend class RegionPass;

  static constexpr int kBins = 256;          // 4 mm height bins, 0 to 1.024 m
  static constexpr int kHullSamples = 2048;  // points of a top its footprint is taken from
  static constexpr int kHullBins = 64;       // columns a footprint hull is thinned to

  int max_pixels_{0};
  int max_objects_{0};
  std::vector<std::int32_t> labels_;         // the label image written when changed
  std::vector<std::int32_t> pixel_indices_;  // the objects' pixels, object after object
  std::vector<std::int32_t> scratch_;        // pixels of the piece being split
  std::vector<std::uint8_t> side_;           // per pixel: 1 = upper object
  std::vector<float> height_;                // per pixel of an object: height above the plane
  std::vector<std::uint8_t> up_;             // per pixel of an object: faces up
  std::vector<ObjectSpan> pieces_;           // spans into pixel_indices_ (2 max_objects)
  std::vector<ObjectSpan> objects_;          // the output spans, by decreasing size
  std::vector<std::int32_t> written_;        // the pixels labelled last time (to reset)
  int written_count_{0};
  std::array<int, kBins> histogram_{};
  std::array<int, kBins> smoothed_{};
  std::vector<Eigen::Vector2d> samples_;  // footprint points (kHullSamples)
  std::vector<Eigen::Vector2d> extremes_;
  std::vector<Eigen::Vector2d> hull_;
  // Step 4, per piece: its low and high height, union-find parent, border with the upper
  // object, and the output order; per pixel the piece it is in (-1 outside, reset after).
  std::vector<float> low_, high_;
  std::vector<std::int32_t> parent_, border_, order_, group_size_;
  std::vector<std::uint8_t> same_;        // per piece: its colour agrees with the reference's
  std::vector<std::uint8_t> tried_;       // per piece: tried as the reference
  std::vector<std::uint8_t> has_chroma_;  // per piece: not yet known, none, chroma_ holds it
  std::vector<Eigen::Vector2f> chroma_;   // per piece: mean chromaticity (r, g over the sum)
  std::vector<std::int32_t> piece_of_;
};

// Splits the objects of `segment` (RunSegment's result for input.cloud) in place: when an
// object splits, `segment`'s labels, pixel_indices, objects and object_count are replaced
// by views into `workspace` (valid until its next run); its counters stay the segmentation's.
Status RunRegions(const RegionOptions& options, const RegionInput& input,
                  RegionWorkspace& workspace, SegmentResult* segment, RegionResult* result);

}  // namespace sqgrasp
