// One frame through every stage: support plane -> candidates + normals -> segmentation ->
// per object: outliers -> pose -> mirroring (the paper's Algorithm 1, "CompleteCloud") ->
// superquadric fit -> grasp synthesis over all objects.
//
// A Pipeline is built once from PipelineOptions: it owns one workspace per stage, sized
// from options.capacities, and ProcessFrame() never allocates. Results land in a FrameResult
// made once by MakeResult() and reused every frame. Each stage's status is recorded in the
// result, not thrown; ProcessFrame returns kOk when objects were found, kNotFound (with the
// reason, e.g. "no support plane: ...") for a valid frame without objects, and another code
// only for a broken contract (frame larger than the capacities).
//
// Frames: every stage works in the camera frame C. The output frame F is the world W when
// extrinsics X_WC are configured, else C; X_FO and plane_F are given in it.
//
// Unorganized input (height 1): plane, pose and mirroring run; there is no grid to grow
// regions over, so all points over the support plane inside the workspace are taken as
// one object (the case of a pre-segmented object cloud), which FrameResult::segment's
// status says.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/core/cloud.hpp"
#include "sqgrasp/fit/fitter.hpp"
#include "sqgrasp/grasp/planner.hpp"
#include "sqgrasp/perception/mirror.hpp"
#include "sqgrasp/perception/normals.hpp"
#include "sqgrasp/perception/outliers.hpp"
#include "sqgrasp/perception/plane.hpp"
#include "sqgrasp/perception/pose.hpp"
#include "sqgrasp/perception/regions.hpp"
#include "sqgrasp/perception/segment.hpp"
#include "sqgrasp/pipeline/pipeline_options.hpp"

namespace sqgrasp {

// Wall-clock time per stage of the last frame, ms (std::chrono::steady_clock). Per-object
// stages are summed over the objects. Data for benchmarks and logs, never asserted on.
struct StageTiming {
  double plane_ms{0.0};
  double normals_ms{0.0};  // candidate mask + normals
  double segment_ms{0.0};
  double outliers_ms{0.0};
  double pose_ms{0.0};
  double mirror_ms{0.0};
  double fit_ms{0.0};    // superquadric fit
  double grasp_ms{0.0};  // grasp synthesis, all objects (surface sampling included)
  double total_ms{0.0};
};

struct DetectedObject {
  int id{0};
  // Segmentation: the object's pixel indices (views into the pipeline, valid until the
  // next frame) and inclusive bounds u0, v0, u1, v1 (organized input only).
  const std::int32_t* pixels{nullptr};
  int pixel_count{0};
  bool has_bbox{false};
  std::array<int, 4> bbox_px{};
  OutlierResult outliers;
  PoseResult pose;                                  // X_CO, extent, both centres
  RigidTransform X_FO{RigidTransform::Identity()};  // pose in the output frame
  MirrorResult mirror;
  // The completed cloud, camera frame: points[0, visible) seen, [visible, total) mirrored.
  ObjectCloud cloud;
  Status status;  // the first per-object stage that failed, with its reason
  // Left out by a FrameBudget's deadline (status and grasps.status say "deadline: ...");
  // always false without a budget.
  bool deferred{false};
  // The pose's centre (X_FO) lies inside workspace.reach (always true without a reach). An
  // object out of reach is fitted (an obstacle for its neighbours' grasps) but gets no
  // grasp: grasps.status is kNotFound, "out_of_reach: ...".
  bool in_reach{true};
  // The superquadric fitted to the completed cloud (fit/fitter.hpp): fit.sq is in the camera
  // frame, sq_F in the output frame. Valid when fit.status is OK.
  FitResult fit;
  Superquadric sq_F;
  // Grasp synthesis (grasp/planner.hpp) in the output frame: the best grasps first, the counts of
  // rejected candidates by reason; status kNotFound with the reason when there is none.
  GraspSet grasps;
};

struct FrameResult {
  FrameResult() = default;
  // Allocates every buffer once: max_objects objects of max_points_per_object points.
  explicit FrameResult(const Capacities& capacities);

