// Candidate mask over the support plane (step 1 of segment.hpp), and RunSegment (step 2):
// convexity-aware region growing on the grid, border merging, the region filter and the
// output. Step 2c, the contained parts, is in segment_parts.cpp.
#include "sqgrasp/perception/segment.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>

#include "chroma.hpp"
#include "segment_parts.hpp"
#include "sqgrasp/core/geometry2d.hpp"

namespace sqgrasp {
namespace {

// Rows of the footprint polygon rasterised along its second coordinate, so "is this point
// over the support" costs O(1) per pixel instead of O(vertices).
constexpr int kFootprintRows = 256;
constexpr double kMinFootprintRowHeight = 1e-9;  // m, for a footprint of no extent
// Region adjacency table (step 2b): distinct pairs of touching regions per merge round.
constexpr int kPairSlots = 1 << 17;
constexpr int kMaxPairProbes = 64;  // linear probes per lookup in the pair table
// Pairs the table takes at most: at half load, a lookup of a pair not in it ends after a
// few probes (complex real frames have about 40,000 pairs in the first round; a frame of
// speckle has hundreds of thousands, and a full table would cost kMaxPairProbes for each
// of its pixels).
constexpr int kPairLoadLimit = kPairSlots / 2;
constexpr std::uint64_t kEmptyPair = ~std::uint64_t{0};
// Fibonacci hashing of a pair's key: the key times 2^64 / golden ratio, whose bits from
// kPairHashShift up index the table.
constexpr std::uint64_t kFibonacciMultiplier = 0x9E3779B97F4A7C15ull;
constexpr int kPairHashShift = 40;
// A region with this many pixels within kCeilingBand (m) of the workspace ceiling reaches it.
constexpr int kCeilingPixels = 20;
constexpr double kCeilingBand = 0.01;
// A region's centroid must lie this far inside the support's footprint hull, m.
constexpr double kFootInside = 0.01;
// Occluder join (step 2c5): pieces of one surface seen on both sides of something in front.
constexpr int kOccluderMaxGapPx = 80;      // pixels between the pieces along a row or column
constexpr float kOccluderMaxGap = 0.15f;   // m between the pieces' end points
constexpr float kOccluderInFront = 0.02f;  // m the occluder is nearer than both pieces
constexpr int kOccluderInwardPx = 8;       // normals taken this far inside each piece
constexpr float kOccluderCosMaxBend =
    0.5f;  // cos 60 deg: normals of the two ends at most this apart
constexpr float kOccluderTolerance = 0.008f;      // m, off the common arc (flat: plane)...
constexpr float kOccluderToleranceSlope = 0.05f;  // ...plus this share of the gap
constexpr int kOccluderMinLines = 6;              // rows and columns bridged, at least
constexpr double kOccluderMinAgree = 0.7;         // share of them that continue the surface
constexpr std::int32_t kNoObject = -1;            // in the label image and object_of_region_
constexpr std::int32_t kNoTarget = -1;            // merge_target_ of a region that stays
// The flood fill's label of a candidate no region has reached yet (kUnlabelled's role, with
// a value no pixel outside the candidates has: one load tells a pixel to grow into).
constexpr std::int32_t kUngrown = -3;
static_assert(kUngrown != kNoObject && kUngrown != kNotCandidate && kUngrown != kUnlabelled);

struct FootprintRows {
  double y0{0.0};
  double dy{1.0};
  double inv_dy{1.0};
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
    dy = std::max((ymax - ymin + 2.0 * margin) / kFootprintRows, kMinFootprintRowHeight);
    inv_dy = 1.0 / dy;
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
  // Whether (x, y) lies in the row floor((y - y0) / dy) of the footprint. The row comes
  // from a product with 1 / dy, which is within 1e-13 rows of the quotient; within kEdge of
  // a row boundary the quotient decides, so the row is the quotient's.
  bool Inside(double x, double y) const {
    constexpr double kEdge = 1e-9;  // rows
    const double t = (y - y0) * inv_dy;
    if (!(t >= -kEdge && t < kFootprintRows + kEdge)) return false;
    int ri = static_cast<int>(t);
    const double fraction = t - ri;
    if (fraction < kEdge || fraction > 1.0 - kEdge) {
      const double r = std::floor((y - y0) / dy);
      if (r < 0.0 || r >= kFootprintRows) return false;
      ri = static_cast<int>(r);
    }
    return x >= lo[ri] && x <= hi[ri];
  }
};

// Pixels per block of the candidate mask's first loop.
constexpr int kMaskBlock = 256;

// Per point of points[0, len): height[k] = n.p + d (in Eigen's order for a 3-vector dot:
// n_x x + (n_y y + n_z z), then + d), and within[k] = 1 when the point is finite, its height
// in (h_base, h_hi] and its squared range x x + (y y + z z) in [r_lo2, r_hi2], else 0. Built
// for AVX2 and for the baseline x86-64 (the dynamic loader picks by CPU; AVX2 without FMA:
// the same float operations), eight points at a time.
__attribute__((target_clones("avx2", "default"))) void BandAndRange(
    const Point3f* points, int len, const Eigen::Vector3f& n, float d, float h_base, float h_hi,
    float r_lo2, float r_hi2, float* height, std::int32_t* within) {
  const float nx = n.x(), ny = n.y(), nz = n.z();
  constexpr float kMax = std::numeric_limits<float>::max();
  for (int k = 0; k < len; ++k) {
    const float x = points[k].x(), y = points[k].y(), z = points[k].z();
    const float h = (nx * x + (ny * y + nz * z)) + d;
    const float r2 = x * x + (y * y + z * z);
    height[k] = h;
    // Without branches (so the loop vectorises); |c| <= max is std::isfinite(c). The first
    // test as an int: the rest are `&`-ed into it as 0 or 1 (bitwise on purpose).
    within[k] = static_cast<std::int32_t>(std::abs(x) <= kMax) & (std::abs(y) <= kMax) &
                (std::abs(z) <= kMax) & (h > h_base) & (h <= h_hi) & (r2 >= r_lo2) & (r2 <= r_hi2);
  }
}

}  // namespace

// The organized cloud's pinhole (CandidateMask::OutOfView): least squares of u against x/z
// and of v against y/z over every kProjectionStride-th finite point, accepted when every
// sample lies within kProjectionTolerance pixels of it.
constexpr int kProjectionStride = 97;
constexpr int kProjectionMinSamples = 32;
constexpr double kProjectionTolerance = 0.5;

struct PinholeFit {
  bool ok{false};
  double fx{0.0}, cx{0.0}, fy{0.0}, cy{0.0};
};

PinholeFit FitPinhole(const OrganizedCloud& cloud) {
  PinholeFit f;
  const int W = cloud.width();
  if (!cloud.organized()) return f;
  double n = 0, sa = 0, saa = 0, su = 0, sau = 0, sb = 0, sbb = 0, sv = 0, sbv = 0;
  const std::size_t size = cloud.size();
  for (std::size_t i = 0; i < size; i += kProjectionStride) {
    const Point3f& p = cloud[i];
    if (!IsFinite(p) || !(p.z() > 0.0f)) continue;
    const double a = p.x() / p.z(), b = p.y() / p.z();
    const double u = static_cast<double>(i % W), v = static_cast<double>(i / W);
    n += 1;
    sa += a, saa += a * a, su += u, sau += a * u;
    sb += b, sbb += b * b, sv += v, sbv += b * v;
  }
  const double da = n * saa - sa * sa, db = n * sbb - sb * sb;
  if (n < kProjectionMinSamples || !(da > 0.0) || !(db > 0.0)) return f;
  f.fx = (n * sau - sa * su) / da;
  f.cx = (su - f.fx * sa) / n;
  f.fy = (n * sbv - sb * sv) / db;
  f.cy = (sv - f.fy * sb) / n;
  for (std::size_t i = 0; i < size; i += kProjectionStride) {
    const Point3f& p = cloud[i];
    if (!IsFinite(p) || !(p.z() > 0.0f)) continue;
    const double du = f.fx * p.x() / p.z() + f.cx - static_cast<double>(i % W);
    const double dv = f.fy * p.y() / p.z() + f.cy - static_cast<double>(i / W);
    if (std::abs(du) > kProjectionTolerance || std::abs(dv) > kProjectionTolerance) return f;
  }
  f.ok = std::isfinite(f.fx) && std::isfinite(f.fy) && std::isfinite(f.cx) && std::isfinite(f.cy);
  return f;
}

bool ReachOptions::Contains(const Eigen::Vector3d& p_F, double grow) const {
  if (box) {
    const Eigen::Vector3d g = Eigen::Vector3d::Constant(grow);
    if ((p_F.array() < (box_min_F - g).array()).any() ||
        (p_F.array() > (box_max_F + g).array()).any()) {
      return false;
    }
  }
  return radius <= 0.0 || (p_F - centre_F).norm() <= radius + grow;
}

Status ReachOptions::Validate() const {
  if (box && !(box_min_F.array() < box_max_F.array()).all()) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "workspace.reach: need box_min < box_max in x, y and z");
  }
  if (!(radius >= 0.0) || !(margin >= 0.0) || !centre_F.allFinite()) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "workspace.reach: need radius >= 0, margin >= 0, a finite centre");
  }
  return Status::Ok();
}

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
  return reach.Validate();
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
  if (!(stacked_min_height >= 0.0) || !(stacked_colour >= 0.0)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "segment: need stacked_min_height and stacked_colour >= 0");
  }
  if (!(side_seam_deg >= 0.0 && side_seam_deg <= 180.0)) {
    return Status::Error(StatusCode::kInvalidArgument, "segment: need side_seam_deg in [0, 180]");
  }
  if (!(stacked_quantile >= 0.0 && stacked_quantile < 0.5)) {
    return Status::Error(StatusCode::kInvalidArgument, "segment: need 0 <= stacked_quantile < 0.5");
  }
  if (!(colour_edge >= 0.0) || !(colour_weak_step >= 0.0) ||
      !(colour_weak_bend_deg >= 0.0 && colour_weak_bend_deg <= 180.0)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "segment: need colour_edge, colour_weak_step >= 0 and "
                         "colour_weak_bend_deg in [0, 180]");
  }
  return Status::Ok();
}

