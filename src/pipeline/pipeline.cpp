// The per-frame perception loop over preallocated workspaces.
#include "sqgrasp/pipeline/pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <stdexcept>
#include <string>

namespace sqgrasp {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

std::int64_t Ns(Clock::time_point t) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
}

// Reports [start, now) to the budget's monitor, if any.
void Report(const FrameBudget& budget, PipelineStage stage, int object, Clock::time_point start) {
  if (budget.monitor != nullptr)
    budget.monitor->OnStage(stage, object, Ns(start), Ns(Clock::now()));
}

bool PastDeadline(const FrameBudget& budget) {
  return budget.deadline_ns > 0 && Ns(Clock::now()) >= budget.deadline_ns;
}

const FrameBudget kNoBudget{};

void Check(const Status& s) {
  if (!s.ok()) throw std::invalid_argument(s.reason());
}

}  // namespace

const char* ToString(PipelineStage stage) {
  switch (stage) {
    case PipelineStage::kPlane:
      return "plane";
    case PipelineStage::kNormals:
      return "normals";
    case PipelineStage::kSegment:
      return "segment";
    case PipelineStage::kOutliers:
      return "outliers";
    case PipelineStage::kPose:
      return "pose";
    case PipelineStage::kMirror:
      return "mirror";
    case PipelineStage::kFit:
      return "fit";
    case PipelineStage::kGrasp:
      return "grasp";
  }
  return "?";
}

FrameResult::FrameResult(const Capacities& capacities) {
  objects.resize(static_cast<std::size_t>(capacities.max_objects));
  object_order.resize(static_cast<std::size_t>(capacities.max_objects));
  for (DetectedObject& o : objects) o.cloud = ObjectCloud(capacities.max_points_per_object);
}

Status PipelineOptions::Validate() const {
  const Status checks[] = {plane.Validate(),   normals.Validate(),   segment.Validate(),
                           regions.Validate(), workspace.Validate(), outliers.Validate(),
                           pose.Validate(),    fit.Validate(),       gripper.Validate(),
                           grasp.Validate()};
  for (const Status& s : checks) {
    if (!s.ok()) return s;
  }
  if (capacities.max_objects < 1 || capacities.max_points_per_object < 16) {
    return Status::Error(StatusCode::kInvalidArgument,
                         "capacities: need max_objects >= 1, max_points_per_object >= 16");
  }
  return Status::Ok();
}

namespace {

// The options, or std::invalid_argument with the first failure's reason.
const PipelineOptions& Validated(const PipelineOptions& options) {
  Check(options.Validate());
  return options;
}

}  // namespace

Pipeline::Pipeline(const PipelineOptions& options)
    : options_(Validated(options)),
      plane_ws_(options.plane),
      candidates_(options.capacities.frame_width * options.capacities.frame_height),
      normals_ws_(options.normals, options.capacities.frame_width, options.capacities.frame_height),
      segment_ws_(options.capacities.frame_width, options.capacities.frame_height,
                  options.capacities.max_objects),
      regions_ws_(options.capacities.frame_width, options.capacities.frame_height,
                  options.capacities.max_objects),
      outlier_ws_(options.outliers, options.capacities.max_points_per_object),
      pose_ws_(options.pose, options.capacities.max_points_per_object),
      fitter_(options.fit, options.capacities.max_points_per_object),
      grasp_planner_(options.gripper, options.grasp, options.capacities),
      grasp_objects_(static_cast<std::size_t>(options.capacities.max_objects)),
      grasp_enabled_(new bool[static_cast<std::size_t>(options.capacities.max_objects)]()),
      unorganized_indices_(static_cast<std::size_t>(options.capacities.frame_width) *
                           options.capacities.frame_height) {
  // The objects' clouds are in the camera frame: the camera is at its origin.
  fitter_.SetViewpoint(Eigen::Vector3d::Zero());
}

