// The synthetic Kinect: cluttered table scenes with exact ground truth, ray-cast with
// the sensor's defects.
//
// A Scene is a table (a finite box whose top is at `height` above the floor z = 0 of
// the world frame W, z up), objects resting on it (shapes.hpp gives each kind's frame O;
// X_WO places it) and a camera X_WC looking at the table. PlaceObjects() samples a
// clutter of objects with a seeded generator: objects may touch, never interpenetrate
// (their horizontal footprints are kept apart, which is sufficient whatever the heights).
// SceneRenderer ray-casts a SensorFrame: an organized cloud in the camera frame C
// (x right, y down, z forward; NaN where there is no reading), a label image, an RGB
// image and the 11-bit raw disparities, with each defect of SensorOptions switchable.
//
// Everything is deterministic: the generator below is splitmix64 with hand-written
// uniform and Gaussian draws, so the same seed gives the same scene and frame with any
// standard library. Rendering allocates nothing; storage is sized when the frame and
// renderer are built.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string_view>
#include <vector>

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/capture/kinect_depth.hpp"
#include "sqgrasp/core/cloud.hpp"
#include "sqgrasp/core/geometry.hpp"
#include "sqgrasp/core/random.hpp"
#include "sqgrasp/sim/shapes.hpp"

namespace sqgrasp {

// What the scene generator draws. Spheres, boxes and cylinders are superellipsoids with
// fixed exponents; `superellipsoid` draws any a and e1, e2 in [0.1, 1.9].
enum class ObjectKind : std::uint8_t {
  kSphere,
  kBox,
  kCylinder,
  kSuperellipsoid,
  kCone,
  kMug,
  kBanana,
  kScrewdriver,
};
inline constexpr int kObjectKindCount = 8;
inline constexpr std::uint32_t kAllObjectKinds = (1u << kObjectKindCount) - 1;

const char* ToString(ObjectKind kind);
// Parses a kind's name (as ToString prints it); false when unknown.
bool ParseObjectKind(std::string_view name, ObjectKind* kind);
inline std::uint32_t KindBit(ObjectKind kind) { return 1u << static_cast<int>(kind); }

// A shape of the kind with sizes drawn from household ranges (2-7 cm semi-axes, mugs
// 7-9 cm across, screwdrivers 16-25 cm long, ...).
Shape RandomShape(ObjectKind kind, SplitMix64& rng);

struct Table {
  Eigen::Vector2d center_W{0.0, 0.0};  // centre of the top in world x-y
  double length{1.2};                  // along world x (m)
  double width{0.8};                   // along world y (m)
  double height{0.75};                 // top above the floor z = 0
  double thickness{0.04};
  Eigen::Vector3d TopCenter() const { return {center_W.x(), center_W.y(), height}; }
};

struct SceneObject {
  ObjectKind kind{ObjectKind::kSphere};
  Shape shape;
  RigidTransform X_WO{RigidTransform::Identity()};
};

// How objects are placed. kUpright is the original generator (objects standing with a
// random yaw, footprints apart) and draws exactly as it always did; the others are the
// clutter families of real tables:
//   kLying    every object in a resting pose that is a rotation, not only a yaw: boxes
//             and superellipsoids on any face, cylinders on their side, cones on a
//             generator line, mugs on their side with the handle touching the table
//             (bananas and screwdrivers lie in their own frames already), then a yaw;
//             the lowest point of the solid is on the table.
//   kStacked  objects / 3 (at least 1) pairs of a box on a box: the upper box rests on the
//             lower's top (its lowest point at the lower's highest), its centre within
//             0.35 of the lower's half sides from the lower's axis; the rest stand free.
//   kTouching touching_share of the objects are slid against an earlier one until they
//             touch (boxes against boxes face to face with the same yaw half of the time:
//             flush pairs), the rest free; each object upright or lying (even odds).
//   kOccluded occluded_share of the objects stand in front of an earlier one as seen
//             from viewpoint_W (touching it or up to 2 cm away), shifted sideways by up
//             to half the sum of their bounding radii, so that they partly hide it; the
//             others upright or lying (even odds).
// Leaning objects are not generated (no static equilibrium check with friction exists).
// Every family but kUpright checks overlap on the rotated solids in 3-D (ShapeHull pieces
// separated along some axis), which is sufficient for any orientation.
enum class Placement : std::uint8_t { kUpright, kLying, kStacked, kTouching, kOccluded };
inline constexpr int kPlacementCount = 5;
const char* ToString(Placement placement);
bool ParsePlacement(std::string_view name, Placement* placement);

struct SceneOptions {
  int objects{5};
  Placement placement{Placement::kUpright};
  double touching_share{0.35};  // kTouching
  double occluded_share{0.6};   // kOccluded
  // kOccluded: the camera centre the occluders hide objects from (MakeScene sets it from
  // the camera pose when has_viewpoint is false).
  bool has_viewpoint{false};
  Eigen::Vector3d viewpoint_W{Eigen::Vector3d::Zero()};
  std::uint32_t kinds{kAllObjectKinds};  // bit set of KindBit(kind) to draw from
  Table table;
  // Objects are placed (fully) inside this rectangle centred on the table's top.
  double clutter_length{0.40};
  double clutter_width{0.30};
  int max_attempts{400};  // pose draws per object before giving up

