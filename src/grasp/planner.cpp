// Grasp synthesis: Algorithm 1 of the paper plus collision checks and ranking (see
// grasp/planner.hpp for the candidate order, the filters and the score).
#include "sqgrasp/grasp/planner.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace sqgrasp {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Slack on comparisons against a limit (radians or metres), so a value exactly at the
// limit passes despite rounding.
constexpr double kLimitSlack = 1e-9;
// Shortest line of sight (m) that has a direction for the view term.
constexpr double kMinSightLength = 1e-9;
// The pad's surface patch: points within this depth (m) of the outermost point along the
// closing line; a plane patch whose second covariance eigenvalue (m^2)
// exceeds the floor spreads over both pad directions and has a normal.
constexpr double kPadPatchDepth = 0.004;
constexpr double kPadPatchMinSpread = 1e-6;
// A shallow patch whose points end this far (m) short of the contact line does not cover
// it.
constexpr double kPadContactLineGap = 0.001;
// The evidence test's boxes: each half of the region between the pads (half of the
// opening, centred a quarter of it from the middle).
constexpr double kHalfBetweenPads = 0.25;
// Relative slack on a squared margin, far above its rounding: a distance at the margin
// always reaches the exact test.
constexpr double kSquareSlack = 1e-9;
// Slack on the bounding-sphere cull (m), far above the rounding of the spheres and the
// rotation: a run is skipped only when all its points are surely beyond the distance.
constexpr double kCullSlack = 1e-9;
// Relative slack on the bounds of a tile's sample scales F^(-e1/2), far above pow's
// rounding.
constexpr double kScaleSlack = 1e-9;

// Bounding spheres of consecutive runs of `block` points.
void MakeBlocks(const Eigen::Vector3d* p, int n, int block, Eigen::Vector4d* out) {
  for (int b = 0; b * block < n; ++b) {
    const int end = std::min(n, (b + 1) * block);
    Eigen::Vector3d lo = p[b * block], hi = lo;
    for (int i = b * block + 1; i < end; ++i) lo = lo.cwiseMin(p[i]), hi = hi.cwiseMax(p[i]);
    const Eigen::Vector3d c = 0.5 * (lo + hi);
    out[b] << c, 0.5 * (hi - lo).norm();
  }
}

bool Finite(const SuperquadricShape& s) {
  return s.a.allFinite() && (s.a.array() > 0.0).all() && std::isfinite(s.e1) &&
         std::isfinite(s.e2) && s.e1 > 0.0 && s.e1 < 2.0 && s.e2 > 0.0 && s.e2 < 2.0;
}

// Rodrigues rotation of v about the unit axis k by angle t.
Eigen::Vector3d Rotate(const Eigen::Vector3d& v, const Eigen::Vector3d& k, double t) {
  const double c = std::cos(t), s = std::sin(t);
  return v * c + k.cross(v) * s + k * k.dot(v) * (1.0 - c);
}

}  // namespace

const char* ToString(RejectReason reason) {
  switch (reason) {
    case RejectReason::kApproachAngle:
      return "approach_angle";
    case RejectReason::kTooWide:
      return "too_wide";
    case RejectReason::kFingerReach:
      return "finger_reach";
    case RejectReason::kContactNormal:
      return "contact_normal";
    case RejectReason::kTable:
      return "table";
    case RejectReason::kTarget:
      return "target";
    case RejectReason::kEmpty:
      return "empty";
    case RejectReason::kNeighbourAtGrasp:
      return "neighbour_at_grasp";
    case RejectReason::kNeighbourOnApproach:
      return "neighbour_on_approach";
    case RejectReason::kCapacity:
      return "capacity";
  }
  return "none";
}

Status GraspOptions::Validate() const {
  if (!(tilt_step_rad > 0.0) || !(max_tilt_rad >= 0.0) || max_tilt_rad > kPi / 2.0) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "grasp: tilt_step must be > 0 and max_tilt in [0, 90] degrees");
  }
  if (!(contacts.circle_step_rad > 0.0)) {
    return Status::Error(StatusCode::kInvalidArgument, "grasp: circle_step must be > 0");
  }
  if (!(sample_spacing > 0.0) || max_samples_per_object < 64) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "grasp: sample_spacing must be > 0 and max_samples_per_object >= 64");
  }
  if (max_grasps < 1 || max_grasps > kMaxGraspsPerObject) {
    return Status::Error(StatusCode::kInvalidArgument, "grasp: max_grasps must be in [1, %d]",
                         kMaxGraspsPerObject);
  }
  const double w =
      weight_centre + weight_curvature + weight_clearance + weight_vertical + weight_view;
  if (!(weight_centre >= 0.0 && weight_curvature >= 0.0 && weight_clearance >= 0.0 &&
        weight_vertical >= 0.0 && weight_view >= 0.0 && w > 0.0)) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "grasp: score weights must be >= 0 with a positive sum");
  }
  if (!(clearance_reference > 0.0)) {
    return Status::Error(StatusCode::kInvalidArgument, "grasp: clearance_reference must be > 0");
  }
  return Status::Ok();
}

