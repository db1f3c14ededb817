// Candidate mask over the support plane, and convexity-aware region growing on the grid.
#include "sqgrasp/perception/segment.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "sqgrasp/core/geometry2d.hpp"

namespace sqgrasp {
namespace {

constexpr std::int32_t kNotCandidate = -2;
constexpr std::int32_t kUnlabelled = -1;

// Rows of the footprint polygon rasterised along its second coordinate, so "is this point
// over the support" costs O(1) per pixel instead of O(vertices).
constexpr int kFootprintRows = 256;
// Region adjacency table: distinct pairs of touching regions per merge pass.
constexpr int kPairSlots = 1 << 14;
constexpr int kMaxPairProbes = 64;  // linear probes per lookup in the pair table
// Work bound of the contained-part merge (step c), in its own units (about 1 ns each on
// the 2-core machine of the README): 200 synthetic clutter scenes need at most 6 million
// (tools/bench_perception); adversarial frames (tools/bench_worst: hundreds of nested
// rings) would need 200 million.
constexpr long kMergeWork = 16'000'000;
// A region with this many pixels within kCeilingBand of the workspace ceiling reaches it.
constexpr int kCeilingPixels = 20;
constexpr double kCeilingBand = 0.01;
// A region's centroid must lie this far inside the support's footprint hull, m.
constexpr double kFootInside = 0.01;

struct FootprintRows {
  double y0{0.0};
  double dy{1.0};
  std::array<float, kFootprintRows> lo{};
  std::array<float, kFootprintRows> hi{};

  void Build(const PlaneResult& plane, double margin) {
    const int h = plane.footprint_size;
    double ymin = std::numeric_limits<double>::infinity(), ymax = -ymin;
    for (int i = 0; i < h; ++i) {
      ymin = std::min(ymin, plane.footprint[i].y());
      ymax = std::max(ymax, plane.footprint[i].y());
    }
    y0 = ymin - margin;
    dy = std::max((ymax - ymin + 2.0 * margin) / kFootprintRows, 1e-9);
    for (int r = 0; r < kFootprintRows; ++r) {
      // The row's centre, clamped into the polygon's span so the margin rows above and
      // below take the nearest interval.
      const double y = std::clamp(y0 + (r + 0.5) * dy, ymin, ymax);
      double xl = std::numeric_limits<double>::infinity(), xr = -xl;
      for (int i = 0; i < h; ++i) {
        const Eigen::Vector2d& a = plane.footprint[i];
        const Eigen::Vector2d& b = plane.footprint[(i + 1) % h];
        if ((a.y() - y) * (b.y() - y) > 0.0) continue;
        double x;
        if (a.y() == b.y()) {
          xl = std::min({xl, a.x(), b.x()});
          xr = std::max({xr, a.x(), b.x()});
          continue;
        }
        x = a.x() + (y - a.y()) * (b.x() - a.x()) / (b.y() - a.y());
        xl = std::min(xl, x);
        xr = std::max(xr, x);
      }
      lo[r] = static_cast<float>(xl - margin);
      hi[r] = static_cast<float>(xr + margin);
    }
  }
  bool Inside(double x, double y) const {
    const double r = std::floor((y - y0) / dy);
    if (r < 0.0 || r >= kFootprintRows) return false;
    const int ri = static_cast<int>(r);
    return x >= lo[ri] && x <= hi[ri];
  }
};

}  // namespace

Status WorkspaceOptions::Validate() const {
  if (!(min_height >= 0.0 && max_height > min_height)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "workspace: need 0 <= min_height < max_height, got %g, %g", min_height,
                         max_height);
  }
  if (!(min_range >= 0.0 && max_range > min_range)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "workspace: need 0 <= min_range < max_range, got %g, %g", min_range,
                         max_range);
  }
  if (!(footprint_margin >= 0.0)) {
    return Status::Error(StatusCode::kInvalidArgument, "workspace.footprint_margin must be >= 0");
  }
  return Status::Ok();
}

Status SegmentOptions::Validate() const {
  if (!(max_depth_step > 0.0 && max_depth_step < 1.0)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "segment.max_depth_step must be in (0, 1), got %g", max_depth_step);
  }
  if (!(max_normal_angle_deg > 0.0 && max_normal_angle_deg <= 180.0) ||
      !(concavity_tolerance_deg >= 0.0 && concavity_tolerance_deg <= 180.0)) {
    return Status::Error(StatusCode::kInvalidArgument, "segment: angles must be in [0, 180] deg");
  }
  if (convexity_offset_px < 1 || min_region_pixels < 1 || max_region_pixels < min_region_pixels) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "segment: need convexity_offset_px >= 1 and 1 <= min_region_pixels "
                         "<= max_region_pixels");
  }
  if (!(contained_share >= 0.0 && contained_share <= 1.0) ||
      !(touching_share >= 0.0 && touching_share <= contained_share) ||
      !(round_min_on_fraction >= 0.0 && round_min_on_fraction <= 1.0)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "segment: need 0 <= touching_share <= contained_share <= 1 and "
                         "round_min_on_fraction in [0, 1]");
  }
  if (!(round_min_arc_deg >= 0.0 && round_min_arc_deg <= 360.0) || !(low_part_margin >= 0.0) ||
      !(thin_part_width >= 0.0) || !(fragment_base_height >= 0.0) || min_low_part_pixels < 1 ||
      thin_min_border_px < 1) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "segment: need round_min_arc_deg in [0, 360], low_part_margin, "
                         "thin_part_width, fragment_base_height >= 0, min_low_part_pixels and "
                         "thin_min_border_px >= 1");
  }
  return Status::Ok();
}