Status MarkCandidates(const WorkspaceOptions& options, const OrganizedCloud& cloud,
                      const PlaneResult& plane, CandidateMask* mask, const RigidTransform* X_FC) {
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
  const bool footprint = options.require_footprint && plane.footprint_size >= kMinPolygonVertices;
  FootprintRows rows;
  if (footprint) rows.Build(plane, options.footprint_margin);
  const PinholeFit pinhole = footprint ? FitPinhole(cloud) : PinholeFit{};
  mask->has_projection_ = pinhole.ok;
  mask->fx_ = pinhole.fx, mask->cx_ = pinhole.cx, mask->fy_ = pinhole.fy, mask->cy_ = pinhole.cy;
  const Eigen::Vector3d n_C = plane.plane.n;
  // Over a part of the plane the camera does not see: the foot p - h n is Unobserved.
  auto foot_out_of_view = [&](const Point3f& p, float h) {
    return pinhole.ok && mask->Unobserved(cloud, p.cast<double>() - static_cast<double>(h) * n_C);
  };
  const Eigen::Vector3f nf = plane.plane.n.cast<float>();
  const float d = static_cast<float>(plane.plane.d);
  const Eigen::Vector3f e1 = plane.e1.cast<float>();
  const Eigen::Vector3f e2 = plane.e2.cast<float>();
  const float h_lo = static_cast<float>(options.min_height);
  const float h_base = static_cast<float>(std::min(options.base_height, options.min_height));
  const float h_hi = static_cast<float>(options.max_height);
  const float r_lo2 = static_cast<float>(options.min_range * options.min_range);
  const float r_hi2 = static_cast<float>(options.max_range * options.max_range);
  // The reach grown by its margin, in the camera frame: a box in F is a rotated box in C.
  const ReachOptions& reach = options.reach;
  const RigidTransform X = X_FC != nullptr ? *X_FC : RigidTransform::Identity();
  const Eigen::Matrix3f R_FC = X.linear().cast<float>();
  const Eigen::Vector3f t_FC = X.translation().cast<float>();
  const float grow = static_cast<float>(reach.margin);
  const Eigen::Array3f box_lo = reach.box_min_F.cast<float>().array() - grow;
  const Eigen::Array3f box_hi = reach.box_max_F.cast<float>().array() + grow;
  const Eigen::Vector3f ball_c = reach.centre_F.cast<float>();
  const float ball_r2 =
      static_cast<float>((reach.radius + reach.margin) * (reach.radius + reach.margin));
  auto in_reach = [&](const Point3f& p_C) {
    const Eigen::Vector3f p = R_FC * p_C + t_FC;
    if (reach.box && ((p.array() < box_lo).any() || (p.array() > box_hi).any())) return false;
    return reach.radius <= 0.0 || (p - ball_c).squaredNorm() <= ball_r2;
  };
  const bool use_reach = reach.enabled();
  int count = 0;
  // Per block: the height band and the range of every pixel in one loop, then the
  // footprint and the reach of those within both (listed without branches first: most
  // pixels of a frame are not).
  float height[kMaskBlock];
  std::int32_t within[kMaskBlock];
  int listed[kMaskBlock];
  std::uint8_t* out = mask->mask_.data();
  for (std::size_t b0 = 0; b0 < n; b0 += kMaskBlock) {
    const int len = static_cast<int>(std::min<std::size_t>(kMaskBlock, n - b0));
    BandAndRange(cloud.data() + b0, len, nf, d, h_base, h_hi, r_lo2, r_hi2, height, within);
    std::memset(out + b0, 0, static_cast<std::size_t>(len));
    int m = 0;
    int k = 0;
    for (; k + 8 <= len; k += 8) {  // eight at a time past those outside (most of a frame)
      std::uint64_t w[4];
      std::memcpy(w, within + k, sizeof(w));
      if ((w[0] | w[1] | w[2] | w[3]) == 0) continue;
      for (int e = k; e < k + 8; ++e) {
        listed[m] = e;
        m += within[e];
      }
    }
    for (; k < len; ++k) {
      listed[m] = k;
      m += within[k];
    }
    for (int j = 0; j < m; ++j) {
      const int k = listed[j];
      const Point3f& p = cloud[b0 + k];
      const float h = height[k];
      if ((!footprint || rows.Inside(e1.dot(p), e2.dot(p)) || foot_out_of_view(p, h)) &&
          (!use_reach || in_reach(p))) {
        out[b0 + k] = h > h_lo ? kSeedCandidate : kBaseCandidate;
        ++count;
      }
    }
  }
  mask->count_ = count;
  return Status::Ok();
}

bool CandidateMask::Unobserved(const OrganizedCloud& cloud, const Eigen::Vector3d& p_C) const {
  if (!has_projection_ || cloud.width() != width_ || cloud.height() != height_) return false;
  if (!(p_C.z() > 0.0)) return true;
  const double u = fx_ * p_C.x() / p_C.z() + cx_, v = fy_ * p_C.y() / p_C.z() + cy_;
  if (!(u >= -0.5 && v >= -0.5 && u < width_ - 0.5 && v < height_ - 0.5)) return true;
  const Point3f& seen =
      cloud.at(static_cast<int>(std::lround(u)), static_cast<int>(std::lround(v)));
  if (!IsFinite(seen)) return true;
  const double range = p_C.norm();
  return seen.cast<double>().norm() < range - std::max(kHiddenDepth, kHiddenDepth * range);
}

