// The usual way of building the paper's pipeline with PCL, for the side-by-side benchmark
// (bench_baseline.cpp). One frame, camera frame C throughout:
//
//   input    the finite points of the organized cloud within 1.5 m of the camera (the
//            authors' workspace crop, filterCloud) into a pcl::PointCloud<PointXYZ>;
//            with a voxel leaf, pcl::VoxelGrid on them (the rest runs on the voxels)
//   plane    pcl::SACSegmentation, SACMODEL_PLANE, RANSAC, 1 cm threshold, optimised
//            coefficients (the authors' detectObjectsOnTable); the points 1 cm to 50 cm
//            above it (on the camera's side) are the objects' points
//   normals  (a) only: pcl::NormalEstimation, 30 nearest neighbours
//   segment  (a) pcl::RegionGrowing: 30 neighbours, 3 degrees smoothness, curvature 1.0
//                (the PCL tutorial's values);
//            (b) pcl::SupervoxelClustering + pcl::LCCPSegmentation with the parameters of the
//                authors' code (sq_grasp, sq_fitting/segmentation.h): voxel 7.5 mm, seed
//                3 cm, colour 0, spatial 1, normal 4, no single-camera transform;
//                concavity tolerance 10 degrees, smoothness check (0.1), sanity criterion,
//                k factor 0, min segment size 3;
//            (c) pcl::EuclideanClusterExtraction, 1 cm tolerance.
//            Segments of fewer than min_object_points points (voxels on the grid) are
//            dropped (the authors' th_points = 400 at full resolution).
//   objects  per segment: pcl::StatisticalOutlierRemoval (mean k 5, 0.8 sigma: the
//            authors' cutCloud), then the paper's mirroring (Algorithm 1): every point
//            reflected through the segment's centroid
//   fit      authors_fit.hpp on the visible and mirrored points
//
// Grasp synthesis is not part of this: the benchmark runs sqgrasp's own planner on these
// fits, so that both columns plan the same way.
#pragma once

#include <cstdint>
#include <vector>

#include "sqgrasp/core/cloud.hpp"
#include "sqgrasp/core/geometry.hpp"
#include "sqgrasp/fit/superquadric.hpp"

namespace sqgrasp::baseline {

enum class Segmenter { kRegionGrowing, kLccp, kEuclidean };

struct PclOptions {
  Segmenter segmenter{Segmenter::kRegionGrowing};
  double voxel_leaf{0.0};  // m; 0 = full resolution
  int min_object_points{400};
};

// Wall-clock ms per stage (steady_clock).
struct PclTiming {
  double input_ms{0.0};  // conversion to PCL (+ voxel grid)
  double plane_ms{0.0};
  double normals_ms{0.0};
  double segment_ms{0.0};
  double objects_ms{0.0};  // outlier removal + mirroring, all objects
  double fit_ms{0.0};
  double Total() const {
    return input_ms + plane_ms + normals_ms + segment_ms + objects_ms + fit_ms;
  }
};

struct PclObject {
  // Pixels of the organized input (index v * width + u) of the segment: the segment's own
  // points at full resolution, the input points of its voxels on the grid. Filled after
  // the timed stages, for the quality figures.
  std::vector<std::int32_t> pixels;
  std::vector<Point3f> points_C;  // [0, visible) the filtered segment, then mirrored
  int visible{0};
  bool fitted{false};
  Superquadric sq_C;
  double rms_m{0.0};  // rms radial distance of points_C to the fit
  int evaluations{0};
};

struct PclFrame {
  bool plane_found{false};
  Plane plane_C;     // n towards the camera
  int points_in{0};  // points after input (voxels on the grid)
  int points_above{0};
  std::vector<PclObject> objects;
  PclTiming timing;
};

// Runs the stages above on `cloud` (camera frame, NaN = no reading). Allocates.
void RunPclPipeline(const OrganizedCloud& cloud, const PclOptions& options, PclFrame* frame);

}  // namespace sqgrasp::baseline