Status MarkCandidates(const WorkspaceOptions& options, const OrganizedCloud& cloud,
                      const PlaneResult& plane, CandidateMask* mask) {
  const int W = cloud.width();
  const int H = cloud.height();
  const std::size_t n = cloud.size();
  mask->width_ = W;
  mask->height_ = H;
  mask->count_ = 0;
  if (n > mask->mask_.size()) {
    return Status::Error(StatusCode::kCapacityExceeded,
                         "candidates: %dx%d frame exceeds the mask's %zu pixels", W, H,
                         mask->mask_.size());
  }
  if (!plane.found) {
    std::fill(mask->mask_.begin(), mask->mask_.begin() + n, 0);
    return Status::Error(StatusCode::kNotFound, "candidates: no support plane");
  }
  const bool footprint = options.require_footprint && plane.footprint_size >= 3;
  FootprintRows rows;
  if (footprint) rows.Build(plane, options.footprint_margin);
  const Eigen::Vector3f nf = plane.plane.n.cast<float>();
  const float d = static_cast<float>(plane.plane.d);
  const Eigen::Vector3f e1 = plane.e1.cast<float>();
  const Eigen::Vector3f e2 = plane.e2.cast<float>();
  const float h_lo = static_cast<float>(options.min_height);
  const float h_base = static_cast<float>(std::min(options.base_height, options.min_height));
  const float h_hi = static_cast<float>(options.max_height);
  const float r_lo2 = static_cast<float>(options.min_range * options.min_range);
  const float r_hi2 = static_cast<float>(options.max_range * options.max_range);
  int count = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Point3f& p = cloud[i];
    std::uint8_t keep = 0;
    if (IsFinite(p)) {
      const float h = nf.dot(p) + d;
      const float r2 = p.squaredNorm();
      if (h > h_base && h <= h_hi && r2 >= r_lo2 && r2 <= r_hi2 &&
          (!footprint || rows.Inside(e1.dot(p), e2.dot(p)))) {
        keep = h > h_lo ? kSeedCandidate : kBaseCandidate;
      }
    }
    mask->mask_[i] = keep;
    count += keep != 0;
  }
  mask->count_ = count;
  return Status::Ok();
}

SegmentWorkspace::SegmentWorkspace(int max_width, int max_height, int max_objects)
    : max_pixels_(max_width * max_height), max_objects_(max_objects) {
  const std::size_t n = static_cast<std::size_t>(max_pixels_);
  labels_.assign(n, kNotCandidate);
  queue_.assign(n, 0);
  region_size_.assign(n + 1, 0);
  region_offset_.assign(n + 1, 0);
  original_size_.assign(n + 1, 0);
  region_sum_.assign(n + 1, Eigen::Vector3f::Zero());
  region_high_.assign(n + 1, 0);
  region_pixels_.assign(n, 0);
  part_projected_.assign(kPartSamples, Eigen::Vector2d::Zero());
  part_extremes_.assign(2 * kPartHullBins + 2, Eigen::Vector2d::Zero());
  part_hulls_.assign(static_cast<std::size_t>(kMaxParts) * kHullCap, Eigen::Vector2d::Zero());
  part_group_hulls_.assign(static_cast<std::size_t>(kMaxParts) * kHullCap, Eigen::Vector2d::Zero());
  clip_a_.assign(2 * kHullCap + 1, Eigen::Vector2d::Zero());
  clip_b_.assign(2 * kHullCap + 1, Eigen::Vector2d::Zero());
  best_target_.assign(n + 1, 0);
  best_border_.assign(n + 1, 0);
  pair_keys_.assign(kPairSlots, 0);
  pair_counts_.assign(kPairSlots, 0);
  remap_.assign(n + 1, 0);
  order_.assign(n + 1, 0);
  pixel_indices_.assign(n, 0);
  objects_.assign(static_cast<std::size_t>(max_objects), ObjectSpan{});
}