SegmentWorkspace::SegmentWorkspace(int max_width, int max_height, int max_objects)
    : max_pixels_(max_width * max_height), max_objects_(max_objects) {
  const std::size_t pixels = static_cast<std::size_t>(max_pixels_);
  const std::size_t regions = pixels + 1;
  const std::size_t polygon = 2 * kHullCap + 1;  // the vertices of two footprint hulls
  labels_.assign(pixels, kNoObject);
  queue_.assign(pixels, 0);
  candidates_.assign(pixels, 0);
  region_size_.assign(regions, 0);
  original_size_.assign(regions, 0);
  region_high_.assign(regions, 0);
  remap_.assign(regions, 0);
  merge_target_.assign(regions, 0);
  merge_border_px_.assign(regions, 0);
  ceiling_pixels_.assign(regions, 0);
  region_sum_.assign(regions, Eigen::Vector3f::Zero());
  kept_regions_.assign(regions, 0);
  object_of_region_.assign(regions, 0);
  pair_keys_.assign(kPairSlots, kEmptyPair);
  pair_used_.assign(kPairLoadLimit, 0);
  border_first_.assign(kPairLoadLimit, 0);
  border_second_.assign(kPairLoadLimit, 0);
  border_pixels_.assign(kPairLoadLimit, 0);
  pair_counts_.assign(kPairSlots, 0);
  pair_support_.assign(kPairSlots, 0);
  bridge_columns_.assign(static_cast<std::size_t>(std::max(max_width, 1)), BridgeLine{});
  bridge_root_.assign(regions, 0);
  part_candidates_.assign(regions, 0);
  slot_of_root_.assign(regions, 0);
  part_pixels_.assign(pixels, 0);
  part_rim_pixels_.assign(pixels, 0);
  part_hulls_.assign(static_cast<std::size_t>(kMaxParts) * kHullCap, Eigen::Vector2d::Zero());
  group_hulls_.assign(static_cast<std::size_t>(kMaxParts) * kHullCap, Eigen::Vector2d::Zero());
  container_memo_.assign(static_cast<std::size_t>(kMaxParts) * kMaxParts, RuleMemo{});
  thin_memo_.assign(static_cast<std::size_t>(kMaxParts) * kMaxParts, RuleMemo{});
  part_projected_.assign(kPartSamples, Eigen::Vector2d::Zero());
  part_heights_.assign(kPartSamples, 0.0f);
  part_sampled_.assign(kPartSamples, Eigen::Vector2d::Zero());
  part_edge_norms_.assign(static_cast<std::size_t>(kMaxParts) * kHullCap, 0.0);
  part_extremes_.assign(2 * kPartHullBins + 2, Eigen::Vector2d::Zero());  // ColumnExtremes2d's
  hull_points_.assign(polygon, Eigen::Vector2d::Zero());
  joint_hull_.assign(polygon, Eigen::Vector2d::Zero());
  circle_vertices_.assign(polygon, Eigen::Vector2d::Zero());
  outside_hull_.assign(polygon, Eigen::Vector2d::Zero());
  pixel_indices_.assign(pixels, 0);
  objects_.assign(static_cast<std::size_t>(max_objects), ObjectSpan{});
}

namespace {

// Step 2a's test whether neighbours p, q of a region grown from above join: the depth step,
// then LCCP's convexity over the normals beyond the edge, then the colour edge (segment.hpp).
class GrowthRule {
 public:
  GrowthRule(const SegmentOptions& options, const OrganizedCloud& cloud, const Point3f* normals,
             const std::uint8_t* mask, const Plane* plane)
      : cloud_(cloud),
        normals_(normals),
        mask_(mask),
        colour_(options.colour_edge > 0.0 && cloud.has_rgb() ? &cloud.rgb(0) : nullptr),
        width_(cloud.width()),
        height_(cloud.height()),
        step_(static_cast<float>(options.max_depth_step)),
        cos_normal_(static_cast<float>(std::cos(DegToRad(options.max_normal_angle_deg)))),
        cos_concave_(static_cast<float>(std::cos(DegToRad(options.concavity_tolerance_deg)))),
        offset_px_(options.convexity_offset_px),
        colour_edge2_(static_cast<float>(options.colour_edge * options.colour_edge)),
        weak_step_(static_cast<float>(options.colour_weak_step)),
        cos_weak_bend_(static_cast<float>(std::cos(DegToRad(options.colour_weak_bend_deg)))),
        seam_(options.side_seam_deg > 0.0 && plane != nullptr),
        up_(plane != nullptr ? Eigen::Vector3f(plane->n.cast<float>()) : Eigen::Vector3f::UnitZ()),
        cos_seam_(static_cast<float>(std::cos(DegToRad(options.side_seam_deg)))),
        cos_seam_bend_((1.0f - kSinSeamTilt * kSinSeamTilt) * cos_seam_ +
                       kSinSeamTilt * kSinSeamTilt + kSeamBendMargin) {
    if (colour_ == nullptr) return;
    for (int t = 1; t <= kMaxSum; ++t) inverse_[t] = 1.0f / static_cast<float>(t);
  }

  // Depths of pixels p and q within max_depth_step * z of each other.
  bool WithinDepthStep(int p, int q) const {
    const float zp = cloud_[p].z(), zq = cloud_[q].z();
    return !(std::abs(zp - zq) > step_ * std::min(zp, zq));
  }

  // Pixel (up, vp) and its neighbour (up + du, vp + dv), anywhere in the frame (bounds
  // tested; ConnectedInner is the same decision away from the frame's edges).
  bool Connected(int up, int vp, int du, int dv) const {
    const int p = vp * width_ + up;
    const int q = p + dv * width_ + du;
    if (!WithinDepthStep(p, q)) return false;
    if (!HasNormal(p) || !HasNormal(q)) return true;  // depth alone decides
    int sa = 0, sb = 0;
    const int a = Beyond(up, vp, -du, -dv, p, &sa);
    const int b = Beyond(up + du, vp + dv, du, dv, q, &sb);
    return Convex<false>(p, q, a, sa, b, sb);
  }

  // Connected(u, v, kDu, kDv) for p = v * width + u (at least convexity_offset_px + 2
  // pixels of the frame on every side: the colour windows around the pixels beyond p and its
  // neighbour too), inlined into the flood fill with the direction a constant: the same
  // pixels, tests and arithmetic, indices stepped along the line.
  template <int kDu, int kDv>
  __attribute__((always_inline)) inline bool ConnectedInner(int p) const {
    const int step = kDv * width_ + kDu;
    const int q = p + step;
    if (!WithinDepthStep(p, q)) return false;
    if (!HasNormal(p) || !HasNormal(q)) return true;  // depth alone decides
    int sa = 0, sb = 0;
    const int a = BeyondInner(p, -step, &sa);
    const int b = BeyondInner(q, step, &sb);
    return Convex<true>(p, q, a, sa, b, sb);
  }

 private:
  // Connected's decision for neighbours p, q given a (sa steps before p) and b (sb after q).
  // kInner: a and b have a pixel of the frame on every side.
  template <bool kInner>
  __attribute__((always_inline)) inline bool Convex(int p, int q, int a, int sa, int b,
                                                    int sb) const {
    const Eigen::Vector3f& na = normals_[a];
    const Eigen::Vector3f& nb = normals_[b];
    // Convex connections pass (LCCP), even folds as sharp as a mug's rim; concave (or
    // flat) ones are cut when the faces clearly bend, or when neighbours disagree.
    const Eigen::Vector3f ab = cloud_[a] - cloud_[b];
    const bool convex = (na - nb).dot(ab) > 0.0f;
    const float cos_bend = na.dot(nb);
    if (!convex) {
      if (cos_bend < cos_concave_) return false;
      if (normals_[p].dot(normals_[q]) < cos_normal_) return false;
    }
    // A side seam cuts where the colours beyond it differ too (a cloud with colour), as one
    // object's own surfaces turn about the vertical so as well (a mug's handle leaving its
    // body); without colour the geometry alone decides.
    // The bend test first, inline: most connections are within one face and stop there.
    if (seam_ && cos_bend <= cos_seam_bend_ && SideSeam(na, nb, ab) &&
        (colour_ == nullptr || ColoursDiffer<kInner>(a, b))) {
      return false;
    }
    if (colour_ == nullptr) return true;
    // A colour edge cuts where a weak geometric cue agrees: a small step in depth beyond
    // what the slopes on both sides explain, or a shallow valley.
    const bool bend = !convex && cos_bend < cos_weak_bend_;
    return !((bend || StepExcess(a, sa, p, q, b, sb)) && ColoursDiffer<kInner>(a, b));
  }

