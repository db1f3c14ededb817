// A picture of what one frame saw and decided, drawn over the camera image (colour darkened
// where there is no depth reading, or shaded depth): the support
// plane's pixels tinted, each segmented object in its own colour with its id, the fitted
// superquadric's silhouette outline (solid where it is in front of what the camera
// measured, lighter and dashed where the measured scene is nearer: the hidden part), the
// frame's best grasp as a two-finger gripper (fingers, palm, approach arrow from the
// pre-grasp, a ring at the TCP), the other accepted grasps lighter, optionally the rejected
// candidates in red (approach towards the object's centre, and the contacts when the
// candidate got that far) with a legend of reasons, a label under each object without a grasp
// saying why, and a caption naming the chosen object.
//
// Colours: object k ObjectColor(k) (the same as its mesh in the PLY scene), the best grasp
// kBestGraspColor, the others kGraspColor, rejected kRejectedColor.
//
// Projection: the intrinsics of the cloud itself (RecoverIntrinsics for organized clouds
// whose file does not state them). Points in the result's output frame F are taken to the
// camera by X_FC^-1.
//
// OverlayRenderer is sized once from the capacities; Render() allocates nothing, so a
// frame loop can take snapshots (the PNG is then written by io::PngWriter, also
// allocation-free). The same inputs give the same pixels.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/core/capacities.hpp"
#include "sqgrasp/core/cloud.hpp"
#include "sqgrasp/draw/image.hpp"
#include "sqgrasp/grasp/gripper.hpp"
#include "sqgrasp/grasp/planner.hpp"
#include "sqgrasp/pipeline/pipeline.hpp"
#include "sqgrasp/pipeline/pipeline_options.hpp"

namespace sqgrasp::draw {

inline constexpr Rgb kBestGraspColor{40, 230, 40};
inline constexpr Rgb kGraspColor{250, 215, 30};
inline constexpr Rgb kRejectedColor{235, 35, 35};
inline constexpr Rgb kPlaneTint{60, 110, 255};
// Distinct colours per object index (cycled).
Rgb ObjectColor(int k);

// Pinhole intrinsics that reproduce an organized cloud's points: the least-squares fit of
// u = fx x/z + cx and v = fy y/z + cy over its finite points (pixel centres at integers).
// kDegenerate when the cloud is not organized or its points do not span a camera (fewer
// than 100 finite points, or no spread in x/z or y/z); kInvalidArgument when the fit's
// residual exceeds 0.5 pixel (the points are not a pinhole image of the grid). No allocation.
Status RecoverIntrinsics(const OrganizedCloud& cloud, Intrinsics* out);

struct OverlayOptions {
  bool rejected{false};         // draw rejected candidates and the legend of reasons
  bool timing{false};           // the frame's total time in the caption (bytes then vary)
  double plane_band{0.012};     // pixels within this distance of the support plane are tinted, m
  double hidden_margin{0.015};  // outline hidden where the measured depth is nearer by this, m
  int outline_rings{48};        // superquadric surface samples: rings of constant eta
  int outline_segments{96};     // ... and points per ring
  int max_accepted_drawn{4};    // accepted grasps drawn per object besides the best
  // 0: the background as it is; else each of its channels rounded to this many levels
  // (2..255), which makes much smaller PNG files of real colour images.
  int background_levels{0};
};

// Candidates to draw in red (Render with options.rejected); `object` is their object index.
struct RejectedGrasp {
  int object{0};
  GraspCandidate candidate;
};

class OverlayRenderer {
 public:
  // Image and masks for frames up to capacities.frame_width x frame_height.
  OverlayRenderer(const Capacities& capacities, const GripperOptions& gripper);

  // Draws `frame`'s result (made from `cloud`) into image(). `rejected` (n of them, may be
  // null) are drawn only with options.rejected. kInvalidArgument when the cloud is not
  // organized or does not fit the capacities. No allocation.
  Status Render(const OrganizedCloud& cloud, const FrameResult& frame, const Intrinsics& intrinsics,
                const OverlayOptions& options, const RejectedGrasp* rejected = nullptr,
                int rejected_count = 0);

  const Image& image() const { return image_; }

 private:
  void DrawBackground(const OrganizedCloud& cloud);
  void DrawOutline(const OrganizedCloud& cloud, const Superquadric& sq_C, Rgb color,
                   const OverlayOptions& options);
  void DrawGripper(const Grasp& g_F, Rgb color, int thickness, double opacity, bool arrow);

  GripperOptions gripper_;
  Image image_;
  std::vector<float> depth_;           // superquadric depth per pixel (one object at a time)
  std::vector<std::uint8_t> mask_;     // 1 where the superquadric covers the pixel
  std::vector<Eigen::Vector3d> ring_;  // one ring of surface points, camera frame
  Intrinsics intrinsics_;
  RigidTransform X_CF_{RigidTransform::Identity()};
};

// The candidates Plan() rejected for every object of the frame, re-planned with the
// pipeline's own options on the frame's superquadrics and points (as the pipeline plans).
// Allocates: for pictures at the edge, not for the frame loop.
std::vector<RejectedGrasp> ReplanRejected(const PipelineOptions& options, const FrameResult& frame);

}  // namespace sqgrasp::draw