void Pipeline::OrderObjects(FrameResult* result, const FrameBudget& budget) const {
  const int n = result->object_count;
  int* order = result->object_order.data();
  for (int k = 0; k < n; ++k) order[k] = k;
  if (budget.deadline_ns <= 0) return;
  auto carried = [&](int k) {
    const DetectedObject& o = result->objects[k];
    if (!o.has_bbox) return false;
    for (int i = 0; i < budget.first_count; ++i) {
      const std::int32_t u = budget.first_px[2 * i];
      const std::int32_t v = budget.first_px[2 * i + 1];
      if (u >= o.bbox_px[0] && u <= o.bbox_px[2] && v >= o.bbox_px[1] && v <= o.bbox_px[3]) {
        return true;
      }
    }
    return false;
  };
  // Insertion sort: at most max_objects, no allocation, stable.
  for (int i = 1; i < n; ++i) {
    const int k = order[i];
    const bool ck = carried(k);
    int j = i;
    while (j > 0) {
      const int p = order[j - 1];
      const bool cp = carried(p);
      const bool before =
          ck != cp ? ck : result->objects[k].pixel_count > result->objects[p].pixel_count;
      if (!before) break;
      order[j] = p;
      --j;
    }
    order[j] = k;
  }
}

void Pipeline::RunGrasps(FrameResult* result, const FrameBudget& budget) {
  const Clock::time_point t = Clock::now();
  const int n = result->object_count;
  for (int k = 0; k < n; ++k) {
    const DetectedObject& o = result->objects[k];
    grasp_objects_[k] = o.sq_F;
    grasp_enabled_[k] = o.status.ok() && o.fit.status.ok();
  }
  // Up: world z with extrinsics, else the support normal (plane_F is then in the camera frame).
  const Eigen::Vector3d up = result->output_in_world ? Eigen::Vector3d::UnitZ() : result->plane_F.n;
  const Status scene =
      grasp_planner_.SetScene(grasp_objects_.data(), n, result->plane_F, up, grasp_enabled_.get());
  grasp_planner_.SetViewpoint(result->X_FC.translation());
  // Every object's points first: they are obstacles for the others' grasps.
  for (int k = 0; k < n && scene.ok(); ++k) {
    const ObjectCloud& c = result->objects[k].cloud;
    if (grasp_enabled_[k]) {
      grasp_planner_.SetObjectPoints(k, c.points.data(), c.total, result->X_FC, c.visible)
          .IgnoreError();
    }
  }
  Report(budget, PipelineStage::kGrasp, -1, t);
  // Best: the highest score, objects whose fit explains their points first.
  double best_score = -1.0;
  int planned = 0;
  for (int i = 0; i < n; ++i) {
    const int k = result->object_order[i];
    GraspSet& g = result->objects[k].grasps;
    if (grasp_enabled_[k] && scene.ok() && planned > 0 && PastDeadline(budget)) {
      DetectedObject& o = result->objects[k];
      g.count = 0;
      g.candidates = 0;
      g.rejected.fill(0);
      g.status = Status::Error(StatusCode::kTimeout, "deadline: no time left for its grasps");
      if (!o.deferred) {
        o.deferred = true;
        ++result->deferred_count;
      }
      continue;
    }
    if (!scene.ok() || !grasp_enabled_[k]) {
      g.count = 0;
      g.candidates = 0;
      g.rejected.fill(0);
      g.status = !scene.ok() ? scene
                             : Status::Error(StatusCode::kNotFound,
                                             "no grasp: the object has no superquadric");
      continue;
    }
    if (!result->objects[k].in_reach) {
      const Eigen::Vector3d c = result->objects[k].X_FO.translation();
      g.count = 0;
      g.candidates = 0;
      g.rejected.fill(0);
      g.status = Status::Error(StatusCode::kNotFound,
                               "out_of_reach: centre (%.3f, %.3f, %.3f) m outside workspace.reach",
                               c.x(), c.y(), c.z());
      continue;
    }
    ++planned;
    const Clock::time_point plan_start = Clock::now();
    grasp_planner_.Plan(k, &g).IgnoreError();
    Report(budget, PipelineStage::kGrasp, k, plan_start);
    const bool trusted = result->objects[k].fit.rms_residual <= options_.grasp.max_fit_rms;
    const double rank = g.count > 0 ? g.grasps[0].score + (trusted ? 1.0 : 0.0) : -1.0;
    if (g.count > 0 && rank > best_score) {
      best_score = rank;
      result->best_object = k;
      result->best_grasp = 0;
    }
  }
  if (result->best_object < 0) {
    result->best_status = n == 0 ? Status::Error(StatusCode::kNotFound, "no grasp: no objects")
                                 : Status::Error(StatusCode::kNotFound,
                                                 "no grasp on any of %d objects (object 0: %s)", n,
                                                 result->objects[0].grasps.status.reason());
  }
  result->timing.grasp_ms += MsSince(t);
}

