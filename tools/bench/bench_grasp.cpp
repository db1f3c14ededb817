// bench_grasp: grasp success on the TRUE shapes of synthetic scenes, as the paper's
// Table III, and the time per grasp decision.
//
// Every scene goes the whole way a real frame goes: the synthetic Kinect renders it with
// its defects (sqgrasp_scene), the perception Pipeline finds the plane and the objects and
// which fits a superquadric to each completed object, the GraspPlanner plans on the
// superquadrics (the neighbours' fits are the obstacles), and the first-ranked grasp of
// the scene (the best score over all objects) is executed by the ground-truth evaluator
// (sim/grasp_eval.hpp) on the true shapes. A scene with no detected object or no grasp counts
// as a failure with that reason.
//
//  - Isolation: ball, box, toy cylinder and the screwdriver-like object, each at 3
//    locations on the table x 3 trials with a random yaw (and sensor noise seed).
//  - Clutter: --scenes (default 200) seeded scenes of 3 to 10 objects of every kind the
//    scene generator has (superellipsoids, cones, mugs, bananas, screwdrivers).
//
// Time per grasp decision: the Pipeline's grasp stage time of a frame (surface sampling of
// every object, then synthesis with all collision checks for each) divided by the frame's
// object count, wall clock (steady_clock), median and max over the frames of the run. Everything
// else is deterministic (seeded scenes, noise and placement).
//
//  - The clutter families (sim/scene.hpp, Placement: lying, stacked, touching, occluded),
//    --family-scenes scenes each (default --scenes) on their own seeds after the upright
//    clutter above (which draws as it always did), printed one by one and together, with
//    the outcomes by what the chosen object is (lying, on a box, under a box, touching
//    another, hidden by >= 10 %) and which object a failed approach or finger met.
//    The chosen object is the ground-truth label of most of its segment's pixels.
//
// Usage: bench_grasp [--scenes N] [--families LIST|none] [--family-scenes N] [--seed S]
//                    [--verbose] [--fit-mode shape_yaw|full] [--sensor calibrated|uncalibrated]
//                    [--no-regions] (the region pass off: regions.enabled false)
//                    [--no-coverage] (the fit's free-space check off: fit.refine_coverage false)
//                    [--hypotheses | --no-hypotheses] (fit.orientation_hypotheses true /
//                    false; the default: true)
//                    [--grasp-dump FILE] (every frame's grasps as hex floats, grasp_dump.hpp)
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "grasp_dump.hpp"
#include "sqgrasp/grasp/planner.hpp"
#include "sqgrasp/io/config.hpp"
#include "sqgrasp/pipeline/pipeline.hpp"
#include "sqgrasp/sim/grasp_eval.hpp"
#include "sqgrasp/sim/scene.hpp"

namespace sqgrasp {
namespace {

using bench::ForEachListItem;
using bench::Median;
using bench::ParseWhole;

using Clock = std::chrono::steady_clock;
double Ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

// Outcome of one scene, for the tables.
enum Outcome : int {
  kSuccess = 0,
  kNoObject = eval::kFailureCount,  // after the evaluator's failure codes
  kNoGrasp,
  kOutcomeCount,
};
const char* OutcomeName(int o) {
  if (o == kSuccess) return "success";
  if (o == kNoObject) return "no_object";
  if (o == kNoGrasp) return "no_grasp";
  return eval::ToString(static_cast<eval::Failure>(o));
}

struct Stats {
  std::array<int, kOutcomeCount> outcomes{};
  int trials{0};
  int successes{0};
  void Add(int outcome) {
    ++outcomes[outcome];
    ++trials;
    successes += outcome == kSuccess;
  }
  double Rate() const { return trials > 0 ? 100.0 * successes / trials : 0.0; }
};

class Bench {
 public:
  Bench(const Config& config, const SensorOptions& sensor)
      : config_(config),
        sensor_(sensor),
        pipeline_(config.pipeline),
        result_(pipeline_.MakeResult()),
        renderer_(config.pipeline.capacities.max_objects),
        frame_(Intrinsics::KinectV1Depth(), config.pipeline.capacities.max_objects) {}

