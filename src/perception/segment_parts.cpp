// Step 2c of the segmentation (segment.hpp): parts inside an object's outline join it
// though no border links them (the inside of a mug, cut into strips by its concave wall;
// the side of a mug seen through its handle; a screwdriver's shaft).
#include "segment_parts.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "chroma.hpp"

namespace sqgrasp {
namespace {

// Work bound of the step, in its own units: hull edge tests, slots scanned, and pixels
// examined as the rules would examine them for each target on its own (4 per pixel of the
// part for the touching and framed tests, and a slot scan per point for the thin-part
// test, though those are counted once per part and over the nearby parts only: the units
// do not depend on how the rules are computed, so neither does where the bound cuts).
// 200 synthetic clutter scenes need at most 6 million (tools/bench_perception), the real
// clouds of ../shared/data up to 12 million; adversarial frames (tools/bench/bench_worst.cpp:
// hundreds of nested rings) would need 200 million.
constexpr long kMergeWork = 16'000'000;
// Only slots whose pixel bounds are this close (pixels) are compared.
constexpr int kNearBoxPx = 10;
// Points of a part sampled to estimate the share of it inside a footprint or a circle.
constexpr int kShareSamples = 256;
// Framed in front (2c2): a pixel of the other region frames the part's outline when its
// depth is at most this much behind the part's pixel (m), on this share of the outline.
constexpr float kFrameDepthTolerance = 0.01f;
constexpr double kMinFramedShare = 0.5;
// Targets that pass by a rule rank just above contained_share, by rule: this much apart.
constexpr double kRuleRankStep = 1e-3;
constexpr int kFramedRank = 1;
constexpr int kTouchingRank = 2;
constexpr int kRoundRank = 3;
// A base-band part contained in a target scores this plus the share of it inside the
// target's footprint without the margin: targets rank by how deep it lies in them.
constexpr double kLowPartScoreBase = 1.0;
// Round joint footprint: the joint hull needs this many vertices to be tested, and three
// vertices whose circumcircle's denominator is under this (m^2) are collinear.
constexpr int kMinRoundHull = 6;
constexpr double kCollinear = 1e-12;

// The circle through three vertices a third of the hull apart that most vertices lie on
// (within kCircleTolerance of its radius); the number of those vertices, 0 if none.
int CircleOfMostVertices(const Eigen::Vector2d* hull, int h, Eigen::Vector2d* centre,
                         double* radius) {
  int best_on = 0;
  const int third = h / 3;
  for (int i = 0; i < third; ++i) {
    const Eigen::Vector2d& a = hull[i];
    const Eigen::Vector2d& b = hull[i + third];
    const Eigen::Vector2d& c = hull[i + 2 * third];
    const double den =
        2.0 * (a.x() * (b.y() - c.y()) + b.x() * (c.y() - a.y()) + c.x() * (a.y() - b.y()));
    if (std::abs(den) < kCollinear) continue;
    const Eigen::Vector2d through(
        (a.squaredNorm() * (b.y() - c.y()) + b.squaredNorm() * (c.y() - a.y()) +
         c.squaredNorm() * (a.y() - b.y())) /
            den,
        (a.squaredNorm() * (c.x() - b.x()) + b.squaredNorm() * (a.x() - c.x()) +
         c.squaredNorm() * (b.x() - a.x())) /
            den);
    const double r = (a - through).norm();
    int on = 0;
    for (int j = 0; j < h; ++j)
      on += std::abs((hull[j] - through).norm() - r) <= kCircleTolerance * r;
    if (on > best_on) {
      best_on = on;
      *centre = through;
      *radius = r;
    }
  }
  return best_on;
}

}  // namespace

ContainedPartMerge::ContainedPartMerge(const SegmentOptions& options, const SegmentInput& input,
                                       int regions, SegmentWorkspace& ws, SegmentResult* result)
    : options_(options),
      cloud_(*input.cloud),
      regions_(regions),
      ws_(ws),
      result_(result),
      width_(input.cloud->width()),
      height_(input.cloud->height()) {
  const Plane& plane = *input.plane;
  const Eigen::Matrix3d R = FrameFromZX(plane.n, Eigen::Vector3d::UnitX());
  e1_ = R.col(0).cast<float>();
  e2_ = R.col(1).cast<float>();
  nf_ = plane.n.cast<float>();
  d_ = static_cast<float>(plane.d);
  gap2_ = static_cast<float>(options.merge_gap * options.merge_gap);
}

void ContainedPartMerge::Run() {
  if (!TakeParts()) return;
  GroupPixels();
  BuildFootprints();
  SortSlotsBySize();
  for (int pass = 0; pass < SegmentWorkspace::kContainPasses && !cut_; ++pass) {
    if (!MergeRound()) break;
  }
  DropFragments();
  FlattenRemap();
  TrimLowPixels();
  if (work_ > kMergeWork) result_->merge_overflow = true;
}

// ---- 2c1: the part table ----

// The root regions `wanted` accepts, in region order. When there are more than the slots
// left, the largest get them (not the first in raster order, which would favour the top
// of the image), and merge_overflow says so.
template <typename Wanted>
void ContainedPartMerge::TakeTier(Wanted wanted) {
  std::int32_t* candidates = ws_.part_candidates_.data();
  int n = 0;
  for (int r = 0; r < regions_; ++r)
    if (ws_.remap_[r] == r && wanted(r)) candidates[n++] = r;
  const int room = SegmentWorkspace::kMaxParts - slots_;
  if (n > room) {
    std::nth_element(candidates, candidates + room, candidates + n, [&](int a, int b) {
      return ws_.region_size_[a] > ws_.region_size_[b] ||
             (ws_.region_size_[a] == ws_.region_size_[b] && a < b);
    });
    std::sort(candidates, candidates + room);  // back to region order
    n = room;
    result_->merge_overflow = true;
  }
  for (int i = 0; i < n; ++i) ws_.part_root_[slots_++] = candidates[i];
}

// Roots that are objects (>= min_region_pixels), then low regions down to
// min_low_part_pixels (pieces of a mug's floor, split by the noise of the table band it
// lies in), while slots are left.
bool ContainedPartMerge::TakeParts() {
  const int min_px = options_.min_region_pixels;
  TakeTier([&](int r) { return ws_.region_size_[r] >= min_px; });
  if (slots_ < 1) return false;
  TakeTier([&](int r) {
    return !ws_.region_high_[r] && ws_.region_size_[r] < min_px &&
           ws_.region_size_[r] >= options_.min_low_part_pixels;
  });
  return slots_ >= 2;
}

// Each slot's pixels, slot after slot in part_pixels_ (a counting sort), and their bounds.
void ContainedPartMerge::GroupPixels() {
  const int width = width_, height = height_;  // locals: see SegmentRun (segment.cpp)
  for (int r = 0; r < regions_; ++r) ws_.slot_of_root_[r] = -1;
  for (int k = 0; k < slots_; ++k) {
    ws_.part_box_[k] = {width, height, -1, -1};
    ws_.part_count_[k] = 0;
    ws_.slot_of_root_[ws_.part_root_[k]] = k;
    ws_.part_rim_offset_[k] = -1;
  }
  const std::int32_t* labels = ws_.labels_.data();
  auto slot_of = [&](int i) {
    if (labels[i] < 0) return -1;
    return ws_.slot_of_root_[ws_.remap_[labels[i]]];
  };
  const int n = ws_.candidate_count_;
  const std::int32_t* candidates = ws_.candidates_.data();
  for (int c = 0; c < n; ++c) {
    const int k = slot_of(candidates[c]);
    if (k >= 0) ++ws_.part_count_[k];
  }
  int offset = 0;
  for (int k = 0; k < slots_; ++k) {
    ws_.part_offset_[k] = offset;
    offset += ws_.part_count_[k];
    ws_.part_count_[k] = 0;
  }
  for (int c = 0; c < n; ++c) {
    const int i = candidates[c];
    const int k = slot_of(i);
    if (k < 0) continue;
    ws_.part_pixels_[ws_.part_offset_[k] + ws_.part_count_[k]++] = i;
    std::array<int, 4>& box = ws_.part_box_[k];
    const int u = i % width, v = i / width;
    box = {std::min(box[0], u), std::min(box[1], v), std::max(box[2], u), std::max(box[3], v)};
  }
}

// Per slot: the footprint hull on the plane (from an evenly spaced subset of the points)
// and its bounds, and the lowest and highest point. Every slot starts as a group of its own.
void ContainedPartMerge::BuildFootprints() {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  for (int k = 0; k < slots_; ++k) {
    const int m = std::min(ws_.part_count_[k], SegmentWorkspace::kPartSamples);
    float top = -kInf, base = kInf;
    for (int j = 0; j < m; ++j) {
      const Point3f& p = Sample(k, j, m);
      ws_.part_projected_[j] = Project(p);
      const float h = Height(p);
      ws_.part_heights_[j] = h;
      top = std::max(top, h);
      base = std::min(base, h);
    }
    // The quantiles stacked_apart compares (the extremes when stacked_quantile is 0).
    float low = base, high = top;
    const int skip = static_cast<int>(options_.stacked_quantile * m);
    if (skip > 0 && skip < m) {
      float* heights = ws_.part_heights_.data();
      std::nth_element(heights, heights + skip, heights + m);
      low = heights[skip];
      std::nth_element(heights + skip, heights + (m - 1 - skip), heights + m);
      high = heights[m - 1 - skip];
    }
    ws_.part_low_[k] = low;
    ws_.part_high_[k] = high;
    const int ne = ColumnExtremes2d(ws_.part_projected_.data(), m, SegmentWorkspace::kPartHullBins,
                                    ws_.part_extremes_.data());
    ws_.part_hull_size_[k] = ConvexHull2d(ws_.part_extremes_.data(), ne, OwnHull(k));
    ws_.group_hull_size_[k] = ws_.part_hull_size_[k];
    std::copy(OwnHull(k), OwnHull(k) + ws_.part_hull_size_[k], GroupHull(k));
    ws_.part_top_[k] = top;
    ws_.part_base_[k] = base;
    ws_.part_group_[k] = ws_.part_root_[k];
    ws_.group_first_[k] = k;
    ws_.part_next_[k] = -1;
    ws_.group_version_[k] = ++ws_.versions_;
    SetBounds(k);
  }
}

// Slots by increasing size (then slot), so that parts of parts find their object.
void ContainedPartMerge::SortSlotsBySize() {
  for (int k = 0; k < slots_; ++k) ws_.part_order_[k] = k;
  std::sort(ws_.part_order_.begin(), ws_.part_order_.begin() + slots_, [&](int a, int b) {
    const int sa = ws_.region_size_[ws_.part_root_[a]], sb = ws_.region_size_[ws_.part_root_[b]];
    return sa < sb || (sa == sb && a < b);
  });
}

// ---- 2c2: the rules ----

bool ContainedPartMerge::MergeRound() {
  bool merged = false;
  for (int o = 0; o < slots_ && !cut_; ++o) {
    const int k = ws_.part_order_[o];
    if (!Alive(k)) continue;
    int best = BestContainer(k);
    if (best < 0 && !cut_ && ws_.region_high_[ws_.part_root_[k]] &&
        options_.thin_part_width > 0.0 && ws_.part_hull_size_[k] >= 1) {
      best = BestThinTarget(k);
    }
    if (best >= 0) {
      Merge(k, best);
      merged = true;
    }
  }
  return merged;
}

// The target with the best score of at least contained_share (the first among equals),
// or -1. Sets cut_ when the work bound is reached (the best so far stands).
int ContainedPartMerge::BestContainer(int k) {
  const bool high = ws_.region_high_[ws_.part_root_[k]] != 0;
  int best = -1;
  double best_score = 0.0;
  for (int t = 0; t < slots_; ++t) {
    if (work_ > kMergeWork) {
      cut_ = true;
      break;
    }
    if (!MayJoin(k, t)) continue;
    const double score = Remembered(
        ws_.container_memo_, k, t, [&] { return high ? HighPartScore(k, t) : LowPartScore(k, t); });
    if (score >= options_.contained_share && score > best_score) {
      best_score = score;
      best = t;
    }
  }
  return best;
}

// Thin part: nothing this narrow stands alone next to an object it touches (a
// screwdriver's shaft, a mug's handle). A part joins the touching object it shares most
// border with when it is that narrow, or when what of it lies outside that object's
// footprint is (a handle grown together with a piece of the rim); -1 if none.
int ContainedPartMerge::BestThinTarget(int k) {
  const bool thin =
      MinAreaRectangle(OwnHull(k), ws_.part_hull_size_[k]).width < options_.thin_part_width;
  int best = -1;
  int best_border = 0;
  for (int t = 0; t < slots_; ++t) {
    if (!MayJoin(k, t) || KeptApart(k, t)) continue;
    const double border = Remembered(ws_.thin_memo_, k, t, [&] {
      return !thin && !ThinOutside(k, t) ? -1.0 : TouchingPixels(k, ws_.part_root_[t]);
    });
    if (border >= options_.thin_min_border_px && border > best_border) {
      best_border = static_cast<int>(border);
      best = t;
    }
  }
  return best;
}

// rule()'s answer for part k and target t, or the answer it gave them when neither group
// has changed since (the rules read nothing else that a merge changes), with the work it
// added then: a round after a merge repeats only what the merge changed.
template <typename Rule>
double ContainedPartMerge::Remembered(std::vector<SegmentWorkspace::RuleMemo>& memo, int k, int t,
                                      Rule rule) {
  SegmentWorkspace::RuleMemo& m =
      memo[static_cast<std::size_t>(k) * SegmentWorkspace::kMaxParts + t];
  if (m.part_version == ws_.group_version_[k] && m.target_version == ws_.group_version_[t]) {
    work_ += m.work;
    return m.answer;
  }
  const long before = work_;
  m.answer = rule();
  m.work = work_ - before;
  m.part_version = ws_.group_version_[k];
  m.target_version = ws_.group_version_[t];
  return m.answer;
}

// Whether slot t is a target for part k: another live region grown from above, near it in
// the image, and for a part grown from above, larger. A low part (the floor inside a mug)
// may join any region from above, since a floor seen from above is larger than each arc
// of the rim.
bool ContainedPartMerge::MayJoin(int k, int t) const {
  if (t == k || !Alive(t)) return false;
  const int s = ws_.part_root_[k], l = ws_.part_root_[t];
  if (!ws_.region_high_[l] || !NearBoxes(k, t)) return false;
  return !ws_.region_high_[s] || ws_.region_size_[s] < ws_.region_size_[l];
}

// A base-band piece between two objects' feet is inside both footprints with the margin;
// it belongs to the one it lies deepest in (then the one earlier in order).
double ContainedPartMerge::LowPartScore(int k, int t) {
  const double share = Overlap(k, t, options_.merge_gap);
  return share >= options_.contained_share ? kLowPartScoreBase + Overlap(k, t, 0.0) : share;
}

// Footprint containment either way round: the inside of a mug lies within the footprint
// of its outer wall and rim and no higher, or the outer wall within the footprint of the
// inside (back wall and floor). Short of that, the other rules, ranked by how specific
// they are.
double ContainedPartMerge::HighPartScore(int k, int t) {
  if (KeptApart(k, t)) return 0.0;
  double share = Overlap(k, t, options_.merge_gap);
  share = std::max(share, Overlap(t, k, options_.merge_gap));
  if (share >= options_.contained_share) return share;
  double score = share;
  auto by_rule = [&](int rank) {
    score = std::max(score, options_.contained_share + kRuleRankStep * rank);
  };
  if (FramedInFront(k, t)) by_rule(kFramedRank);
  if (TouchingHalfInside(k, t, share)) by_rule(kTouchingRank);
  if (RoundJointFootprint(k, t)) by_rule(kRoundRank);
  return score;
}

// Whether slot `upper` rests on slot `lower` (segment.hpp, stacked_apart): all of lower at
// most merge_gap above upper's lowest point, which is off the plane (a mug's wall reaching
// the table does not rest on its floor), upper's top at least stacked_min_height above
// lower's, and their colours apart. A tin on a can, a bowl in its holder, a box on a box:
// the lower one lies inside the upper one's footprint and no higher than its top, as the
// inside of a mug lies in its outer wall or rim, but the inside reaches up to the rim (and
// a cylinder's top face cut from its side, or a rim arc, is no higher than the rest of
// it). One object that region growing cut across (a post in front of a cylinder,
// tests/perception/regions_test.cpp) has one colour.
bool ContainedPartMerge::KeptApart(int k, int t) {
  return options_.stacked_apart && (Stacked(k, t) || Stacked(t, k));
}

bool ContainedPartMerge::Stacked(int lower, int upper) {
  const float gap = static_cast<float>(options_.merge_gap);
  const float top = ws_.part_high_[lower], base = ws_.part_low_[upper];
  if (!(base >= gap && top <= base + gap &&
        ws_.part_high_[upper] >= top + static_cast<float>(options_.stacked_min_height))) {
    return false;
  }
  Eigen::Vector2f a, b;
  if (!MeanChroma(lower, &a) || !MeanChroma(upper, &b)) return true;
  return (a - b).norm() > static_cast<float>(options_.stacked_colour);
}

// Slot k's mean chromaticity (r, g over r + g + b) over kShareSamples of its pixels bright
// enough (as the colour edges of step 2a take it); false when the cloud has no colour or
// none of them is.
bool ContainedPartMerge::MeanChroma(int k, Eigen::Vector2f* chroma) {
  constexpr std::uint8_t kUnknown = 0, kNone = 1, kKnown = 2;
  if (chroma_state_[k] == kUnknown) {
    // Up to kShareSamples of the slot's pixels, evenly spaced.
    const int n = ws_.part_count_[k], m = std::min(n, kShareSamples);
    const auto pixel = [&](int j) {
      return ws_.part_pixels_[ws_.part_offset_[k] + static_cast<long>(j) * n / m];
    };
    chroma_state_[k] = MeanChromaOf(cloud_, m, pixel, &chroma_[k]) ? kKnown : kNone;
  }
  *chroma = chroma_[k];
  return chroma_state_[k] == kKnown;
}

// Framed in front: the inside of a mug seen from low, its floor hidden, is framed by the
// outer wall; an object behind the target shows above it, one in front is not behind it.
bool ContainedPartMerge::FramedInFront(int k, int t) {
  const float margin = static_cast<float>(options_.merge_gap);
  return ws_.part_top_[k] <= ws_.part_top_[t] + margin &&
         FramedShare(k, ws_.part_root_[t]) >= kMinFramedShare;
}

// Touching half inside: an arc of a mug's rim with the handle attached (the handle sticks
// out of every footprint). Two solids that touch only meet there; they do not reach this
// far into each other's footprint.
bool ContainedPartMerge::TouchingHalfInside(int k, int t, double share) {
  return share >= options_.touching_share &&
         TouchingPixels(k, ws_.part_root_[t]) >= options_.merge_min_border_px;
}

// Round joint footprint: the outer wall of a mug seen from the side covers the near half
// of its circle, the inside (back wall, floor) the far half; they need not touch (the rim
// between them is a few noisy pixels). Two separate solids side by side make an oval or a
// figure eight, not a circle. The convex hull of both groups' hulls, less a protrusion (a
// mug's handle), is on one circle (FitCircle's tolerance) over round_min_arc_deg and
// round_min_on_fraction of its perimeter, and part k lies inside that circle.
bool ContainedPartMerge::RoundJointFootprint(int k, int t) {
  if (!(options_.round_min_arc_deg > 0.0)) return false;
  const float margin = static_cast<float>(options_.merge_gap);
  if (!(ws_.part_top_[k] <= ws_.part_top_[t] + margin)) return false;
  const int ha = ws_.group_hull_size_[k], hb = ws_.group_hull_size_[t];
  if (ha < kMinPolygonVertices || hb < kMinPolygonVertices) return false;
  Vec2* points = ws_.hull_points_.data();
  std::copy(GroupHull(k), GroupHull(k) + ha, points);
  std::copy(GroupHull(t), GroupHull(t) + hb, points + ha);
  Vec2* hull = ws_.joint_hull_.data();
  const int h = ConvexHull2d(points, ha + hb, hull);
  if (h < kMinRoundHull) return false;
  // The circle most vertices lie on, then FitCircle over those vertices in hull order: the
  // edge across a protrusion becomes a chord, like the unseen back of a round footprint.
  Vec2 centre = Vec2::Zero();
  double radius = 0.0;
  if (CircleOfMostVertices(hull, h, &centre, &radius) < kMinPolygonVertices) return false;
  Vec2* on_circle = ws_.circle_vertices_.data();
  int n = 0;
  for (int j = 0; j < h; ++j) {
    if (std::abs((hull[j] - centre).norm() - radius) <= kCircleTolerance * radius)
      on_circle[n++] = hull[j];
  }
  const Circle2d circle = FitCircle(on_circle, n);
  if (!(circle.radius > 0.0) || circle.arc < DegToRad(options_.round_min_arc_deg) ||
      circle.on_fraction < options_.round_min_on_fraction) {
    return false;
  }
  return MostlyInsideCircle(k, circle);
}

// contained_share of part k's points inside the circle (solids do not interpenetrate: a
// block beside a cylinder, its hull completing no circle, lies outside the cylinder's), or
// touching_share with what sticks out thin: a rim arc with the handle attached.
bool ContainedPartMerge::MostlyInsideCircle(int k, const Circle2d& circle) {
  const int m = std::min(ws_.part_count_[k], kShareSamples);
  const double reach = (1.0 + kCircleTolerance) * circle.radius;
  int inside = 0, outside = 0;
  for (int j = 0; j < m; ++j) {
    const Vec2 q = Project(Sample(k, j, m));
    if ((q - circle.centre).norm() <= reach) {
      ++inside;
    } else {
      ws_.part_projected_[outside++] = q;
    }
  }
  if (m == 0 || inside < options_.touching_share * m) return false;
  if (inside >= options_.contained_share * m || outside < kMinPolygonVertices) return true;
  if (!(options_.thin_part_width > 0.0)) return false;
  return ThinFootprint(outside);
}

// Whether the points of part k outside group t's footprint (plus merge_gap) make a
// footprint narrower than thin_part_width (and are at least a few, and not all of it).
bool ContainedPartMerge::ThinOutside(int k, int t) {
  const int m = std::min(ws_.part_count_[k], SegmentWorkspace::kPartSamples);
  const Vec2* points = SampledFootprint(k);
  // The parts of group t whose bounds (plus merge_gap) reach the points' bounds, in group
  // order: InGroup over them alone is InGroup (the others' bounds test fails for every point).
  const double g = options_.merge_gap;
  std::array<int, SegmentWorkspace::kMaxParts> near;
  int n_near = 0;
  for (int j = ws_.group_first_[ws_.slot_of_root_[ws_.part_root_[t]]]; j >= 0;
       j = ws_.part_next_[j]) {
    const std::array<double, 4>& b = ws_.part_bounds_[j];
    if (sampled_box_[2] < b[0] - g || sampled_box_[0] > b[2] + g || sampled_box_[3] < b[1] - g ||
        sampled_box_[1] > b[3] + g) {
      continue;
    }
    near[n_near++] = j;
  }
  work_ += static_cast<long>(slots_) * m;  // InGroup's, per point
  if (n_near == 0) return false;           // every point outside
  // Their bounds grown by merge_gap (x0, x1, y0, y1: the same sums as InGroup's), in a local
  // the loop's stores cannot alias.
  std::array<std::array<double, 4>, SegmentWorkspace::kMaxParts> grown;
  for (int e = 0; e < n_near; ++e) {
    const std::array<double, 4>& b = ws_.part_bounds_[near[e]];
    grown[e] = {b[0] - g, b[2] + g, b[1] - g, b[3] + g};
  }
  int outside = 0;
  for (int i = 0; i < m; ++i) {
    const Vec2 q = points[i];
    bool in = false;
    for (int e = 0; e < n_near && !in; ++e) {
      const std::array<double, 4>& b = grown[e];
      if (q.x() < b[0] || q.x() > b[1] || q.y() < b[2] || q.y() > b[3]) continue;
      in = InHull(near[e], q, g);
    }
    if (!in) ws_.part_projected_[outside++] = q;
  }
  if (outside < kMinPolygonVertices || outside == m) return false;
  return ThinFootprint(outside);
}

// The projections of Sample(k, j, m) for j < m = min(pixels, kPartSamples), and their
// bounds in sampled_box_ (x0, y0, x1, y1); kept for the next call on the same slot (a
// slot's pixels do not change in this step).
const Eigen::Vector2d* ContainedPartMerge::SampledFootprint(int k) {
  if (sampled_of_ != k) {
    sampled_of_ = k;
    const int m = std::min(ws_.part_count_[k], SegmentWorkspace::kPartSamples);
    constexpr double kInf = std::numeric_limits<double>::infinity();
    sampled_box_ = {kInf, kInf, -kInf, -kInf};
    for (int j = 0; j < m; ++j) {
      const Vec2 q = Project(Sample(k, j, m));
      ws_.part_sampled_[j] = q;
      sampled_box_ = {std::min(sampled_box_[0], q.x()), std::min(sampled_box_[1], q.y()),
                      std::max(sampled_box_[2], q.x()), std::max(sampled_box_[3], q.y())};
    }
  }
  return ws_.part_sampled_.data();
}

// Part k joins group t: sizes, the lowest and highest point, the group's convex hull (for
// the round rule), the pixel bounds and the group of every slot in k's group.
void ContainedPartMerge::Merge(int k, int t) {
  const int s = ws_.part_root_[k], l = ws_.part_root_[t];
  ws_.region_size_[l] += ws_.region_size_[s];
  ++result_->merged_small;
  ws_.part_base_[t] = std::min(ws_.part_base_[t], ws_.part_base_[k]);
  if (ws_.region_high_[s]) {
    // A base-band piece that joins (table noise by a foot, a mug's floor) says nothing of
    // where the group rests: its quantiles stay those of the parts grown from above.
    ws_.part_low_[t] = std::min(ws_.part_low_[t], ws_.part_low_[k]);
    ws_.part_high_[t] = std::max(ws_.part_high_[t], ws_.part_high_[k]);
    UniteGroupHull(t, GroupHull(k), ws_.group_hull_size_[k]);
  } else {
    KeepFootprintInside(k, l);
    UniteGroupHull(t, OwnHull(k), ws_.part_hull_size_[k]);
  }
  ws_.remap_[s] = l;  // after the trimming: s is not yet part of l's footprint there
  ++merges_;          // the groups changed: CountTouching's and CountFramed's counts are stale
  ws_.group_version_[t] = ++ws_.versions_;  // and what the rules said of group t
  for (int j = 0; j < slots_; ++j) {
    if (ws_.part_group_[j] == s) ws_.part_group_[j] = l;
  }
  // The two groups' slot lists merged, in slot order.
  int a = ws_.group_first_[t], b = ws_.group_first_[k];
  int head = -1, tail = -1;
  while (a >= 0 || b >= 0) {
    int next;
    if (b < 0 || (a >= 0 && a < b)) {
      next = a;
      a = ws_.part_next_[a];
    } else {
      next = b;
      b = ws_.part_next_[b];
    }
    if (tail < 0) {
      head = next;
    } else {
      ws_.part_next_[tail] = next;
    }
    tail = next;
  }
  ws_.part_next_[tail] = -1;
  ws_.group_first_[t] = head;
  ws_.group_first_[k] = -1;
  ws_.part_top_[t] = std::max(ws_.part_top_[t], ws_.part_top_[k]);
  std::array<int, 4>& bl = ws_.part_box_[t];
  const std::array<int, 4>& bs = ws_.part_box_[k];
  bl = {std::min(bl[0], bs[0]), std::min(bl[1], bs[1]), std::max(bl[2], bs[2]),
        std::max(bl[3], bs[3])};
}

// A base-band part keeps as its own footprint only its points inside group l's (plus
// merge_gap): the floor of a mug seen past one arc of its rim completes the circle, table
// noise along two objects' feet does not bridge them.
void ContainedPartMerge::KeepFootprintInside(int k, int l) {
  const int m = std::min(ws_.part_count_[k], SegmentWorkspace::kPartSamples);
  int inside = 0;
  for (int j = 0; j < m; ++j) {
    const Vec2 q = Project(Sample(k, j, m));
    if (InGroup(l, q, options_.merge_gap, false)) ws_.part_projected_[inside++] = q;
  }
  const int ne = ColumnExtremes2d(ws_.part_projected_.data(), inside,
                                  SegmentWorkspace::kPartHullBins, ws_.part_extremes_.data());
  ws_.part_hull_size_[k] =
      inside >= kMinPolygonVertices ? ConvexHull2d(ws_.part_extremes_.data(), ne, OwnHull(k)) : 0;
  SetBounds(k);
}

// Group t's convex hull grows by the polygon add[0..n_add), thinned by column extremes
// when it would not fit its slot.
void ContainedPartMerge::UniteGroupHull(int t, const Vec2* add, int n_add) {
  Vec2* into = GroupHull(t);
  int& n_into = ws_.group_hull_size_[t];
  Vec2* points = ws_.hull_points_.data();
  Vec2* hull = ws_.joint_hull_.data();
  std::copy(into, into + n_into, points);
  std::copy(add, add + n_add, points + n_into);
  int h = ConvexHull2d(points, n_into + n_add, hull);
  if (h > SegmentWorkspace::kHullCap) {
    const int ne =
        ColumnExtremes2d(hull, h, SegmentWorkspace::kPartHullBins, ws_.part_extremes_.data());
    h = ConvexHull2d(ws_.part_extremes_.data(), ne, hull);
  }
  std::copy(hull, hull + h, into);
  n_into = h;
}

// ---- 2c3, 2c4 ----

// A small part beside an object, hanging in the air and resting on nothing: a fragment
// (stereo speckle over a rim, a part cut off by a depth gap), not an object.
void ContainedPartMerge::DropFragments() {
  for (int o = 0; o < slots_; ++o) {
    const int k = ws_.part_order_[o];
    if (!Alive(k)) continue;
    const int s = ws_.part_root_[k];
    if (!ws_.region_high_[s] || ws_.part_base_[k] <= options_.fragment_base_height) continue;
    for (int t = 0; t < slots_; ++t) {
      if (t == k || !Alive(t)) continue;
      const int l = ws_.part_root_[t];
      if (!ws_.region_high_[l] || !NearBoxes(k, t)) continue;
      if (ws_.region_size_[s] <= options_.merge_part_fraction * ws_.region_size_[l]) {
        ws_.region_size_[s] = 0;
        ++result_->dropped_fragments;
        break;
      }
    }
  }
}

void ContainedPartMerge::FlattenRemap() {
  for (int r = 0; r < regions_; ++r) {
    int root = r;
    while (ws_.remap_[root] != root) root = ws_.remap_[root];
    ws_.remap_[r] = root;
  }
}

// Base-band pixels that joined an object keep only what lies inside its footprint hulls
// grown from above (plus low_part_margin): the floor of a mug does, table noise beside its
// foot does not. Within the work bound.
void ContainedPartMerge::TrimLowPixels() {
  std::int32_t* labels = ws_.labels_.data();
  const int n = ws_.candidate_count_;
  const std::int32_t* candidates = ws_.candidates_.data();
  for (int c = 0; c < n && work_ <= kMergeWork; ++c) {
    const int i = candidates[c];
    const int r = labels[i];
    if (r < 0 || ws_.region_high_[r]) continue;
    const int root = ws_.remap_[r];
    if (root == r) continue;  // not merged: dropped as a low region
    if (!InGroup(root, Project(cloud_[i]), options_.low_part_margin, true)) {
      labels[i] = kNotCandidate;
      --ws_.region_size_[root];
      --ws_.original_size_[r];
    }
  }
}

// ---- Footprint geometry ----

const Point3f& ContainedPartMerge::Sample(int k, int j, int m) const {
  const int n = ws_.part_count_[k];
  return cloud_[ws_.part_pixels_[ws_.part_offset_[k] + static_cast<long>(j) * n / m]];
}

Eigen::Vector2d* ContainedPartMerge::OwnHull(int k) {
  return ws_.part_hulls_.data() + static_cast<long>(k) * SegmentWorkspace::kHullCap;
}

Eigen::Vector2d* ContainedPartMerge::GroupHull(int k) {
  return ws_.group_hulls_.data() + static_cast<long>(k) * SegmentWorkspace::kHullCap;
}

// Bounds of slot k's own hull (most points are far from most hulls) and its edges' lengths.
void ContainedPartMerge::SetBounds(int k) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  std::array<double, 4>& b = ws_.part_bounds_[k];
  b = {kInf, kInf, -kInf, -kInf};
  const Vec2* hull = OwnHull(k);
  const int h = ws_.part_hull_size_[k];
  double* norms = ws_.part_edge_norms_.data() + static_cast<long>(k) * SegmentWorkspace::kHullCap;
  for (int i = 0; i < h; ++i) {
    b = {std::min(b[0], hull[i].x()), std::min(b[1], hull[i].y()), std::max(b[2], hull[i].x()),
         std::max(b[3], hull[i].y())};
    norms[i] = (hull[(i + 1) % h] - hull[i]).norm();
  }
}