  bool HasNormal(int i) const { return !std::isnan(normals_[i].x()); }

  // Side seam (side_seam_deg): faces a and b both within kSeamTiltDeg of vertical, one above
  // the other (a to b mostly along the support normal), whose normals turn about the
  // vertical by more than side_seam_deg. One vertical face keeps its normal along its
  // height (a box's side, a cylinder's), and two faces of one box meet in a vertical edge;
  // the side of a box standing on another box turned on it ends in a horizontal line over
  // the lower box's side.
  // Called for normals whose cos bend is at most cos_seam_bend_: closer ones cannot turn by
  // side_seam_deg about the vertical while both lie within kSinSeamTilt of horizontal (the
  // most they can: both tilted alike, where cos bend = cos^2 tilt cos turn + sin^2 tilt), so
  // Convex tests that bound inline and calls this, out of the flood fill's hot path, only
  // past it.
  __attribute__((noinline)) bool SideSeam(const Eigen::Vector3f& na, const Eigen::Vector3f& nb,
                                          const Eigen::Vector3f& ab) const {
    const float ua = na.dot(up_), ub = nb.dot(up_);
    if (std::abs(ua) > kSinSeamTilt || std::abs(ub) > kSinSeamTilt) return false;
    const float vertical = ab.dot(up_);
    if (vertical * vertical < kCosSeamRise2 * ab.squaredNorm()) return false;
    const Eigen::Vector3f ha = na - ua * up_, hb = nb - ub * up_;
    return ha.dot(hb) < cos_seam_ * std::sqrt(ha.squaredNorm() * hb.squaredNorm());
  }
  // sin 20 deg: a face this near vertical; cos^2 45 deg: a displacement mostly vertical.
  static constexpr float kSinSeamTilt = 0.342f;
  static constexpr float kCosSeamRise2 = 0.5f;
  static constexpr float kSeamBendMargin = 1e-5f;  // above float rounding of the bound

 public:
  int offset_px() const { return offset_px_; }

 private:
  // Whether the depth jumps from p to q by more than colour_weak_step * z beyond the slope
  // that a (sa steps before p) and b (sb steps after q) continue along the line.
  bool StepExcess(int a, int sa, int p, int q, int b, int sb) const {
    const float zp = cloud_[p].z(), zq = cloud_[q].z();
    const float jump = zq - zp;
    const float slope_a = sa > 0 ? (zp - cloud_[a].z()) / static_cast<float>(sa) : 0.0f;
    const float slope_b = sb > 0 ? (cloud_[b].z() - zq) / static_cast<float>(sb) : 0.0f;
    const float expected = sa > 0 && sb > 0 ? 0.5f * (slope_a + slope_b)
                           : sa > 0         ? slope_a
                                            : slope_b;
    return std::abs(jump - expected) > weak_step_ * std::min(zp, zq);
  }
  // Mean chromaticity (r, g over r + g + b: the same under any shading) of the candidate
  // pixels bright enough to have one in the 3 x 3 window around i; false when none is.
  // kInner: i has a pixel of the frame on every side (no bounds tests; the same window in
  // the same order).
  template <bool kInner>
  bool Chroma(int i, Eigen::Vector2f* chroma) const {
    float sr = 0.0f, sg = 0.0f;
    int sum = 0;
    const int u = kInner ? 0 : i % width_, v = kInner ? 0 : i / width_;
    for (int dv = -1; dv <= 1; ++dv) {
      for (int du = -1; du <= 1; ++du) {
        if (!kInner) {
          const int uu = u + du, vv = v + dv;
          if (uu < 0 || uu >= width_ || vv < 0 || vv >= height_) continue;
        }
        const int o = i + dv * width_ + du;
        if (mask_[o] == 0) continue;
        const Rgb& c = colour_[o];
        const int total = c.r + c.g + c.b;
        if (total < kMinChromaBrightness) continue;
        const float inv = inverse_[total];
        sr += static_cast<float>(c.r) * inv;
        sg += static_cast<float>(c.g) * inv;
        ++sum;
      }
    }
    if (sum == 0) return false;
    const float inv = 1.0f / static_cast<float>(sum);
    *chroma = Eigen::Vector2f(sr * inv, sg * inv);
    return true;
  }
  template <bool kInner>
  bool ColoursDiffer(int a, int b) const {
    Eigen::Vector2f ca, cb;
    if (!Chroma<kInner>(a, &ca) || !Chroma<kInner>(b, &cb)) return false;
    return (ca - cb).squaredNorm() > colour_edge2_;
  }

  static constexpr int kMaxSum = 3 * 255;
  std::array<float, kMaxSum + 1> inverse_{};  // 1 / (r + g + b)

  const OrganizedCloud& cloud_;
  const Point3f* normals_;
  const std::uint8_t* mask_;  // the candidates
  const Rgb* colour_;         // the cloud's colours, null: depth alone
  const int width_;
  const int height_;
  const float step_;           // max_depth_step
  const float cos_normal_;     // of max_normal_angle_deg
  const float cos_concave_;    // of concavity_tolerance_deg
  const int offset_px_;        // convexity_offset_px
  const float colour_edge2_;   // colour_edge squared
  const float weak_step_;      // colour_weak_step
  const float cos_weak_bend_;  // of colour_weak_bend_deg
  const bool seam_;            // side_seam_deg on, with a plane
  const Eigen::Vector3f up_;   // the support normal
  const float cos_seam_;       // of side_seam_deg
  const float cos_seam_bend_;  // the least cos bend of a side seam (SideSeam)

  // The pixel convexity_offset_px steps (or half, a quarter, ... of them) beyond (u, v) along
  // (du, dv) that is a candidate with a normal on i_ref's surface; i_ref if there is none.
  // *steps: how many steps beyond it is (0 for i_ref).
  int Beyond(int u, int v, int du, int dv, int i_ref, int* steps) const {
    const float z = cloud_[i_ref].z();
    for (int s = offset_px_; s >= 1; s /= 2) {
      const int uu = u + s * du, vv = v + s * dv;
      if (uu < 0 || uu >= width_ || vv < 0 || vv >= height_) continue;
      const int o = vv * width_ + uu;
      if (mask_[o] == 0 || !HasNormal(o)) continue;
      if (std::abs(cloud_[o].z() - z) > step_ * z * s) continue;
      *steps = s;
      return o;
    }
    *steps = 0;
    return i_ref;
  }
  // Beyond(u, v, du, dv, i, steps) away from the frame's edges, for i = v * width + u and
  // step = dv * width + du (no bounds tests).
  __attribute__((always_inline)) inline int BeyondInner(int i, int step, int* steps) const {
    const float z = cloud_[i].z();
    for (int s = offset_px_; s >= 1; s /= 2) {
      const int o = i + s * step;
      if (mask_[o] == 0 || !HasNormal(o)) continue;
      if (std::abs(cloud_[o].z() - z) > step_ * z * s) continue;
      *steps = s;
      return o;
    }
    *steps = 0;
    return i;
  }
};

}  // namespace

// Steps 2a, 2b, 2d and 2e of RunSegment over one frame, whose inputs RunSegment has
// checked; made for one call. Loops that write int arrays take the frame's sizes into
// locals first (the compiler would otherwise reload the members, which such writes
// might alias).
class SegmentRun {
 public:
  SegmentRun(const SegmentOptions& options, const SegmentInput& input, SegmentWorkspace& ws,
             SegmentResult* result)
      : options_(options),
        input_(input),
        cloud_(*input.cloud),
        ws_(ws),
        result_(result),
        width_(input.cloud->width()),
        height_(input.cloud->height()) {}

