// The region pass after segmentation (regions.hpp): splits objects that hold one object
// standing on or beside another, and joins the pieces of an object that another lying or
// standing on it cuts apart.
#include "sqgrasp/perception/regions.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "chroma.hpp"
#include "sqgrasp/core/geometry2d.hpp"

namespace sqgrasp {
namespace {

constexpr double kBin = 0.004;  // height bin, m
constexpr float kInvBin = static_cast<float>(1.0 / kBin);
constexpr double kValleyShare = 0.2;   // the valley between two tops, of the smaller peak
constexpr double kSideTiltDeg = 20.0;  // a side pixel's normal within this of horizontal
constexpr double kSideTurnDeg = 25.0;  // and of the footprint edge's normal beside it
constexpr int kMaxSplitsLimit = 8;     // max_splits' upper bound (sizes the piece table)
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr double kJoinMinBase = 0.015;  // step 4: an upper object's bottom above the plane, m
constexpr int kJoinBorderPx = 10;       // its outline pixels next to a piece
constexpr int kJoinReachPx = 6;         // how far from its outline a piece is looked for
constexpr float kJoinGap = 0.05f;       // the two points at most this far apart across, m
constexpr std::uint8_t kChromaUnknown = 0, kChromaNo = 1, kChromaYes = 2;  // has_chroma_

double DegToRad(double deg) { return deg * 3.14159265358979323846 / 180.0; }

}  // namespace

Status RegionOptions::Validate() const {
  if (!(min_step > 0.0 && min_step <= 0.5)) {
    return Status::Error(StatusCode::kInvalidArgument, "regions.min_step must be in (0, 0.5] m");
  }
  if (!(top_angle_deg > 0.0 && top_angle_deg < 90.0)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "regions.top_angle_deg must be in (0, 90) deg");
  }
  if (min_top_pixels < 1 || min_object_pixels < 1) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "regions: need min_top_pixels >= 1 and min_object_pixels >= 1");
  }
  if (!(min_top_width >= 0.0 && min_top_width <= 1.0) || !(margin >= 0.0 && margin <= 0.1)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "regions: need min_top_width in [0, 1] m and margin in [0, 0.1] m");
  }
  if (!(outside_share >= 0.0 && outside_share <= 1.0)) {
    return Status::Error(StatusCode::kInvalidArgument, "regions.outside_share must be in [0, 1]");
  }
  if (!(join_tolerance > 0.0 && join_tolerance <= 0.1) ||
      !(join_cover >= 0.0 && join_cover <= 1.0) || !(join_colour >= 0.0 && join_colour <= 1.0)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "regions: need join_tolerance in (0, 0.1] m, join_cover and join_colour "
                         "in [0, 1]");
  }
  if (max_splits < 0 || max_splits > kMaxSplitsLimit) {
    return Status::Error(StatusCode::kInvalidArgument, "regions.max_splits must be in [0, %d]",
                         kMaxSplitsLimit);
  }
  return Status::Ok();
}

RegionWorkspace::RegionWorkspace(int max_width, int max_height, int max_objects)
    : max_pixels_(max_width * max_height),
      max_objects_(max_objects),
      labels_(static_cast<std::size_t>(max_width) * max_height, -1),
      pixel_indices_(static_cast<std::size_t>(max_width) * max_height),
      scratch_(static_cast<std::size_t>(max_width) * max_height),
      side_(static_cast<std::size_t>(max_width) * max_height, 0),
      height_(static_cast<std::size_t>(max_width) * max_height, kNaN),
      up_(static_cast<std::size_t>(max_width) * max_height, 0),
      pieces_(static_cast<std::size_t>(max_objects) * (kMaxSplitsLimit + 1)),
      objects_(static_cast<std::size_t>(max_objects)),
      written_(static_cast<std::size_t>(max_width) * max_height),
      samples_(kHullSamples),
      extremes_(2 * kHullBins + 2),
      hull_(2 * (2 * kHullBins + 3)),
      low_(pieces_.size()),
      high_(pieces_.size()),
      parent_(pieces_.size()),
      border_(pieces_.size()),
      order_(pieces_.size()),
      group_size_(pieces_.size()),
      same_(pieces_.size()),
      tried_(pieces_.size()),
      has_chroma_(pieces_.size()),
      chroma_(pieces_.size()),
      piece_of_(static_cast<std::size_t>(max_width) * max_height, -1) {}