// Whether q lies within m of every edge's line of slot k's own (counter-clockwise) hull:
// InsideConvexPolygon with the edges' lengths of SetBounds, the same arithmetic.
bool ContainedPartMerge::InHull(int k, const Vec2& q, double m) {
  const int h = ws_.part_hull_size_[k];
  if (h < kMinPolygonVertices) return false;
  work_ += h;
  const Vec2* hull = OwnHull(k);
  const double* norms =
      ws_.part_edge_norms_.data() + static_cast<long>(k) * SegmentWorkspace::kHullCap;
  // The edges to vertex e + 1, then the closing edge back to vertex 0.
  const auto outside_edge = [&](int e, const Vec2& b) {
    const Vec2& a = hull[e];
    const Vec2 ab = b - a;
    return (ab.x() * (q.y() - a.y()) - ab.y() * (q.x() - a.x())) / norms[e] < -m;
  };
  for (int e = 0; e + 1 < h; ++e) {
    if (outside_edge(e, hull[e + 1])) return false;
  }
  return !outside_edge(h - 1, hull[0]);
}

// Whether q lies within margin m of the footprint of group `root`: of one of its parts'
// own hulls (the group's convex hull would span the concave gaps of an L or a handle and
// its shaft), of parts grown from above only if `high_only`. Within m of every edge's
// line and of the hull's bounds (so not far out beyond a sharp corner).
bool ContainedPartMerge::InGroup(int root, const Vec2& q, double m, bool high_only) {
  work_ += slots_;  // as for a scan of every slot (the bound's units, see kMergeWork)
  const int head = ws_.slot_of_root_[root];
  if (head < 0) return false;
  for (int j = ws_.group_first_[head]; j >= 0; j = ws_.part_next_[j]) {
    if (high_only && !ws_.region_high_[ws_.part_root_[j]]) continue;
    const std::array<double, 4>& b = ws_.part_bounds_[j];
    if (q.x() < b[0] - m || q.x() > b[2] + m || q.y() < b[1] - m || q.y() > b[3] + m) continue;
    if (InHull(j, q, m)) return true;
  }
  return false;
}