  int FloodFill();              // 2a: returns the number of regions grown
  void MergeBorders();          // 2b
  void JoinAcrossOccluders();   // 2c5
  int FilterRegions();          // 2d: returns the number of regions kept
  void WriteObjects(int kept);  // 2e

 private:
  int GrowRegion(int seed, int id, bool from_above, const GrowthRule& rule);
  int FindRoot(int r);
  void ClearPairs();
  bool CountBorders();  // the first round's; false: the pair table overflowed
  bool AddBorder(int a, int b, int pixels = 1);
  void KeepRegionPairs();
  bool SumBordersByRoot();  // false: the pair table overflowed
  void ChooseBorderTargets();
  bool ApplyBorderTargets();
  void SumRootSizes();
  // One pixel of a bridge line: within one piece (the usual case) inline, else BridgeStep.
  void Bridge(BridgeLine& line, int i, int root, int step) {
    if (line.last >= 0 && root == line.last_root) {
      line = BridgeLine{i, root};
    } else {
      BridgeStep(line, i, root, step);
    }
  }
  void BridgeStep(BridgeLine& line, int i, int root, int step);  // past the piece
  bool ContinuesSurface(int a, int b, int step) const;
  int Inward(int i, int step) const;
  bool AddBridge(int a, int b, bool agrees);
  void SumRegions();
  bool OverSupport(int r) const;

  const SegmentOptions& options_;
  const SegmentInput& input_;
  const OrganizedCloud& cloud_;
  SegmentWorkspace& ws_;
  SegmentResult* result_;
  const int width_;
  const int height_;
  int regions_{0};
};

// ---- 2a: flood fill ----

// Regions grow first from pixels well above the plane, taking the base-band pixels they
// reach; the base-band pixels left then form "low" regions, which survive only by joining
// an object as a contained part (the floor inside a mug) in step 2c.
int SegmentRun::FloodFill() {
  const std::uint8_t* mask = input_.candidates->data();
  std::int32_t* labels = ws_.labels_.data();
  const int n = ws_.candidate_count_;
  const std::int32_t* candidates = ws_.candidates_.data();
  for (int k = 0; k < n; ++k) labels[candidates[k]] = kUngrown;
  result_->candidate_pixels = input_.candidates->count();
  const GrowthRule rule(options_, cloud_, input_.normals->normals, mask, input_.plane);
  for (const bool from_above : {true, false}) {
    for (int k = 0; k < n; ++k) {
      const int seed = candidates[k];
      if (labels[seed] != kUngrown || (from_above && mask[seed] != kSeedCandidate)) continue;
      const int id = regions_++;
      ws_.region_high_[id] = from_above;
      const int size = GrowRegion(seed, id, from_above, rule);
      ws_.region_size_[id] = size;
      ws_.original_size_[id] = size;
    }
  }
  result_->regions = regions_;
  return regions_;
}

// Labels `id` on every unlabelled candidate reachable from `seed`; returns their number.
// Low regions grow by depth alone: the base band is where the table's noise lives, its
// normals (over a support full of holes) are noise too, and a low region only ever
// survives as a contained part.
int SegmentRun::GrowRegion(int seed, int id, bool from_above, const GrowthRule& rule) {
  const int width = width_, height = height_;
  std::int32_t* labels = ws_.labels_.data();
  std::int32_t* queue = ws_.queue_.data();
  int head = 0, tail = 0;
  queue[tail++] = seed;
  labels[seed] = id;
  // Pixels with at least this many pixels of the frame on every side: their neighbours, the
  // pixels the growth rule looks at beyond them and the colour windows around those are all
  // in it (no bounds tests).
  const int margin = rule.offset_px() + 2;
  while (head < tail) {
    const int p = queue[head++];
    const int u = p % width, v = p / width;
    if (u >= margin && u < width - margin && v >= margin && v < height - margin) {
      // The four neighbours in kNeighbourDu / kNeighbourDv's order, each with its direction
      // a constant.
      const auto visit = [&](auto du_constant, auto dv_constant) {
        constexpr int du = decltype(du_constant)::value, dv = decltype(dv_constant)::value;
        const int q = p + dv * width + du;
        if (labels[q] != kUngrown) return;  // not a candidate (kNoObject) or grown
        if (from_above ? !rule.ConnectedInner<du, dv>(p) : !rule.WithinDepthStep(p, q)) return;
        labels[q] = id;
        queue[tail++] = q;
      };
      static_assert(kNeighbourDu[0] == 1 && kNeighbourDv[0] == 0 && kNeighbourDu[1] == -1 &&
                    kNeighbourDv[1] == 0 && kNeighbourDu[2] == 0 && kNeighbourDv[2] == 1 &&
                    kNeighbourDu[3] == 0 && kNeighbourDv[3] == -1);
      visit(std::integral_constant<int, 1>{}, std::integral_constant<int, 0>{});
      visit(std::integral_constant<int, -1>{}, std::integral_constant<int, 0>{});
      visit(std::integral_constant<int, 0>{}, std::integral_constant<int, 1>{});
      visit(std::integral_constant<int, 0>{}, std::integral_constant<int, -1>{});
      continue;
    }
    for (int k = 0; k < kNeighbours; ++k) {
      const int uu = u + kNeighbourDu[k], vv = v + kNeighbourDv[k];
      if (uu < 0 || uu >= width || vv < 0 || vv >= height) continue;
      const int q = vv * width + uu;
      if (labels[q] != kUngrown) continue;
      const bool joins = from_above ? rule.Connected(u, v, kNeighbourDu[k], kNeighbourDv[k])
                                    : rule.WithinDepthStep(p, q);
      if (!joins) continue;
      labels[q] = id;
      queue[tail++] = q;
    }
  }
  return tail;
}

// ---- 2b: border merging ----

// LCCP's small-segment merge, extended to parts: a region joins the larger neighbour it
// shares the longest border with when it is under min_region_pixels, or when it is at
// most merge_part_fraction of that neighbour's size and the border is at least
// merge_min_border_px long (a mug's handle, the inside of a mug seen through its opening).
// Borders are counted over all candidate pixels in each round; a few rounds let chains of
// parts reach their object. Leaves remap_ mapping every region to its root.
void SegmentRun::MergeBorders() {
  for (int r = 0; r < regions_; ++r) ws_.remap_[r] = r;
  for (int pass = 0; pass < options_.merge_passes; ++pass) {
    // The first round counts the border pixels; the later ones (only after a complete
    // first round) sum its counts by pair of roots, which is the same count.
    const bool complete = pass == 0 ? CountBorders() : SumBordersByRoot();
    if (pass == 0 && complete) KeepRegionPairs();
    result_->merge_overflow = result_->merge_overflow || !complete;
    ChooseBorderTargets();
    if (!ApplyBorderTargets()) break;
    SumRootSizes();
    // A frame with more touching pairs than the table holds (speckle) gets one round: each
    // more would cost a pass over every pixel for merges the bound cuts short anyway.
    if (!complete) break;
  }
  for (int r = 0; r < regions_; ++r) ws_.remap_[r] = FindRoot(r);
}

// Empties the pair table (the slots the last use filled).
void SegmentRun::ClearPairs() {
  for (int used = 0; used < ws_.pair_fill_; ++used)
    ws_.pair_keys_[ws_.pair_used_[used]] = kEmptyPair;
  ws_.pair_fill_ = 0;
}

// The root of region r, halving the path to it.
int SegmentRun::FindRoot(int r) {
  while (ws_.remap_[r] != r) {
    ws_.remap_[r] = ws_.remap_[ws_.remap_[r]];
    r = ws_.remap_[r];
  }
  return r;
}