  Status status;  // overall: kOk, or why there are no objects
  int width{0};
  int height{0};
  bool organized{false};
  bool output_in_world{false};  // F = W (extrinsics configured) or F = C
  RigidTransform X_FC{RigidTransform::Identity()};
  PlaneResult plane;      // camera frame
  Plane plane_F;          // the support plane in the output frame (valid when plane.found)
  SegmentResult segment;  // after the region pass (regions.hpp) when it split objects
  RegionResult regions;
  std::vector<DetectedObject> objects;  // capacity max_objects; [0, object_count) valid
  int object_count{0};
  // The best grasp of the frame: objects[best_object].grasps.grasps[best_grasp], the
  // highest score over the objects whose fit's rms residual is within grasp.max_fit_rms
  // (over all objects when none of those has a grasp), or -1 with best_status saying why.
  int best_object{-1};
  int best_grasp{-1};
  Status best_status;
  StageTiming timing;
  // Objects left out by a FrameBudget's deadline (0 without a budget), and the order the
  // per-object stages took the objects in (index order without a deadline).
  int deferred_count{0};
  std::vector<int> object_order;  // capacity max_objects; [0, object_count) valid
};

// The stages of a frame, for a FrameMonitor.
enum class PipelineStage : std::uint8_t {
  kPlane,
  kNormals,  // candidate mask + normals
  kSegment,
  kOutliers,
  kPose,
  kMirror,
  kFit,
  kGrasp,  // grasp synthesis: the scene once (object -1), then one span per object planned
};
inline constexpr int kPipelineStageCount = 8;
const char* ToString(PipelineStage stage);

// Sees each stage's span as it ends: steady_clock nanoseconds since its epoch; object is the
// object's index for per-object stages, -1 for whole-frame ones. Must not allocate.
class FrameMonitor {
 public:
  virtual ~FrameMonitor() = default;
  virtual void OnStage(PipelineStage stage, int object, std::int64_t start_ns,
                       std::int64_t end_ns) = 0;
};

// The hooks of a per-frame loop (runtime/), all off by default; ProcessFrame without one is
// bounded only by budgets of points and iterations, so its output depends on the frame
// alone.
//
// With deadline_ns > 0 (steady_clock nanoseconds since its epoch) the per-object stages
// (outliers -> pose -> mirror -> fit) and then grasp planning take the objects in priority
// order and take no further object once the clock has passed the deadline, so that a frame
// overruns it by at most one object's fit and one object's grasp planning; the first object
// of the order is always taken (each frame makes progress, however slow its early stages).
// Priority: first the objects whose pixel bounding box contains one of `first_px` (u, v pairs:
// where the objects left out last frame were), then by pixel count, largest first, then by index.
// Objects left out get deferred = true and the reason "deadline: ...".
struct FrameBudget {
  std::int64_t deadline_ns{0};            // 0 = no deadline
  const std::int32_t* first_px{nullptr};  // first_count (u, v) pairs
  int first_count{0};
  FrameMonitor* monitor{nullptr};  // may be null
};

class Pipeline {
 public:
  // Validates every stage's options first (throws std::invalid_argument with the reason:
  // this is start-up, not the per-frame path), then sizes all workspaces.
  explicit Pipeline(const PipelineOptions& options);

  // A result sized for this pipeline; make it once and reuse it.
  FrameResult MakeResult() const { return FrameResult(options_.capacities); }

  // Runs every stage on `cloud` (camera frame). No allocation.
  Status ProcessFrame(const OrganizedCloud& cloud, FrameResult* result);
  // The same under a per-frame loop's budget and monitor (FrameBudget). No allocation.
  Status ProcessFrame(const OrganizedCloud& cloud, FrameResult* result, const FrameBudget& budget);

  const PipelineOptions& options() const { return options_; }

 private:
  // Grasp synthesis on the fitted objects of `result` (objects [0, object_count)).
  void RunGrasps(FrameResult* result, const FrameBudget& budget);
  // result->object_order for this frame: index order, or the budget's priority order.
  void OrderObjects(FrameResult* result, const FrameBudget& budget) const;

  PipelineOptions options_;  // first member: validated before any workspace is sized
  PlaneWorkspace plane_ws_;
  CandidateMask candidates_;
  NormalsWorkspace normals_ws_;
  SegmentWorkspace segment_ws_;
  RegionWorkspace regions_ws_;
  OutlierWorkspace outlier_ws_;
  PoseWorkspace pose_ws_;
  SuperquadricFitter fitter_;
  GraspPlanner grasp_planner_;
  std::vector<Superquadric> grasp_objects_;        // the frame's superquadrics, contiguous
  std::unique_ptr<bool[]> grasp_enabled_;          // which of them exist
  std::vector<std::int32_t> unorganized_indices_;  // the one-object fallback's pixel list
};

}  // namespace sqgrasp