GraspPlanner::GraspPlanner(const GripperOptions& gripper, const GraspOptions& options,
                           const Capacities& capacities)
    : gripper_(gripper),
      options_(options),
      max_objects_(std::max(1, capacities.max_objects)),
      max_candidates_(std::max(1, capacities.max_grasp_candidates)) {
  options_.max_samples_per_object = std::max(64, options_.max_samples_per_object);
  // The pad patch over which the ranking's contact curvature is averaged.
  options_.contacts.patch_half_width = 0.5 * gripper_.finger_width;
  objects_.resize(max_objects_);
  enabled_.assign(max_objects_, 0);
  bound_radius_.assign(max_objects_, 0.0);
  samples_.resize(static_cast<std::size_t>(max_objects_) * options_.max_samples_per_object);
  sample_count_.assign(max_objects_, 0);
  sampled_.assign(max_objects_, 0);
  options_.max_cloud_points = std::max(0, options_.max_cloud_points);
  cloud_.resize(static_cast<std::size_t>(max_objects_) * options_.max_cloud_points);
  cloud_count_.assign(max_objects_, 0);
  cloud_visible_.assign(max_objects_, 0);
  const int cloud_blocks = (options_.max_cloud_points + kBlock - 1) / kBlock;
  cloud_blocks_.resize(static_cast<std::size_t>(max_objects_) * std::max(1, cloud_blocks));
  // Every tile holds at least one sample: at most as many tiles as samples.
  tiled_samples_.resize(samples_.size());
  sample_tiles_.resize(samples_.size());
  tiles_.resize(samples_.size());
  line_u_.resize(samples_.size());
  line_v_.resize(samples_.size());
  faces_.resize(static_cast<std::size_t>(max_objects_) * 6);
  face_count_.assign(max_objects_, 0);
  tiled_.assign(max_objects_, 0);
  sample_tile_count_.assign(max_objects_, 0);
  sorted_cloud_.resize(cloud_.size());
  sorted_blocks_.resize(cloud_blocks_.size());
  morton_key_.resize(std::max(1, options_.max_cloud_points));
  morton_count_.resize(kMortonKeys + 1);
  candidates_.resize(max_candidates_);
  pad_points_.resize(std::max(1, options_.max_cloud_points));
}

Status GraspPlanner::Check() const {
  if (Status s = gripper_.Validate(); !s.ok()) return s;
  return options_.Validate();
}

Status GraspPlanner::SetScene(const Superquadric* objects, int count, const Plane& support_F,
                              const Eigen::Vector3d& up_F, const bool* enabled) {
  object_count_ = 0;
  if (count < 0 || count > max_objects_) {
    return Status::Error(StatusCode::kCapacityExceeded,
                         "grasp: %d objects, storage for %d (capacities.max_objects)", count,
                         max_objects_);
  }
  if (!(up_F.norm() > 0.5) || !support_F.n.allFinite() || !std::isfinite(support_F.d)) {
    return Status::Error(StatusCode::kInvalidArgument, "grasp: invalid up vector or plane");
  }
  support_ = support_F;
  up_ = up_F.normalized();
  for (int k = 0; k < count; ++k) {
    objects_[k] = objects[k];
    enabled_[k] = (enabled == nullptr || enabled[k]) && Finite(objects[k].shape) ? 1 : 0;
    sample_count_[k] = 0;
    cloud_count_[k] = 0;
    cloud_visible_[k] = 0;
    sampled_[k] = 0;
    tiled_[k] = 0;
    if (!enabled_[k]) continue;
    bound_radius_[k] = objects[k].shape.a.norm();
  }
  object_count_ = count;
  return Status::Ok();
}