// Share of slot ka's points (an evenly spaced subset) that lie inside group kb's
// footprint (plus m) and not above kb's top (plus merge_gap).
double ContainedPartMerge::Overlap(int ka, int kb, double m) {
  const int root = ws_.part_root_[kb];
  const float top = ws_.part_top_[kb] + static_cast<float>(options_.merge_gap);
  const int samples = std::min(ws_.part_count_[ka], kShareSamples);
  int inside = 0;
  for (int j = 0; j < samples; ++j) {
    const Point3f& p = Sample(ka, j, samples);
    if (Height(p) > top) continue;
    inside += InGroup(root, Project(p), m, false);
  }
  return samples > 0 ? static_cast<double>(inside) / samples : 0.0;
}

// Whether the points part_projected_[0..n) make a footprint narrower than thin_part_width.
bool ContainedPartMerge::ThinFootprint(int n) {
  const int ne = ColumnExtremes2d(ws_.part_projected_.data(), n, SegmentWorkspace::kPartHullBins,
                                  ws_.part_extremes_.data());
  const int h = ConvexHull2d(ws_.part_extremes_.data(), ne, ws_.outside_hull_.data());
  return MinAreaRectangle(ws_.outside_hull_.data(), h).width < options_.thin_part_width;
}

// ---- The image ----