void SegmentWorkspace::MergeContainedParts(const SegmentOptions& options, const SegmentInput& input,
                                           int regions, SegmentResult* result) {
  SegmentWorkspace& ws = *this;
  const OrganizedCloud& cloud = *input.cloud;
  const int W = cloud.width();
  const int H = cloud.height();
  const int N = W * H;
  const std::int32_t* labels = ws.labels_.data();
  const int min_px = options.min_region_pixels;
  // Roots that are objects (>= min_px), at most kMaxParts of them, with pixel bounds.
  // Then low regions down to min_low_part_pixels (pieces of a mug's floor, split by the
  // noise of the table band it lies in), while slots are left. When a tier has more than
  // the slots left, its largest regions get them (not the first in raster order, which
  // would favour the top of the image), and merge_overflow says so. order_ is free here.
  int roots = 0;
  auto take = [&](auto wanted) {
    int n = 0;
    for (int r = 0; r < regions; ++r)
      if (ws.remap_[r] == r && wanted(r)) ws.order_[n++] = r;
    const int room = SegmentWorkspace::kMaxParts - roots;
    if (n > room) {
      std::nth_element(ws.order_.begin(), ws.order_.begin() + room, ws.order_.begin() + n,
                       [&](int a, int b) {
                         return ws.region_size_[a] > ws.region_size_[b] ||
                                (ws.region_size_[a] == ws.region_size_[b] && a < b);
                       });
      std::sort(ws.order_.begin(), ws.order_.begin() + room);  // back to region order
      n = room;
      result->merge_overflow = true;
    }
    for (int i = 0; i < n; ++i) ws.part_root_[roots++] = ws.order_[i];
  };
  take([&](int r) { return ws.region_size_[r] >= min_px; });
  if (roots < 1) return;
  take([&](int r) {
    return !ws.region_high_[r] && ws.region_size_[r] < min_px &&
           ws.region_size_[r] >= options.min_low_part_pixels;
  });
  if (roots < 2) return;
  for (int r = 0; r < regions; ++r) ws.best_target_[r] = -1;
  for (int k = 0; k < roots; ++k) {
    ws.part_box_[k] = {W, H, -1, -1};
    ws.part_count_[k] = 0;
    ws.best_target_[ws.part_root_[k]] = k;  // root -> part slot
  }
  // Group the roots' pixels (counting sort by slot).
  auto slot_of = [&](int i) {
    if (labels[i] < 0) return -1;
    return ws.best_target_[ws.remap_[labels[i]]];
  };
  for (int i = 0; i < N; ++i) {
    const int k = slot_of(i);
    if (k >= 0) ++ws.part_count_[k];
  }
  int offset = 0;
  for (int k = 0; k < roots; ++k) {
    ws.part_offset_[k] = offset;
    offset += ws.part_count_[k];
    ws.part_count_[k] = 0;
  }
  for (int i = 0; i < N; ++i) {
    const int k = slot_of(i);
    if (k < 0) continue;
    ws.region_pixels_[ws.part_offset_[k] + ws.part_count_[k]++] = i;
    std::array<int, 4>& box = ws.part_box_[k];
    const int u = i % W, v = i / W;
    box = {std::min(box[0], u), std::min(box[1], v), std::max(box[2], u), std::max(box[3], v)};
  }
  const Plane& plane = *input.plane;
  const Eigen::Matrix3d R = FrameFromZX(plane.n, Eigen::Vector3d::UnitX());
  const Eigen::Vector3f e1 = R.col(0).cast<float>(), e2 = R.col(1).cast<float>();
  const Eigen::Vector3f nf = plane.n.cast<float>();
  const float d = static_cast<float>(plane.d);
  const double margin = options.merge_gap;
  constexpr int kBins = SegmentWorkspace::kPartHullBins;
  constexpr int kCap = SegmentWorkspace::kHullCap;
  // Per slot: the footprint hull on the plane (from an evenly spaced subset of the
  // points), its area and narrowest width, and the lowest and highest point.
  for (int k = 0; k < roots; ++k) {
    const int n = ws.part_count_[k];
    const int m = std::min(n, SegmentWorkspace::kPartSamples);
    float top = -1e9f, base = 1e9f;
    for (int j = 0; j < m; ++j) {
      const Point3f& p =
          cloud[ws.region_pixels_[ws.part_offset_[k] + static_cast<long>(j) * n / m]];
      ws.part_projected_[j] = Eigen::Vector2d(e1.dot(p), e2.dot(p));
      const float h = nf.dot(p) + d;
      top = std::max(top, h);
      base = std::min(base, h);
    }
    const int ne = ColumnExtremes2d(ws.part_projected_.data(), m, kBins, ws.part_extremes_.data());
    Eigen::Vector2d* hull = ws.part_hulls_.data() + static_cast<long>(k) * kCap;
    ws.part_hull_n_[k] = ConvexHull2d(ws.part_extremes_.data(), ne, hull);
    ws.part_group_hull_n_[k] = ws.part_hull_n_[k];
    std::copy(hull, hull + ws.part_hull_n_[k],
              ws.part_group_hulls_.data() + static_cast<long>(k) * kCap);
    ws.part_top_[k] = top;
    ws.part_base_[k] = base;
    ws.part_gid_[k] = ws.part_root_[k];
  }
  auto hull_of = [&](int k) { return ws.part_hulls_.data() + static_cast<long>(k) * kCap; };
  // Bounds of each slot's own hull: most points are far from most hulls.
  auto set_bounds = [&](int k) {
    std::array<double, 4>& b = ws.part_bounds_[k];
    b = {1e9, 1e9, -1e9, -1e9};
    const Eigen::Vector2d* hull = hull_of(k);
    for (int i = 0; i < ws.part_hull_n_[k]; ++i) {
      b = {std::min(b[0], hull[i].x()), std::min(b[1], hull[i].y()), std::max(b[2], hull[i].x()),
           std::max(b[3], hull[i].y())};
    }
  };
  for (int k = 0; k < roots; ++k) set_bounds(k);
  auto group_hull_of = [&](int k) {
    return ws.part_group_hulls_.data() + static_cast<long>(k) * kCap;
  };
  // The merge's work so far (hull edge tests, slots scanned, pixels examined: about a
  // nanosecond each here), bounded by kMergeWork so that no frame's merge runs away.
  long work = 0;
  auto in_hull = [&work](const Eigen::Vector2d* hull, int h, const Eigen::Vector2d& q, double m) {
    if (h < 3) return false;
    work += h;
    for (int e = 0; e < h; ++e) {
      const Eigen::Vector2d& a = hull[e];
      const Eigen::Vector2d ab = hull[(e + 1) % h] - a;
      // Signed distance to the edge's line, positive inside (counter-clockwise hull).
      if ((ab.x() * (q.y() - a.y()) - ab.y() * (q.x() - a.x())) / ab.norm() < -m) return false;
    }
    return true;
  };
  // Whether q lies within margin m of the footprint of group `root`: of one of its parts'
  // own hulls (the group's convex hull would span the concave gaps of an L or a handle
  // and its shaft), of parts grown from above only if `high_only`. Within m of every
  // edge's line and of the hull's bounds (so not far out beyond a sharp corner).
  auto in_group = [&](int root, int roots_n, const Eigen::Vector2d& q, double m, bool high_only) {
    work += roots_n;
    for (int j = 0; j < roots_n; ++j) {
      if (ws.part_gid_[j] != root || (high_only && !ws.region_high_[ws.part_root_[j]])) continue;
      const std::array<double, 4>& b = ws.part_bounds_[j];
      if (q.x() < b[0] - m || q.x() > b[2] + m || q.y() < b[1] - m || q.y() > b[3] + m) continue;
      if (in_hull(hull_of(j), ws.part_hull_n_[j], q, m)) return true;
    }
    return false;
  };
  // Share of slot a's points (an evenly spaced subset) that lie inside group b's
  // footprint hull (plus the margin) and not above b's top.
  auto overlap = [&](int ka, int kb, double m) {
    constexpr int kSamples = 256;
    const int root = ws.part_root_[kb];
    const float top = ws.part_top_[kb] + static_cast<float>(margin);
    const int na = ws.part_count_[ka];
    const int ma = std::min(na, kSamples);
    int inside = 0;
    for (int j = 0; j < ma; ++j) {
      const Point3f& p =
          cloud[ws.region_pixels_[ws.part_offset_[ka] + static_cast<long>(j) * na / ma]];
      if (nf.dot(p) + d > top) continue;
      inside += in_group(root, roots, Eigen::Vector2d(e1.dot(p), e2.dot(p)), m, false);
    }
    return ma > 0 ? static_cast<double>(inside) / ma : 0.0;
  };
  // Pixels of slot k with a pixel of group l within merge_gap_px along a row or column
  // whose point is within merge_gap (touching in 3-D, not just in the image).
  const float gap2 = static_cast<float>(options.merge_gap * options.merge_gap);
  auto group_of = [&](int q) {
    int r = labels[q] >= 0 ? ws.remap_[labels[q]] : -1;
    while (r >= 0 && ws.remap_[r] != r) r = ws.remap_[r];
    return r;
  };
  auto touching = [&](int k, int l) {
    const int ns = ws.part_count_[k];
    work += 4L * ns;
    int count = 0;
    for (int j = 0; j < ns; ++j) {
      const int i = ws.region_pixels_[ws.part_offset_[k] + j];
      const int u = i % W, v = i / W;
      constexpr int du[4] = {1, -1, 0, 0}, dv[4] = {0, 0, 1, -1};
      bool near = false;
      for (int dir = 0; dir < 4 && !near; ++dir) {
        for (int g = 1; g <= options.merge_gap_px; ++g) {
          const int uu = u + g * du[dir], vv = v + g * dv[dir];
          if (uu < 0 || uu >= W || vv < 0 || vv >= H) break;
          const int q = vv * W + uu;
          if (group_of(q) == l && (cloud[q] - cloud[i]).squaredNorm() <= gap2) {
            near = true;
            break;
          }
        }
      }
      count += near;
    }
    return count;
  };
  // Share of slot k's outline (pixels with a 4-neighbour outside it) that has a pixel of
  // group l within merge_gap_px along a row or column, in front of it or level with it.
  // The inside of a mug is framed by its rim this way; an object behind l shows above
  // it (checked by the caller), one in front is not behind l.
  auto framed_share = [&](int k, int l) {
    const int ns = ws.part_count_[k];
    work += 4L * ns;
    const int s = ws.part_root_[k];
    int outline = 0, framed = 0;
    for (int j = 0; j < ns; ++j) {
      const int i = ws.region_pixels_[ws.part_offset_[k] + j];
      const int u = i % W, v = i / W;
      constexpr int du[4] = {1, -1, 0, 0}, dv[4] = {0, 0, 1, -1};
      bool edge = false, near_l = false;
      for (int dir = 0; dir < 4; ++dir) {
        for (int g = 1; g <= options.merge_gap_px + 1; ++g) {
          const int uu = u + g * du[dir], vv = v + g * dv[dir];
          if (uu < 0 || uu >= W || vv < 0 || vv >= H) break;
          const int q = vv * W + uu;
          const int rq = group_of(q);
          if (rq == s) {
            if (g == 1) break;  // inside s along this direction
            continue;
          }
          if (g == 1) edge = true;
          if (rq == l && cloud[q].z() < cloud[i].z() + 0.01f) near_l = true;
        }
      }
      outline += edge;
      framed += edge && near_l;
    }
    return outline > 0 ? static_cast<double>(framed) / outline : 0.0;
  };
  // Whether slots a (the part) and b (the object) together have a round footprint: the
  // hull of both, less a protrusion (a mug's handle), on one circle (FitCircle's
  // tolerance) over round_min_arc_deg and round_min_on_fraction of its perimeter; and
  // contained_share of a's points inside that circle (solids do not interpenetrate: a
  // block beside a cylinder, its hull completing no circle, lies outside the cylinder's).
  const double round_arc = options.round_min_arc_deg * kPi / 180.0;
  auto round_together = [&](int ka, int kb) {
    const int ha = ws.part_group_hull_n_[ka], hb = ws.part_group_hull_n_[kb];
    if (ha < 3 || hb < 3) return false;
    Eigen::Vector2d* pts = ws.clip_a_.data();
    std::copy(group_hull_of(ka), group_hull_of(ka) + ha, pts);
    std::copy(group_hull_of(kb), group_hull_of(kb) + hb, pts + ha);
    Eigen::Vector2d* hull = ws.clip_b_.data();
    const int h = ConvexHull2d(pts, ha + hb, hull);
    if (h < 6) return false;
    // The circle through three vertices a third of the hull apart that most vertices lie
    // on (deterministic triples), then FitCircle over those vertices in hull order: the
    // edge across a protrusion becomes a chord, like the unseen back of a round footprint.
    int best_on = 0;
    Eigen::Vector2d best_c = Eigen::Vector2d::Zero();
    double best_r = 0.0;
    const int third = h / 3;
    for (int i = 0; i < third; ++i) {
      const Eigen::Vector2d& a = hull[i];
      const Eigen::Vector2d& b = hull[i + third];
      const Eigen::Vector2d& c = hull[i + 2 * third];
      const double den =
          2.0 * (a.x() * (b.y() - c.y()) + b.x() * (c.y() - a.y()) + c.x() * (a.y() - b.y()));
      if (std::abs(den) < 1e-12) continue;
      const Eigen::Vector2d centre(
          (a.squaredNorm() * (b.y() - c.y()) + b.squaredNorm() * (c.y() - a.y()) +
           c.squaredNorm() * (a.y() - b.y())) /
              den,
          (a.squaredNorm() * (c.x() - b.x()) + b.squaredNorm() * (a.x() - c.x()) +
           c.squaredNorm() * (b.x() - a.x())) /
              den);
      const double r = (a - centre).norm();
      int on = 0;
      for (int j = 0; j < h; ++j)
        on += std::abs((hull[j] - centre).norm() - r) <= kCircleTolerance * r;
      if (on > best_on) {
        best_on = on;
        best_c = centre;
        best_r = r;
      }
    }
    if (best_on < 3) return false;
    int n = 0;
    for (int j = 0; j < h; ++j) {
      if (std::abs((hull[j] - best_c).norm() - best_r) <= kCircleTolerance * best_r)
        pts[n++] = hull[j];
    }
    const Circle2d circle = FitCircle(pts, n);
    if (!(circle.radius > 0.0) || circle.arc < round_arc ||
        circle.on_fraction < options.round_min_on_fraction) {
      return false;
    }
    constexpr int kSamples = 256;
    const int na = ws.part_count_[ka];
    const int ma = std::min(na, kSamples);
    const double reach = (1.0 + kCircleTolerance) * circle.radius;
    int inside = 0, outside = 0;
    for (int j = 0; j < ma; ++j) {
      const Point3f& p =
          cloud[ws.region_pixels_[ws.part_offset_[ka] + static_cast<long>(j) * na / ma]];
      const Eigen::Vector2d q(e1.dot(p), e2.dot(p));
      if ((q - circle.centre).norm() <= reach) {
        ++inside;
      } else {
        ws.part_projected_[outside++] = q;
      }
    }
    if (ma == 0 || inside < options.touching_share * ma) return false;
    if (inside >= options.contained_share * ma || outside < 3) return true;
    // Mostly inside, and what sticks out is thin: a rim arc with the handle attached.
    if (!(options.thin_part_width > 0.0)) return false;
    const int ne =
        ColumnExtremes2d(ws.part_projected_.data(), outside, kBins, ws.part_extremes_.data());
    const int hh = ConvexHull2d(ws.part_extremes_.data(), ne, pts);
    return MinAreaRectangle(pts, hh).width < options.thin_part_width;
  };
  // Whether the points of slot ka outside group kb's footprint (plus the margin) make a
  // footprint narrower than thin_part_width (and are at least a few).
  auto thin_outside = [&](int ka, int kb) {
    const int root = ws.part_root_[kb];
    const int na = ws.part_count_[ka];
    const int ma = std::min(na, SegmentWorkspace::kPartSamples);
    int outside = 0;
    for (int j = 0; j < ma; ++j) {
      const Point3f& p =
          cloud[ws.region_pixels_[ws.part_offset_[ka] + static_cast<long>(j) * na / ma]];
      const Eigen::Vector2d q(e1.dot(p), e2.dot(p));
      if (!in_group(root, roots, q, margin, false)) ws.part_projected_[outside++] = q;
    }
    if (outside < 3 || outside == ma) return false;  // inside, or all of it (not thin)
    const int ne =
        ColumnExtremes2d(ws.part_projected_.data(), outside, kBins, ws.part_extremes_.data());
    const int h = ConvexHull2d(ws.part_extremes_.data(), ne, ws.clip_b_.data());
    return MinAreaRectangle(ws.clip_b_.data(), h).width < options.thin_part_width;
  };
  // Slots by increasing size (then id), so parts of parts find their object.
  for (int k = 0; k < roots; ++k) ws.part_order_[k] = k;
  std::sort(ws.part_order_.begin(), ws.part_order_.begin() + roots, [&](int a, int b) {
    const int sa = ws.region_size_[ws.part_root_[a]], sb = ws.region_size_[ws.part_root_[b]];
    return sa < sb || (sa == sb && a < b);
  });
  auto alive = [&](int k) {
    const int r = ws.part_root_[k];
    return ws.remap_[r] == r && ws.region_size_[r] > 0;
  };
  auto near_boxes = [&](int k, int t) {
    constexpr int kNear = 10;  // pixels: only regions near each other in the image
    const std::array<int, 4>& bs = ws.part_box_[k];
    const std::array<int, 4>& bl = ws.part_box_[t];
    return !(bs[2] < bl[0] - kNear || bs[0] > bl[2] + kNear || bs[3] < bl[1] - kNear ||
             bs[1] > bl[3] + kNear);
  };
  auto merge = [&](int k, int t) {
    const int s = ws.part_root_[k], l = ws.part_root_[t];
    ws.region_size_[l] += ws.region_size_[s];
    ++result->merged_small;
    ws.part_base_[t] = std::min(ws.part_base_[t], ws.part_base_[k]);
    // The group's convex hull (for the round test) grows by the part's hull.
    auto unite = [&](Eigen::Vector2d* into, int* n_into, const Eigen::Vector2d* add, int n_add) {
      Eigen::Vector2d* pts = ws.clip_a_.data();
      std::copy(into, into + *n_into, pts);
      std::copy(add, add + n_add, pts + *n_into);
      int h = ConvexHull2d(pts, *n_into + n_add, ws.clip_b_.data());
      if (h > kCap) {  // keep the hull within its slot: thin it by column extremes
        const int ne = ColumnExtremes2d(ws.clip_b_.data(), h, kBins, ws.part_extremes_.data());
        h = ConvexHull2d(ws.part_extremes_.data(), ne, ws.clip_b_.data());
      }
      std::copy(ws.clip_b_.data(), ws.clip_b_.data() + h, into);
      *n_into = h;
    };
    if (ws.region_high_[s]) {
      unite(group_hull_of(t), &ws.part_group_hull_n_[t], group_hull_of(k),
            ws.part_group_hull_n_[k]);
    } else {
      // A base-band part keeps as its footprint only its points inside the group's (plus
      // the margin): the floor of a mug seen past one arc of its rim completes the
      // circle, table noise along two objects' feet does not bridge them.
      const int n = ws.part_count_[k];
      const int m = std::min(n, SegmentWorkspace::kPartSamples);
      int inside = 0;
      for (int j = 0; j < m; ++j) {
        const Point3f& p =
            cloud[ws.region_pixels_[ws.part_offset_[k] + static_cast<long>(j) * n / m]];
        const Eigen::Vector2d q(e1.dot(p), e2.dot(p));
        if (in_group(l, roots, q, margin, false)) ws.part_projected_[inside++] = q;
      }
      const int ne =
          ColumnExtremes2d(ws.part_projected_.data(), inside, kBins, ws.part_extremes_.data());
      ws.part_hull_n_[k] = inside >= 3 ? ConvexHull2d(ws.part_extremes_.data(), ne, hull_of(k)) : 0;
      set_bounds(k);
      unite(group_hull_of(t), &ws.part_group_hull_n_[t], hull_of(k), ws.part_hull_n_[k]);
    }
    ws.remap_[s] = l;  // after the trimming: s is not yet part of l's footprint there
    for (int j = 0; j < roots; ++j) {
      if (ws.part_gid_[j] == s) ws.part_gid_[j] = l;
    }
    ws.part_top_[t] = std::max(ws.part_top_[t], ws.part_top_[k]);
    std::array<int, 4>& bl = ws.part_box_[t];
    const std::array<int, 4>& bs = ws.part_box_[k];
    bl = {std::min(bl[0], bs[0]), std::min(bl[1], bs[1]), std::max(bl[2], bs[2]),
          std::max(bl[3], bs[3])};
  };
  const float fmargin = static_cast<float>(margin);
  bool cut = false;  // the work bound was reached: the merges so far stand, no more
  for (int pass = 0; pass < SegmentWorkspace::kContainPasses && !cut; ++pass) {
    bool merged = false;
    for (int o = 0; o < roots && !cut; ++o) {
      const int k = ws.part_order_[o];
      if (!alive(k)) continue;
      const int s = ws.part_root_[k];
      const bool high = ws.region_high_[s] != 0;
      int best = -1;
      double best_score = 0.0;
      for (int t = 0; t < roots; ++t) {
        if (work > kMergeWork) {
          cut = true;
          break;
        }
        if (t == k || !alive(t)) continue;
        const int l = ws.part_root_[t];
        if (!ws.region_high_[l] || !near_boxes(k, t)) continue;
        // A high part joins a larger object; a low one (the floor inside a mug) any high
        // region, since a floor seen from above is larger than each arc of the rim.
        if (high && ws.region_size_[s] >= ws.region_size_[l]) continue;
        // Either way round: the inside of a mug lies within the footprint of its outer
        // wall and rim and no higher, or the outer wall within the footprint of the
        // inside (back wall and floor); or the inside is framed by the outer wall
        // (seen from low, its floor hidden).
        double share = overlap(k, t, margin);
        if (high) share = std::max(share, overlap(t, k, margin));
        double score = share;
        // Targets that pass by one of the rules below rank just above the threshold, by
        // the most specific rule that holds: one round footprint together, then half
        // inside and touching, then framed.
        auto by_rule = [&](int rank) {
          score = std::max(score, options.contained_share + 1e-3 * rank);
        };
        const bool contained = share >= options.contained_share;
        if (!contained && high && ws.part_top_[k] <= ws.part_top_[t] + fmargin &&
            framed_share(k, l) >= 0.5) {
          by_rule(1);
        }
        // Half inside and touching in 3-D: an arc of a mug's rim with the handle attached
        // (the handle sticks out of every footprint). Two solids that touch only meet
        // there; they do not reach this far into each other's footprint.
        if (!contained && high && share >= options.touching_share &&
            touching(k, l) >= options.merge_min_border_px) {
          by_rule(2);
        }
        // One round footprint together: the outer wall of a mug seen from the side covers
        // the near half of its circle, the inside (back wall, floor) the far half; they
        // need not touch (the rim between them is a few noisy pixels). Two separate solids
        // side by side make an oval or a figure eight, not a circle.
        if (!contained && high && options.round_min_arc_deg > 0.0 &&
            ws.part_top_[k] <= ws.part_top_[t] + fmargin && round_together(k, t)) {
          by_rule(3);
        }
        // A base-band piece between two objects' feet is inside both footprints with the
        // margin; it belongs to the one it lies deepest in (then the one earlier in order).
        if (!high && score >= options.contained_share) score = 1.0 + overlap(k, t, 0.0);
        if (score >= options.contained_share && score > best_score) {
          best_score = score;
          best = t;
        }
      }
      if (best < 0 && !cut && high && options.thin_part_width > 0.0 && ws.part_hull_n_[k] >= 1) {
        // Nothing this narrow stands alone next to an object it touches: a screwdriver's
        // shaft, a mug's handle. A part joins the touching object it shares most border
        // with when it is that narrow, or when what of it lies outside that object's
        // footprint is (a handle grown together with a piece of the rim).
        const bool thin =
            MinAreaRectangle(hull_of(k), ws.part_hull_n_[k]).width < options.thin_part_width;
        int best_border = 0;
        for (int t = 0; t < roots; ++t) {
          if (t == k || !alive(t)) continue;
          const int l = ws.part_root_[t];
          if (!ws.region_high_[l] || !near_boxes(k, t) ||
              ws.region_size_[s] >= ws.region_size_[l]) {
            continue;
          }
          if (!thin && !thin_outside(k, t)) continue;
          const int border = touching(k, l);
          if (border >= options.thin_min_border_px && border > best_border) {
            best_border = border;
            best = t;
          }
        }
      }
      if (best >= 0) {
        merge(k, best);
        merged = true;
      }
    }
    if (!merged) break;
  }
  // A small part beside an object, hanging in the air and resting on nothing: a fragment
  // (stereo speckle over a rim, a part cut off by a depth gap), not an object.
  for (int o = 0; o < roots; ++o) {
    const int k = ws.part_order_[o];
    if (!alive(k)) continue;
    const int s = ws.part_root_[k];
    if (!ws.region_high_[s] || ws.part_base_[k] <= options.fragment_base_height) continue;
    for (int t = 0; t < roots; ++t) {
      if (t == k || !alive(t)) continue;
      const int l = ws.part_root_[t];
      if (!ws.region_high_[l] || !near_boxes(k, t)) continue;
      if (ws.region_size_[s] <= options.merge_part_fraction * ws.region_size_[l]) {
        ws.region_size_[s] = 0;
        ++result->dropped_fragments;
        break;
      }
    }
  }
  for (int r = 0; r < regions; ++r) {
    int root = r;
    while (ws.remap_[root] != root) root = ws.remap_[root];
    ws.remap_[r] = root;
  }
  // Base-band pixels that joined an object keep only what lies inside its footprint hull
  // (plus low_part_margin): the floor of a mug does, table noise beside its foot does not.
  std::int32_t* lab = ws.labels_.data();
  const double low_margin = options.low_part_margin;
  for (int i = 0; i < N && work <= kMergeWork; ++i) {
    const int r = lab[i];
    if (r < 0 || ws.region_high_[r]) continue;
    const int root = ws.remap_[r];
    if (root == r) continue;  // not merged: dropped as a low region
    const Point3f& p = cloud[i];
    const bool in = in_group(root, roots, Eigen::Vector2d(e1.dot(p), e2.dot(p)), low_margin, true);
    if (!in) {
      lab[i] = kNotCandidate;
      --ws.region_size_[root];
      --ws.original_size_[r];
    }
  }
  if (work > kMergeWork) result->merge_overflow = true;
}