  // Runs one scene; returns the outcome (kSuccess or why not).
  int Run(const Scene& scene, std::uint64_t noise_seed, bool verbose) {
    target_ = -1;
    hit_object_ = -1;
    if (!renderer_.Render(scene, sensor_, noise_seed, &frame_).ok()) return kNoObject;
    const Clock::time_point t0 = Clock::now();
    pipeline_.ProcessFrame(frame_.cloud, &result_).IgnoreError();
    const Clock::time_point t1 = Clock::now();
    if (dump_ != nullptr) {
      bench::DumpGrasps(dump_, std::to_string(++dumped_).c_str(), result_);
    }
    const int n = result_.object_count;
    if (n == 0) {
      if (verbose) std::printf("  no object: %s\n", result_.status.reason());
      frame_ms_.push_back(Ms(t1 - t0));
      return kNoObject;
    }
    // The Pipeline's grasps (output frame = world: extrinsics are configured), and its
    // choice of the frame's best grasp.
    grasp_ms_.push_back(result_.timing.grasp_ms / n);
    frame_ms_.push_back(Ms(t1 - t0));
    for (int k = 0; k < n; ++k) {
      for (int r = 0; r < kRejectReasonCount; ++r)
        rejected_[r] += result_.objects[k].grasps.rejected[r];
    }
    const int best_object = result_.best_object;
    if (best_object < 0) {
      if (verbose) std::printf("  no grasp on %d objects: %s\n", n, result_.best_status.reason());
      return kNoGrasp;
    }
    // The true object the chosen one is: the ground-truth label of most of its segment's
    // pixels (a stacked pair shares its centre in the table plane). The nearest centre in
    // the table plane, the rule before, is counted where it differs.
    const Eigen::Vector3d c = result_.objects[best_object].sq_F.X_FS.translation();
    int nearest = 0;
    double best_d = 1e300;
    for (int k = 0; k < static_cast<int>(scene.objects.size()); ++k) {
      const double d = (scene.objects[k].X_WO.translation() - c).head<2>().norm();
      if (d < best_d) best_d = d, nearest = k;
    }
    std::vector<int> votes(scene.objects.size() + 1, 0);
    if (result_.segment.labels != nullptr) {
      for (std::size_t i = 0; i < frame_.labels.size(); ++i) {
        if (result_.segment.labels[i] == best_object) ++votes[frame_.labels[i]];
      }
    }
    int target = nearest;
    int most = 0;
    for (std::size_t k = 1; k < votes.size(); ++k) {
      if (votes[k] > most) most = votes[k], target = static_cast<int>(k) - 1;
    }
    target_ = target;
    target_differs_ += target != nearest;
    const Grasp& g = result_.objects[best_object].grasps.grasps[result_.best_grasp];
    const eval::EvalResult r = eval::EvaluateGrasp(scene, target, config_.pipeline.gripper, g);
    hit_object_ = r.failure == eval::Failure::kTouchesOther
                      ? (r.touched[0] != target ? r.touched[0] : r.touched[1])
                      : r.hit_object;
    if (verbose) {
      const SuperquadricShape& s = result_.objects[best_object].sq_F.shape;
      std::printf(
          "  %s on %s: fit a=(%.3f %.3f %.3f) e=(%.2f %.2f); grasp %s axis %d tilt %.0f "
          "width %.3f approach (%.2f %.2f %.2f) score %.3f; width %.3f angles %.1f %.1f; "
          "fit rms %.4f\n",
          r.success ? "ok  " : eval::ToString(r.failure), ToString(scene.objects[target].kind),
          s.a.x(), s.a.y(), s.a.z(), s.e1, s.e2, ToString(g.rule), g.axis, g.tilt_rad * 180 / kPi,
          g.width, g.approach_F.x(), g.approach_F.y(), g.approach_F.z(), g.score, r.width,
          r.normal_angle_rad[0] * 180 / kPi, r.normal_angle_rad[1] * 180 / kPi,
          result_.objects[best_object].fit.rms_residual);
      if (r.hit_part >= 0 && !r.success) {
        std::printf(
            "    hit: part %d object %d (target %d) %.3f m before the grasp; tip %.3f opening "
            "%.3f\n",
            r.hit_part, r.hit_object, target, r.hit_distance, g.tip_offset, g.opening);
      }
    }
    return r.success ? kSuccess : static_cast<int>(r.failure);
  }

