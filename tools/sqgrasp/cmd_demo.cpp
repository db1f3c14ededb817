// `sqgrasp demo`: the README's main job on a built-in default. Renders the built-in demo
// scene with the synthetic Kinect (scene.hpp), runs the per-frame pipeline on it exactly
// as on a camera frame, and prints one JSON summary that sets what was found beside the
// scene's exact ground truth. Fields: docs/output.md ("sqgrasp demo").
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "commands.hpp"
#include "frame_output.hpp"
#include "picture_output.hpp"
#include "sqgrasp/io/json.hpp"
#include "sqgrasp/pipeline/pipeline.hpp"
#include "sqgrasp/sim/grasp_eval.hpp"
#include "sqgrasp/sim/scene.hpp"
#include "sqgrasp/sim/shapes.hpp"

namespace sqgrasp::cli {
namespace {

constexpr const char* kUsage =
    "usage: sqgrasp demo [--seed N] [--objects K] [--config FILE.yaml] [--camera-frame]\n"
    "                 [--png FILE [--png-rejected] [--png-timing] [--png-small]]\n"
    "\n"
    "Renders a cluttered table with the synthetic Kinect (the built-in demo scene unless\n"
    "--seed or --objects is given), runs the whole per-frame pipeline on the frame and\n"
    "prints one JSON object: per ground-truth object what was detected (overlap with the\n"
    "true pixels, centre error, fitted superquadric, grasps found), the frame's best grasp\n"
    "and what happens when it is executed on the TRUE shapes (the ground-truth grasp\n"
    "evaluator), the plane error and the stage timing.\n"
    "The camera pose of the scene is used as the calibrated extrinsics, so results are in\n"
    "the world frame, unless --camera-frame is given.\n";

// The ground-truth object most of a detection's pixels belong to, and its overlap.
struct Match {
  int truth{-1};    // index into scene.objects, -1 when mostly table or nothing
  double iou{0.0};  // |detected & true| / |detected | true| over labelled pixels
};

Match MatchDetection(const DetectedObject& o, const SensorFrame& frame) {
  std::vector<int> votes(frame.object_count + 1, 0);
  for (int i = 0; i < o.pixel_count; ++i) ++votes[frame.labels[o.pixels[i]]];
  Match m;
  int best = 0;
  for (int k = 1; k <= frame.object_count; ++k) {
    if (votes[k] > best) {
      best = votes[k];
      m.truth = k - 1;
    }
  }
  if (m.truth < 0) return m;
  const int truth_pixels = frame.visible_pixels[m.truth];
  m.iou = static_cast<double>(best) / (o.pixel_count + truth_pixels - best);
  return m;
}

// "best_grasp": the frame's first-ranked grasp and its execution on the true shapes.
void WriteBestGrasp(io::JsonWriter& w, const Scene& scene, const Config& config,
                    const FrameResult& result, const std::vector<Match>& matches,
                    const RigidTransform& X_FW) {
  if (result.best_object < 0) {
    w.Key("best_grasp")
        .BeginObject()
        .NullField("grasp")
        .Field("reason", result.best_status.reason());
    w.EndObject();
    return;
  }
  const Grasp& grasp = result.objects[result.best_object].grasps.grasps[result.best_grasp];
  const int truth = matches[result.best_object].truth;
  w.Key("best_grasp").BeginObject();
  w.Field("detection", result.objects[result.best_object].id);
  w.Field("truth", truth);
  w.Field("kind", truth >= 0 ? ToString(scene.objects[truth].kind) : "none");
  w.Field("position", grasp.position_F).Field("approach", grasp.approach_F);
  w.Field("closing", grasp.closing_F).Field("width", grasp.width);
  w.Field("opening", grasp.opening).Field("score", grasp.score);
  if (truth >= 0) {
    const Grasp grasp_W = eval::TransformGrasp(X_FW.inverse(), grasp);
    const eval::EvalResult e = eval::EvaluateGrasp(scene, truth, config.pipeline.gripper, grasp_W);
    w.Field("executed_on_truth", e.success ? "success" : eval::ToString(e.failure));
  } else {
    w.Field("executed_on_truth", "no target");
  }
  w.EndObject();
}

}  // namespace

int RunDemo(Args& args) {
  if (!args.Parse({"--seed", "--objects", "--config", "--png"},
                  {"--camera-frame", "--png-rejected", "--png-timing", "--png-small"})) {
    std::fputs(kUsage, stdout);
    std::fputs(kPictureUsage, stdout);
    return kExitOk;
  }
  Config config = LoadConfigOrDefault(args);
  Scene scene;
  std::uint64_t seed = kDemoSeed;
  if (args.Has("--seed") || args.Has("--objects")) {
    seed = static_cast<std::uint64_t>(
        args.GetInt("--seed", static_cast<long>(kDemoSeed), 0, 1L << 40));
    SceneOptions options;
    options.objects = static_cast<int>(args.GetInt("--objects", options.objects, 1, 10));
    const Status placed = MakeScene(options, CameraPose{}, seed, &scene);
    if (!placed.ok()) throw UsageError(std::string("cannot build the scene: ") + placed.reason());
  } else {
    scene = DemoScene();
  }
  scene.intrinsics = config.pipeline.camera.intrinsics;
  if (!args.Has("--camera-frame")) {
    config.pipeline.camera.has_extrinsics = true;
    config.pipeline.camera.X_WC = scene.X_WC;
  }

  SceneRenderer renderer(static_cast<int>(scene.objects.size()));
  SensorFrame frame(scene.intrinsics, static_cast<int>(scene.objects.size()));
  const Status rendered = renderer.Render(scene, SensorOptions{}, seed, &frame);
  if (!rendered.ok())
    throw UsageError(std::string("cannot render the scene: ") + rendered.reason());

  const std::unique_ptr<Pipeline> pipeline = MakePipeline(config.pipeline);
  FrameResult result = pipeline->MakeResult();
  const Status status = pipeline->ProcessFrame(frame.cloud, &result);
  if (status.code() == StatusCode::kInvalidArgument ||
      status.code() == StatusCode::kCapacityExceeded) {
    throw UsageError(std::string("the frame does not fit the configuration: ") + status.reason());
  }

  WritePictureIfAsked(args, frame.cloud, result, config.pipeline, &scene.intrinsics);
  const RigidTransform X_FW =
      result.output_in_world ? RigidTransform::Identity() : scene.X_WC.inverse();
  io::JsonWriter w(2);
  w.BeginObject()
      .Field("schema", io::kSchema)
      .Field("job", "demo")
      .Field("seed", static_cast<long>(seed));
  w.Field("frame", result.output_in_world ? "world" : "camera");
  const Plane truth_C = scene.TablePlaneInCamera();
  if (result.plane.found) {
    w.Field("plane_error_deg", AngleBetween(result.plane.plane.n, truth_C.n) * 180.0 / kPi);
  } else {
    w.NullField("plane_error_deg");
  }
  w.Field("detected", result.object_count);

  // Per ground-truth object: the detection that covers most of it.
  std::vector<int> best_detection(scene.objects.size(), -1);
  std::vector<Match> matches(result.object_count);
  for (int d = 0; d < result.object_count; ++d) {
    matches[d] = MatchDetection(result.objects[d], frame);
    const int t = matches[d].truth;
    if (t >= 0 && (best_detection[t] < 0 || matches[d].iou > matches[best_detection[t]].iou)) {
      best_detection[t] = d;
    }
  }
  w.Key("objects").BeginArray();
  for (std::size_t t = 0; t < scene.objects.size(); ++t) {
    const SceneObject& truth = scene.objects[t];
    const Aabb box = BoundingBox(truth.shape);
    const Eigen::Vector3d centre_F = X_FW * (truth.X_WO * box.center);
    w.BeginObject();
    w.Field("truth", static_cast<long>(t)).Field("kind", ToString(truth.kind));
    w.Field("visible_pixels", frame.visible_pixels[t]);
    w.Field("true_centre", centre_F);
    const int d = best_detection[t];
    if (d < 0) {
      w.NullField("detection");
    } else {
      const DetectedObject& o = result.objects[d];
      w.Key("detection").BeginObject();
      w.Field("id", o.id).Field("iou", matches[d].iou);
      w.Field("centre", Eigen::Vector3d(o.X_FO.translation()));
      w.Field("centre_error_mm", (o.X_FO.translation() - centre_F).norm() * 1e3);
      w.Field("extent", o.pose.extent);
      if (o.fit.status.ok()) {
        w.Key("superquadric").BeginObject();
        w.Field("a", o.sq_F.shape.a);
        w.Key("e").BeginArray().Value(o.sq_F.shape.e1).Value(o.sq_F.shape.e2).EndArray();
        w.Field("iterations", o.fit.iterations);
        w.EndObject();
      } else {
        w.Field("superquadric", o.fit.status.reason());
      }
      w.Field("grasps", o.grasps.count);
      w.EndObject();
    }
    w.EndObject();
  }
  w.EndArray();
  WriteBestGrasp(w, scene, config, result, matches, X_FW);
  if (status.ok()) {
    w.NullField("reason");
  } else {
    w.Field("reason", status.reason());
  }
  WriteTimingJson(w, result.timing);
  w.EndObject();
  std::puts(w.str().c_str());
  return kExitOk;
}

}  // namespace sqgrasp::cli