// The pair table of the first round (every region its own root): pairs of labelled pixels
// up to merge_gap_px apart along a row or a column whose points are within merge_gap in 3-D
// (touching, or parted by a sliver of missing or noisy depth: stereo holes along a handle),
// by pair of regions.
bool SegmentRun::CountBorders() {
  const int width = width_, height = height_;
  ClearPairs();
  const std::int32_t* labels = ws_.labels_.data();
  const int gap_px = options_.merge_gap_px;
  const float gap2 = static_cast<float>(options_.merge_gap * options_.merge_gap);
  bool complete = true;
  const int n = ws_.candidate_count_;
  const std::int32_t* candidates = ws_.candidates_.data();
  // Inside a region (the usual case): every pixel within the gap to the right and below is
  // in the frame and of the same region, so there is nothing to count. Told by the runs of
  // one label through the pixel: the last pixel of its run along the row (right_end, an
  // index) and, per column, the last row of its run down the column (below_end, in the
  // queue, free after the flood fill), each found once per run.
  int right_end = -1;
  std::int32_t* const below_end = ws_.queue_.data();
  for (int u = 0; u < width; ++u) below_end[u] = -1;
  for (int k = 0; k < n; ++k) {
    const int p = candidates[k];
    const std::int32_t lp = labels[p];
    if (lp < 0) continue;
    const int u = p % width, v = p / width;
    if (p > right_end) {  // a new run along the row
      const int row_last = p - u + width - 1;
      right_end = p;
      while (right_end < row_last && labels[right_end + 1] == lp) ++right_end;
    }
    if (v > below_end[u]) {  // a new run down the column
      int last = v;
      while (last + 1 < height && labels[(last + 1) * width + u] == lp) ++last;
      below_end[u] = last;
    }
    if (right_end - p >= gap_px && below_end[u] - v >= gap_px) continue;
    // Nothing has merged yet: every region is its own root.
    for (int g = 1; g <= gap_px; ++g) {
      const int right = p + g, below = p + g * width;
      if (u + g < width && labels[right] >= 0 && labels[right] != lp &&
          (cloud_[p] - cloud_[right]).squaredNorm() <= gap2) {
        complete = AddBorder(lp, labels[right]) && complete;
      }
      if (v + g < height && labels[below] >= 0 && labels[below] != lp &&
          (cloud_[p] - cloud_[below]).squaredNorm() <= gap2) {
        complete = AddBorder(lp, labels[below]) && complete;
      }
    }
  }
  return complete;
}

// The first round's pairs of regions (roots then: nothing has merged) and their borders.
void SegmentRun::KeepRegionPairs() {
  ws_.border_pairs_ = ws_.pair_fill_;
  for (int used = 0; used < ws_.pair_fill_; ++used) {
    const int k = ws_.pair_used_[used];
    ws_.border_first_[used] = static_cast<int>(ws_.pair_keys_[k] >> 32);
    ws_.border_second_[used] = static_cast<int>(ws_.pair_keys_[k] & 0xFFFFFFFFu);
    ws_.border_pixels_[used] = ws_.pair_counts_[k];
  }
}

// The pair table of a later round: the first round's borders summed by pair of roots (the
// pixels CountBorders would count are those of pairs of regions with different roots).
bool SegmentRun::SumBordersByRoot() {
  ClearPairs();
  bool complete = true;
  for (int e = 0; e < ws_.border_pairs_; ++e) {
    const int ra = FindRoot(ws_.border_first_[e]), rb = FindRoot(ws_.border_second_[e]);
    if (ra != rb) complete = AddBorder(ra, rb, ws_.border_pixels_[e]) && complete;
  }
  return complete;
}

// `pixels` more of border between regions a and b; false when the pair has no slot within
// kMaxPairProbes (a frame of speckle, thousands of tiny regions, would otherwise cost a
// whole-table scan per pixel pair).
bool SegmentRun::AddBorder(int a, int b, int pixels) {
  if (a > b) std::swap(a, b);
  const std::uint64_t key = (static_cast<std::uint64_t>(a) << 32) | static_cast<std::uint32_t>(b);
  const std::uint64_t hash = key * kFibonacciMultiplier;
  int slot = static_cast<int>(hash >> kPairHashShift) & (kPairSlots - 1);
  for (int probe = 0; probe < kMaxPairProbes; ++probe) {
    if (ws_.pair_keys_[slot] == key) {
      ws_.pair_counts_[slot] += pixels;
      return true;
    }
    if (ws_.pair_keys_[slot] == kEmptyPair) {
      if (ws_.pair_fill_ >= kPairLoadLimit) return false;
      ws_.pair_used_[ws_.pair_fill_++] = slot;
      ws_.pair_keys_[slot] = key;
      ws_.pair_counts_[slot] = pixels;
      return true;
    }
    slot = (slot + 1) & (kPairSlots - 1);
  }
  return false;
}

// Per region, the neighbour it joins this round (see MergeBorders), or kNoTarget. Only
// regions grown from above merge by border; low ones only in step 2c.
void SegmentRun::ChooseBorderTargets() {
  for (int r = 0; r < regions_; ++r) {
    ws_.merge_target_[r] = kNoTarget;
    ws_.merge_border_px_[r] = 0;
  }
  // Region a is "smaller" than b in a strict total order: size, then id.
  auto smaller = [&](int a, int b) {
    return ws_.region_size_[a] < ws_.region_size_[b] ||
           (ws_.region_size_[a] == ws_.region_size_[b] && a < b);
  };
  for (int used = 0; used < ws_.pair_fill_; ++used) {
    const int k = ws_.pair_used_[used];
    const int a = static_cast<int>(ws_.pair_keys_[k] >> 32);
    const int b = static_cast<int>(ws_.pair_keys_[k] & 0xFFFFFFFFu);
    const int border = ws_.pair_counts_[k];
    const int small = smaller(a, b) ? a : b;
    const int large = small == a ? b : a;
    if (!ws_.region_high_[small] || !ws_.region_high_[large]) continue;
    const bool tiny = ws_.region_size_[small] < options_.min_region_pixels;
    const bool part =
        ws_.region_size_[small] <= options_.merge_part_fraction * ws_.region_size_[large] &&
        border >= options_.merge_min_border_px;
    if (!tiny && !part) continue;
    if (border > ws_.merge_border_px_[small] ||
        (border == ws_.merge_border_px_[small] && large < ws_.merge_target_[small])) {
      ws_.merge_border_px_[small] = border;
      ws_.merge_target_[small] = large;
    }
  }
}

// Merges every region with a target into it; false if there was none.
bool SegmentRun::ApplyBorderTargets() {
  bool merged = false;
  for (int r = 0; r < regions_; ++r) {
    if (ws_.merge_target_[r] == kNoTarget) continue;
    ws_.remap_[r] = ws_.merge_target_[r];  // r is a root; targets are strictly larger: no cycles
    ++result_->merged_small;
    merged = true;
  }
  return merged;
}

// Root sizes from the regions' sizes after the flood fill; 0 for regions merged away.
void SegmentRun::SumRootSizes() {
  for (int r = 0; r < regions_; ++r) ws_.region_size_[r] = 0;
  for (int r = 0; r < regions_; ++r) ws_.region_size_[FindRoot(r)] += ws_.original_size_[r];
}

// ---- 2c5: occluder join ----

