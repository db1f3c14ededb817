// Support plane: sequential RANSAC on a deterministic subsample, ranked by facing up and
// by what stands on it, refined by least squares on the full cloud's inliers.
#include "sqgrasp/perception/plane.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "sqgrasp/core/geometry2d.hpp"
#include "sqgrasp/core/random.hpp"

namespace sqgrasp {
namespace {

// Planes within this angle are parallel (a table top and the floor under it), degrees.
constexpr double kParallelDeg = 5.0;
// Subsample points standing on a plane for it to carry objects (a few: objects are small).
constexpr int kMinObjectSamples = 3;

// Accumulates first and second moments for a least-squares plane. The second moments are
// the six distinct entries of the sum of p p^T, each summed in point order.
struct Moments {
  double sx{0.0}, sy{0.0}, sz{0.0};
  double xx{0.0}, xy{0.0}, xz{0.0}, yy{0.0}, yz{0.0}, zz{0.0};
  long count{0};

  void Add(double x, double y, double z) {
    sx += x, sy += y, sz += z;
    xx += x * x, xy += x * y, xz += x * z;
    yy += y * y, yz += y * z, zz += z * z;
    ++count;
  }
  // The total-least-squares plane (normal = smallest eigenvector of the covariance),
  // oriented like `reference`. False when too few points.
  bool Fit(const Eigen::Vector3d& reference, Plane* plane) const {
    if (count < 3) return false;
    const Eigen::Vector3d sum(sx, sy, sz);
    Eigen::Matrix3d outer;
    outer << xx, xy, xz, xy, yy, yz, xz, yz, zz;
    const Eigen::Vector3d mean = sum / static_cast<double>(count);
    const Eigen::Matrix3d cov = outer / static_cast<double>(count) - mean * mean.transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
    eig.computeDirect(cov);
    Eigen::Vector3d n = eig.eigenvectors().col(0).normalized();
    if (!n.allFinite()) return false;
    if (n.dot(reference) < 0.0) n = -n;
    plane->n = n;
    plane->d = -n.dot(mean);
    return true;
  }
};

// Points per block of the inlier scans: the distance tests of a block run in one loop,
// then its inliers are summed in order.
constexpr int kScanBlock = 256;

// n.p + d as Plane::SignedDistance computes it: ((n_x x + n_y y) + n_z z) + d.
inline double Distance(const Plane& h, double x, double y, double z) {
  return h.n.x() * x + h.n.y() * y + h.n.z() * z + h.d;
}

// The two scans below are built twice, for AVX2 and for the baseline x86-64 (the dynamic
// loader picks by CPU at start): the same operations per point (AVX2 without FMA, so no
// contraction), four points at a time; the counts are integer sums.

// How many of the points (rx, ry, rz)[q0, q1) lie within thr of h.
__attribute__((target_clones("avx2", "default"))) std::int64_t CountWithin(const Plane& h,
                                                                           const double* rx,
                                                                           const double* ry,
                                                                           const double* rz, int q0,
                                                                           int q1, double thr) {
  const double nx = h.n.x(), ny = h.n.y(), nz = h.n.z(), d = h.d;
  std::int64_t count = 0;
  for (int q = q0; q < q1; ++q) count += std::abs(nx * rx[q] + ny * ry[q] + nz * rz[q] + d) < thr;
  return count;
}

// Per point of block[0, len): in_band[k] = 1 when it lies within thr of h, else 0; adds the
// finite points (those whose double sum of coordinates is finite) to *finite; returns the
// points in the band.
__attribute__((target_clones("avx2", "default"))) std::int64_t ScanBand(const Plane& h,
                                                                        const Point3f* block,
                                                                        int len, double thr,
                                                                        std::int64_t* in_band,
                                                                        std::int64_t* finite) {
  const double nx = h.n.x(), ny = h.n.y(), nz = h.n.z(), d = h.d;
  std::int64_t band = 0, seen = 0;
  for (int k = 0; k < len; ++k) {
    const double x = block[k].x(), y = block[k].y(), z = block[k].z();
    seen += std::isfinite(x + y + z);
    const std::int64_t inside = std::abs(nx * x + ny * y + nz * z + d) < thr;
    in_band[k] = inside;
    band += inside;
  }
  *finite += seen;
  return band;
}

bool PlaneFrom3(const Point3f& a, const Point3f& b, const Point3f& c, Plane* plane) {
  const Eigen::Vector3d pa = a.cast<double>();
  const Eigen::Vector3d n = (b.cast<double>() - pa).cross(c.cast<double>() - pa);
  const double len = n.norm();
  if (len < 1e-9) return false;
  plane->n = n / len;
  plane->d = -plane->n.dot(pa);
  return true;
}

}  // namespace

Status PlaneOptions::Validate() const {
  if (!(distance_threshold > 0.0 && distance_threshold <= 0.2)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "plane.distance_threshold must be in (0, 0.2] m, got %g",
                         distance_threshold);
  }
  if (max_hypotheses < 1 || sample_size < 10 || max_planes < 1 || min_inliers < 3) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "plane: max_hypotheses, max_planes >= 1, sample_size >= 10 and "
                         "min_inliers >= 3 required");
  }
  if (!(max_tilt_deg > 0.0 && max_tilt_deg <= 90.0)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "plane.max_tilt_deg must be in (0, 90], got %g", max_tilt_deg);
  }
  if (refine_stride < 1 || refine_stride > 16) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "plane.refine_stride must be in [1, 16], got %d", refine_stride);
  }
  if (!(prior_normal_C.allFinite() && prior_normal_C.norm() > 1e-6)) {
    return Status::Error(StatusCode::kInvalidArgument, "plane.prior_normal must be non-zero");
  }
  return Status::Ok();
}