void GraspPlanner::EnsureTiles(int k) const {
  if (k < 0 || k >= object_count_ || !enabled_[k] || tiled_[k]) return;
  tiled_[k] = 1;
  const SuperquadricShape& s = objects_[k].shape;
  const int cap = options_.max_samples_per_object;
  // Surface samples: a grid on each face of the bounding box [-a, a], projected radially
  // onto the surface (p F(p)^(-e1/2)). Unlike an (eta, omega) grid, this keeps box-like
  // shapes (e near 0.1) evenly covered instead of crowding the edges.
  const Eigen::Vector3d& a = s.a;
  const double area = 8.0 * (a.x() * a.y() + a.y() * a.z() + a.x() * a.z());
  double spacing = options_.sample_spacing;
  // Each face gets at least 2 x 2 points, so leave room for the +1 per grid line.
  spacing = std::max(spacing, std::sqrt(area / (0.5 * cap)));
  // F(q) = (X + Y)^(e2/e1) + Z with X, Y, Z each a power of one coordinate, so on a face
  // (one coordinate fixed) every term but the outer power is one grid line's: computed once
  // per line, with the same operations as InsideOutside, so F is the same to the bit.
  auto term = [&s](int c, double value) {
    return std::pow(std::abs(value) / s.a[c], 2.0 / (c == 2 ? s.e1 : s.e2));
  };
  const double outer = s.e2 / s.e1;
  const std::size_t base = static_cast<std::size_t>(k) * cap;
  double* const line_u = &line_u_[base];
  double* const line_v = &line_v_[base];
  FaceGrid* const faces = &faces_[static_cast<std::size_t>(k) * 6];
  SampleTile* const tiles = &tiles_[base];
  Eigen::Vector4d* const spheres = &sample_tiles_[base];
  int n = 0, face_count = 0, lines_u = 0, lines_v = 0, tile_count = 0;
  for (int axis = 0; axis < 3 && n < cap; ++axis) {
    const int i = (axis + 1) % 3, j = (axis + 2) % 3;
    const int ni = std::max(2, static_cast<int>(std::ceil(2.0 * a[i] / spacing)) + 1);
    const int nj = std::max(2, static_cast<int>(std::ceil(2.0 * a[j] / spacing)) + 1);
    for (int side = -1; side <= 1 && n < cap; side += 2) {
      FaceGrid& face = faces[face_count++];
      face.axis = axis;
      face.side = side;
      face.ni = ni;
      face.nj = nj;
      face.start = n;
      // Row by row, up to the capacity.
      face.end = n + static_cast<int>(std::min<long>(static_cast<long>(ni) * nj, cap - n));
      n = face.end;
      const int rows = (face.end - face.start + nj - 1) / nj;
      const int cols = std::min(nj, face.end - face.start);
      face.fixed = term(axis, side * a[axis]);
      face.u = lines_u;
      face.v = lines_v;
      // axis 2: X(u) + Y(v) under the outer power, Z fixed; axis 0: X fixed, Y(u), Z(v)
      // (the power of X + Y(u) per row); axis 1: Y fixed, Z(u), X(v) (the power of
      // X(v) + Y per column).
      for (int v = 0; v < cols; ++v) {
        const double t = term(j, a[j] * (-1.0 + 2.0 * v / (nj - 1)));
        line_v[lines_v++] = axis == 1 ? std::pow(t + face.fixed, outer) : t;
      }
      for (int u = 0; u < rows; ++u) {
        const double tu = term(i, a[i] * (-1.0 + 2.0 * u / (ni - 1)));
        line_u[lines_u++] = axis == 0 ? std::pow(face.fixed + tu, outer) : tu;
      }
      // kTile x kTile tiles of the grid, each with a bounding sphere found without its
      // samples: F grows with every line term, so over a tile the samples' scales
      // F^(-e1/2) lie between those of its smallest and largest terms, and each sample
      // (scale times grid point) lies in the hull of the tile's corners at both scales.
      for (int u0 = 0; u0 < rows; u0 += kTile) {
        for (int v0 = 0; v0 < cols; v0 += kTile) {
          const int u1 = std::min(rows, u0 + kTile), v1 = std::min(cols, v0 + kTile);
          int count = 0;
          for (int u = u0; u < u1; ++u) {
            count += std::max(0, std::min(v1, face.end - face.start - u * nj) - v0);
          }
          if (count == 0) continue;
          SampleTile& tile = tiles[tile_count];
          tile.face = face_count - 1;
          tile.u0 = u0;
          tile.v0 = v0;
          tile.begin = tile_count > 0 ? tiles[tile_count - 1].end : 0;
          tile.end = tile.begin + count;
          tile.ready = 0;
          double lo_u = kInf, hi_u = -kInf, lo_v = kInf, hi_v = -kInf;
          for (int u = u0; u < u1; ++u) {
            lo_u = std::min(lo_u, line_u[face.u + u]);
            hi_u = std::max(hi_u, line_u[face.u + u]);
          }
          for (int v = v0; v < v1; ++v) {
            lo_v = std::min(lo_v, line_v[face.v + v]);
            hi_v = std::max(hi_v, line_v[face.v + v]);
          }
          auto F = [&](double tu, double tv) {
            return axis == 2 ? std::pow(tu + tv, outer) + face.fixed : tu + tv;
          };
          const double scale_hi = std::pow(F(lo_u, lo_v), -s.e1 / 2.0) * (1.0 + kScaleSlack);
          const double scale_lo = std::pow(F(hi_u, hi_v), -s.e1 / 2.0) * (1.0 - kScaleSlack);
          // The sphere about the corners' box in S, moved to F (a rigid motion).
          Eigen::Vector3d lo = Eigen::Vector3d::Constant(kInf), hi = -lo;
          for (int corner = 0; corner < 8; ++corner) {
            const int u = corner & 1 ? u1 - 1 : u0, v = corner & 2 ? v1 - 1 : v0;
            Eigen::Vector3d q;
            q[axis] = side * a[axis];
            q[i] = a[i] * (-1.0 + 2.0 * u / (ni - 1));
            q[j] = a[j] * (-1.0 + 2.0 * v / (nj - 1));
            const Eigen::Vector3d p = q * (corner & 4 ? scale_hi : scale_lo);
            lo = lo.cwiseMin(p);
            hi = hi.cwiseMax(p);
          }
          spheres[tile_count] << objects_[k].X_FS * Eigen::Vector3d(0.5 * (lo + hi)),
              0.5 * (hi - lo).norm() * (1.0 + kScaleSlack) + kCullSlack;
          ++tile_count;
        }
      }
    }
  }
  face_count_[k] = face_count;
  sample_count_[k] = n;
  sample_tile_count_[k] = tile_count;
}

void GraspPlanner::EnsureTile(int k, int t) const {
  const int cap = options_.max_samples_per_object;
  const std::size_t base = static_cast<std::size_t>(k) * cap;
  SampleTile& tile = tiles_[base + t];
  if (tile.ready) return;
  tile.ready = 1;
  const SuperquadricShape& s = objects_[k].shape;
  const Eigen::Vector3d& a = s.a;
  const FaceGrid& face = faces_[static_cast<std::size_t>(k) * 6 + tile.face];
  const int axis = face.axis, i = (axis + 1) % 3, j = (axis + 2) % 3;
  const double outer = s.e2 / s.e1;
  const double* const line_u = &line_u_[base + face.u];
  const double* const line_v = &line_v_[base + face.v];
  Eigen::Vector3d* out = &tiled_samples_[base + tile.begin];
  for (int u = tile.u0; u < std::min(face.ni, tile.u0 + kTile); ++u) {
    const double qi = a[i] * (-1.0 + 2.0 * u / (face.ni - 1));
    for (int v = tile.v0; v < std::min(face.nj, tile.v0 + kTile); ++v) {
      if (face.start + u * face.nj + v >= face.end) break;
      Eigen::Vector3d q;
      q[axis] = face.side * a[axis];
      q[i] = qi;
      q[j] = a[j] * (-1.0 + 2.0 * v / (face.nj - 1));
      double F;
      if (axis == 2) {
        F = std::pow(line_u[u] + line_v[v], outer) + face.fixed;
      } else if (axis == 0) {
        F = line_u[u] + line_v[v];
      } else {
        F = line_v[v] + line_u[u];
      }
      *out++ = objects_[k].X_FS * (q * std::pow(F, -s.e1 / 2.0));
    }
  }
  // The samples' own bounding sphere replaces the bound taken without them.
  MakeBlocks(&tiled_samples_[base + tile.begin], tile.end - tile.begin, tile.end - tile.begin,
             &sample_tiles_[base + t]);
}