// The root region of a pixel's region (-1: none), following merges of this step.
int ContainedPartMerge::GroupOf(int pixel) const {
  const std::int32_t label = ws_.labels_[pixel];
  int r = label >= 0 ? ws_.remap_[label] : -1;
  while (r >= 0 && ws_.remap_[r] != r) r = ws_.remap_[r];
  return r;
}

// Pixels of slot k with a pixel of group l within merge_gap_px along a row or column whose
// point is within merge_gap (touching in 3-D, not just in the image). l: a slot's root.
int ContainedPartMerge::TouchingPixels(int k, int l) {
  work_ += static_cast<long>(kNeighbours) * ws_.part_count_[k];  // as for a scan per target
  if (touching_of_ != k || touching_at_ != merges_) CountTouching(k);
  const int t = ws_.slot_of_root_[l];
  return t >= 0 ? touching_px_[t] : 0;
}

// FramedShare(k, l) for every l at once: the outline of slot k and, per slot, how many of
// its outline pixels that slot's group frames.
double ContainedPartMerge::FramedShare(int k, int l) {
  work_ += static_cast<long>(kNeighbours) * ws_.part_count_[k];  // as for a scan per target
  if (framed_of_ != k || framed_at_ != merges_) CountFramed(k);
  const int t = ws_.slot_of_root_[l];
  const int framed = t >= 0 ? framed_px_[t] : 0;
  return outline_px_ > 0 ? static_cast<double>(framed) / outline_px_ : 0.0;
}

