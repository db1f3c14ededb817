// Surface normals over the organized grid (input of the region growing; the paper's VCCS
// supervoxels carry a normal each, here every pixel does).
//
// Integral images of x, y, z and a point count give every pixel a box-smoothed point in
// O(1); the normal is the cross product of the smoothed points' central differences
// along u and v, `tangent_offset` pixels apart, oriented towards the camera: O(1) per pixel
// whatever the smoothing radius (a per-pixel covariance would cost O(radius^2)).
// Depth edges: smoothing and differences never cross a depth step larger than
// `max_depth_step` (relative to z): the box shrinks to 3x3 and then to the raw point, and a
// difference becomes one-sided or shorter. An optional mask restricts both the smoothing
// support and the pixels that get a normal (the pipeline passes "above the support
// plane", so the table does not bend the objects' lower edges).
//
// Needs an organized cloud (height > 1). Pixels without a normal hold NaN. With a mask,
// the work covers only the mask's bounding box (the tables, the smoothing and the
// normals), so pixels that can never be objects cost one look at the mask. No allocation
// in Run().
#pragma once

#include <cstdint>
#include <vector>

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/core/cloud.hpp"

namespace sqgrasp {

struct NormalsOptions {
  int smoothing_radius{3};      // box half-size in pixels: (2r+1)^2 support
  int tangent_offset{3};        // pixels between the points whose difference spans a tangent
  double max_depth_step{0.02};  // a step |dz| > this * z per pixel is a depth edge

  Status Validate() const;
};

struct NormalsInput {
  const OrganizedCloud* cloud{nullptr};
  const std::uint8_t* mask{nullptr};  // width*height, nonzero = use; null = every finite point
};

struct NormalsResult {
  Status status;
  const Point3f* normals{nullptr};  // width*height unit normals (camera frame), NaN = none
  int width{0};
  int height{0};
  int computed{0};  // pixels that got a normal
};

class NormalsWorkspace {
 public:
  NormalsWorkspace() = default;
  NormalsWorkspace(const NormalsOptions& options, int max_width, int max_height);

 private:
  friend Status RunNormals(const NormalsOptions&, const NormalsInput&, NormalsWorkspace&,
                           NormalsResult*);
  // Sets smoothed_ and normals_ back to NaN where the last run wrote them, except in the
  // row spans [span_u0_[v], span_u1_[v]] of a frame W wide and H high, which the next run
  // rewrites; then records those spans as written.
  void ResetOutside(int W, int H);
  int max_width_{0};
  int max_height_{0};
  // Per row, the inclusive span of the mask's pixels in this run (u1 < u0: none), and the
  // spans the last run wrote in a frame `written_width_` wide and `written_height_` high;
  // smoothed_ and normals_ are NaN everywhere else.
  std::vector<std::int32_t> span_u0_, span_u1_;
  std::vector<std::int32_t> written_u0_, written_u1_;
  int written_width_{0};
  int written_height_{0};
  // Summed-area tables of x, y, z and the point count over the mask's bounding box, a ring
  // of sum_rows_ rows of at most W+1 cells (the rows the smoothing of one row reads), one
  // cell per entry so that a box's four corners are four loads; doubles keep 300k summed
  // metres exact enough.
  struct SumCell {
    double x, y, z;
    std::int32_t n;
  };
  int sum_rows_{0};
  std::vector<SumCell> sums_;
  std::vector<Point3f> smoothed_;
  std::vector<Point3f> normals_;
};

Status RunNormals(const NormalsOptions& options, const NormalsInput& input,
                  NormalsWorkspace& workspace, NormalsResult* result);

}  // namespace sqgrasp