// Pieces of one object that an occluder in front splits apart (segment.hpp, 2c5): along
// every row and column, two regions grown from above whose pixels are parted only by
// pixels nearer than both (or without depth), are bridged; the pair joins when enough
// lines bridge it and most of them continue one surface across the gap.
void SegmentRun::JoinAcrossOccluders() {
  // A frame wider than the workspace's columns (same pixels, other shape) is not joined.
  if (!options_.occluder_join || width_ > static_cast<int>(ws_.bridge_columns_.size())) return;
  ClearPairs();
  const int width = width_;
  const int n = ws_.candidate_count_;
  if (n == 0) return;
  const int v0 = ws_.candidates_[0] / width, v1 = ws_.candidates_[n - 1] / width;
  int u0 = width, u1 = -1;
  for (int k = 0; k < n; ++k) {
    const int u = ws_.candidates_[k] % width;
    u0 = std::min(u0, u);
    u1 = std::max(u1, u);
  }
  // Per region, the root a pixel of it bridges from: its root if that grew from above and
  // was not dropped, else -1 (nothing in the pass below changes these).
  std::int32_t* bridge_root = ws_.bridge_root_.data();
  for (int r = 0; r < regions_; ++r) {
    const int root = ws_.remap_[r];
    bridge_root[r] = ws_.region_high_[root] && ws_.region_size_[root] > 0 ? root : -1;
  }
  // Rows and columns of the candidates' bounds in one raster pass, a state per column.
  const std::int32_t* labels = ws_.labels_.data();
  BridgeLine* columns = ws_.bridge_columns_.data();
  for (int u = u0; u <= u1; ++u) columns[u] = BridgeLine{};
  for (int v = v0; v <= v1; ++v) {
    BridgeLine row;
    for (int u = u0; u <= u1; ++u) {
      const int i = v * width + u;
      const std::int32_t l = labels[i];
      const int root = l >= 0 ? bridge_root[l] : -1;
      // Nothing to do far from every region: no line is open and this pixel opens none.
      if (root < 0 && row.last < 0 && columns[u].last < 0) continue;
      Bridge(row, i, root, 1);
      Bridge(columns[u], i, root, width);
    }
  }
  // Pairs with the evidence join, the smaller root into the larger one's root.
  bool joined = false;
  for (int used = 0; used < ws_.pair_fill_; ++used) {
    const int k = ws_.pair_used_[used];
    const int lines = ws_.pair_counts_[k], agree = ws_.pair_support_[k];
    if (lines < kOccluderMinLines || agree < kOccluderMinAgree * lines) continue;
    int a = FindRoot(static_cast<int>(ws_.pair_keys_[k] >> 32));
    int b = FindRoot(static_cast<int>(ws_.pair_keys_[k] & 0xFFFFFFFFu));
    if (a == b) continue;
    if (ws_.region_size_[a] < ws_.region_size_[b] ||
        (ws_.region_size_[a] == ws_.region_size_[b] && a > b)) {
      std::swap(a, b);
    }
    ws_.remap_[b] = a;
    ws_.region_size_[a] += ws_.region_size_[b];
    ++result_->joined_occluded;
    joined = true;
  }
  if (joined) {
    for (int r = 0; r < regions_; ++r) ws_.remap_[r] = FindRoot(r);
  }
}

// One more pixel i (of root `root`, -1 for none) along a row (step 1) or column (step
// width) with its state `line`: every run of pixels between two regions' pixels that is
// nearer than both by kOccluderInFront (or has no depth, but is at least half nearer
// pixels) is a bridge between the two. Bridge has taken a pixel of the line's last piece
// already.
void SegmentRun::BridgeStep(BridgeLine& line, int i, int root, int step) {
  const Point3f& p = cloud_[i];
  if (line.last >= 0) {
    // A pixel in front of the last piece is part of the gap (the occluder, even when it is
    // a region itself); anything else ends the gap.
    const bool finite = IsFinite(p);
    if (!finite || p.z() < cloud_[line.last].z() - kOccluderInFront) {
      if (++line.gap > kOccluderMaxGapPx) line.last = -1;
      if (finite) {
        ++line.gap_finite;
        line.gap_far = std::max(line.gap_far, p.z());
      }
      return;
    }
    if (root >= 0 && line.gap > 0 && 2 * line.gap_finite >= line.gap &&
        line.gap_far < p.z() - kOccluderInFront &&
        (cloud_[line.last] - p).squaredNorm() <= kOccluderMaxGap * kOccluderMaxGap) {
      const bool agrees = ContinuesSurface(line.last, i, step);
      result_->merge_overflow = !AddBridge(line.last_root, root, agrees) || result_->merge_overflow;
    }
  }
  line = root >= 0 ? BridgeLine{i, root} : BridgeLine{};
}

// Pixel `step` * kOccluderInwardPx (or fewer) back from i into its own region along the line
// (i itself when none has a normal).
int SegmentRun::Inward(int i, int step) const {
  const std::int32_t* labels = ws_.labels_.data();
  const Point3f* normals = input_.normals->normals;
  const int root = ws_.remap_[labels[i]];
  const int pixels = width_ * height_;
  for (int s = kOccluderInwardPx; s >= 1; --s) {
    const int o = i + s * step;
    if (o < 0 || o >= pixels || (std::abs(step) == 1 && o / width_ != i / width_)) continue;
    if (labels[o] < 0 || ws_.remap_[labels[o]] != root || std::isnan(normals[o].x())) continue;
    return o;
  }
  return i;
}

// Whether pixels a (before the gap) and b (after it, `step` along the line) lie on one
// surface continued behind the occluder: their normals (taken a little inside each piece)
// bend by at most 60 degrees, and each end lies where a circular arc through both with
// those normals puts it (a plane when the normals agree), within a tolerance growing with
// the gap. Two faces at different depths, or meeting in a valley, are not one.
bool SegmentRun::ContinuesSurface(int a, int b, int step) const {
  const Point3f* normals = input_.normals->normals;
  const int ia = Inward(a, -step), ib = Inward(b, step);
  const Eigen::Vector3f na = normals[ia], nb = normals[ib];
  if (std::isnan(na.x()) || std::isnan(nb.x())) return false;
  const float cos_bend = na.dot(nb);
  if (cos_bend < kOccluderCosMaxBend) return false;
  const Eigen::Vector3f d = cloud_[ib] - cloud_[ia];
  const float c = d.norm();
  // On a convex arc of chord c whose normals bend by theta, each end lies c sin(theta / 2)
  // behind the other's tangent plane.
  const float sin_half = std::sqrt(std::max(0.0f, 0.5f * (1.0f - cos_bend)));
  const float tol = kOccluderTolerance + kOccluderToleranceSlope * c;
  return std::abs(na.dot(d) + c * sin_half) <= tol && std::abs(-nb.dot(d) + c * sin_half) <= tol;
}

// One more bridged line between roots a and b (agreeing or not); false when the pair table
// has no slot for it.
bool SegmentRun::AddBridge(int a, int b, bool agrees) {
  if (a > b) std::swap(a, b);
  const std::uint64_t key = (static_cast<std::uint64_t>(a) << 32) | static_cast<std::uint32_t>(b);
  const std::uint64_t hash = key * kFibonacciMultiplier;
  int slot = static_cast<int>(hash >> kPairHashShift) & (kPairSlots - 1);
  for (int probe = 0; probe < kMaxPairProbes; ++probe) {
    if (ws_.pair_keys_[slot] == kEmptyPair) {
      if (ws_.pair_fill_ >= kPairLoadLimit) return false;
      ws_.pair_used_[ws_.pair_fill_++] = slot;
      ws_.pair_keys_[slot] = key;
      ws_.pair_counts_[slot] = 0;
      ws_.pair_support_[slot] = 0;
    }
    if (ws_.pair_keys_[slot] == key) {
      ++ws_.pair_counts_[slot];
      ws_.pair_support_[slot] += agrees;
      return true;
    }
    slot = (slot + 1) & (kPairSlots - 1);
  }
  return false;
}

// ---- 2d: region filter ----