// One run over a frame's objects (regions.hpp, steps 1-3).
class RegionPass {
 public:
  RegionPass(const RegionOptions& o, const RegionInput& in, RegionWorkspace& ws)
      : o_(o),
        cloud_(*in.cloud),
        normals_(in.normals->normals),
        ws_(ws),
        cos_top_(static_cast<float>(std::cos(DegToRad(o.top_angle_deg)))),
        sin_side_tilt_(static_cast<float>(std::sin(DegToRad(kSideTiltDeg)))),
        cos_side_turn_(std::cos(DegToRad(kSideTurnDeg))) {
    n_ = in.plane->n.cast<float>();
    d_ = static_cast<float>(in.plane->d);
    // Any orthonormal pair spanning the plane.
    const Eigen::Vector3d n = in.plane->n.normalized();
    const Eigen::Vector3d a =
        std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    e1_ = n.cross(a).normalized();
    e2_ = n.cross(e1_);
  }

  // Splits pixels[0, n) (raster order, in ws_.pixel_indices_) when they hold two objects:
  // the lower object's pixels stay first (lower_count), the upper object's follow.
  bool Split(std::int32_t* pixels, int n, int* lower_count) {
    if (!Tops(pixels, n)) return false;
    // The upper object's footprint: its points above the lower top (its top and sides).
    int core = 0;
    for (int j = 0; j < n; ++j) core += IsAbove(pixels[j]);
    int m = 0;
    const int stride_u = std::max(1, core / RegionWorkspace::kHullSamples + 1);
    int seen = 0;
    for (int j = 0; j < n; ++j) {
      const int i = pixels[j];
      if (!IsAbove(i)) continue;
      if (seen++ % stride_u == 0 && m < RegionWorkspace::kHullSamples) {
        ws_.samples_[m++] = Project(i);
      }
    }
    upper_hull_ = Hull(m, ws_.hull_.data());
    if (upper_hull_ < 3) return false;
    const Eigen::Vector2d* uh = ws_.hull_.data();
    // The lower top beside the upper, and no strip.
    int outside = 0;
    m = 0;
    const int stride_l = std::max(1, lower_count_ / RegionWorkspace::kHullSamples + 1);
    seen = 0;
    for (int j = 0; j < n; ++j) {
      const int i = pixels[j];
      if (!IsLower(i)) continue;
      const Eigen::Vector2d q = Project(i);
      if (!InsideConvexPolygon(uh, upper_hull_, q, o_.margin)) ++outside;
      if (seen++ % stride_l == 0 && m < RegionWorkspace::kHullSamples) ws_.samples_[m++] = q;
    }
    if (outside < o_.outside_share * lower_count_) return false;
    Eigen::Vector2d* lh = ws_.hull_.data() + (2 * RegionWorkspace::kHullBins + 3);
    const int lower_hull = Hull(m, lh);
    if (lower_hull < 3 || MinAreaRectangle(lh, lower_hull).width < o_.min_top_width) return false;
    // The split: above the lower top and, below it, the sides that continue the upper
    // object's faces: along its footprint's edge, facing out of it (a vertical face down
    // to the support when it stands beside the lower object). The lower object's sides
    // under an overhang lie farther inside; those that the edge crosses (the upper object
    // turned on the lower one) face another way; its top's rim faces up.
    int upper = 0;
    for (int j = 0; j < n; ++j) {
      const int i = pixels[j];
      bool is_upper = IsAbove(i);
      if (!is_upper && std::isfinite(ws_.height_[i]) && !IsLower(i)) {
        is_upper = ContinuesSide(uh, i);
      }
      ws_.side_[i] = is_upper ? 1 : 0;
      upper += is_upper;
    }
    if (upper < o_.min_object_pixels || n - upper < o_.min_object_pixels) return false;
    // Stable partition: lower first, then upper, each in raster order.
    int lower = 0, k = 0;
    for (int j = 0; j < n; ++j) {
      const int i = pixels[j];
      if (ws_.side_[i]) {
        ws_.scratch_[k++] = i;
      } else {
        pixels[lower++] = i;
      }
    }
    std::copy(ws_.scratch_.begin(), ws_.scratch_.begin() + k, pixels + lower);
    *lower_count = lower;
    return true;
  }