// TouchingPixels of slot k for every slot's group: per pixel of k, the slots whose group
// has a pixel within merge_gap_px along a row or column with its point within merge_gap.
// The pixels of slot k with a pixel of another group (or none) within max(merge_gap_px, 1)
// along a row or column, in the image: the only ones CountTouching and CountFramed can count
// (a pixel surrounded by its own group is, for the rest of this step).
void ContainedPartMerge::ListRim(int k) {
  if (ws_.part_rim_offset_[k] >= 0) return;
  const int n = ws_.part_count_[k];
  const int s = ws_.part_root_[k];
  const int reach = std::max(options_.merge_gap_px, 1);
  const int width = width_, height = height_;  // locals: see SegmentRun (segment.cpp)
  const std::int32_t* labels = ws_.labels_.data();
  const std::int32_t* pixels = ws_.part_pixels_.data() + ws_.part_offset_[k];
  std::int32_t* rim = ws_.part_rim_pixels_.data() + rim_fill_;
  int count = 0;
  for (int j = 0; j < n; ++j) {
    const int i = pixels[j];
    const int u = i % width, v = i / width;
    const std::int32_t own = labels[i];
    bool inner = true;
    if (u >= reach && u + reach < width && v >= reach && v + reach < height) {
      // Away from the image's edges: the neighbours by their offsets, first whether all are
      // of its own region (most pixels), then, if not, whether those that are not are of
      // its group.
      bool own_region = true;
      for (int g = 1; g <= reach; ++g) {
        own_region = own_region && labels[i + g] == own && labels[i - g] == own &&
                     labels[i + g * width] == own && labels[i - g * width] == own;
      }
      if (own_region) continue;
      for (int g = 1; g <= reach && inner; ++g) {
        for (const int q : {i + g, i - g, i + g * width, i - g * width}) {
          if (labels[q] != own && GroupOf(q) != s) {
            inner = false;
            break;
          }
        }
      }
      if (!inner) rim[count++] = i;
      continue;
    }
    for (int dir = 0; dir < kNeighbours && inner; ++dir) {
      for (int g = 1; g <= reach; ++g) {
        const int uu = u + g * kNeighbourDu[dir], vv = v + g * kNeighbourDv[dir];
        if (uu < 0 || uu >= width || vv < 0 || vv >= height) break;
        const int q = vv * width + uu;
        // The same region: the same group, without following the merges.
        if (labels[q] != own && GroupOf(q) != s) {
          inner = false;
          break;
        }
      }
    }
    if (!inner) rim[count++] = i;
  }
  ws_.part_rim_offset_[k] = rim_fill_;
  ws_.part_rim_count_[k] = count;
  rim_fill_ += count;
}

