// Support-plane detection: the plane the objects stand on (the paper's "dominant table
// plane is removed", section "Partial-view Model Completion: Segmentation").
//
// Sequential RANSAC on a deterministic subsample finds up to `max_planes` candidate
// planes; each is least-squares refined on its inliers. The support plane is not simply
// the largest (a back wall can have more points than the table): a candidate must face
// "up" -- world z when the camera pose X_WC is known, else a prior normal in the camera
// frame -- and candidates are ranked by (inliers + points standing above the plane's
// footprint) times the cosine of their tilt. A table seen from far and low can score
// below the floor under it: a parallel candidate facing up that lies more than above_band
// higher than the winner (so it is no object standing on it), with min_inliers and a few
// points standing on it in turn, replaces it (the highest such). The chosen plane is
// refined once more on all inliers of the full cloud. Its normal points towards the camera
// (d > 0), which makes it "up" for every later stage.
//
// Works on organized and unorganized (height 1) clouds alike. Deterministic: the same
// input and seed give the same plane bit for bit. No allocation in Run().
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/core/cloud.hpp"
#include "sqgrasp/core/geometry.hpp"

namespace sqgrasp {

struct PlaneOptions {
  double distance_threshold{0.01};  // inlier band half-width, m
  int max_hypotheses{300};          // RANSAC hypotheses per candidate plane (upper bound)
  int sample_size{4000};            // points in the deterministic subsample
  int max_planes{4};                // candidate planes extracted one after another
  int min_inliers{2000};            // inliers over the full cloud for a support plane
  double max_tilt_deg{40.0};        // largest angle between the plane normal and "up"
  // "Up" in the camera frame when no extrinsics are given: a camera looking down at a
  // table sees its normal pointing up (-y) and back (-z). The default is the normal seen
  // from 60 degrees of elevation, so with max_tilt_deg 40 any elevation from 20 to 100
  // degrees is accepted while a wall seen from 20 degrees or more is not. Normalised on use.
  Eigen::Vector3d prior_normal_C{0.0, -0.5, -0.8660254037844386};
  double above_band{0.3};  // points this far above a candidate (m) count as objects on it
  // The full-cloud refine looks at a share 1 / refine_stride of the blocks of 256 points,
  // spread evenly over the frame with no period (1: all of them); inliers and finite_points
  // are then its counts scaled by the share it skipped.
  int refine_stride{2};
  std::uint64_t seed{1};  // RANSAC PRNG seed

  // OK, or kInvalidArgument naming the first bad value.
  Status Validate() const;
};

// Largest number of vertices kept for the support footprint polygon.
inline constexpr int kMaxFootprintVertices = 260;

struct PlaneInput {
  const OrganizedCloud* cloud{nullptr};
  const RigidTransform* X_WC{nullptr};  // camera pose in the world (z up); null if unknown
};

struct PlaneResult {
  Status status;
  bool found{false};
  Plane plane;           // n.p_C + d = 0, n towards the camera
  int inliers{0};        // points of the full cloud within distance_threshold of the
                         // subsample's plane, on which `plane` is the least-squares fit
                         // (an estimate from the refine's blocks, see refine_stride)
  int finite_points{0};  // finite points in the input (when a candidate plane was found;
                         // the same estimate)
  int candidates{0};     // planes the sequential RANSAC extracted
  double tilt_rad{0.0};  // angle between n and "up" (world z or the prior)
  int hypotheses{0};     // RANSAC hypotheses evaluated, all candidates together
  // The support footprint: the convex hull (counter-clockwise) of the subsample inliers in
  // plane coordinates (q = (e1.p, e2.p)); objects stand inside it.
  Eigen::Vector3d e1{1.0, 0.0, 0.0};
  Eigen::Vector3d e2{0.0, 1.0, 0.0};
  std::array<Eigen::Vector2d, kMaxFootprintVertices> footprint{};
  int footprint_size{0};
};

// Storage for Run, sized once.
class PlaneWorkspace {
 public:
  PlaneWorkspace() = default;
  explicit PlaneWorkspace(const PlaneOptions& options);

 private:
  friend Status RunPlane(const PlaneOptions&, const PlaneInput&, PlaneWorkspace&, PlaneResult*);
  struct Candidate {
    Plane plane;
    int sub_inliers{0};
    bool up{false};  // within max_tilt_deg of up
    int above{0};    // subsample points standing on it (within above_band over its extent)
  };
  std::vector<Point3f> sample_;          // subsample, capacity sample_size
  std::vector<std::int32_t> offsets_;    // per subsample block, its random first pixel
  std::vector<std::int32_t> remaining_;  // indices into sample_ not yet explained
  std::vector<double> remaining_x_, remaining_y_, remaining_z_;  // their coordinates
  std::vector<std::uint8_t> taken_;
  std::vector<Candidate> candidates_;
  std::vector<Eigen::Vector2d> projected_;  // for the footprint hull
  std::vector<Eigen::Vector2d> hull_scratch_;
};

// Finds the support plane of `input.cloud`. A frame without one is a valid answer:
// status kNotFound with the reason (e.g. "no support plane: best plane facing up has 312
// inliers, need 2000"), result->found false. kDegenerate when there are too few points.
Status RunPlane(const PlaneOptions& options, const PlaneInput& input, PlaneWorkspace& workspace,
                PlaneResult* result);

// The "up" direction in the camera frame the plane stage uses: R_WC^T z_W with
// extrinsics, else the normalised prior.
Eigen::Vector3d UpInCamera(const PlaneOptions& options, const RigidTransform* X_WC);

}  // namespace sqgrasp