// Keeps large-enough, not-too-large regions grown from above, the biggest first, up to
// max_objects. A region that reaches the workspace's ceiling goes on above it: a wall or a
// person, not an object standing on the table. A region whose centroid, projected on the
// plane, is not inside the support's footprint stands on nothing there: the foot of a
// wall lies on the footprint's boundary.
int SegmentRun::FilterRegions() {
  const int min_px = options_.min_region_pixels;
  for (int r = 0; r < regions_; ++r) {
    if (ws_.remap_[r] == r && ws_.region_size_[r] < min_px) ++result_->dropped_small;
  }
  SumRegions();
  int kept = 0;
  for (int r = 0; r < regions_; ++r) {
    if (ws_.remap_[r] != r || ws_.region_size_[r] < min_px || !ws_.region_high_[r]) continue;
    if (ws_.region_size_[r] > options_.max_region_pixels) {
      ++result_->dropped_large;
      continue;
    }
    if (ws_.ceiling_pixels_[r] >= kCeilingPixels || !OverSupport(r)) {
      ++result_->dropped_tall;
      continue;
    }
    ws_.kept_regions_[kept++] = r;
  }
  std::sort(ws_.kept_regions_.begin(), ws_.kept_regions_.begin() + kept, [&](int a, int b) {
    return ws_.region_size_[a] > ws_.region_size_[b] ||
           (ws_.region_size_[a] == ws_.region_size_[b] && a < b);
  });
  if (kept > ws_.max_objects_) {
    result_->dropped_over_cap = kept - ws_.max_objects_;
    kept = ws_.max_objects_;
  }
  for (int r = 0; r < regions_; ++r) ws_.object_of_region_[r] = kNoObject;
  for (int k = 0; k < kept; ++k) ws_.object_of_region_[ws_.kept_regions_[k]] = k;
  return kept;
}

// Per root region, the sum of its points and its pixels within kCeilingBand of the
// ceiling (given the plane; otherwise both stay 0).
void SegmentRun::SumRegions() {
  for (int r = 0; r < regions_; ++r) {
    ws_.ceiling_pixels_[r] = 0;
    ws_.region_sum_[r] = Eigen::Vector3f::Zero();
  }
  if (input_.plane == nullptr) return;
  const Eigen::Vector3f nf = input_.plane->n.cast<float>();
  const float top = input_.ceiling > 0.0 ? static_cast<float>(input_.ceiling - kCeilingBand) -
                                               static_cast<float>(input_.plane->d)
                                         : std::numeric_limits<float>::infinity();
  const std::int32_t* labels = ws_.labels_.data();
  const int n = ws_.candidate_count_;
  const std::int32_t* candidates = ws_.candidates_.data();
  for (int k = 0; k < n; ++k) {
    const int i = candidates[k];
    if (labels[i] < 0) continue;
    const int r = ws_.remap_[labels[i]];
    if (nf.dot(cloud_[i]) > top) ++ws_.ceiling_pixels_[r];
    ws_.region_sum_[r] += cloud_[i];
  }
}

// Whether root r's centroid lies kFootInside inside the support's footprint (or there is
// no footprint to test).
bool SegmentRun::OverSupport(int r) const {
  const PlaneResult* support = input_.support;
  if (support == nullptr || support->footprint_size < kMinPolygonVertices) return true;
  const double pixels = std::max(1, ws_.region_size_[r]);
  const Eigen::Vector3d c = ws_.region_sum_[r].cast<double>() / pixels;
  const Eigen::Vector2d q(support->e1.dot(c), support->e2.dot(c));
  // At least kFootInside inside: the hull shrunk by that margin; or over the plane out of
  // view (step 1).
  const Plane& plane = support->plane;
  return InsideConvexPolygon(support->footprint.data(), support->footprint_size, q, -kFootInside) ||
         (input_.candidates != nullptr &&
          input_.candidates->Unobserved(*input_.cloud, c - (plane.n.dot(c) + plane.d) * plane.n));
}

// ---- 2e: output ----

// The label image (object index or kNoObject), every object's pixels in raster order and
// its pixel bounds.
void SegmentRun::WriteObjects(int kept) {
  const int width = width_, height = height_;
  for (int k = 0; k < kept; ++k) {
    ws_.objects_[k] = ObjectSpan{};
    ws_.objects_[k].bbox_px = {width, height, -1, -1};
  }
  std::int32_t* labels = ws_.labels_.data();
  const int n = ws_.candidate_count_;
  const std::int32_t* candidates = ws_.candidates_.data();
  for (int c = 0; c < n; ++c) {
    const int i = candidates[c];
    if (labels[i] < 0) {
      labels[i] = kNoObject;
      continue;
    }
    const int obj = ws_.object_of_region_[ws_.remap_[labels[i]]];
    labels[i] = obj;
    if (obj >= 0) ++ws_.objects_[obj].count;
  }
  int offset = 0;
  for (int k = 0; k < kept; ++k) {
    ws_.objects_[k].offset = offset;
    offset += ws_.objects_[k].count;
    ws_.objects_[k].count = 0;
  }
  for (int c = 0; c < n; ++c) {
    const int i = candidates[c];
    const int obj = labels[i];
    if (obj < 0) continue;
    ObjectSpan& o = ws_.objects_[obj];
    ws_.pixel_indices_[o.offset + o.count++] = i;
    const int u = i % width, v = i / width;
    o.bbox_px[0] = std::min(o.bbox_px[0], u);
    o.bbox_px[1] = std::min(o.bbox_px[1], v);
    o.bbox_px[2] = std::max(o.bbox_px[2], u);
    o.bbox_px[3] = std::max(o.bbox_px[3], v);
  }
  result_->labels = ws_.labels_.data();
  result_->pixel_indices = ws_.pixel_indices_.data();
  result_->objects = ws_.objects_.data();
  result_->object_count = kept;
}

namespace {

Status CheckSegmentInput(const SegmentInput& input, int max_pixels) {
  if (input.cloud == nullptr || input.candidates == nullptr || input.normals == nullptr) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "segment: cloud, candidates and normals are required");
  }
  const OrganizedCloud& cloud = *input.cloud;
  const int W = cloud.width();
  const int H = cloud.height();
  if (!cloud.organized()) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "segmentation needs an organized cloud (got %dx%d)", W, H);
  }
  if (W * H > max_pixels) {
    return Status::Error(StatusCode::kCapacityExceeded,
                         "segment: frame %dx%d exceeds the workspace's %d pixels", W, H,
                         max_pixels);
  }
  if (input.candidates->width() != W || input.candidates->height() != H ||
      input.normals->normals == nullptr || input.normals->width != W ||
      input.normals->height != H) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "segment: candidates and normals are not of this %dx%d frame", W, H);
  }
  return Status::Ok();
}

}  // namespace

Status RunSegment(const SegmentOptions& options, const SegmentInput& input, SegmentWorkspace& ws,
                  SegmentResult* result) {
  *result = SegmentResult{};
  result->status = CheckSegmentInput(input, ws.max_pixels_);
  if (!result->status.ok()) return result->status;
  // The labels of the last run's candidates back to -1, then this run's candidates listed
  // in raster order (the mask read eight pixels at a time).
  {
    std::int32_t* labels = ws.labels_.data();
    std::int32_t* list = ws.candidates_.data();
    for (int k = 0; k < ws.candidate_count_; ++k) labels[list[k]] = kNoObject;
    const std::uint8_t* m = input.candidates->data();
    const int pixels = input.cloud->width() * input.cloud->height();
    int n = 0, i = 0;
    for (; i + 8 <= pixels; i += 8) {
      std::uint64_t word;
      std::memcpy(&word, m + i, sizeof(word));
      if (word == 0) continue;
      for (int k = 0; k < 8; ++k) {
        if (m[i + k] != 0) list[n++] = i + k;
      }
    }
    for (; i < pixels; ++i) {
      if (m[i] != 0) list[n++] = i;
    }
    ws.candidate_count_ = n;
  }
  SegmentRun run(options, input, ws, result);
  const int regions = run.FloodFill();  // 2a
  run.MergeBorders();                   // 2b
  if (input.plane != nullptr) {
    ContainedPartMerge(options, input, regions, ws, result).Run();  // 2c1-2c4
  }
  run.JoinAcrossOccluders();             // 2c5
  const int kept = run.FilterRegions();  // 2d
  run.WriteObjects(kept);                // 2e
  result->status = Status::Ok();
  return result->status;
}

}  // namespace sqgrasp