  // Step 4 over pieces[0, count) (spans into `work`): joins the pieces of an object under
  // another in the union-find ws_.parent_ (initialised here). Returns the joins made.
  // `labels`: the piece of every pixel (-1 none) when the pieces are the segmentation's
  // objects (no split), else null: ws_.piece_of_ is filled for the run and reset after.
  int JoinUnder(const std::int32_t* work, const ObjectSpan* pieces, int count, int W, int H,
                const std::int32_t* labels) {
    std::int32_t* parent = ws_.parent_.data();
    const std::int32_t* piece_of = labels != nullptr ? labels : ws_.piece_of_.data();
    for (int k = 0; k < count; ++k) {
      parent[k] = k;
      LowHigh(work + pieces[k].offset, pieces[k].count, &ws_.low_[k], &ws_.high_[k]);
      ws_.has_chroma_[k] = kChromaUnknown;  // computed when first needed (JoinGroup)
      if (labels != nullptr) continue;
      for (int j = 0; j < pieces[k].count; ++j) ws_.piece_of_[work[pieces[k].offset + j]] = k;
    }
    const float tol = static_cast<float>(o_.join_tolerance);
    int joins = 0;
    for (int c = 0; c < count; ++c) {
      if (ws_.low_[c] < kJoinMinBase || pieces[c].count < o_.min_object_pixels) continue;
      int candidates = 0;
      for (int k = 0; k < count; ++k) {
        ws_.border_[k] = 0;
        candidates += IsBelow(k, c, tol);
      }
      if (candidates < 2) continue;
      // The pieces that C's outline touches in the image at their top (within kJoinReachPx,
      // the points within kJoinGap).
      const std::int32_t* cp = work + pieces[c].offset;
      for (int j = 0; j < pieces[c].count; ++j) {
        const int i = cp[j];
        const int u = i % W, v = i / W;
        const bool inner = u > 0 && u + 1 < W && v > 0 && v + 1 < H && piece_of[i - 1] == c &&
                           piece_of[i + 1] == c && piece_of[i - W] == c && piece_of[i + W] == c;
        if (inner) continue;
        const Point3f& p = cloud_[static_cast<std::size_t>(i)];
        if (!IsFinite(p)) continue;
        static constexpr int kDu[4] = {1, -1, 0, 0}, kDv[4] = {0, 0, 1, -1};
        for (int dir = 0; dir < 4; ++dir) {
          for (int r = 1; r <= kJoinReachPx; ++r) {
            const int uu = u + r * kDu[dir], vv = v + r * kDv[dir];
            if (uu < 0 || uu >= W || vv < 0 || vv >= H) break;
            const int q = vv * W + uu;
            const int l = piece_of[q];
            if (l == c) break;
            if (l < 0) continue;
            const Point3f& pq = cloud_[static_cast<std::size_t>(q)];
            if (IsBelow(l, c, tol) && IsFinite(pq)) {
              const float hq = n_.dot(pq) + d_;
              const Eigen::Vector3f d = pq - p;
              if (hq >= ws_.high_[l] - tol && (d - n_.dot(d) * n_).norm() <= kJoinGap) {
                ++ws_.border_[l];
              }
            }
            break;
          }
        }
      }
      // The members: a piece C touches (the largest first) and the pieces touching C whose
      // tops agree with its top; the first such group of two or more that covers C.
      for (int k = 0; k < count; ++k) ws_.tried_[k] = 0;
      for (;;) {
        int ref = -1;
        for (int k = 0; k < count; ++k) {
          if (ws_.tried_[k] || ws_.border_[k] < kJoinBorderPx || !IsBelow(k, c, tol)) continue;
          if (ref < 0 || pieces[k].count > pieces[ref].count) ref = k;
        }
        if (ref < 0) break;
        ws_.tried_[ref] = 1;
        if (JoinGroup(work, pieces, count, c, ref, tol, &joins)) break;
      }
    }
    for (int k = 0; k < count && labels == nullptr; ++k) {
      for (int j = 0; j < pieces[k].count; ++j) ws_.piece_of_[work[pieces[k].offset + j]] = -1;
    }
    return joins;
  }