void ContainedPartMerge::SlotSet::Add(int k) {
  for (int j = 0; j < n; ++j)
    if (slot[j] == k) return;
  slot[n++] = k;
}

void ContainedPartMerge::CountTouching(int k) {
  touching_of_ = k;
  touching_at_ = merges_;
  touching_px_.fill(0);
  ListRim(k);
  const int n = ws_.part_rim_count_[k];
  const int s = ws_.part_root_[k];
  const int gap_px = options_.merge_gap_px;
  SlotSet seen;
  for (int j = 0; j < n; ++j) {
    const int i = ws_.part_rim_pixels_[ws_.part_rim_offset_[k] + j];
    const int u = i % width_, v = i / width_;
    seen.n = 0;
    for (int dir = 0; dir < kNeighbours; ++dir) {
      for (int g = 1; g <= gap_px; ++g) {
        const int uu = u + g * kNeighbourDu[dir], vv = v + g * kNeighbourDv[dir];
        if (uu < 0 || uu >= width_ || vv < 0 || vv >= height_) break;
        const int q = vv * width_ + uu;
        const int rq = GroupOf(q);
        if (rq < 0 || rq == s) continue;
        const int t = ws_.slot_of_root_[rq];
        if (t >= 0 && (cloud_[q] - cloud_[i]).squaredNorm() <= gap2_) seen.Add(t);
      }
    }
    for (int e = 0; e < seen.n; ++e) ++touching_px_[seen.slot[e]];
  }
}