Eigen::Vector3d UpInCamera(const PlaneOptions& options, const RigidTransform* X_WC) {
  if (X_WC != nullptr) return X_WC->linear().transpose() * Eigen::Vector3d::UnitZ();
  return options.prior_normal_C.normalized();
}

PlaneWorkspace::PlaneWorkspace(const PlaneOptions& options)
    : sample_(static_cast<std::size_t>(options.sample_size)),
      offsets_(static_cast<std::size_t>(options.sample_size)),
      remaining_(static_cast<std::size_t>(options.sample_size)),
      remaining_x_(static_cast<std::size_t>(options.sample_size)),
      remaining_y_(static_cast<std::size_t>(options.sample_size)),
      remaining_z_(static_cast<std::size_t>(options.sample_size)),
      taken_(static_cast<std::size_t>(options.sample_size)),
      candidates_(static_cast<std::size_t>(options.max_planes)),
      projected_(static_cast<std::size_t>(options.sample_size)),
      hull_scratch_(
          static_cast<std::size_t>(std::max(options.sample_size + 1, kMaxFootprintVertices))) {}

Status RunPlane(const PlaneOptions& options, const PlaneInput& input, PlaneWorkspace& ws,
                PlaneResult* result) {
  *result = PlaneResult{};
  auto fail = [result](Status s) {
    result->status = s;
    return s;
  };
  if (input.cloud == nullptr) {
    return fail(Status::Error(StatusCode::kInvalidArgument, "plane: no input cloud"));
  }
  if (static_cast<int>(ws.sample_.size()) < options.sample_size ||
      static_cast<int>(ws.candidates_.size()) < options.max_planes) {
    return fail(
        Status::Error(StatusCode::kInvalidArgument, "plane: workspace sized for other options"));
  }
  const OrganizedCloud& cloud = *input.cloud;
  const std::size_t total = cloud.size();
  const Eigen::Vector3d up = UpInCamera(options, input.X_WC);
  const double thr = options.distance_threshold;

  // 1. Deterministic subsample: one finite point per stride block, at a random offset
  // (the first finite one from there, within the block).
  SplitMix64 rng(options.seed);
  const std::size_t blocks = std::min<std::size_t>(options.sample_size, total);
  const std::size_t step = std::max<std::size_t>(1, total / std::max<std::size_t>(blocks, 1));
  // The blocks' offsets are drawn first, in block order (the same draws as one per block
  // while sampling), so that each block's first point is fetched a few blocks ahead of its
  // test: the blocks lie about a kilobyte apart, one random point each, a cache miss each.
  std::int32_t* const offsets = ws.offsets_.data();
  std::size_t block_count = 0;
  for (std::size_t b = 0; b < blocks; ++b) {
    const std::size_t begin = b * step;
    if (begin >= total) break;
    offsets[b] = static_cast<std::int32_t>(rng.Below(std::min(step, total - begin)));
    block_count = b + 1;
  }
  constexpr std::size_t kFetchAhead = 8;  // blocks
  int m = 0;
  for (std::size_t b = 0; b < block_count; ++b) {
    if (b + kFetchAhead < block_count) {
      __builtin_prefetch(&cloud[(b + kFetchAhead) * step + offsets[b + kFetchAhead]]);
    }
    const std::size_t begin = b * step;
    const std::size_t end = begin + std::min(step, total - begin);
    std::size_t i = begin + static_cast<std::size_t>(offsets[b]);
    for (std::size_t t = begin; t < end; ++t) {  // from the offset on, wrapping around
      if (IsFinite(cloud[i])) {
        ws.sample_[m++] = cloud[i];
        break;
      }
      if (++i == end) i = begin;
    }
  }
  if (m < 3) {
    int finite = 0;
    for (std::size_t i = 0; i < total; ++i) finite += IsFinite(cloud[i]) ? 1 : 0;
    result->finite_points = finite;
    return fail(Status::Error(StatusCode::kDegenerate,
                              "no support plane: %d finite points in a %dx%d frame", finite,
                              cloud.width(), cloud.height()));
  }
  // Blocks without any finite point are empty regions of the frame, so m blocks stand for
  // about m * step pixels' worth of finite points.
  const int finite =
      static_cast<int>(std::min<std::size_t>(total, static_cast<std::size_t>(m) * step));
  const double full_per_sample = static_cast<double>(finite) / std::max(m, 1);
  // A candidate must explain at least this many subsample points to be worth keeping.
  const int min_sub = std::max(3, static_cast<int>(options.min_inliers / full_per_sample / 4));

  // 2. Sequential RANSAC over the subsample.
  for (int i = 0; i < m; ++i) ws.taken_[i] = 0;
  int candidates = 0;
  for (int c = 0; c < options.max_planes; ++c) {
    int r = 0;
    for (int i = 0; i < m; ++i) {
      if (!ws.taken_[i]) ws.remaining_[r++] = i;
    }
    if (r < std::max(3, min_sub)) break;
    double* const rx = ws.remaining_x_.data();
    double* const ry = ws.remaining_y_.data();
    double* const rz = ws.remaining_z_.data();
    for (int q = 0; q < r; ++q) {
      const Point3f& p = ws.sample_[ws.remaining_[q]];
      rx[q] = p.x(), ry[q] = p.y(), rz[q] = p.z();
    }
    Plane best;
    int best_count = 0;
    // Adaptive stop: enough hypotheses to draw one all-inlier triple with 99 % odds.
    double needed = options.max_hypotheses;
    for (int hyp = 0; hyp < options.max_hypotheses && hyp < needed; ++hyp) {
      ++result->hypotheses;
      const int a = ws.remaining_[rng.Below(r)];
      const int b = ws.remaining_[rng.Below(r)];
      const int cc = ws.remaining_[rng.Below(r)];
      Plane h;
      if (a == b || b == cc || a == cc ||
          !PlaneFrom3(ws.sample_[a], ws.sample_[b], ws.sample_[cc], &h)) {
        continue;
      }
      // Blocks of points; stop once the hypothesis can no longer beat the best one.
      int count = 0;
      for (int q0 = 0; q0 < r; q0 += kScanBlock) {
        const int q1 = std::min(r, q0 + kScanBlock);
        count += static_cast<int>(CountWithin(h, rx, ry, rz, q0, q1, thr));
        if (count + (r - q1) <= best_count) break;
      }
      if (count > best_count) {
        best_count = count;
        best = h;
        const double w = static_cast<double>(count) / r;
        const double miss = 1.0 - w * w * w;
        needed = miss <= 1e-12 ? 1.0 : std::log(0.01) / std::log(miss);
      }
    }
    if (best_count < min_sub) break;
    // Least-squares refinement on the hypothesis' inliers, twice (the band moves once).
    for (int pass = 0; pass < 2; ++pass) {
      Moments mom;
      for (int q = 0; q < r; ++q) {
        if (std::abs(Distance(best, rx[q], ry[q], rz[q])) < thr) mom.Add(rx[q], ry[q], rz[q]);
      }
      Plane refined;
      if (mom.Fit(best.n, &refined)) best = refined;
    }
    best.OrientTowardsOrigin();
    int count = 0;
    for (int q = 0; q < r; ++q) {
      if (std::abs(Distance(best, rx[q], ry[q], rz[q])) < thr) {
        ws.taken_[ws.remaining_[q]] = 1;
        ++count;
      }
    }
    if (count < 3) break;
    ws.candidates_[candidates++] = PlaneWorkspace::Candidate{best, count};
  }
  result->candidates = candidates;
  if (candidates == 0) {
    return fail(
        Status::Error(StatusCode::kNotFound,
                      "no support plane: no plane of %d+ points among about %d finite points "
                      "(threshold %.3f m)",
                      options.min_inliers, finite, thr));
  }

  // 3. Rank: facing up, then inliers plus the points standing above the plane's extent.
  const double cos_max_tilt = std::cos(options.max_tilt_deg * kPi / 180.0);
  int chosen = -1;
  double best_score = -1.0;
  double closest_tilt = kPi;
  int closest_inliers = 0;
  for (int c = 0; c < candidates; ++c) {
    const Plane& pl = ws.candidates_[c].plane;
    const double cos_tilt = pl.n.dot(up);
    const double tilt = std::acos(std::clamp(cos_tilt, -1.0, 1.0));
    if (tilt < closest_tilt) {
      closest_tilt = tilt;
      closest_inliers = ws.candidates_[c].sub_inliers;
    }
    if (cos_tilt < cos_max_tilt) continue;
    // The candidate's inlier extent in its own plane coordinates.
    const Eigen::Matrix3d R = FrameFromZX(pl.n, Eigen::Vector3d::UnitX());
    double lo1 = std::numeric_limits<double>::infinity(), hi1 = -lo1, lo2 = lo1, hi2 = -lo1;
    for (int i = 0; i < m; ++i) {
      const Eigen::Vector3d p = ws.sample_[i].cast<double>();
      if (std::abs(pl.SignedDistance(p)) >= thr) continue;
      const double q1 = R.col(0).dot(p), q2 = R.col(1).dot(p);
      lo1 = std::min(lo1, q1), hi1 = std::max(hi1, q1);
      lo2 = std::min(lo2, q2), hi2 = std::max(hi2, q2);
    }
    int above = 0;
    for (int i = 0; i < m; ++i) {
      const Eigen::Vector3d p = ws.sample_[i].cast<double>();
      const double h = pl.SignedDistance(p);
      if (h <= 2.0 * thr || h > options.above_band) continue;
      const double q1 = R.col(0).dot(p), q2 = R.col(1).dot(p);
      if (q1 >= lo1 && q1 <= hi1 && q2 >= lo2 && q2 <= hi2) ++above;
    }
    ws.candidates_[c].up = true;
    ws.candidates_[c].above = above;
    const double score = (ws.candidates_[c].sub_inliers + above) * cos_tilt;
    if (score > best_score) {
      best_score = score;
      chosen = c;
    }
  }
  // A table standing on the floor: seen from far and low, the floor can outscore the
  // table. A parallel plane facing up, higher above the chosen one than above_band (so
  // it is not an object standing on it), with enough inliers and objects of its own is
  // the surface the objects stand on; the highest such plane wins.
  if (chosen >= 0) {
    const Plane& low = ws.candidates_[chosen].plane;
    const double cos_parallel = std::cos(kParallelDeg * kPi / 180.0);
    double highest = options.above_band;
    int upper = -1;
    for (int c = 0; c < candidates; ++c) {
      const PlaneWorkspace::Candidate& cand = ws.candidates_[c];
      if (c == chosen || !cand.up || cand.plane.n.dot(low.n) < cos_parallel) continue;
      // Both normals point towards the camera: the plane nearer to it is the higher one.
      const double height = low.d - cand.plane.d;
      if (height <= highest || cand.sub_inliers * full_per_sample < options.min_inliers ||
          cand.above < kMinObjectSamples) {
        continue;
      }
      highest = height;
      upper = c;
    }
    if (upper >= 0) chosen = upper;
  }
  if (chosen < 0) {
    return fail(Status::Error(StatusCode::kNotFound,
                              "no support plane: %d planes found, none within %.0f deg of up "
                              "(closest %.0f deg, about %.0f inliers)",
                              candidates, options.max_tilt_deg, closest_tilt * 180.0 / kPi,
                              closest_inliers * full_per_sample));
  }

  // 4. Refine on the full cloud: one least-squares pass over all points within the band
  // of the subsample's plane (which is already within noise of the final one), of a share
  // 1 / refine_stride of the blocks of kScanBlock points, spread over the frame (below).
  Plane plane = ws.candidates_[chosen].plane;
  long inliers = 0;
  std::int64_t finite_points = 0;
  std::size_t scanned = 0;
  {
    // Per block: the finite test and the band test of every point in one loop (a point is
    // finite exactly when the double sum of its coordinates is), then the band's points
    // summed in order.
    Moments mom;
    std::int64_t in_band[kScanBlock];
    const Point3f* points = cloud.data();
    // Block j is taken when frac(j / golden ratio) < 1 / refine_stride (Fibonacci hashing:
    // j times 2^64 / golden ratio, below 2^64 / refine_stride): a share 1 / refine_stride of
    // the blocks, spread evenly along the frame and with no period a frame's width could
    // share (a fixed stride takes the same columns in every row when the width is a
    // multiple of it). Only the flat index decides, so an unorganized copy of a frame gives
    // the same plane; refine_stride 1 takes every block.
    const std::uint64_t below = options.refine_stride > 1
                                    ? std::numeric_limits<std::uint64_t>::max() /
                                          static_cast<std::uint64_t>(options.refine_stride)
                                    : std::numeric_limits<std::uint64_t>::max();
    std::uint64_t j = 0;
    for (std::size_t b0 = 0; b0 < total; b0 += kScanBlock, ++j) {
      if (j * 0x9E3779B97F4A7C15ull > below) continue;
      const int len = static_cast<int>(std::min<std::size_t>(kScanBlock, total - b0));
      scanned += static_cast<std::size_t>(len);
      const Point3f* block = points + b0;
      if (ScanBand(plane, block, len, thr, in_band, &finite_points) == 0) continue;
      for (int k = 0; k < len; ++k) {
        if (in_band[k]) mom.Add(block[k].x(), block[k].y(), block[k].z());
      }
    }
    inliers = mom.count;
    Plane refined;
    if (mom.Fit(plane.n, &refined)) plane = refined;
  }
  // The counts of the whole cloud, estimated from the blocks scanned.
  if (scanned > 0 && scanned < total) {
    const double scale = static_cast<double>(total) / static_cast<double>(scanned);
    inliers = std::lround(static_cast<double>(inliers) * scale);
    finite_points = std::llround(static_cast<double>(finite_points) * scale);
  }
  result->finite_points = static_cast<int>(finite_points);
  plane.OrientTowardsOrigin();
  result->plane = plane;
  result->inliers = static_cast<int>(inliers);
  result->tilt_rad = AngleBetween(plane.n, up);
  if (inliers < options.min_inliers) {
    return fail(Status::Error(StatusCode::kNotFound,
                              "no support plane: best plane facing up has %ld inliers, need %d",
                              inliers, options.min_inliers));
  }

  // 5. Footprint: hull of the subsample's inliers in plane coordinates.
  const Eigen::Matrix3d R = FrameFromZX(plane.n, Eigen::Vector3d::UnitX());
  result->e1 = R.col(0);
  result->e2 = R.col(1);
  int np = 0;
  for (int i = 0; i < m; ++i) {
    const Eigen::Vector3d p = ws.sample_[i].cast<double>();
    if (std::abs(plane.SignedDistance(p)) < thr) {
      ws.projected_[np++] = Eigen::Vector2d(result->e1.dot(p), result->e2.dot(p));
    }
  }
  constexpr int kBins = (kMaxFootprintVertices - 3) / 2;
  const int ne = ColumnExtremes2d(ws.projected_.data(), np, kBins, ws.hull_scratch_.data());
  result->footprint_size = ConvexHull2d(ws.hull_scratch_.data(), ne, result->footprint.data());
  result->found = true;
  result->status = Status::Ok();
  return result->status;
}

}  // namespace sqgrasp