  // Step 4 for the upper object c and the reference piece ref: joins the group when it has
  // two or more members and their footprints' hull covers join_cover of c's.
  bool JoinGroup(const std::int32_t* work, const ObjectSpan* pieces, int count, int c, int ref,
                 float tol, int* joins) {
    std::int32_t* parent = ws_.parent_.data();
    const std::int32_t* cp = work + pieces[c].offset;
    for (int k = 0; k < count; ++k) {
      // Colours agree, or either piece has none (depth alone decides).
      ws_.same_[k] = 1;
      if (k == ref || o_.join_colour <= 0.0 || ws_.border_[k] < kJoinBorderPx ||
          !IsBelow(k, c, tol)) {
        continue;
      }
      if (HasChroma(work, pieces, k) && HasChroma(work, pieces, ref)) {
        ws_.same_[k] = (ws_.chroma_[k] - ws_.chroma_[ref]).norm() <= o_.join_colour;
      }
    }
    int members = 0, total = 0;
    for (int k = 0; k < count; ++k) {
      const bool m = IsMember(k, c, ref, tol);
      members += m;
      total += m ? pieces[k].count : 0;
    }
    if (members < 2) return false;
    // Their footprints' hull covers C's footprint.
    int m = 0;
    const int stride = std::max(1, total / RegionWorkspace::kHullSamples + 1);
    int seen = 0;
    for (int k = 0; k < count; ++k) {
      if (!IsMember(k, c, ref, tol)) continue;
      for (int j = 0; j < pieces[k].count; ++j) {
        const int i = work[pieces[k].offset + j];
        if (!IsFinite(cloud_[static_cast<std::size_t>(i)])) continue;
        if (seen++ % stride == 0 && m < RegionWorkspace::kHullSamples) {
          ws_.samples_[m++] = Project(i);
        }
      }
    }
    const int h = Hull(m, ws_.hull_.data());
    if (h < 3) return false;
    int in = 0, sampled = 0;
    const int cstride = std::max(1, pieces[c].count / RegionWorkspace::kHullSamples + 1);
    for (int j = 0; j < pieces[c].count; j += cstride) {
      const int i = cp[j];
      if (!IsFinite(cloud_[static_cast<std::size_t>(i)])) continue;
      ++sampled;
      in += InsideConvexPolygon(ws_.hull_.data(), h, Project(i), o_.margin);
    }
    if (sampled == 0 || in < o_.join_cover * sampled) return false;
    for (int k = 0; k < count; ++k) {
      if (k == ref || !IsMember(k, c, ref, tol)) continue;
      const int a = Find(k), b = Find(ref);
      if (a == b) continue;
      parent[std::max(a, b)] = std::min(a, b);
      ++*joins;
    }
    return true;
  }

