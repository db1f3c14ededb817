// Object pose: plane projection, convex hull, rotating calipers (paper, "Pose estimation").
#include "sqgrasp/perception/pose.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace sqgrasp {

Status PoseOptions::Validate() const {
  if (hull_bins < 4 || hull_bins > 4096) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "pose.hull_bins must be in [4, 4096], got %d", hull_bins);
  }
  if (min_points < 3) {
    return Status::Error(StatusCode::kInvalidArgument, "pose.min_points must be >= 3, got %d",
                         min_points);
  }
  return Status::Ok();
}

PoseWorkspace::PoseWorkspace(const PoseOptions& options, int max_points)
    : projected_(static_cast<std::size_t>(std::max(max_points, 1))),
      extremes_(static_cast<std::size_t>(2 * options.hull_bins + 2)),
      hull_(static_cast<std::size_t>(2 * options.hull_bins + 3)),
      max_points_(max_points) {}

Status RunPose(const PoseOptions& options, const PoseInput& input, PoseWorkspace& ws,
               PoseResult* result) {
  *result = PoseResult{};
  if (input.count > ws.max_points_) {
    result->status =
        Status::Error(StatusCode::kCapacityExceeded, "pose: %d points exceed the workspace's %d",
                      input.count, ws.max_points_);
    return result->status;
  }
  if (static_cast<int>(ws.extremes_.size()) < 2 * options.hull_bins + 2) {
    result->status =
        Status::Error(StatusCode::kInvalidArgument,
                      "pose: workspace built for fewer hull bins than %d", options.hull_bins);
    return result->status;
  }
  if (input.count < options.min_points) {
    result->status = Status::Error(StatusCode::kDegenerate, "pose: %d points, need %d", input.count,
                                   options.min_points);
    return result->status;
  }
  const Eigen::Vector3d n = input.plane.n.normalized();
  const double d = input.plane.d;
  const Eigen::Vector3d x_hint_C(1.0, 0.0, 0.0);
  const Eigen::Matrix3d R_plane = FrameFromZX(n, x_hint_C);
  const Eigen::Vector3d e1 = R_plane.col(0);
  const Eigen::Vector3d e2 = R_plane.col(1);

  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double h_max = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < input.count; ++i) {
    const Eigen::Vector3d p = input.points_C[i].cast<double>();
    sum += p;
    h_max = std::max(h_max, n.dot(p) + d);
    ws.projected_[i] = Eigen::Vector2d(e1.dot(p), e2.dot(p));
  }
  const int extra = input.hull_points_C == nullptr
                        ? 0
                        : std::clamp(input.hull_count, 0, ws.max_points_ - input.count);
  for (int i = 0; i < extra; ++i) {
    const Eigen::Vector3d p = input.hull_points_C[i].cast<double>();
    h_max = std::max(h_max, n.dot(p) + d);
    ws.projected_[input.count + i] = Eigen::Vector2d(e1.dot(p), e2.dot(p));
  }
  const int ne = ColumnExtremes2d(ws.projected_.data(), input.count + extra, options.hull_bins,
                                  ws.extremes_.data());
  const int h = ConvexHull2d(ws.extremes_.data(), ne, ws.hull_.data());
  const Rectangle2d rect = MinAreaRectangle(ws.hull_.data(), h);
  // The circle is fitted to the camera-facing half of the hull only: there the hull is the
  // side wall's silhouette, while the far rim of a top face loses pixels to the depth edge
  // (mixed pixels, dropouts) and pulls a whole-hull fit towards the camera. The half is a
  // contiguous run of the counter-clockwise hull, closed by a chord like a half-seen disc.
  // The half is split at a first fit to the whole hull (the rectangle's centre sits r / 2
  // towards the camera when only the near half is seen, and would cut the arc short).
  // extremes_ is free once the hull is built and holds at least h points.
  const Circle2d whole = FitCircle(ws.hull_.data(), h);
  const Eigen::Vector2d split = whole.radius > 0.0 ? whole.centre : rect.centre;
  const Eigen::Vector2d toward = -split;  // the camera (plane origin) seen from it
  auto near = [&](int i) { return (ws.hull_[(i + h) % h] - split).dot(toward) > 0.0; };
  int first = -1;
  for (int i = 0; i < h && first < 0; ++i) {
    if (near(i) && !near(i - 1)) first = i;
  }
  int nh = 0;
  if (first < 0 && h > 0 && near(0)) {
    for (int i = 0; i < h; ++i) ws.extremes_[nh++] = ws.hull_[i];  // all of it faces us
  } else if (first >= 0) {
    for (int i = first; near(i) && nh < h; ++i) ws.extremes_[nh++] = ws.hull_[i % h];
  }
  const Circle2d circle = FitCircle(ws.extremes_.data(), nh);
  const double ratio = rect.length > 0.0 ? circle.radius / rect.length : 0.0;
  const bool round = circle.radius > 0.0 && circle.arc >= kCircleMinArc &&
                     circle.on_fraction >= kCircleMinOnFraction && ratio >= kCircleMinRatio &&
                     ratio <= kCircleMaxRatio && rect.width >= kCircleMinWidth * circle.radius;

  Eigen::Vector3d x_O = rect.axis.x() * e1 + rect.axis.y() * e2;
  if (x_O.dot(x_hint_C) < 0.0) x_O = -x_O;
  Eigen::Matrix3d R_CO;
  R_CO.col(0) = x_O.normalized();
  R_CO.col(1) = n.cross(R_CO.col(0));
  R_CO.col(2) = n;

  const double height = std::max(h_max, 0.0);
  result->height = height;
  result->hull_vertices = h;
  result->extent = Eigen::Vector3d(rect.length, rect.width, height);
  result->centre_paper_C = sum / input.count;
  // A point with plane coordinates (cx, cy) on the plane is cx e1 + cy e2 - d n.
  const Eigen::Vector3d lift = (0.5 * height - d) * n;
  result->centre_rectangle_C = rect.centre.x() * e1 + rect.centre.y() * e2 + lift;
  result->footprint_round = round;
  result->circle_radius = circle.radius;
  result->circle_arc = circle.arc;
  result->circle_on_fraction = circle.on_fraction;
  result->centre_footprint_C =
      round ? Eigen::Vector3d(circle.centre.x() * e1 + circle.centre.y() * e2 + lift)
            : result->centre_rectangle_C;
  result->X_CO = RigidTransform::Identity();
  result->X_CO.linear() = R_CO;
  result->X_CO.translation() =
      options.centre == CentreMethod::kPaper ? result->centre_paper_C : result->centre_footprint_C;
  result->status = Status::Ok();
  return result->status;
}

}  // namespace sqgrasp