  std::vector<double> grasp_ms_;
  std::vector<double> frame_ms_;
  std::array<long, kRejectReasonCount> rejected_{};
  int target_{-1};      // the true object of the last scene's chosen grasp, -1 none
  int hit_object_{-1};  // the object an approach hit or a finger touched instead, -1 none
  int target_differs_{0};
  std::FILE* dump_{nullptr};  // --grasp-dump
  int dumped_{0};

 private:
  Config config_;
  SensorOptions sensor_;
  Pipeline pipeline_;
  FrameResult result_;
  SceneRenderer renderer_;
  SensorFrame frame_;
};

double Max(const std::vector<double>& v) {
  return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end());
}

struct IsolatedKind {
  const char* name;
  ObjectKind kind;
  Shape shape;
};

std::vector<IsolatedKind> IsolatedKinds() {
  ScrewdriverShape screwdriver;  // 15 mm handle radius x 100 mm, 3 mm shaft x 100 mm
  return {
      {"ball", ObjectKind::kSphere, Shape::Superellipsoid({{0.035, 0.035, 0.035}, 1.0, 1.0})},
      {"box", ObjectKind::kBox, Shape::Superellipsoid({{0.05, 0.03, 0.025}, 0.1, 0.1})},
      {"toy cylinder", ObjectKind::kCylinder,
       Shape::Superellipsoid({{0.023, 0.023, 0.075}, 0.1, 1.0})},
      {"screwdriver", ObjectKind::kScrewdriver, Shape::Screwdriver(screwdriver)},
  };
}

}  // namespace
}  // namespace sqgrasp