  int Find(int k) const {
    std::int32_t* parent = ws_.parent_.data();
    while (parent[k] != k) {
      parent[k] = parent[parent[k]];
      k = parent[k];
    }
    return k;
  }

 private:
  // Step 4: piece k's top is above the table and C does not reach below it.
  bool IsBelow(int k, int c, float tol) const {
    return k != c && ws_.high_[k] >= kJoinMinBase && ws_.high_[k] <= ws_.low_[c] + tol;
  }
  bool IsMember(int k, int c, int ref, float tol) const {
    return ws_.border_[k] >= kJoinBorderPx && IsBelow(k, c, tol) &&
           std::abs(ws_.high_[k] - ws_.high_[ref]) <= tol && ws_.same_[k];
  }
  // Piece k's mean chromaticity into ws_.chroma_[k], once per run; false when it has none.
  bool HasChroma(const std::int32_t* work, const ObjectSpan* pieces, int k) {
    if (ws_.has_chroma_[k] == kChromaUnknown) {
      ws_.has_chroma_[k] = MeanChroma(work + pieces[k].offset, pieces[k].count, &ws_.chroma_[k])
                               ? kChromaYes
                               : kChromaNo;
    }
    return ws_.has_chroma_[k] == kChromaYes;
  }
  // The mean chromaticity of the pixels of pixels[0, n) (chroma.hpp).
  bool MeanChroma(const std::int32_t* pixels, int n, Eigen::Vector2f* chroma) const {
    return MeanChromaOf(
        cloud_, n, [pixels](int j) { return pixels[j]; }, chroma);
  }

  // The 5th and 95th percentiles of the heights above the plane of pixels[0, n), binned.
  void LowHigh(const std::int32_t* pixels, int n, float* low, float* high) {
    std::array<int, RegionWorkspace::kBins>& hist = ws_.histogram_;
    hist.fill(0);
    int finite = 0;
    for (int j = 0; j < n; ++j) {
      const Point3f& p = cloud_[static_cast<std::size_t>(pixels[j])];
      if (!IsFinite(p)) continue;
      const int b = static_cast<int>((n_.dot(p) + d_) * kInvBin);
      ++hist[std::clamp(b, 0, RegionWorkspace::kBins - 1)];
      ++finite;
    }
    *low = 0.0f;
    *high = 0.0f;
    if (finite == 0) return;
    const int lo_rank = finite / 20, hi_rank = finite - 1 - finite / 20;
    int sum = 0;
    bool have_low = false;
    for (int b = 0; b < RegionWorkspace::kBins; ++b) {
      sum += hist[b];
      const float centre = static_cast<float>((b + 0.5) * kBin);
      if (!have_low && sum > lo_rank) {
        *low = centre;
        have_low = true;
      }
      if (sum > hi_rank) {
        *high = centre;
        return;
      }
    }
  }