// FramedShare's counts for slot k: its outline (pixels with a 4-neighbour outside its
// group), and per slot the outline pixels with a pixel of that slot's group within
// merge_gap_px + 1 along a row or column, in front of it or level with it.
void ContainedPartMerge::CountFramed(int k) {
  framed_of_ = k;
  framed_at_ = merges_;
  framed_px_.fill(0);
  outline_px_ = 0;
  ListRim(k);
  const int n = ws_.part_rim_count_[k];
  const int s = ws_.part_root_[k];
  const int reach = options_.merge_gap_px + 1;
  SlotSet seen;
  for (int j = 0; j < n; ++j) {
    const int i = ws_.part_rim_pixels_[ws_.part_rim_offset_[k] + j];
    const int u = i % width_, v = i / width_;
    const float z = cloud_[i].z() + kFrameDepthTolerance;
    bool edge = false;
    seen.n = 0;
    for (int dir = 0; dir < kNeighbours; ++dir) {
      for (int g = 1; g <= reach; ++g) {
        const int uu = u + g * kNeighbourDu[dir], vv = v + g * kNeighbourDv[dir];
        if (uu < 0 || uu >= width_ || vv < 0 || vv >= height_) break;
        const int q = vv * width_ + uu;
        const int rq = GroupOf(q);
        if (rq == s) {
          if (g == 1) break;  // inside s along this direction
          continue;
        }
        if (g == 1) edge = true;
        if (rq < 0 || !(cloud_[q].z() < z)) continue;
        const int t = ws_.slot_of_root_[rq];
        if (t >= 0) seen.Add(t);
      }
    }
    if (!edge) continue;
    ++outline_px_;
    for (int e = 0; e < seen.n; ++e) ++framed_px_[seen.slot[e]];
  }
}

// Whether slot k still heads a group that has not been dropped.
bool ContainedPartMerge::Alive(int k) const {
  const int r = ws_.part_root_[k];
  return ws_.remap_[r] == r && ws_.region_size_[r] > 0;
}

bool ContainedPartMerge::NearBoxes(int k, int t) const {
  const std::array<int, 4>& bs = ws_.part_box_[k];
  const std::array<int, 4>& bl = ws_.part_box_[t];
  return !(bs[2] < bl[0] - kNearBoxPx || bs[0] > bl[2] + kNearBoxPx || bs[3] < bl[1] - kNearBoxPx ||
           bs[1] > bl[3] + kNearBoxPx);
}

}  // namespace sqgrasp