int main(int argc, char** argv) {
  using namespace sqgrasp;
  int scenes = 200;
  std::uint64_t seed = 1;
  bool verbose = false;
  int family_scenes = -1;    // default: --scenes
  bool no_regions = false;   // the region pass off (regions.enabled: false)
  bool no_coverage = false;  // the fit's free-space check off (fit.refine_coverage: false)
  int hypotheses = -1;       // fit.orientation_hypotheses on (1), off (0), the default (-1)
  bool fit_full = false;     // fit.mode full (roll and pitch free) instead of the default
  std::vector<Placement> families = {Placement::kLying, Placement::kStacked, Placement::kTouching,
                                     Placement::kOccluded};
  // fit.residual and mirror.method other than the shipped ones, for comparison.
  const char* residual = nullptr;
  const char* mirror = nullptr;
  bool uncalibrated = false;
  std::FILE* dump = nullptr;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--scenes") && i + 1 < argc && ParseWhole(argv[i + 1], 0) >= 0) {
      scenes = static_cast<int>(ParseWhole(argv[++i], 0));
    } else if (!std::strcmp(argv[i], "--seed") && i + 1 < argc && ParseWhole(argv[i + 1], 0) >= 0) {
      seed = static_cast<std::uint64_t>(ParseWhole(argv[++i], 0));
    } else if (!std::strcmp(argv[i], "--family-scenes") && i + 1 < argc &&
               ParseWhole(argv[i + 1], 0) >= 0) {
      family_scenes = static_cast<int>(ParseWhole(argv[++i], 0));
    } else if (!std::strcmp(argv[i], "--families") && i + 1 < argc) {
      families.clear();
      const std::string bad = ForEachListItem(argv[++i], [&](const std::string& name) {
        Placement p{};
        if (name == "none") return true;
        if (!ParsePlacement(name, &p) || p == Placement::kUpright) return false;
        families.push_back(p);
        return true;
      });
      if (!bad.empty()) {
        std::fprintf(stderr,
                     "bench_grasp: unknown family '%s' (lying, stacked, touching, occluded, "
                     "none)\n",
                     bad.c_str());
        return 2;
      }
    } else if (!std::strcmp(argv[i], "--fit-mode") && i + 1 < argc &&
               (!std::strcmp(argv[i + 1], "shape_yaw") || !std::strcmp(argv[i + 1], "full"))) {
      fit_full = !std::strcmp(argv[++i], "full");
    } else if (!std::strcmp(argv[i], "--grasp-dump") && i + 1 < argc) {
      dump = bench::OpenGraspDump("bench_grasp", argv[++i]);
      if (dump == nullptr) return 2;
    } else if (!std::strcmp(argv[i], "--no-regions")) {
      no_regions = true;
    } else if (!std::strcmp(argv[i], "--no-coverage")) {
      no_coverage = true;
    } else if (!std::strcmp(argv[i], "--hypotheses")) {
      hypotheses = 1;
    } else if (!std::strcmp(argv[i], "--no-hypotheses")) {
      hypotheses = 0;
    } else if (!std::strcmp(argv[i], "--verbose")) {
      verbose = true;
    } else if (!std::strcmp(argv[i], "--fit-residual") && i + 1 < argc &&
               (!std::strcmp(argv[i + 1], "radial") || !std::strcmp(argv[i + 1], "authors") ||
                !std::strcmp(argv[i + 1], "solina"))) {
      residual = argv[++i];
    } else if (!std::strcmp(argv[i], "--mirror") && i + 1 < argc &&
               (!std::strcmp(argv[i + 1], "point") || !std::strcmp(argv[i + 1], "half_turn"))) {
      mirror = argv[++i];
    } else if (!std::strcmp(argv[i], "--sensor") && i + 1 < argc &&
               (!std::strcmp(argv[i + 1], "calibrated") ||
                !std::strcmp(argv[i + 1], "uncalibrated"))) {
      uncalibrated = !std::strcmp(argv[++i], "uncalibrated");
    } else {
      std::fprintf(stderr,
                   "usage: bench_grasp [--scenes N] [--families LIST|none] [--family-scenes N] "
                   "[--seed S] [--verbose] [--fit-mode shape_yaw|full] "
                   "[--fit-residual radial|authors|solina] [--mirror point|half_turn] "
                   "[--sensor calibrated|uncalibrated] [--no-regions] [--no-coverage] "
                   "[--hypotheses | --no-hypotheses] [--grasp-dump FILE]\n");
      return 2;
    }
  }

  if (family_scenes < 0) family_scenes = scenes;
  // One camera for every scene, looking at the table centre; the output frame is the
  // world (extrinsics configured), as on a calibrated robot.
  const Table table;
  const CameraPose camera{0.9, 50.0, 0.0};
  Config config;
  config.pipeline.camera.has_extrinsics = true;
  config.pipeline.camera.X_WC = CameraLookingAt(table.TopCenter(), camera);
  if (residual != nullptr) {
    config.pipeline.fit.residual = !std::strcmp(residual, "radial")    ? FitResidual::kRadial
                                   : !std::strcmp(residual, "authors") ? FitResidual::kAuthors
                                                                       : FitResidual::kSolina;
  }
  if (fit_full) config.pipeline.fit.mode = FitMode::kFull;
  config.pipeline.regions.enabled = !no_regions;
  if (no_coverage) config.pipeline.fit.refine_coverage = false;
  if (hypotheses >= 0) config.pipeline.fit.orientation_hypotheses = hypotheses == 1;
  if (mirror != nullptr) {
    config.pipeline.mirror.method =
        !std::strcmp(mirror, "point") ? MirrorMethod::kPointReflection : MirrorMethod::kHalfTurn;
  }
  Bench bench(config, uncalibrated ? SensorOptions::KinectV1Uncalibrated() : SensorOptions{});
  bench.dump_ = dump;
  std::printf("sensor: %s\n", uncalibrated ? "uncalibrated (before bench_sensor)"
                                           : "calibrated against real frames (default)");
  SplitMix64 rng(seed);

  std::printf(
      "bench_grasp: first-ranked grasp executed on the true shapes (seed %llu, fit "
      "mode %s, residual %s, mirror %s)\n",
      static_cast<unsigned long long>(seed), ToString(config.pipeline.fit.mode),
      ToString(config.pipeline.fit.residual), ToString(config.pipeline.mirror.method));
  std::printf(
      "gripper: opening %.0f mm, finger depth %.0f mm, friction mu %.2f; camera %.1f m at "
      "%.0f deg elevation\n\n",
      config.pipeline.gripper.max_opening * 1e3, config.pipeline.gripper.finger_depth * 1e3,
      eval::EvalOptions{}.friction_coefficient, camera.distance, camera.elevation_deg);

  // Isolation: 3 locations (left-near, far, right-near of the camera's view) x 3 trials.
  const Eigen::Vector2d locations[3] = {{-0.12, -0.06}, {0.0, 0.12}, {0.12, -0.06}};
  std::array<int, kOutcomeCount> iso_failures{};
  std::printf("%-14s %6s %6s %6s %9s\n", "object", "loc 1", "loc 2", "loc 3", "success");
  bool iso_ok = true;
  for (const IsolatedKind& kind : IsolatedKinds()) {
    Stats stats;
    int per_loc[3] = {0, 0, 0};
    for (int loc = 0; loc < 3; ++loc) {
      for (int trial = 0; trial < 3; ++trial) {
        Scene scene;
        scene.table = table;
        SceneObject o;
        o.kind = kind.kind;
        o.shape = kind.shape;
        const double yaw = rng.Uniform(-kPi, kPi);
        o.X_WO = RigidTransform::Identity();
        o.X_WO.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
        o.X_WO.translation() = Eigen::Vector3d(
            table.center_W.x() + locations[loc].x(), table.center_W.y() + locations[loc].y(),
            table.height + BoundingBox(o.shape).half_extents.z());
        scene.objects.push_back(o);
        scene.X_WC = config.pipeline.camera.X_WC;
        if (verbose)
          std::printf("%s loc %d trial %d yaw %.0f\n", kind.name, loc + 1, trial + 1,
                      yaw * 180 / kPi);
        const int outcome = bench.Run(scene, rng.Next(), verbose);
        stats.Add(outcome);
        per_loc[loc] += outcome == kSuccess;
        ++iso_failures[outcome];
      }
    }
    iso_ok &= stats.Rate() >= 90.0;
    std::printf("%-14s %4d/3 %4d/3 %4d/3 %8.1f%%\n", kind.name, per_loc[0], per_loc[1], per_loc[2],
                stats.Rate());
  }
  std::printf("isolation outcomes:");
  for (int o = 0; o < kOutcomeCount; ++o) {
    if (iso_failures[o] > 0) std::printf(" %s %d", OutcomeName(o), iso_failures[o]);
  }
  std::printf("\n\n");

  // Clutter.
  Stats clutter;
  int skipped = 0;
  std::uint64_t scene_seed = seed * 1000003ull;
  while (clutter.trials < scenes) {
    SceneOptions options;
    options.table = table;
    options.objects = 3 + static_cast<int>(rng.UniformInt(8));
    Scene scene;
    if (!PlaceObjects(options, scene_seed++, &scene).ok()) {
      ++skipped;
      continue;
    }
    scene.X_WC = config.pipeline.camera.X_WC;
    if (verbose) std::printf("clutter scene %d: %d objects\n", clutter.trials, options.objects);
    clutter.Add(bench.Run(scene, rng.Next(), verbose));
  }
  std::printf(
      "clutter: %d scenes of 3-10 objects (%d placements skipped), first-ranked grasp "
      "success %.1f%%\n",
      clutter.trials, skipped, clutter.Rate());
  std::printf("clutter outcomes:");
  for (int o = 0; o < kOutcomeCount; ++o) {
    if (clutter.outcomes[o] > 0) std::printf(" %s %d", OutcomeName(o), clutter.outcomes[o]);
  }
  const int upright_differs = bench.target_differs_;
  std::printf("candidates rejected by synthesis (isolation and upright clutter):");
  for (int r = 0; r < kRejectReasonCount; ++r) {
    std::printf(" %s %ld", ToString(static_cast<RejectReason>(r)), bench.rejected_[r]);
  }
  std::printf(
      "\nchosen object by pixel majority differs from the nearest centre in the table "
      "plane in %d of these scenes\n",
      upright_differs);

  // The clutter families (sim/scene.hpp, Placement), each on its own seeds.
  const double clutter_rate = clutter.Rate();
  Stats pooled;
  enum What { kLying, kUpper, kLower, kTouching, kHidden, kPlain, kWhatCount };
  const char* what_names[kWhatCount] = {"lying",    "stacked upper", "stacked lower",
                                        "touching", "hidden >= 10%", "none of these"};
  std::array<Stats, kWhatCount> pooled_what{};
  std::vector<std::pair<Placement, Stats>> family_stats;
  int pooled_placed = 0, pooled_touching = 0;
  int hit_lower = 0, hit_toucher = 0, hit_other_failures = 0;
  for (Placement family : families) {
    Stats st;
    std::array<Stats, kWhatCount> st_what{};
    SplitMix64 frng(Mix64(seed ^ (0x51afd7ed558ccd1dULL * static_cast<std::uint64_t>(family))));
    std::uint64_t family_seed = Mix64(seed * 1000003ull + static_cast<std::uint64_t>(family));
    int placed = 0, touching_count = 0, family_skipped = 0;
    while (st.trials < family_scenes) {
      SceneOptions options;
      options.table = table;
      options.placement = family;
      options.has_viewpoint = true;
      options.viewpoint_W = config.pipeline.camera.X_WC.translation();
      options.objects = 3 + static_cast<int>(frng.UniformInt(8));
      Scene scene;
      if (!PlaceObjects(options, family_seed++, &scene).ok()) {
        ++family_skipped;
        continue;
      }
      scene.X_WC = config.pipeline.camera.X_WC;
      const int n_placed = static_cast<int>(scene.objects.size());
      std::vector<char> touching;
      touching_count += TouchingObjects(scene, 1e-3, &touching);
      placed += n_placed;
      std::vector<double> visible;
      VisibleFractions(scene, 2, &visible);
      if (verbose)
        std::printf("%s scene %d: %d objects\n", ToString(family), st.trials, options.objects);
      const int outcome = bench.Run(scene, frng.Next(), verbose);
      st.Add(outcome);
      const int t = bench.target_;
      if (t >= 0) {
        const SceneObject& o = scene.objects[t];
        const Eigen::Matrix3d& R = o.X_WO.linear();
        const double bottom = o.X_WO.translation().z() + LowestPoint(o.shape, R);
        const double top = o.X_WO.translation().z() + HighestPoint(o.shape, R);
        bool lower = false;
        for (int j = 0; j < n_placed; ++j) {
          const SceneObject& q = scene.objects[j];
          lower |= j != t && std::abs(q.X_WO.translation().z() +
                                      LowestPoint(q.shape, q.X_WO.linear()) - top) < 1e-6;
        }
        const bool what[kWhatCount] = {std::abs(R(2, 2)) < 0.99,
                                       bottom > table.height + 1e-4,
                                       lower,
                                       touching[t] != 0,
                                       std::isfinite(visible[t]) && visible[t] < 0.9,
                                       false};
        bool any = false;
        for (int a = 0; a < kPlain; ++a) {
          if (!what[a]) continue;
          any = true;
          st_what[a].Add(outcome);
        }
        if (!any) st_what[kPlain].Add(outcome);
        const int h = bench.hit_object_;
        if (outcome != kSuccess && h >= 0) {
          const SceneObject& q = scene.objects[h];
          const bool below = std::abs(q.X_WO.translation().z() +
                                      HighestPoint(q.shape, q.X_WO.linear()) - bottom) < 1e-6;
          if (below) {
            ++hit_lower;
          } else if (MeasureGap(o, q).upper <= 1e-3) {
            ++hit_toucher;
          } else {
            ++hit_other_failures;
          }
        }
      }
    }
    std::printf(
        "\n%s clutter: %d scenes of 3-10 objects (%d placements skipped), first-ranked "
        "grasp success %.1f%%; objects touching another (exact, gap <= 1 mm) %d of %d = "
        "%.1f%%\n",
        ToString(family), st.trials, family_skipped, st.Rate(), touching_count, placed,
        placed > 0 ? 100.0 * touching_count / placed : 0.0);
    std::printf("%s outcomes:", ToString(family));
    for (int o = 0; o < kOutcomeCount; ++o) {
      if (st.outcomes[o] > 0) std::printf(" %s %d", OutcomeName(o), st.outcomes[o]);
    }
    std::printf("\n  by what the chosen object is:");
    for (int a = 0; a < kWhatCount; ++a) {
      if (st_what[a].trials == 0) continue;
      std::printf(" %s %d/%d;", what_names[a], st_what[a].successes, st_what[a].trials);
    }
    std::printf("\n");
    for (int a = 0; a < kWhatCount; ++a) {
      for (int o = 0; o < kOutcomeCount; ++o) {
        for (int r = 0; r < st_what[a].outcomes[o]; ++r) pooled_what[a].Add(o);
      }
    }
    for (int o = 0; o < kOutcomeCount; ++o) {
      for (int r = 0; r < st.outcomes[o]; ++r) pooled.Add(o);
    }
    pooled_placed += placed;
    pooled_touching += touching_count;
    family_stats.emplace_back(family, st);
  }
  if (!families.empty()) {
    std::printf(
        "\nnew families together: %d scenes, first-ranked grasp success %.1f%% (target "
        "90%%: %s); objects touching another %.1f%%\n",
        pooled.trials, pooled.Rate(), pooled.Rate() >= 90.0 ? "met" : "NOT met",
        pooled_placed > 0 ? 100.0 * pooled_touching / pooled_placed : 0.0);
    std::printf("together outcomes:");
    for (int o = 0; o < kOutcomeCount; ++o) {
      if (pooled.outcomes[o] > 0) std::printf(" %s %d", OutcomeName(o), pooled.outcomes[o]);
    }
    std::printf("\n  by what the chosen object is:");
    for (int a = 0; a < kWhatCount; ++a) {
      if (pooled_what[a].trials == 0) continue;
      std::printf(" %s %d/%d;", what_names[a], pooled_what[a].successes, pooled_what[a].trials);
    }
    std::printf(
        "\n  failed grasps whose approach or finger met another object: the box below "
        "the target %d, an object touching it %d, another %d\n",
        hit_lower, hit_toucher, hit_other_failures);
    std::printf(
        "  chosen object by pixel majority differs from the nearest centre in the table "
        "plane in %d scenes\n",
        bench.target_differs_ - upright_differs);
    std::printf("\n%-10s %7s %9s\n", "family", "scenes", "success");
    std::printf("%-10s %7d %8.1f%%\n", "upright", clutter.trials, clutter_rate);
    for (const auto& [family, st] : family_stats)
      std::printf("%-10s %7d %8.1f%%\n", ToString(family), st.trials, st.Rate());
    std::printf("%-10s %7d %8.1f%%\n", "new, all", pooled.trials, pooled.Rate());
  }

  std::printf("\ncandidates rejected by synthesis (all objects, every family):");
  for (int r = 0; r < kRejectReasonCount; ++r) {
    std::printf(" %s %ld", ToString(static_cast<RejectReason>(r)), bench.rejected_[r]);
  }
  std::printf(
      "\n\ntime per grasp decision (synthesis incl. collision checks and surface "
      "sampling, per object: a frame's grasp time / its objects): median %.3f ms, "
      "max %.3f ms over %zu frames\n",
      Median(bench.grasp_ms_), Max(bench.grasp_ms_), bench.grasp_ms_.size());
  std::printf("time per frame (perception + fits + grasps): median %.1f ms, max %.1f ms\n",
              Median(bench.frame_ms_), Max(bench.frame_ms_));
  const bool time_ok = Median(bench.grasp_ms_) <= 1.0;
  std::printf(
      "\ntargets: isolation >= 90%% per kind: %s; clutter >= 85%%: %s; synthesis <= 1 ms "
      "per object (median): %s\n",
      iso_ok ? "met" : "NOT met", clutter_rate >= 85.0 ? "met" : "NOT met",
      time_ok ? "met" : "NOT met");
  if (dump != nullptr) std::fclose(dump);
  return 0;
}