void GraspPlanner::EnsureSamples(int k) const {
  if (k < 0 || k >= object_count_ || !enabled_[k] || sampled_[k]) return;
  sampled_[k] = 1;
  EnsureTiles(k);
  // The public order: face by face, row by row.
  const std::size_t base = static_cast<std::size_t>(k) * options_.max_samples_per_object;
  for (int t = 0; t < sample_tile_count_[k]; ++t) {
    EnsureTile(k, t);
    const SampleTile& tile = tiles_[base + t];
    const FaceGrid& face = faces_[static_cast<std::size_t>(k) * 6 + tile.face];
    int m = tile.begin;
    for (int u = tile.u0; u < std::min(face.ni, tile.u0 + kTile); ++u) {
      for (int v = tile.v0; v < std::min(face.nj, tile.v0 + kTile); ++v) {
        const int index = face.start + u * face.nj + v;
        if (index >= face.end) break;
        samples_[base + index] = tiled_samples_[base + m++];
      }
    }
  }
}

Status GraspPlanner::SetObjectPoints(int object, const Point3f* points, int n,
                                     const RigidTransform& X_FP, int visible) {
  if (visible < 0 || visible > n) visible = n;
  if (object < 0 || object >= object_count_) {
    return Status::Error(StatusCode::kInvalidArgument, "grasp: object %d is not in the scene",
                         object);
  }
  const int cap = options_.max_cloud_points;
  const int stride = std::max(1, (n + cap - 1) / std::max(1, cap));
  int m = 0;
  cloud_visible_[object] = 0;
  for (int i = 0; i < n && m < cap; i += stride) {
    if (!IsFinite(points[i])) continue;
    if (i < visible) cloud_visible_[object] = m + 1;
    const Eigen::Vector3d p = X_FP * points[i].cast<double>();
    cloud_[static_cast<std::size_t>(object) * cap + m++] = p;
    // The near-object test must reach every point, also those outside the fit.
    bound_radius_[object] =
        std::max(bound_radius_[object], (p - objects_[object].X_FS.translation()).norm());
  }
  cloud_count_[object] = m;
  const Eigen::Vector3d* const stored = &cloud_[static_cast<std::size_t>(object) * cap];
  const std::size_t block_offset =
      static_cast<std::size_t>(object) * std::max(1, (cap + kBlock - 1) / kBlock);
  MakeBlocks(stored, m, kBlock, &cloud_blocks_[block_offset]);
  // The checks' copy, along a Morton curve over the points' bounding box (16 cells per
  // axis), by a counting sort: a run of kBlock points is a small cluster; points of one
  // cell keep the stored order.
  Eigen::Vector3d* const sorted = &sorted_cloud_[static_cast<std::size_t>(object) * cap];
  if (m > 0) {
    Eigen::Vector3d lo = stored[0], hi = lo;
    for (int i = 1; i < m; ++i) lo = lo.cwiseMin(stored[i]), hi = hi.cwiseMax(stored[i]);
    const Eigen::Vector3d scale =
        (kMortonCells / (hi - lo).array().max(std::numeric_limits<double>::min())).matrix();
    // The 4 bits of a cell index spread to every third bit.
    auto spread = [](std::uint32_t x) {
      x = (x | x << 4) & 0x0c3u;
      return (x | x << 2) & 0x249u;
    };
    int* const count = morton_count_.data();
    std::fill(count, count + kMortonKeys + 1, 0);
    for (int i = 0; i < m; ++i) {
      const Eigen::Vector3d c =
          (stored[i] - lo).cwiseProduct(scale).cwiseMax(0.0).cwiseMin(kMortonCells - 1.0);
      const std::uint32_t key = spread(static_cast<std::uint32_t>(c.x())) << 2 |
                                spread(static_cast<std::uint32_t>(c.y())) << 1 |
                                spread(static_cast<std::uint32_t>(c.z()));
      morton_key_[i] = static_cast<std::uint16_t>(key);
      ++count[key + 1];
    }
    for (int key = 0; key < kMortonKeys; ++key) count[key + 1] += count[key];
    for (int i = 0; i < m; ++i) sorted[count[morton_key_[i]]++] = stored[i];
  }
  MakeBlocks(sorted, m, kBlock, &sorted_blocks_[block_offset]);
  return Status::Ok();
}