Status RunSegment(const SegmentOptions& options, const SegmentInput& input, SegmentWorkspace& ws,
                  SegmentResult* result) {
  *result = SegmentResult{};
  auto fail = [result](Status s) {
    result->status = s;
    return s;
  };
  if (input.cloud == nullptr || input.candidates == nullptr || input.normals == nullptr) {
    return fail(Status::Error(StatusCode::kInvalidArgument,
                              "segment: cloud, candidates and normals are required"));
  }
  const OrganizedCloud& cloud = *input.cloud;
  const int W = cloud.width();
  const int H = cloud.height();
  if (!cloud.organized()) {
    return fail(Status::Error(StatusCode::kInvalidArgument,
                              "segmentation needs an organized cloud (got %dx%d)", W, H));
  }
  if (W * H > ws.max_pixels_) {
    return fail(Status::Error(StatusCode::kCapacityExceeded,
                              "segment: frame %dx%d exceeds the workspace's %d pixels", W, H,
                              ws.max_pixels_));
  }
  if (input.candidates->width() != W || input.candidates->height() != H ||
      input.normals->normals == nullptr || input.normals->width != W ||
      input.normals->height != H) {
    return fail(Status::Error(StatusCode::kInvalidArgument,
                              "segment: candidates and normals are not of this %dx%d frame", W, H));
  }
  const std::uint8_t* mask = input.candidates->data();
  const Point3f* normals = input.normals->normals;
  const int N = W * H;
  std::int32_t* labels = ws.labels_.data();
  for (int i = 0; i < N; ++i) labels[i] = mask[i] ? kUnlabelled : kNotCandidate;
  result->candidate_pixels = input.candidates->count();

  const float step = static_cast<float>(options.max_depth_step);
  const float cos_normal = static_cast<float>(std::cos(options.max_normal_angle_deg * kPi / 180));
  const float cos_concave =
      static_cast<float>(std::cos(options.concavity_tolerance_deg * kPi / 180));
  const int S = options.convexity_offset_px;

  auto has_normal = [&](int i) { return !std::isnan(normals[i].x()); };
  // A pixel `o` steps beyond p along the edge; usable when it is a candidate on p's surface.
  auto beyond = [&](int u, int v, int du, int dv, int i_ref) {
    const float z = cloud[i_ref].z();
    for (int s = S; s >= 1; s /= 2) {
      const int uu = u + s * du, vv = v + s * dv;
      if (uu < 0 || uu >= W || vv < 0 || vv >= H) continue;
      const int o = vv * W + uu;
      if (labels[o] == kNotCandidate || !has_normal(o)) continue;
      if (std::abs(cloud[o].z() - z) > step * z * s) continue;
      return o;
    }
    return i_ref;
  };
  auto connected = [&](int up, int vp, int du, int dv) {
    const int p = vp * W + up;
    const int q = p + dv * W + du;
    const float zp = cloud[p].z(), zq = cloud[q].z();
    if (std::abs(zp - zq) > step * std::min(zp, zq)) return false;
    if (!has_normal(p) || !has_normal(q)) return true;  // depth alone decides
    const int a = beyond(up, vp, -du, -dv, p);
    const int b = beyond(up + du, vp + dv, du, dv, q);
    const Eigen::Vector3f& na = normals[a];
    const Eigen::Vector3f& nb = normals[b];
    // Convex connections always pass (LCCP), even folds as sharp as a mug's rim.
    if ((na - nb).dot(cloud[a] - cloud[b]) > 0.0f) return true;
    // Concave (or flat): cut when the faces clearly bend, or when neighbours disagree.
    if (na.dot(nb) < cos_concave) return false;
    return normals[p].dot(normals[q]) >= cos_normal;
  };

  // 1. Flood fill.
  // Regions grow first from pixels well above the plane, taking the base-band pixels they
  // reach; the base-band pixels left then form "low" regions, which survive only by
  // joining an object as a contained part (the floor inside a mug) in step 2c.
  int regions = 0;
  for (int pass = 0; pass < 2; ++pass) {
    for (int seed = 0; seed < N; ++seed) {
      if (labels[seed] != kUnlabelled || (pass == 0 && mask[seed] != kSeedCandidate)) continue;
      const int id = regions++;
      ws.region_high_[id] = pass == 0;
      int head = 0, tail = 0;
      ws.queue_[tail++] = seed;
      labels[seed] = id;
      while (head < tail) {
        const int p = ws.queue_[head++];
        const int u = p % W, v = p / W;
        constexpr int kDu[4] = {1, -1, 0, 0};
        constexpr int kDv[4] = {0, 0, 1, -1};
        for (int k = 0; k < 4; ++k) {
          const int uu = u + kDu[k], vv = v + kDv[k];
          if (uu < 0 || uu >= W || vv < 0 || vv >= H) continue;
          const int q = vv * W + uu;
          if (labels[q] != kUnlabelled) continue;
          // Low regions (pass 1) grow by depth alone: the base band is where the table's
          // noise lives, its normals (over a support full of holes) are noise too, and a
          // low region only ever survives as a contained part.
          if (pass == 1 ? std::abs(cloud[p].z() - cloud[q].z()) >
                              step * std::min(cloud[p].z(), cloud[q].z())
                        : !connected(u, v, kDu[k], kDv[k])) {
            continue;
          }
          labels[q] = id;
          ws.queue_[tail++] = q;
        }
      }
      ws.region_size_[id] = tail;
      ws.original_size_[id] = tail;
    }
  }
  result->regions = regions;

  // 2. Merge parts into neighbours (LCCP's small-segment merge, extended to parts): a region
  // joins the larger neighbour it shares the longest border (see below) with when it is
  // under min_region_pixels, or when it is at most merge_part_fraction of that neighbour's
  // size and the border is at least merge_min_border_px long (a mug's handle, the inside of
  // a mug seen through its opening). Borders are counted over the whole image in each
  // pass; a few passes let chains of parts reach their object.
  for (int r = 0; r < regions; ++r) ws.remap_[r] = r;
  auto find = [&](int r) {
    while (ws.remap_[r] != r) {
      ws.remap_[r] = ws.remap_[ws.remap_[r]];
      r = ws.remap_[r];
    }
    return r;
  };
  const int min_px = options.min_region_pixels;
  const int gap_px = options.merge_gap_px;
  const float gap2 = static_cast<float>(options.merge_gap * options.merge_gap);
  const int slots = static_cast<int>(ws.pair_keys_.size());
  for (int pass = 0; pass < options.merge_passes; ++pass) {
    for (int k = 0; k < slots; ++k) ws.pair_keys_[k] = ~std::uint64_t{0};
    bool overflow = false;
    auto add_border = [&](int a, int b) {
      if (a > b) std::swap(a, b);
      const std::uint64_t key =
          (static_cast<std::uint64_t>(a) << 32) | static_cast<std::uint32_t>(b);
      std::uint64_t h = key * 0x9E3779B97F4A7C15ull;
      int slot = static_cast<int>(h >> 40) & (slots - 1);
      // At most kMaxPairProbes slots: a full table (a frame of speckle, thousands of tiny
      // regions) would otherwise cost a whole-table scan per pixel pair.
      for (int probe = 0; probe < kMaxPairProbes; ++probe) {
        if (ws.pair_keys_[slot] == key) {
          ++ws.pair_counts_[slot];
          return;
        }
        if (ws.pair_keys_[slot] == ~std::uint64_t{0}) {
          ws.pair_keys_[slot] = key;
          ws.pair_counts_[slot] = 1;
          return;
        }
        slot = (slot + 1) & (slots - 1);
      }
      overflow = true;
    };
    // Pairs of labelled pixels up to merge_gap_px apart along a row or a column whose
    // points are within merge_gap in 3-D: touching, or parted by a sliver of missing or
    // noisy depth (stereo holes along a handle).
    for (int v = 0; v < H; ++v) {
      for (int u = 0; u < W; ++u) {
        const int p = v * W + u;
        if (labels[p] < 0) continue;
        const int rp = find(labels[p]);
        for (int g = 1; g <= gap_px; ++g) {
          if (u + g < W && labels[p + g] >= 0) {
            const int rq = find(labels[p + g]);
            if (rq != rp && (cloud[p] - cloud[p + g]).squaredNorm() <= gap2) add_border(rp, rq);
          }
          if (v + g < H && labels[p + g * W] >= 0) {
            const int rq = find(labels[p + g * W]);
            if (rq != rp && (cloud[p] - cloud[p + g * W]).squaredNorm() <= gap2) {
              add_border(rp, rq);
            }
          }
        }
      }
    }
    result->merge_overflow = result->merge_overflow || overflow;
    for (int r = 0; r < regions; ++r) {
      ws.best_target_[r] = -1;
      ws.best_border_[r] = 0;
    }
    // Region a is "smaller" than b in a strict total order: size, then id.
    auto smaller = [&](int a, int b) {
      return ws.region_size_[a] < ws.region_size_[b] ||
             (ws.region_size_[a] == ws.region_size_[b] && a < b);
    };
    for (int k = 0; k < slots; ++k) {
      if (ws.pair_keys_[k] == ~std::uint64_t{0}) continue;
      const int a = static_cast<int>(ws.pair_keys_[k] >> 32);
      const int b = static_cast<int>(ws.pair_keys_[k] & 0xFFFFFFFFu);
      const int border = ws.pair_counts_[k];
      const int small = smaller(a, b) ? a : b;
      const int large = small == a ? b : a;
      if (!ws.region_high_[small] || !ws.region_high_[large]) continue;  // low: step 2c only
      const bool tiny = ws.region_size_[small] < min_px;
      const bool part =
          ws.region_size_[small] <= options.merge_part_fraction * ws.region_size_[large] &&
          border >= options.merge_min_border_px;
      if (!tiny && !part) continue;
      if (border > ws.best_border_[small] ||
          (border == ws.best_border_[small] && large < ws.best_target_[small])) {
        ws.best_border_[small] = border;
        ws.best_target_[small] = large;
      }
    }
    bool merged = false;
    for (int r = 0; r < regions; ++r) {
      if (ws.best_target_[r] < 0) continue;
      ws.remap_[r] = ws.best_target_[r];  // r is a root; targets are strictly larger: no cycles
      ++result->merged_small;
      merged = true;
    }
    if (!merged) break;
    // Recompute root sizes from the original region sizes.
    for (int r = 0; r < regions; ++r) ws.best_border_[r] = 0;
    for (int r = 0; r < regions; ++r) ws.best_border_[find(r)] += ws.original_size_[r];
    for (int r = 0; r < regions; ++r)
      ws.region_size_[r] = ws.remap_[r] == r ? ws.best_border_[r] : 0;
  }
  for (int r = 0; r < regions; ++r) ws.remap_[r] = find(r);

  // 3. Parts inside an object's outline: a region smaller than another whose points,
  // projected on the support plane, fall inside the larger one's footprint hull (plus
  // merge_gap) and below its top joins it, though no border links them (the inside of a
  // mug, cut into strips by its concave wall; the side of a mug seen through its handle).
  // Solids do not interpenetrate, so only a part of the object can be there.
  if (input.plane != nullptr) ws.MergeContainedParts(options, input, regions, result);

  for (int r = 0; r < regions; ++r) {
    if (ws.remap_[r] == r && ws.region_size_[r] < min_px) ++result->dropped_small;
  }

  // 4. Keep large-enough, not-too-large regions, the biggest first, up to the cap. A
  // region that reaches the workspace's ceiling goes on above it: a wall or a person, not
  // an object standing on the table.
  // A region whose centroid, projected on the plane, is not inside the support's footprint
  // stands on nothing there: the foot of a wall lies on the footprint's boundary.
  for (int r = 0; r < regions; ++r) {
    ws.best_border_[r] = 0;
    ws.region_sum_[r] = Eigen::Vector3f::Zero();
  }
  if (input.plane != nullptr) {
    const Eigen::Vector3f nf = input.plane->n.cast<float>();
    const float top = input.ceiling > 0.0 ? static_cast<float>(input.ceiling - kCeilingBand) -
                                                static_cast<float>(input.plane->d)
                                          : std::numeric_limits<float>::infinity();
    for (int i = 0; i < N; ++i) {
      if (labels[i] < 0) continue;
      const int r = ws.remap_[labels[i]];
      if (nf.dot(cloud[i]) > top) ++ws.best_border_[r];
      ws.region_sum_[r] += cloud[i];
    }
  }
  const PlaneResult* support = input.support;
  auto over_support = [&](int r) {
    if (support == nullptr || support->footprint_size < 3) return true;
    const Eigen::Vector3d c = ws.region_sum_[r].cast<double>() / ws.original_total(r);
    const Eigen::Vector2d q(support->e1.dot(c), support->e2.dot(c));
    const int h = support->footprint_size;
    for (int e = 0; e < h; ++e) {
      const Eigen::Vector2d& a = support->footprint[e];
      const Eigen::Vector2d& b = support->footprint[(e + 1) % h];
      const Eigen::Vector2d ab = b - a;
      if ((ab.x() * (q.y() - a.y()) - ab.y() * (q.x() - a.x())) / ab.norm() < kFootInside) {
        return false;
      }
    }
    return true;
  };
  int kept = 0;
  for (int r = 0; r < regions; ++r) {
    if (ws.remap_[r] != r || ws.region_size_[r] < min_px || !ws.region_high_[r]) continue;
    if (ws.region_size_[r] > options.max_region_pixels) {
      ++result->dropped_large;
      continue;
    }
    if (ws.best_border_[r] >= kCeilingPixels || !over_support(r)) {
      ++result->dropped_tall;
      continue;
    }
    ws.order_[kept++] = r;
  }
  std::sort(ws.order_.begin(), ws.order_.begin() + kept, [&](int a, int b) {
    return ws.region_size_[a] > ws.region_size_[b] ||
           (ws.region_size_[a] == ws.region_size_[b] && a < b);
  });
  if (kept > ws.max_objects_) {
    result->dropped_over_cap = kept - ws.max_objects_;
    kept = ws.max_objects_;
  }
  // Region -> object index (reuse region_offset_ as the table: offsets are no longer needed).
  for (int r = 0; r < regions; ++r) ws.region_offset_[r] = -1;
  for (int k = 0; k < kept; ++k) ws.region_offset_[ws.order_[k]] = k;

  // 5. Final label image, per-object pixel lists (raster order) and pixel bounds.
  for (int k = 0; k < kept; ++k) {
    ws.objects_[k] = ObjectSpan{};
    ws.objects_[k].bbox_px = {W, H, -1, -1};
  }
  for (int i = 0; i < N; ++i) {
    if (labels[i] < 0) {
      labels[i] = -1;
      continue;
    }
    const int obj = ws.region_offset_[ws.remap_[labels[i]]];
    labels[i] = obj;
    if (obj >= 0) ++ws.objects_[obj].count;
  }
  int offset = 0;
  for (int k = 0; k < kept; ++k) {
    ws.objects_[k].offset = offset;
    offset += ws.objects_[k].count;
    ws.objects_[k].count = 0;
  }
  for (int i = 0; i < N; ++i) {
    const int obj = labels[i];
    if (obj < 0) continue;
    ObjectSpan& o = ws.objects_[obj];
    ws.pixel_indices_[o.offset + o.count++] = i;
    const int u = i % W, v = i / W;
    o.bbox_px[0] = std::min(o.bbox_px[0], u);
    o.bbox_px[1] = std::min(o.bbox_px[1], v);
    o.bbox_px[2] = std::max(o.bbox_px[2], u);
    o.bbox_px[3] = std::max(o.bbox_px[3], v);
  }
  result->labels = ws.labels_.data();
  result->pixel_indices = ws.pixel_indices_.data();
  result->objects = ws.objects_.data();
  result->object_count = kept;
  result->status = Status::Ok();
  return result->status;
}

}  // namespace sqgrasp