  // Step 1: heights and up-facing pixels, the two tops (upper_h_, lower_h_).
  bool Tops(const std::int32_t* pixels, int n) {
    std::array<int, RegionWorkspace::kBins>& hist = ws_.histogram_;
    hist.fill(0);
    for (int j = 0; j < n; ++j) {
      const int i = pixels[j];
      const Point3f& p = cloud_[static_cast<std::size_t>(i)];
      ws_.up_[i] = 0;
      if (!IsFinite(p)) {
        ws_.height_[i] = kNaN;
        continue;
      }
      const float h = n_.dot(p) + d_;
      ws_.height_[i] = h;
      const Point3f& nm = normals_[i];
      if (!std::isfinite(nm.x())) continue;
      const float c = std::abs(n_.dot(nm));
      if (c < cos_top_) continue;
      ws_.up_[i] = 1;
      const int b = static_cast<int>(h / kBin);
      if (b >= 0 && b < RegionWorkspace::kBins) ++hist[b];
    }
    std::array<int, RegionWorkspace::kBins>& s = ws_.smoothed_;
    for (int b = 0; b < RegionWorkspace::kBins; ++b) {
      s[b] =
          hist[b] + (b > 0 ? hist[b - 1] : 0) + (b + 1 < RegionWorkspace::kBins ? hist[b + 1] : 0);
    }
    int bu = RegionWorkspace::kBins - 1;
    while (bu >= 0 && s[bu] < o_.min_top_pixels) --bu;
    if (bu < 0) return false;
    while (bu > 0 && s[bu - 1] > s[bu]) --bu;
    const int step_bins = static_cast<int>(std::ceil(o_.min_step / kBin));
    int bl = -1;
    const int lowest = std::max(0, step_bins);
    for (int b = bu - step_bins; b >= lowest; --b) {
      if (bl < 0 || s[b] > s[bl]) bl = b;
    }
    if (bl < 0 || s[bl] < o_.min_top_pixels) return false;
    int valley = s[bu];
    for (int b = bl + 1; b < bu; ++b) valley = std::min(valley, s[b]);
    if (valley > kValleyShare * std::min(s[bu], s[bl])) return false;
    upper_h_ = MeanHeight(pixels, n, bu);
    lower_h_ = MeanHeight(pixels, n, bl);
    tolerance_ = static_cast<float>(0.5 * o_.min_step);
    upper_count_ = 0;
    lower_count_ = 0;
    for (int j = 0; j < n; ++j) {
      upper_count_ += IsUpper(pixels[j]);
      lower_count_ += IsLower(pixels[j]);
    }
    return upper_count_ >= o_.min_top_pixels && lower_count_ >= o_.min_top_pixels;
  }

  // The mean height of the up-facing pixels in bins [b - 1, b + 1].
  float MeanHeight(const std::int32_t* pixels, int n, int b) const {
    const float lo = static_cast<float>((b - 1) * kBin), hi = static_cast<float>((b + 2) * kBin);
    double sum = 0.0;
    int count = 0;
    for (int j = 0; j < n; ++j) {
      const int i = pixels[j];
      if (!ws_.up_[i] || ws_.height_[i] < lo || ws_.height_[i] >= hi) continue;
      sum += ws_.height_[i];
      ++count;
    }
    return count > 0 ? static_cast<float>(sum / count) : 0.5f * (lo + hi);
  }

  bool IsUpper(int i) const {
    return ws_.up_[i] && std::abs(ws_.height_[i] - upper_h_) <= tolerance_;
  }
  bool IsAbove(int i) const { return ws_.height_[i] > lower_h_ + tolerance_; }
  bool IsLower(int i) const {
    return ws_.up_[i] && std::abs(ws_.height_[i] - lower_h_) <= tolerance_;
  }
  // Pixel i projects within margin of the upper footprint's edge (hull uh, counter-
  // clockwise) and its normal is near horizontal and near the outward normal of the
  // nearest edge.
  bool ContinuesSide(const Eigen::Vector2d* uh, int i) const {
    const Point3f& nm = normals_[i];
    if (!std::isfinite(nm.x()) || std::abs(n_.dot(nm)) > sin_side_tilt_) return false;
    const Eigen::Vector2d q = Project(i);
    if (!InsideConvexPolygon(uh, upper_hull_, q, o_.margin) ||
        InsideConvexPolygon(uh, upper_hull_, q, -o_.margin)) {
      return false;
    }
    double best = std::numeric_limits<double>::infinity();
    Eigen::Vector2d out = Eigen::Vector2d::Zero();
    for (int a = 0; a < upper_hull_; ++a) {
      const Eigen::Vector2d& p0 = uh[a];
      const Eigen::Vector2d& p1 = uh[(a + 1) % upper_hull_];
      const Eigen::Vector2d e = p1 - p0;
      const double len2 = e.squaredNorm();
      if (len2 <= 0.0) continue;
      const double t = std::clamp((q - p0).dot(e) / len2, 0.0, 1.0);
      const double d2 = (p0 + t * e - q).squaredNorm();
      if (d2 < best) {
        best = d2;
        out = Eigen::Vector2d(e.y(), -e.x());  // outward for a counter-clockwise hull
      }
    }
    const Eigen::Vector3d n = nm.cast<double>();
    const Eigen::Vector2d h(e1_.dot(n), e2_.dot(n));
    const double norms = h.norm() * out.norm();
    return norms > 0.0 && std::abs(h.dot(out)) >= cos_side_turn_ * norms;
  }
  Eigen::Vector2d Project(int i) const {
    const Point3f& p = cloud_[static_cast<std::size_t>(i)];
    const Eigen::Vector3d v = p.cast<double>();
    return Eigen::Vector2d(e1_.dot(v), e2_.dot(v));
  }
  // The convex hull of samples_[0, m), thinned to column extremes, into `hull`.
  int Hull(int m, Eigen::Vector2d* hull) {
    if (m < 3) return 0;
    const int e =
        ColumnExtremes2d(ws_.samples_.data(), m, RegionWorkspace::kHullBins, ws_.extremes_.data());
    return ConvexHull2d(ws_.extremes_.data(), e, hull);
  }