bool GraspPlanner::HitsObject(int object, const OrientedBox* boxes, int box_count, double margin,
                              double* clearance) const {
  const Eigen::Vector3d centre = objects_[object].X_FS.translation();
  // The distance from the boxes beyond which a sample or point matters no more: the margin
  // without clearance; with it, also the clearance measured so far (this object's or the
  // others', *clearance), never more than the reference (the bound of the first check).
  const double extra = clearance != nullptr ? options_.clearance_reference : margin;
  double relevant = clearance != nullptr ? std::min(extra, std::max(margin, *clearance)) : margin;
  const double reach =
      bound_radius_[object] + margin + (clearance != nullptr ? options_.clearance_reference : 0.0);
  const double relevant_reach = bound_radius_[object] + relevant + kCullSlack;
  bool any_near = false;
  for (int b = 0; b < box_count; ++b) {
    const double d = boxes[b].Distance(centre);
    any_near |= d <= reach && d <= relevant_reach;
  }
  if (!any_near) return false;
  // Surface samples inside a (grown) box find every overlap but one: a box thinner than
  // the sample spacing passing between samples. The margin covers most of that; a box
  // whose centre is inside the object is caught directly.
  const SuperquadricShape& s = objects_[object].shape;
  const RigidTransform X_SF = objects_[object].X_FS.inverse();
  for (int b = 0; b < box_count; ++b) {
    // Beyond the bounding box [-a, a] on any axis F >= 1 (that axis' term is >= 1 and the
    // others >= 0), so only a centre inside it needs F.
    const Eigen::Vector3d c_S = X_SF * boxes[b].center;
    if ((c_S.cwiseAbs().array() > s.a.array()).any()) continue;
    if (InsideOutside(s, c_S) < 1.0) return true;
  }
  // The gripper's boxes share one orientation (GripperBoxes), so each point is rotated into
  // the gripper frame once and compared with every box there.
  const Eigen::Matrix3d Rt = boxes[0].R.transpose();
  const Eigen::Vector3d origin = boxes[0].center;
  Eigen::Vector3d lo[kGripperPartCount], hi[kGripperPartCount];
  for (int b = 0; b < box_count; ++b) {
    const Eigen::Vector3d c = Rt * (boxes[b].center - origin);
    lo[b] = c - boxes[b].half;
    hi[b] = c + boxes[b].half;
  }
  // Squared distances: a point hits when its distance is at most the margin (the square
  // root is taken only near the margin, so the test is the one on the distance), and the
  // closest distance is the root of the smallest square (the root is monotonic).
  const double margin_sq = margin * margin * (1.0 + kSquareSlack);
  double best_sq = kInf;
  // Per run of points: the boxes its bounding sphere comes within `relevant` of (a run
  // farther away can neither hit nor bring the clearance below what is measured); each
  // point of a run near any box is rotated once and tested against those. The hit and the
  // smallest distance do not depend on the order the runs are visited in.
  // `tiles`: the runs are the object's sample tiles, computed here on first use; else runs
  // of kBlock points.
  auto test = [&](const Eigen::Vector3d* p, int runs, int n, const Eigen::Vector4d* blocks,
                  const SampleTile* tiles) {
    int near[kGripperPartCount];
    for (int k = 0; k < runs; ++k) {
      const int first = tiles != nullptr ? tiles[k].begin : k * kBlock;
      const int end = tiles != nullptr ? tiles[k].end : std::min(n, first + kBlock);
      const Eigen::Vector3d c = Rt * (blocks[k].head<3>() - origin);
      const double r = blocks[k].w() + relevant + kCullSlack;
      int near_count = 0;
      for (int b = 0; b < box_count; ++b) {
        if ((lo[b] - c).cwiseMax(c - hi[b]).cwiseMax(0.0).squaredNorm() > r * r) continue;
        near[near_count++] = b;
      }
      if (near_count == 0) continue;
      if (tiles != nullptr && !tiles[k].ready) {
        // Its samples now, and this tile again with their own (tighter) sphere.
        EnsureTile(object, k--);
        continue;
      }
      const double best_before = best_sq;
      for (int i = first; i < end; ++i) {
        const Eigen::Vector3d q = Rt * (p[i] - origin);
        for (int nb = 0; nb < near_count; ++nb) {
          const int b = near[nb];
          const double d_sq = (lo[b] - q).cwiseMax(q - hi[b]).cwiseMax(0.0).squaredNorm();
          if (d_sq <= margin_sq && std::sqrt(d_sq) <= margin) return true;
          best_sq = std::min(best_sq, d_sq);
        }
      }
      if (clearance != nullptr && best_sq < best_before) {
        relevant = std::min(relevant, std::max(margin, std::sqrt(best_sq)));
      }
    }
    return false;
  };
  EnsureTiles(object);
  const int scap = options_.max_samples_per_object, ccap = options_.max_cloud_points;
  const std::size_t samples = static_cast<std::size_t>(object) * scap;
  const std::size_t cloud = static_cast<std::size_t>(object) * ccap;
  const int n_cloud = cloud_count_[object];
  if (test(&tiled_samples_[samples], sample_tile_count_[object], sample_count_[object],
           &sample_tiles_[samples], &tiles_[samples]) ||
      test(&sorted_cloud_[cloud], (n_cloud + kBlock - 1) / kBlock, n_cloud,
           &sorted_blocks_[static_cast<std::size_t>(object) *
                           std::max(1, (ccap + kBlock - 1) / kBlock)],
           nullptr)) {
    return true;
  }
  if (clearance != nullptr) *clearance = std::min(*clearance, std::sqrt(best_sq));
  return false;
}

double GraspPlanner::PointSupport(int target, const Eigen::Vector3d& u_F,
                                  const Eigen::Vector3d& closing_F) const {
  const Eigen::Vector3d centre = objects_[target].X_FS.translation();
  const Eigen::Vector3d across = u_F.cross(closing_F);
  const double half_along = 0.5 * gripper_.palm_length, half_across = 0.5 * gripper_.palm_width;
  const int ccap = options_.max_cloud_points;
  const Eigen::Vector3d* q = &sorted_cloud_[static_cast<std::size_t>(target) * ccap];
  const Eigen::Vector4d* blocks =
      &sorted_blocks_[static_cast<std::size_t>(target) * std::max(1, (ccap + kBlock - 1) / kBlock)];
  // A run is skipped when its bounding sphere lies outside the palm's footprint or cannot
  // reach beyond the support found so far: the maximum is the same in any order.
  const double n_closing = closing_F.norm(), n_across = across.norm(), n_u = u_F.norm();
  const int n = cloud_count_[target];
  double support = -kInf;
  // The run reaching farthest along u first, so that the bound skips most of the others.
  auto reach = [&](int k) {
    const Eigen::Vector3d dc = blocks[k].head<3>() - centre;
    const double r = blocks[k].w() * (1.0 + kSquareSlack) + kCullSlack;
    if (std::abs(dc.dot(closing_F)) - r * n_closing > half_along + kCullSlack ||
        std::abs(dc.dot(across)) - r * n_across > half_across + kCullSlack) {
      return -kInf;
    }
    return dc.dot(u_F) + r * n_u + kCullSlack;
  };
  auto run = [&](int k) {
    const int end = std::min(n, (k + 1) * kBlock);
    for (int i = k * kBlock; i < end; ++i) {
      const Eigen::Vector3d d = q[i] - centre;
      if (std::abs(d.dot(closing_F)) > half_along || std::abs(d.dot(across)) > half_across) {
        continue;
      }
      support = std::max(support, d.dot(u_F));
    }
  };
  const int runs = (n + kBlock - 1) / kBlock;
  int first = -1;
  double first_reach = -kInf;
  for (int k = 0; k < runs; ++k) {
    const double r = reach(k);
    if (r > first_reach) first_reach = r, first = k;
  }
  if (first < 0) return support;
  run(first);
  for (int k = 0; k < runs; ++k) {
    if (k == first) continue;
    const double r = reach(k);
    if (r == -kInf || r < support) continue;
    run(k);
  }
  return support;
}