  Status Validate() const;
};

// Camera placement: `distance` from the camera centre to the table point it looks at,
// `elevation` above the table plane (90 = straight down), `yaw` the azimuth about world z
// (0: camera on the -y side looking along +y, image x along world +x).
struct CameraPose {
  double distance{0.9};
  double elevation_deg{50.0};
  double yaw_deg{0.0};
};

// X_WC of a camera placed as `pose` around the look-at point target_W (world z up).
RigidTransform CameraLookingAt(const Eigen::Vector3d& target_W, const CameraPose& pose);

struct Scene {
  Table table;
  std::vector<SceneObject> objects;  // object k has label k + 1
  Intrinsics intrinsics{Intrinsics::KinectV1Depth()};
  RigidTransform X_WC{RigidTransform::Identity()};

  // The table's top plane in the camera frame, n towards the camera.
  Plane TablePlaneInCamera() const;
  // X_CO of object k.
  RigidTransform X_CO(int k) const { return X_WC.inverse() * objects[k].X_WO; }
};

// True when the horizontal footprints of the two objects (placed by their X_WO) are
// separated, which guarantees the solids do not interpenetrate. Conservative: it may
// report an overlap for two objects that only come close.
bool FootprintsSeparated(const SceneObject& a, const SceneObject& b);

// True when the rotated solids of the two placed objects cannot interpenetrate: every
// pair of their ShapeHull pieces is separated along some axis
// (within 1e-9 m, so that exact resting contact counts as separated). Conservative: it
// may report an overlap for objects that only come close (mug handles, bananas: their
// hulls are wider than the solids).
bool SolidsSeparated(const SceneObject& a, const SceneObject& b);

// The gap between two placed objects that do not interpenetrate, bracketed on the exact
// geometry: `lower` from the best separating axis found between their hull pieces (a
// lower bound of the true distance up to the search's accuracy), `upper` the shortest
// distance found between a surface point of a and one of b on common lines along that
// axis (exact ray intersections; an upper bound of the true distance). upper is
// +infinity when no line meets both within `search` (m) of the closest pieces.
struct ObjectGap {
  double lower{0.0};
  double upper{0.0};
};
ObjectGap MeasureGap(const SceneObject& a, const SceneObject& b);

// Per object: whether it touches another (ObjectGap upper <= tolerance), and the pairs.
// Returns the number of objects that touch another.
int TouchingObjects(const Scene& scene, double tolerance, std::vector<char>* touching);

// Per object: the share of its pixels (every stride-th pixel of the scene's camera, exact
// ray casts, no sensor defects) where it is the nearest object of all that the ray meets
// (1 = not hidden by any other object; NaN when the ray of no sampled pixel meets it).
void VisibleFractions(const Scene& scene, int stride, std::vector<double>* fraction);

// Fills scene->table and scene->objects with options.objects objects resting upright on
// the table (lying kinds on their side), drawn with `seed`, placed as options.placement
// says. Leaves camera fields alone.
// Fails (kNotFound) when an object finds no free place within max_attempts draws.
Status PlaceObjects(const SceneOptions& options, std::uint64_t seed, Scene* scene);

// PlaceObjects, then the camera looking at the table's centre from `pose`.
Status MakeScene(const SceneOptions& options, const CameraPose& pose, std::uint64_t seed,
                 Scene* scene);

// The built-in demo scene of the README's main command: five mixed objects (seed
// kDemoSeed) seen from 0.9 m at 50 degrees elevation.
inline constexpr std::uint64_t kDemoSeed = 7;
Scene DemoScene();

// The sensor defects; each can be switched off. Defaults model a Kinect v1 as measured on
// the real frames of ../shared/data by tools/bench/bench_sensor (README, "The synthetic
// Kinect test bed").
struct SensorOptions {
  // Depth passes through the 11-bit raw disparity (capture/kinect_depth.hpp, Burrus); depths whose
  // disparity leaves 0..2046 have no reading. Noise and quantisation act on the raw
  // disparity and need this on.
  bool disparity{true};
  bool disparity_noise{true};
  // Total white (per pixel) depth error spread sigma_z = coefficient z^2 (noise plus
  // rounding; rounding alone gives about 0.89e-3 z^2). The default is what the real frames'
  // pixel-to-pixel spread allows (bench_sensor); Khoshelham's 1.425e-3 is the spread that
  // real frames show against a plane, which here comes with the correlated noise below.
  double depth_sigma_coefficient{0.9e-3};
  // A spatially correlated depth error on top (a real Kinect's block matching and its
  // fixed depth pattern): per frame, a Gaussian of unit spread at the nodes of a grid of
  // correlated_cell_px pixels, interpolated bilinearly (normalised to unit spread at every
  // pixel), times sigma_c = correlated_sigma_floor + correlated_sigma_coefficient z^2 (m);
  // applied to the raw disparity like the noise above (needs disparity_noise).
  bool correlated_noise{true};
  double correlated_sigma_floor{0.0014};
  double correlated_sigma_coefficient{0.0009};
  double correlated_cell_px{16.0};
  bool quantize{true};  // round to whole raw disparity steps
  // Depth is sampled through a ray jittered by a Gaussian of this many pixels.
  bool lateral_noise{true};
  double lateral_sigma_px{0.5};
  // No reading where the viewing ray meets the surface at more than grazing_full_deg
  // from its normal; between grazing_start_deg and that the reading drops out with a
  // probability rising linearly from 0 to 1.
  bool grazing_dropout{true};
  double grazing_start_deg{82.0};
  double grazing_full_deg{88.0};
  // No reading where the projector (at +projector_baseline along camera x) cannot see
  // the surface point.
  bool projector_shadow{true};
  // The default fits the real frames' shadow widths (bench_sensor), not the device's 7.5 cm.
  double projector_baseline{0.017};
  // No reading where a second viewpoint at +occlusion_baseline along camera x cannot see
  // the surface point: the infrared camera when the depth image is registered to the
  // colour camera (occlusion on the other side of a foreground edge than the shadow).
  bool camera_occlusion{true};
  double occlusion_baseline{-0.017};
  // Depth (z) limits; no reading outside them.
  double min_range{0.5};
  double max_range{4.0};