  const RegionOptions& o_;
  const OrganizedCloud& cloud_;
  const Point3f* normals_;
  RegionWorkspace& ws_;
  const float cos_top_;
  const float sin_side_tilt_;  // |n . up| of a side pixel at most this
  const double cos_side_turn_;
  Eigen::Vector3f n_;
  float d_{0.0f};
  Eigen::Vector3d e1_, e2_;
  float upper_h_{0.0f}, lower_h_{0.0f}, tolerance_{0.0f};
  int upper_count_{0}, lower_count_{0};
  int upper_hull_{0};
};

Status RunRegions(const RegionOptions& options, const RegionInput& input,
                  RegionWorkspace& workspace, SegmentResult* segment, RegionResult* result) {
  *result = RegionResult{};
  auto fail = [&](Status s) {
    result->status = s;
    return s;
  };
  if (segment == nullptr || input.cloud == nullptr || input.normals == nullptr ||
      input.plane == nullptr) {
    return fail(Status::Error(StatusCode::kInvalidArgument,
                              "regions: null segmentation, cloud, normals or plane"));
  }
  if (!options.enabled || segment->object_count == 0 || options.max_splits == 0) {
    return fail(Status::Ok());
  }
  const OrganizedCloud& cloud = *input.cloud;
  const int W = cloud.width(), H = cloud.height();
  if (!cloud.organized() || input.normals->normals == nullptr || input.normals->width != W ||
      input.normals->height != H) {
    return fail(Status::Error(StatusCode::kInvalidArgument,
                              "regions: needs an organized cloud and its normals"));
  }
  if (W * H > workspace.max_pixels_ || segment->object_count > workspace.max_objects_) {
    return fail(Status::Error(StatusCode::kCapacityExceeded,
                              "regions: frame %dx%d or %d objects exceed the workspace", W, H,
                              segment->object_count));
  }
  RegionPass pass(options, input, workspace);
  // Pieces: spans into workspace.pixel_indices_ (their pixels copied there); first the
  // segmentation's objects, then the upper halves of splits.
  std::int32_t* work = workspace.pixel_indices_.data();
  ObjectSpan* pieces = workspace.pieces_.data();
  const int max_pieces = static_cast<int>(workspace.pieces_.size());
  int piece_count = 0, used = 0;
  for (int k = 0; k < segment->object_count; ++k) {
    const ObjectSpan& span = segment->objects[k];
    std::copy(segment->pixel_indices + span.offset,
              segment->pixel_indices + span.offset + span.count, work + used);
    pieces[piece_count++] = ObjectSpan{used, span.count, span.bbox_px};
    used += span.count;
  }
  const int originals = piece_count;
  for (int k = 0; k < originals; ++k) {
    for (int s = 0; s < options.max_splits && piece_count < max_pieces; ++s) {
      ObjectSpan& piece = pieces[k];
      int lower = 0;
      if (!pass.Split(work + piece.offset, piece.count, &lower)) break;
      pieces[piece_count++] = ObjectSpan{piece.offset + lower, piece.count - lower, {}};
      piece.count = lower;
      ++result->splits;
    }
  }
  if (options.join && piece_count >= 3) {
    // Without a split the pieces are the segmentation's objects, in its order: its label
    // image says which pixel is in which.
    result->joins = pass.JoinUnder(work, pieces, piece_count, W, H,
                                   result->splits == 0 ? segment->labels : nullptr);
  }
  if (result->splits == 0 && result->joins == 0) return fail(Status::Ok());

  // Groups (step 4's union-find; without joins each piece is its own), by decreasing size
  // (insertion sort, stable), at most max_objects.
  std::int32_t* group = workspace.group_size_.data();
  std::int32_t* order = workspace.order_.data();
  int groups = 0;
  for (int k = 0; k < piece_count; ++k) group[k] = 0;
  for (int k = 0; k < piece_count; ++k) {
    const int r = result->joins > 0 ? pass.Find(k) : k;
    if (r == k) order[groups++] = k;
    group[r] += pieces[k].count;
  }
  for (int a = 1; a < groups; ++a) {
    const int g = order[a];
    int b = a;
    while (b > 0 && group[order[b - 1]] < group[g]) {
      order[b] = order[b - 1];
      --b;
    }
    order[b] = g;
  }
  std::vector<ObjectSpan>& out = workspace.objects_;
  const int kept = std::min(groups, workspace.max_objects_);
  result->dropped_cap = groups - kept;
  std::int32_t* labels = workspace.labels_.data();
  for (int j = 0; j < workspace.written_count_; ++j) labels[workspace.written_[j]] = -1;
  std::int32_t* written = workspace.written_.data();
  std::int32_t* scratch = workspace.scratch_.data();
  int total = 0;
  for (int k = 0; k < kept; ++k) {
    const int g = order[k];
    ObjectSpan& o = out[static_cast<std::size_t>(k)];
    o.offset = total;
    o.count = group[g];
    int u0 = W, v0 = H, u1 = -1, v1 = -1, members = 0;
    for (int q = g; q < piece_count; ++q)
      members += q == g || (result->joins > 0 && pass.Find(q) == g);
    int j = total;
    for (int q = g; q < piece_count; ++q) {
      if (q != g && (result->joins == 0 || pass.Find(q) != g)) continue;
      const ObjectSpan& p = pieces[q];
      for (int e = 0; e < p.count; ++e) {
        const int i = work[p.offset + e];
        if (members == 1) scratch[j++] = i;
        labels[i] = k;
        const int u = i % W, v = i / W;
        u0 = std::min(u0, u);
        u1 = std::max(u1, u);
        v0 = std::min(v0, v);
        v1 = std::max(v1, v);
      }
    }
    if (members > 1) {
      // Several pieces: their pixels in raster order, from the label image.
      for (int v = v0; v <= v1; ++v) {
        for (int u = u0; u <= u1; ++u) {
          if (labels[v * W + u] == k) scratch[j++] = v * W + u;
        }
      }
    }
    total = j;
    o.bbox_px = {u0, v0, u1, v1};
  }
  // The output pixels live in scratch_; written_ remembers them for the next reset.
  std::copy(scratch, scratch + total, written);
  workspace.written_count_ = total;
  segment->labels = labels;
  segment->pixel_indices = written;
  segment->objects = out.data();
  segment->object_count = kept;
  result->changed = true;
  return fail(Status::Ok());
}

}  // namespace sqgrasp