void GraspPlanner::Evaluate(int target, const Eigen::Vector3d& s_S, const ContactPair& pair,
                            double rho, GraspCandidate* c) const {
  const Superquadric& sq = objects_[target];
  const SuperquadricShape& shape = sq.shape;
  const Eigen::Matrix3d& R_FS = sq.X_FS.linear();
  Grasp& g = c->grasp;
  c->rejection.reset();
  auto reject = [c](RejectReason r) { c->rejection = r; };

  g.approach_F = (R_FS * s_S).normalized();
  g.closing_F = (R_FS * pair.closing_S).normalized();
  g.rule = pair.rule;
  // Algorithm 1, first loop: the angle to -up.
  if (AngleBetween(g.approach_F, -up_) > gripper_.max_approach_angle_rad + kLimitSlack) {
    return reject(RejectReason::kApproachAngle);
  }
  // Second loop: the width of the (centred) Table I pair against the gripper's opening.
  g.width = (pair.p_S[1] - pair.p_S[0]).norm();
  if (g.width > gripper_.max_opening) return reject(RejectReason::kTooWide);

  // Finger reach. u points from the centre towards the gripper; h_u is how far the first
  // surface met along the approach (the support plane in that direction) is from the centre:
  // the superquadric's, or the measured points' under the palm where they reach farther (a
  // bottle's neck and cap above its fitted body, a side the fit cut short). The palm is
  // placed by it, as the target check tests it against the points.
  const Eigen::Vector3d u_S = -s_S;
  const double h_u =
      std::max(SupportDistance(shape, u_S), PointSupport(target, R_FS * u_S, g.closing_F));
  const double depth_max =
      gripper_.finger_depth - options_.fingertip_margin - options_.palm_clearance;
  double shift = 0.0;
  if (options_.reach_rule == GraspOptions::ReachRule::kPaper) {
    if (h_u > gripper_.finger_depth) return reject(RejectReason::kFingerReach);
  } else {
    shift = std::max(0.0, h_u - depth_max);
  }
  Eigen::Vector3d p_S[2] = {pair.p_S[0], pair.p_S[1]};
  if (shift > 0.0) {
    const Eigen::Vector3d o = shift * u_S;
    if (!LineExit(shape, o, -pair.closing_S, &p_S[0]) ||
        !LineExit(shape, o, pair.closing_S, &p_S[1])) {
      return reject(RejectReason::kFingerReach);
    }
    g.width = (p_S[1] - p_S[0]).norm();
    if (g.width > gripper_.max_opening) return reject(RejectReason::kTooWide);
  }
  const double depth = h_u - shift;  // contacts below the first surface, along the approach
  for (int k = 0; k < 2; ++k) {
    g.contacts_F[k] = sq.X_FS * p_S[k];
    g.normals_F[k] = R_FS * SurfaceNormal(shape, p_S[k]);
  }
  const double normal_angle = std::max(AngleBetween(g.normals_F[0], -g.closing_F),
                                       AngleBetween(g.normals_F[1], g.closing_F));
  if (normal_angle > options_.max_contact_normal_rad) return reject(RejectReason::kContactNormal);

  g.position_F = 0.5 * (g.contacts_F[0] + g.contacts_F[1]);
  const RigidTransform X_FG = GraspFrame(g.position_F, g.approach_F, g.closing_F);
  g.closing_F = X_FG.linear().col(0);
  g.opening = std::min(g.width + gripper_.clearance, gripper_.max_opening);

  // Fingertip offset: as deep as the palm allows (palm_clearance above the first surface),
  // raised where the table is in the way. Every box moves by m along the approach, and the
  // approach never points up, so the lowest corner falls linearly with m.
  const double m_palm = gripper_.finger_depth - depth - options_.palm_clearance;
  if (m_palm < options_.fingertip_margin - kLimitSlack) return reject(RejectReason::kFingerReach);
  OrientedBox boxes[kGripperPartCount];
  GripperBoxes(gripper_, X_FG, g.opening, 0.0, 0.0, boxes);
  double lowest = kInf;
  for (const OrientedBox& b : boxes) lowest = std::min(lowest, b.LowestAbove(support_));
  const double slope = g.approach_F.dot(support_.n);  // <= 0 unless the plane tilts from up
  double m_table = kInf;
  if (slope < -kLimitSlack) {
    m_table = (lowest - options_.table_clearance) / -slope;
  } else if (lowest < options_.table_clearance) {
    m_table = -kInf;
  }
  g.tip_offset = std::min(m_palm, m_table);
  if (g.tip_offset < options_.fingertip_margin - kLimitSlack) return reject(RejectReason::kTable);
  g.pregrasp_F = g.position_F - gripper_.pregrasp_distance * g.approach_F;
  // Moving back along -approach raises the gripper, so the grasp pose is the lowest pose of
  // the approach: the table check above covers the whole path.

  // The open fingers and the palm on their way in, against the target itself.
  GripperBoxes(gripper_, X_FG, g.opening, g.tip_offset, gripper_.pregrasp_distance, boxes);
  if (HitsObject(target, boxes, kGripperPartCount, options_.target_margin, nullptr)) {
    // Wider open might pass: the section below the contacts can be wider than at them.
    g.opening = gripper_.max_opening;
    GripperBoxes(gripper_, X_FG, g.opening, g.tip_offset, gripper_.pregrasp_distance, boxes);
    if (g.opening <= g.width ||
        HitsObject(target, boxes, kGripperPartCount, options_.target_margin, nullptr)) {
      return reject(RejectReason::kTarget);
    }
  }
  OrientedBox at_grasp[kGripperPartCount];
  GripperBoxes(gripper_, X_FG, g.opening, g.tip_offset, 0.0, at_grasp);
  // Evidence between the pads: each half of the region the closing fingers sweep at the
  // grasp must hold points, or one finger would close on air (a bent object whose
  // superquadric centre lies off the object, say).
  if (options_.min_points_between > 0 && cloud_count_[target] > 0) {
    OrientedBox half = at_grasp[kFinger0];
    half.half.x() = kHalfBetweenPads * g.opening;
    const int need = (options_.min_points_between + 1) / 2;
    const int ccap = options_.max_cloud_points, n = cloud_count_[target];
    const Eigen::Vector3d* q = &sorted_cloud_[static_cast<std::size_t>(target) * ccap];
    const Eigen::Vector4d* blocks = &sorted_blocks_[static_cast<std::size_t>(target) *
                                                    std::max(1, (ccap + kBlock - 1) / kBlock)];
    const Eigen::Matrix3d Rt = half.R.transpose();
    for (int side = -1; side <= 1; side += 2) {
      half.center = X_FG * Eigen::Vector3d(kHalfBetweenPads * side * g.opening, 0.0,
                                           g.tip_offset - 0.5 * gripper_.finger_depth);
      // A count, the same in any order; runs whose sphere misses the box hold none.
      int inside = 0;
      for (int k = 0; k * kBlock < n && inside < need; ++k) {
        const Eigen::Vector3d c = (Rt * (blocks[k].head<3>() - half.center)).cwiseAbs() - half.half;
        const double r = blocks[k].w() + kCullSlack;
        if (c.cwiseMax(0.0).squaredNorm() > r * r) continue;
        const int end = std::min(n, (k + 1) * kBlock);
        for (int i = k * kBlock; i < end && inside < need; ++i) inside += half.Contains(q[i]);
      }
      if (inside < need) return reject(RejectReason::kEmpty);
    }
  }
  // The measured surface under each pad: the seen points inside the pad's footprint (y, z
  // of G) on that contact's side, the outermost along the closing line (within 4 mm of the
  // outermost) fitted with a plane.
  if (options_.min_normal_points > 0 && cloud_visible_[target] >= options_.min_normal_points) {
    const int ccap = options_.max_cloud_points;
    const Eigen::Vector3d* q = &cloud_[static_cast<std::size_t>(target) * ccap];
    const Eigen::Vector4d* blocks = &cloud_blocks_[static_cast<std::size_t>(target) *
                                                   std::max(1, (ccap + kBlock - 1) / kBlock)];
    const RigidTransform X_GF = X_FG.inverse();
    const double z_lo = g.tip_offset - gripper_.finger_depth, z_hi = g.tip_offset;
    const double half_width = 0.5 * gripper_.finger_width;
    // The seen points in the pads' footprint (both sides share it), in G and in their
    // stored order (the sums below follow it); runs whose sphere lies outside it are skipped.
    Eigen::Vector3d* const pad = pad_points_.data();
    int pad_count = 0;
    const int visible = cloud_visible_[target];
    for (int k = 0; k * kBlock < visible; ++k) {
      const Eigen::Vector3d c = X_GF * Eigen::Vector3d(blocks[k].head<3>());
      const double r = blocks[k].w() * (1.0 + kSquareSlack) + kCullSlack;
      if (std::abs(c.y()) - r > half_width || c.z() + r < z_lo || c.z() - r > z_hi) continue;
      const int end = std::min(visible, (k + 1) * kBlock);
      for (int i = k * kBlock; i < end; ++i) {
        const Eigen::Vector3d p = X_GF * q[i];
        if (std::abs(p.y()) > half_width || p.z() < z_lo || p.z() > z_hi) continue;
        pad[pad_count++] = p;
      }
    }
    for (int side = -1; side <= 1; side += 2) {
      double outer = 0.0;
      for (int i = 0; i < pad_count; ++i) outer = std::max(outer, side * pad[i].x());
      if (!(outer > 0.0)) continue;
      // The shallow band: the points within kPadPatchDepth of the outermost, fitted with a
      // plane.
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      Eigen::Matrix3d sum_sq = Eigen::Matrix3d::Zero();
      int count = 0;
      double patch_z_lo = kInf, patch_z_hi = -kInf;  // the shallow band's extent along z
      for (int i = 0; i < pad_count; ++i) {
        const Eigen::Vector3d& p = pad[i];
        const double below = outer - side * p.x();
        if (below > kPadPatchDepth) continue;
        patch_z_lo = std::min(patch_z_lo, p.z());
        patch_z_hi = std::max(patch_z_hi, p.z());
        sum += p;
        sum_sq += p * p.transpose();
        ++count;
      }
      if (count < options_.min_normal_points) continue;
      const Eigen::Vector3d mean = sum / count;
      const Eigen::Matrix3d cov = sum_sq / count - mean * mean.transpose();
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
      // A patch spread over both pad directions (not a line of points) has a normal.
      if (!(eig.eigenvalues()(1) > kPadPatchMinSpread)) continue;
      const Eigen::Vector3d n = eig.eigenvectors().col(0);  // smallest: the plane normal
      // n points outward (u up); the surface's slopes along the pad's width and length.
      const double n_u = side * n.x();
      const double slope_y = -n.y() / n_u, slope_z = -n.z() / n_u;
      // A round body seen on one side of the line the pad meets (from above, its lower
      // half hidden): the seen patch ends short of the contact line (z = 0) and rises
      // towards it, so its slope along the pad's length is the slope of the arc beyond the
      // crest the pad meets, not at it; there the superquadric's normal (checked above)
      // stands, and only the slope along the width is evidence.
      const bool short_of_contact = (slope_z > 0.0 && patch_z_hi < -kPadContactLineGap) ||
                                    (slope_z < 0.0 && patch_z_lo > kPadContactLineGap);
      const double tilt =
          short_of_contact ? std::atan(std::abs(slope_y)) : std::atan(std::hypot(slope_y, slope_z));
      if (tilt <= options_.max_contact_normal_rad) continue;
      return reject(RejectReason::kContactNormal);
    }
  }
  // Neighbours: at the grasp (also measuring clearance), then along the approach.
  double clearance = options_.clearance_reference;
  for (int k = 0; k < object_count_; ++k) {
    if (k == target || !enabled_[k]) continue;
    if (HitsObject(k, at_grasp, kGripperPartCount, options_.collision_margin, &clearance)) {
      return reject(RejectReason::kNeighbourAtGrasp);
    }
  }
  for (int k = 0; k < object_count_; ++k) {
    if (k == target || !enabled_[k]) continue;
    if (HitsObject(k, boxes, kGripperPartCount, options_.collision_margin, nullptr)) {
      return reject(RejectReason::kNeighbourOnApproach);
    }
  }

  // Score (grasp/planner.hpp).
  const double r_obj = shape.a.maxCoeff();
  g.clearance = std::max(0.0, std::min(clearance, options_.clearance_reference));
  g.centre_term = 1.0 - std::min(1.0, (g.position_F - sq.X_FS.translation()).norm() / r_obj);
  g.curvature_term = 1.0 / (1.0 + pair.patch_curvature * rho);
  g.clearance_term = g.clearance / options_.clearance_reference;
  g.vertical_term = std::max(0.0, g.approach_F.dot(-up_));
  g.view_term = 1.0;
  if (has_viewpoint_) {
    const Eigen::Vector3d sight = g.position_F - camera_F_;
    if (sight.norm() > kMinSightLength) {
      const Eigen::Vector3d s = sight.normalized();
      g.view_term =
          0.5 * (1.0 - std::abs(g.closing_F.dot(s))) + 0.5 * std::max(0.0, g.approach_F.dot(s));
    }
  }
  const GraspOptions& o = options_;
  g.score = (o.weight_centre * g.centre_term + o.weight_curvature * g.curvature_term +
             o.weight_clearance * g.clearance_term + o.weight_vertical * g.vertical_term +
             o.weight_view * g.view_term) /
            (o.weight_centre + o.weight_curvature + o.weight_clearance + o.weight_vertical +
             o.weight_view);
}