  // Every defect off: exact depth of the ray through each pixel centre.
  static SensorOptions Ideal();
  // The model before it was checked against real frames (tools/bench/bench_sensor):
  // white noise of 1.425e-3 z^2, no correlated noise, grazing dropout 75-80 degrees, the
  // projector's shadow at 7.5 cm and no camera occlusion. Kept so that older figures can
  // be reproduced.
  static SensorOptions KinectV1Uncalibrated();
  Status Validate() const;
};

// What one rendered frame holds; all images are row-major width x height.
struct SensorFrame {
  SensorFrame() = default;
  SensorFrame(const Intrinsics& intrinsics, int max_objects);

  Intrinsics intrinsics;
  OrganizedCloud cloud;  // camera frame, with the RGB colours, NaN = no reading
  // 0 = nothing/table/floor, k + 1 = object k: what the pixel's (depth) ray hit, also
  // where the depth has dropped out.
  std::vector<std::uint16_t> labels;
  std::vector<Rgb> rgb;  // objects in distinct colours, Lambert-shaded; table, floor
  std::vector<std::uint16_t> raw_disparity;  // 11-bit Burrus raw, kinect::kNoReading = none
  // z of the exact hit of the pixel's ray before any depth defect (NaN when it hit
  // nothing), for tests and error measurement.
  std::vector<float> true_depth;
  // Per object: pixels labelled with it that have a depth reading. Sized max_objects.
  std::vector<int> visible_pixels;
  int object_count{0};
};

// The Kinect depth-camera palette colour of label k + 1, and of the table and floor.
Rgb ObjectColor(int k);

class SceneRenderer {
 public:
  explicit SceneRenderer(int max_objects = 32);

  // Ray-casts `scene` into `frame` (sized for scene.intrinsics and enough objects).
  // `noise_seed` drives every random defect. No allocation.
  Status Render(const Scene& scene, const SensorOptions& options, std::uint64_t noise_seed,
                SensorFrame* frame);

 private:
  struct ObjectCache {
    RigidTransform X_OC{RigidTransform::Identity()};
    Eigen::Vector3d center_C{Eigen::Vector3d::Zero()};  // bounding sphere, camera frame
    double radius{0.0};
  };
  struct Hit {
    double t{0.0};
    int object{-1};  // -1 table, -2 floor, -3 nothing
    Eigen::Vector3d normal_C{Eigen::Vector3d::Zero()};
  };
  // Nearest hit of origin_C + t dir_C (unit) for t in (t_min, t_max).
  Hit Cast(const Scene& scene, const Eigen::Vector3d& origin_C, const Eigen::Vector3d& dir_C,
           double t_min, double t_max, bool need_normal) const;

  std::vector<ObjectCache> cache_;
  int object_count_{0};
  // The table box and floor in the camera frame.
  RigidTransform X_CW_{RigidTransform::Identity()};
};

}  // namespace sqgrasp