Status Pipeline::ProcessFrame(const OrganizedCloud& cloud, FrameResult* result) {
  return ProcessFrame(cloud, result, kNoBudget);
}

Status Pipeline::ProcessFrame(const OrganizedCloud& cloud, FrameResult* result,
                              const FrameBudget& budget) {
  result->deferred_count = 0;
  result->best_object = -1;
  result->best_grasp = -1;
  result->best_status = Status::Error(StatusCode::kNotFound, "no grasp: no objects");
  const Clock::time_point frame_start = Clock::now();
  const Capacities& cap = options_.capacities;
  result->timing = StageTiming{};
  result->object_count = 0;
  result->width = cloud.width();
  result->height = cloud.height();
  result->organized = cloud.organized();
  result->output_in_world = options_.camera.has_extrinsics;
  result->X_FC = options_.camera.has_extrinsics ? options_.camera.X_WC : RigidTransform::Identity();
  result->segment = SegmentResult{};
  result->regions = RegionResult{};
  auto finish = [&](Status s) {
    result->status = s;
    result->timing.total_ms = MsSince(frame_start);
    return s;
  };
  if (static_cast<int>(result->objects.size()) < cap.max_objects) {
    return finish(Status::Error(StatusCode::kInvalidArgument,
                                "frame result not made by this pipeline's MakeResult()"));
  }
  const std::size_t pixels = cloud.size();
  const bool fits = cloud.organized()
                        ? cloud.width() <= cap.frame_width && cloud.height() <= cap.frame_height
                        : pixels <= static_cast<std::size_t>(cap.frame_width) * cap.frame_height;
  if (!fits) {
    return finish(Status::Error(StatusCode::kCapacityExceeded,
                                "frame %dx%d exceeds the configured %dx%d", cloud.width(),
                                cloud.height(), cap.frame_width, cap.frame_height));
  }

  // 1. Support plane.
  Clock::time_point t = Clock::now();
  const PlaneInput plane_in{&cloud,
                            options_.camera.has_extrinsics ? &options_.camera.X_WC : nullptr};
  const Status plane_status = RunPlane(options_.plane, plane_in, plane_ws_, &result->plane);
  result->timing.plane_ms = MsSince(t);
  Report(budget, PipelineStage::kPlane, -1, t);
  if (!plane_status.ok()) return finish(plane_status);
  const Plane& plane = result->plane.plane;
  result->plane_F.n = result->X_FC.linear() * plane.n;
  result->plane_F.d = plane.d - result->plane_F.n.dot(result->X_FC.translation());

  // 2. Candidates over the plane, and normals over them.
  t = Clock::now();
  Status s = MarkCandidates(options_.workspace, cloud, result->plane, &candidates_, &result->X_FC);
  if (!s.ok()) return finish(s);
  NormalsResult normals;
  if (cloud.organized()) {
    s = RunNormals(options_.normals, NormalsInput{&cloud, candidates_.data()}, normals_ws_,
                   &normals);
    if (!s.ok()) return finish(s);
  }
  result->timing.normals_ms = MsSince(t);
  Report(budget, PipelineStage::kNormals, -1, t);

  // 3. Segmentation (organized), or all candidates as one object (unorganized).
  t = Clock::now();
  int object_count = 0;
  if (cloud.organized()) {
    const SegmentInput segment_in{
        &cloud, &candidates_, &normals, &plane, options_.workspace.max_height, &result->plane};
    s = RunSegment(options_.segment, segment_in, segment_ws_, &result->segment);
    if (!s.ok()) return finish(s);
    // ---- region pass (regions.hpp): objects standing on or beside another split ----
    s = RunRegions(options_.regions, RegionInput{&cloud, &normals, &plane}, regions_ws_,
                   &result->segment, &result->regions);
    if (!s.ok()) return finish(s);
    // ---- end of the region pass ----
    object_count = result->segment.object_count;
    for (int k = 0; k < object_count; ++k) {
      const ObjectSpan& span = result->segment.objects[k];
      DetectedObject& o = result->objects[k];
      o.pixels = result->segment.pixel_indices + span.offset;
      o.pixel_count = span.count;
      o.has_bbox = true;
      o.bbox_px = span.bbox_px;
    }
  } else {
    int n = 0;
    const std::uint8_t* mask = candidates_.data();
    for (std::size_t i = 0; i < pixels; ++i) {
      if (mask[i]) unorganized_indices_[n++] = static_cast<std::int32_t>(i);
    }
    result->segment.status = Status::Error(
        StatusCode::kInvalidArgument,
        "unorganized input: no grid to segment, the %d points over the plane are one object", n);
    result->segment.candidate_pixels = n;
    if (n >= options_.segment.min_region_pixels) {
      object_count = 1;
      DetectedObject& o = result->objects[0];
      o.pixels = unorganized_indices_.data();
      o.pixel_count = n;
      o.has_bbox = false;
      o.bbox_px = {};
    }
  }
  result->timing.segment_ms = MsSince(t);
  Report(budget, PipelineStage::kSegment, -1, t);

  // 4. Per object: outliers -> pose -> mirror -> fit, in the budget's order.
  result->object_count = object_count;
  OrderObjects(result, budget);
  for (int i = 0; i < object_count; ++i) {
    const int k = result->object_order[i];
    DetectedObject& o = result->objects[k];
    o.id = k;
    o.status = Status::Ok();
    o.deferred = false;
    o.in_reach = true;
    o.outliers = OutlierResult{};
    o.pose = PoseResult{};
    o.mirror = MirrorResult{};
    o.fit = FitResult{};
    o.fit.status = Status::Error(StatusCode::kNotFound, "not fitted: no pose");
    // The first object in priority order always runs: every frame makes progress.
    if (i > 0 && PastDeadline(budget)) {
      o.deferred = true;
      ++result->deferred_count;
      o.status = Status::Error(StatusCode::kTimeout, "deadline: left out, first next frame");
      o.fit.status = o.status;
      o.cloud.visible = 0;
      o.cloud.total = 0;
      continue;
    }
    t = Clock::now();
    const OutlierInput out_in{&cloud, o.pixels, o.pixel_count, 0};
    const Status os = RunOutliers(options_.outliers, out_in, outlier_ws_, &o.cloud, &o.outliers);
    // An outlier budget overflow keeps the points unfiltered: worth reporting, not fatal.
    if (!os.ok()) o.status = os;
    result->timing.outliers_ms += MsSince(t);
    Report(budget, PipelineStage::kOutliers, k, t);

    t = Clock::now();
    const PoseInput pose_in{o.cloud.points.data(), o.cloud.visible, plane, o.outliers.silhouette,
                            o.outliers.silhouette_count};
    const Status ps = RunPose(options_.pose, pose_in, pose_ws_, &o.pose);
    // The silhouette's points live in the outlier workspace, which the next object
    // overwrites: the result keeps their count only.
    o.outliers.silhouette = nullptr;
    result->timing.pose_ms += MsSince(t);
    Report(budget, PipelineStage::kPose, k, t);
    if (!ps.ok()) {
      o.status = ps;
      continue;
    }
    o.X_FO = result->X_FC * o.pose.X_CO;
    o.in_reach = options_.workspace.reach.Contains(o.X_FO.translation(), 0.0);

    t = Clock::now();
    const Status ms = RunMirror(options_.mirror, MirrorInput{o.pose.X_CO}, &o.cloud, &o.mirror);
    result->timing.mirror_ms += MsSince(t);
    Report(budget, PipelineStage::kMirror, k, t);
    if (!ms.ok()) o.status = ms;

    // The superquadric on the completed cloud, resting on the support plane.
    t = Clock::now();
    const Status fs = fitter_.Fit(o.cloud.points.data(), o.cloud.total, o.pose.X_CO, &o.fit, &plane,
                                  o.cloud.visible);
    result->timing.fit_ms += MsSince(t);
    Report(budget, PipelineStage::kFit, k, t);
    if (fs.ok()) {
      o.sq_F.shape = o.fit.sq.shape;
      o.sq_F.X_FS = result->X_FC * o.fit.sq.X_FS;
    } else if (o.status.ok()) {
      o.status = fs;
    }
    // ---- later stages: grasps, per object, here. ----
  }
  RunGrasps(result, budget);

  if (object_count == 0) {
    const SegmentResult& sg = result->segment;
    return finish(Status::Error(StatusCode::kNotFound,
                                "no objects: %d candidate pixels over the plane, %d regions "
                                "(%d too small, %d too large; min %d pixels)",
                                sg.candidate_pixels, sg.regions, sg.dropped_small, sg.dropped_large,
                                options_.segment.min_region_pixels));
  }
  return finish(Status::Ok());
}

}  // namespace sqgrasp