Status GraspPlanner::Plan(int target, GraspSet* out) {
  out->count = 0;
  out->candidates = 0;
  out->rejected.fill(0);
  out->status = Status::Ok();
  candidate_count_ = 0;
  if (target < 0 || target >= object_count_ || !enabled_[target]) {
    out->status =
        Status::Error(StatusCode::kInvalidArgument,
                      "grasp: object %d is not in the scene (%d objects)", target, object_count_);
    return out->status;
  }
  const Superquadric& sq = objects_[target];
  const SuperquadricShape& shape = sq.shape;

  // Approach axes by semi-axis length: the min(a_i) direction first.
  // (Insertion sort: std::stable_sort may allocate a buffer.)
  int axes[3] = {0, 1, 2};
  for (int i = 1; i < 3; ++i) {
    for (int j = i; j > 0 && shape.a[axes[j]] < shape.a[axes[j - 1]]; --j)
      std::swap(axes[j], axes[j - 1]);
  }
  const int max_tilt_steps =
      static_cast<int>(std::floor(options_.max_tilt_rad / options_.tilt_step_rad + kLimitSlack));
  constexpr int kMaxPairs = 8;
  ContactPair pairs[kMaxPairs];

  for (int axis : axes) {
    const int n_pairs = PlaneContacts(shape, axis, options_.contacts, pairs, kMaxPairs);
    const GraspPlane plane = PlaneNormalTo(shape, axis);
    const double rho = 0.5 * (plane.A + plane.B);
    // The sign whose approach points more downwards first.
    const Eigen::Vector3d e_F = sq.X_FS.linear().col(axis);
    const int first_sign = e_F.dot(-up_) >= 0.0 ? 1 : -1;
    for (int sign : {first_sign, -first_sign}) {
      Eigen::Vector3d s0 = Eigen::Vector3d::Zero();
      s0[axis] = sign;
      for (int p = 0; p < n_pairs; ++p) {
        for (int t = 0; t <= 2 * max_tilt_steps; ++t) {
          // 0, +step, -step, +2 step, -2 step, ...
          const int k = (t + 1) / 2;
          const double tilt = (t % 2 == 1 ? 1.0 : -1.0) * k * options_.tilt_step_rad;
          if (candidate_count_ >= max_candidates_) {
            ++out->rejected[static_cast<int>(RejectReason::kCapacity)];
            ++out->candidates;
            continue;
          }
          GraspCandidate& c = candidates_[candidate_count_++];
          ++out->candidates;
          c.grasp = Grasp{};
          c.grasp.axis = axis;
          c.grasp.sign = sign;
          c.grasp.tilt_rad = tilt;
          Evaluate(target, Rotate(s0, pairs[p].closing_S, tilt), pairs[p], rho, &c);
          if (!c.accepted()) {
            ++out->rejected[static_cast<int>(*c.rejection)];
            continue;
          }
          // Insert into the best-first list (stable: equal scores keep candidate order).
          const int keep = options_.max_grasps;
          int pos = out->count;
          while (pos > 0 && out->grasps[pos - 1].score < c.grasp.score) --pos;
          if (pos >= keep) continue;
          for (int q = std::min(out->count, keep - 1); q > pos; --q)
            out->grasps[q] = out->grasps[q - 1];
          out->grasps[pos] = c.grasp;
          out->count = std::min(out->count + 1, keep);
        }
      }
    }
  }
  if (out->count == 0) {
    // "no grasp: 40 candidates; too_wide 24, approach_angle 16"
    char buf[Status::kReasonCapacity];
    int len = std::snprintf(buf, sizeof(buf), "no grasp: %d candidates;", out->candidates);
    for (int r = 0; r < kRejectReasonCount; ++r) {
      if (out->rejected[r] == 0 || len < 0 || len >= static_cast<int>(sizeof(buf))) continue;
      len += std::snprintf(buf + len, sizeof(buf) - len, " %s %d",
                           ToString(static_cast<RejectReason>(r)), out->rejected[r]);
    }
    out->status = Status::Error(StatusCode::kNotFound, "%s", buf);
  }
  return out->status;
}

}  // namespace sqgrasp
