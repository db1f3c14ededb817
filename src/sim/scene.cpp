// The synthetic Kinect: scene sampling, camera placement and the ray-cast sensor model
// (see scene.hpp).
#include "sqgrasp/sim/scene.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace sqgrasp {
namespace {

constexpr double kDeg = kPi / 180.0;
constexpr int kHitTable = -1;
constexpr int kHitFloor = -2;
constexpr int kHitNothing = -3;

constexpr const char* kKindNames[kObjectKindCount] = {"sphere", "box", "cylinder", "superellipsoid",
                                                      "cone",   "mug", "banana",   "screwdriver"};

// Support of a footprint piece of an object placed by X_WO, for a world direction u.
double WorldSupport(const FootprintPiece& piece, const RigidTransform& X_WO,
                    const Eigen::Vector2d& u_W) {
  const Eigen::Matrix2d R = X_WO.linear().topLeftCorner<2, 2>();
  const Eigen::Vector2d t = X_WO.translation().head<2>();
  return piece.Support(R.transpose() * u_W) + u_W.dot(t);
}

Eigen::Vector2d PieceCenter(const FootprintPiece& piece) {
  return piece.type == FootprintPiece::Type::kCapsule ? Eigen::Vector2d(0.5 * (piece.p0 + piece.p1))
                                                      : piece.p0;
}

bool SeparatedAlong(const FootprintPiece& a, const RigidTransform& X_WA, const FootprintPiece& b,
                    const RigidTransform& X_WB, const Eigen::Vector2d& u) {
  // Separated along u when A's extent along u ends before B's begins, or the reverse.
  return WorldSupport(a, X_WA, u) + WorldSupport(b, X_WB, -u) <= 0.0 ||
         WorldSupport(a, X_WA, -u) + WorldSupport(b, X_WB, u) <= 0.0;
}

bool PiecesSeparated(const FootprintPiece& a, const RigidTransform& X_WA, const FootprintPiece& b,
                     const RigidTransform& X_WB) {
  // Candidate axes: the line between the pieces' centres (exact for discs), both
  // objects' own axes (exact for rectangles side by side), then a fan of directions.
  const Eigen::Vector2d ca =
      X_WA.linear().topLeftCorner<2, 2>() * PieceCenter(a) + X_WA.translation().head<2>();
  const Eigen::Vector2d cb =
      X_WB.linear().topLeftCorner<2, 2>() * PieceCenter(b) + X_WB.translation().head<2>();
  const Eigen::Vector2d dc = cb - ca;
  if (dc.norm() > 1e-12 && SeparatedAlong(a, X_WA, b, X_WB, dc.normalized())) return true;
  for (const RigidTransform* X : {&X_WA, &X_WB}) {
    const Eigen::Vector2d x = X->linear().col(0).head<2>().normalized();
    const Eigen::Vector2d y(-x.y(), x.x());
    if (SeparatedAlong(a, X_WA, b, X_WB, x) || SeparatedAlong(a, X_WA, b, X_WB, y)) return true;
  }
  constexpr int kFan = 48;
  for (int i = 0; i < kFan; ++i) {
    const double angle = kPi * i / kFan;
    if (SeparatedAlong(a, X_WA, b, X_WB, {std::cos(angle), std::sin(angle)})) return true;
  }
  return false;
}

bool FootprintOnTable(const SceneObject& object, const Table& table, double margin) {
  const Footprint f = ShapeFootprint(object.shape);
  const Eigen::Vector2d dirs[4] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
  const double limits[4] = {table.center_W.x() + table.length / 2.0 - margin,
                            -(table.center_W.x() - table.length / 2.0 + margin),
                            table.center_W.y() + table.width / 2.0 - margin,
                            -(table.center_W.y() - table.width / 2.0 + margin)};
  for (int i = 0; i < f.count; ++i) {
    for (int k = 0; k < 4; ++k) {
      if (WorldSupport(f.pieces[i], object.X_WO, dirs[k]) > limits[k]) return false;
    }
  }
  return true;
}

// Ray against the table box (world frame); returns the entry t and the face normal.
bool IntersectTable(const Table& table, const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                    double t_min, double t_max, double* t_hit, Eigen::Vector3d* n_W) {
  const Eigen::Vector3d lo(table.center_W.x() - table.length / 2.0,
                           table.center_W.y() - table.width / 2.0, table.height - table.thickness);
  const Eigen::Vector3d hi(table.center_W.x() + table.length / 2.0,
                           table.center_W.y() + table.width / 2.0, table.height);
  double t0 = t_min;
  double t1 = t_max;
  int axis = -1;
  double sign = 0.0;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(d[k]) < 1e-300) {
      if (o[k] < lo[k] || o[k] > hi[k]) return false;
      continue;
    }
    const double inv = 1.0 / d[k];
    double ta = (lo[k] - o[k]) * inv;
    double tb = (hi[k] - o[k]) * inv;
    double s = -1.0;  // entering through the low face
    if (ta > tb) {
      std::swap(ta, tb);
      s = 1.0;
    }
    if (ta > t0) {
      t0 = ta;
      axis = k;
      sign = s;
    }
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  if (axis < 0) return false;  // origin inside the box: not a case the camera meets
  *t_hit = t0;
  *n_W = Eigen::Vector3d::Zero();
  (*n_W)[axis] = sign;
  return true;
}

// Per-pixel random stream: the same pixel of the same seed draws the same numbers
// whatever happened at other pixels.
SplitMix64 PixelRandom(std::uint64_t seed, std::size_t index) {
  return SplitMix64(Mix64(seed ^ Mix64(0x5851f42d4c957f2dULL * (index + 1))));
}

// The correlated noise field at pixel (u, v): unit Gaussians at the nodes of a grid of
// `cell` pixels (each node its own stream of `seed`), interpolated bilinearly and divided
// by the interpolation weights' norm, so its spread is 1 at every pixel.
double CorrelatedField(std::uint64_t seed, int u, int v, double cell) {
  const double gu = u / cell, gv = v / cell;
  const double fu = std::floor(gu), fv = std::floor(gv);
  const double wu = gu - fu, wv = gv - fv;
  const std::uint64_t base = Mix64(seed ^ 0x9e3779b97f4a7c15ULL);
  double sum = 0.0, norm = 0.0;
  for (int j = 0; j < 2; ++j) {
    for (int i = 0; i < 2; ++i) {
      const double w = (i ? wu : 1.0 - wu) * (j ? wv : 1.0 - wv);
      if (w == 0.0) continue;
      const auto node =
          static_cast<std::uint64_t>(static_cast<std::int64_t>(fu) + i + 4096) |
          (static_cast<std::uint64_t>(static_cast<std::int64_t>(fv) + j + 4096) << 20);
      SplitMix64 rng(Mix64(base + node));
      sum += w * rng.Gaussian();
      norm += w * w;
    }
  }
  return norm > 0.0 ? sum / std::sqrt(norm) : 0.0;
}

Rgb Shade(const Rgb& base, double cos_incidence) {
  const double k = 0.3 + 0.7 * std::clamp(cos_incidence, 0.0, 1.0);
  auto ch = [k](std::uint8_t c) {
    return static_cast<std::uint8_t>(std::min(255.0, c * k + 0.5));  // k in [0.3, 1]
  };
  return {ch(base.r), ch(base.g), ch(base.b)};
}

constexpr Rgb kTableColor{170, 140, 100};
constexpr Rgb kFloorColor{95, 95, 105};

// ---- 3-D overlap of rotated solids ----

constexpr double kContactSlack = 1e-9;  // m: exact resting contact counts as separated

struct WorldPiece {
  HullPiece piece;
  RigidTransform X_WP{RigidTransform::Identity()};
  double radius{0.0};
};

int WorldPieces(const SceneObject& o, WorldPiece* out) {
  const Hull hull = ShapeHull(o.shape);
  for (int i = 0; i < hull.count; ++i) {
    out[i].piece = hull.pieces[i];
    out[i].X_WP = o.X_WO * hull.pieces[i].X_OP;
    out[i].radius = hull.pieces[i].BoundingRadius();
  }
  return hull.count;
}

double SupportW(const WorldPiece& p, const Eigen::Vector3d& u_W) {
  return u_W.dot(p.X_WP.translation()) + p.piece.Support(p.X_WP.linear().transpose() * u_W);
}

// How far q lies beyond p along the unit u (> 0: separated by a plane normal to u).
double SeparationAlong(const WorldPiece& p, const WorldPiece& q, const Eigen::Vector3d& u_W) {
  return -(SupportW(p, u_W) + SupportW(q, -u_W));
}

// Directions spread evenly over the sphere (Fibonacci lattice).
const std::vector<Eigen::Vector3d>& SphereDirections() {
  static const std::vector<Eigen::Vector3d> dirs = [] {
    constexpr int kCount = 96;
    std::vector<Eigen::Vector3d> d;
    d.reserve(kCount);
    const double golden = kPi * (3.0 - std::sqrt(5.0));
    for (int i = 0; i < kCount; ++i) {
      const double z = 1.0 - (2.0 * i + 1.0) / kCount;
      const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
      d.emplace_back(r * std::cos(golden * i), r * std::sin(golden * i), z);
    }
    return d;
  }();
  return dirs;
}

// The largest separation of q beyond p over the axes tried: the centre line, both
// pieces' axes and their cross products, world z, a sphere of directions, then a pattern
// search on the sphere from the best. Returns early once `enough` is reached.
double BestSeparation(const WorldPiece& p, const WorldPiece& q, double enough,
                      Eigen::Vector3d* axis_W) {
  double best = -std::numeric_limits<double>::infinity();
  Eigen::Vector3d best_u = Eigen::Vector3d::UnitZ();
  auto consider = [&](const Eigen::Vector3d& v) {
    const double n = v.norm();
    if (!(n > 1e-12)) return false;
    const Eigen::Vector3d u = v / n;
    const double sep = SeparationAlong(p, q, u);
    if (sep > best) best = sep, best_u = u;
    return best >= enough;
  };
  auto finish = [&]() {
    if (axis_W != nullptr) *axis_W = best_u;
    return best;
  };
  const Eigen::Matrix3d& Rp = p.X_WP.linear();
  const Eigen::Matrix3d& Rq = q.X_WP.linear();
  if (consider(q.X_WP.translation() - p.X_WP.translation())) return finish();
  for (int sign = -1; sign <= 1; sign += 2) {
    if (consider(sign * Eigen::Vector3d::UnitZ())) return finish();
    for (int k = 0; k < 3; ++k) {
      if (consider(sign * Rp.col(k)) || consider(sign * Rq.col(k))) return finish();
      for (int j = 0; j < 3; ++j) {
        if (consider(sign * Rp.col(k).cross(Rq.col(j)))) return finish();
      }
    }
  }
  for (const Eigen::Vector3d& d : SphereDirections()) {
    if (consider(d)) return finish();
  }
  double step = 0.2;
  for (int it = 0; it < 400 && step > 1e-6; ++it) {
    const Eigen::Vector3d u = best_u;
    Eigen::Vector3d t1 = u.unitOrthogonal();
    Eigen::Vector3d t2 = u.cross(t1);
    const double before = best;
    for (const Eigen::Vector3d& t : {t1, Eigen::Vector3d(-t1), t2, Eigen::Vector3d(-t2)}) {
      if (consider(u + step * t)) return finish();
    }
    if (!(best > before)) step *= 0.5;
  }
  return finish();
}

bool PiecesSeparated3d(const WorldPiece& p, const WorldPiece& q) {
  if ((q.X_WP.translation() - p.X_WP.translation()).norm() > p.radius + q.radius) return true;
  return BestSeparation(p, q, -kContactSlack, nullptr) >= -kContactSlack;
}

bool HullOnTable(const SceneObject& object, const Table& table, double margin) {
  WorldPiece pieces[Hull::kMaxPieces];
  const int n = WorldPieces(object, pieces);
  const Eigen::Vector3d dirs[4] = {Eigen::Vector3d::UnitX(), -Eigen::Vector3d::UnitX(),
                                   Eigen::Vector3d::UnitY(), -Eigen::Vector3d::UnitY()};
  const double limits[4] = {table.center_W.x() + table.length / 2.0 - margin,
                            -(table.center_W.x() - table.length / 2.0 + margin),
                            table.center_W.y() + table.width / 2.0 - margin,
                            -(table.center_W.y() - table.width / 2.0 + margin)};
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < 4; ++k) {
      if (SupportW(pieces[i], dirs[k]) > limits[k]) return false;
    }
  }
  return true;
}

Eigen::Matrix3d RotX(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix();
}
Eigen::Matrix3d RotY(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix();
}
Eigen::Matrix3d RotZ(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

// The resting rotation (before the yaw) of an object lying down (Placement::kLying).
Eigen::Matrix3d LyingTilt(const SceneObject& o, SplitMix64& rng) {
  switch (o.kind) {
    case ObjectKind::kBox:
    case ObjectKind::kSuperellipsoid:
      switch (rng.UniformInt(6)) {  // any face down
        case 0:
          return Eigen::Matrix3d::Identity();
        case 1:
          return RotX(kPi);
        case 2:
          return RotX(kPi / 2.0);
        case 3:
          return RotX(-kPi / 2.0);
        case 4:
          return RotY(kPi / 2.0);
        default:
          return RotY(-kPi / 2.0);
      }
    case ObjectKind::kCylinder:
      return RotX(kPi / 2.0);  // on its side
    case ObjectKind::kCone: {
      // On a generator line: the axis tilts down towards the apex by the half-angle, so
      // the apex and the lowest point of the base rim are at one height.
      const double beta = std::atan2(o.shape.cone.radius, o.shape.cone.height);
      const Eigen::Vector3d axis(0.0, std::cos(beta), -std::sin(beta));
      return Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis).toRotationMatrix();
    }
    case ObjectKind::kMug: {
      // On its side (axis along world x), rolled until the handle's outer point touches
      // the table too: (radius + handle_radius) cos(roll) + tube = radius.
      const MugShape& m = o.shape.mug;
      const double c =
          std::clamp((m.radius - m.handle_tube) / (m.radius + m.handle_radius), 0.0, 1.0);
      const double s = std::sqrt(1.0 - c * c);
      Eigen::Matrix3d R;
      R.col(0) = Eigen::Vector3d(0.0, s, -c);
      R.col(1) = Eigen::Vector3d(0.0, c, s);
      R.col(2) = Eigen::Vector3d::UnitX();
      return R;
    }
    case ObjectKind::kSphere:
    case ObjectKind::kBanana:
    case ObjectKind::kScrewdriver:
      break;  // bananas and screwdrivers lie in their own frame already
  }
  return Eigen::Matrix3d::Identity();
}

constexpr const char* kPlacementNames[kPlacementCount] = {"upright", "lying", "stacked", "touching",
                                                          "occluded"};
}  // namespace

// ---- kinds ----

const char* ToString(ObjectKind kind) { return kKindNames[static_cast<int>(kind)]; }

bool ParseObjectKind(std::string_view name, ObjectKind* kind) {
  for (int i = 0; i < kObjectKindCount; ++i) {
    if (name == kKindNames[i]) {
      *kind = static_cast<ObjectKind>(i);
      return true;
    }
  }
  return false;
}

Shape RandomShape(ObjectKind kind, SplitMix64& rng) {
  switch (kind) {
    case ObjectKind::kSphere: {
      const double r = rng.Uniform(0.025, 0.045);
      return Shape::Superellipsoid({Eigen::Vector3d(r, r, r), 1.0, 1.0});
    }
    case ObjectKind::kBox: {
      const double a1 = rng.Uniform(0.02, 0.06);
      const double a2 = rng.Uniform(0.02, 0.06);
      const double a3 = rng.Uniform(0.02, 0.07);
      return Shape::Superellipsoid({Eigen::Vector3d(a1, a2, a3), 0.1, 0.1});
    }
    case ObjectKind::kCylinder: {
      const double r = rng.Uniform(0.02, 0.045);
      const double h = rng.Uniform(0.03, 0.09);
      return Shape::Superellipsoid({Eigen::Vector3d(r, r, h), 0.1, 1.0});
    }
    case ObjectKind::kSuperellipsoid: {
      const double a1 = rng.Uniform(0.02, 0.06);
      const double a2 = rng.Uniform(0.02, 0.06);
      const double a3 = rng.Uniform(0.02, 0.06);
      const double e1 = rng.Uniform(kMinExponent, kMaxExponent);
      const double e2 = rng.Uniform(kMinExponent, kMaxExponent);
      return Shape::Superellipsoid({Eigen::Vector3d(a1, a2, a3), e1, e2});
    }
    case ObjectKind::kCone: {
      ConeShape c;
      c.radius = rng.Uniform(0.025, 0.045);
      c.height = rng.Uniform(0.06, 0.14);
      return Shape::Cone(c);
    }
    case ObjectKind::kMug: {
      MugShape m;
      m.radius = rng.Uniform(0.035, 0.045);
      m.height = rng.Uniform(0.08, 0.11);
      m.wall = 0.005;
      m.bottom = 0.008;
      m.handle_tube = 0.006;
      m.handle_radius = rng.Uniform(0.25, 0.38) * m.height;
      return Shape::Mug(m);
    }
    case ObjectKind::kBanana: {
      BananaShape b;
      b.bend_radius = rng.Uniform(0.10, 0.16);
      b.arc_angle = rng.Uniform(1.2, 1.8);
      b.tube_radius = rng.Uniform(0.015, 0.02);
      return Shape::Banana(b);
    }
    case ObjectKind::kScrewdriver: {
      ScrewdriverShape s;
      s.handle_radius = rng.Uniform(0.012, 0.017);
      s.handle_length = rng.Uniform(0.08, 0.11);
      s.shaft_radius = rng.Uniform(0.0025, 0.004);
      s.shaft_length = rng.Uniform(0.08, 0.14);
      return Shape::Screwdriver(s);
    }
  }
  return Shape{};
}

// ---- placement ----

Status SceneOptions::Validate() const {
  if (objects < 0 || objects > 1000)
    return Status::Error(StatusCode::kInvalidArgument, "objects must be in [0, 1000] (got %d)",
                         objects);
  if ((kinds & kAllObjectKinds) == 0)
    return Status::Error(StatusCode::kInvalidArgument, "no object kind selected");
  if (!(table.length > 0.0 && table.width > 0.0 && table.height > 0.0 && table.thickness > 0.0 &&
        table.thickness <= table.height))
    return Status::Error(StatusCode::kInvalidArgument,
                         "table sizes must be > 0 with thickness <= height");
  if (!(clutter_length > 0.0 && clutter_width > 0.0 && clutter_length <= table.length &&
        clutter_width <= table.width))
    return Status::Error(StatusCode::kInvalidArgument,
                         "clutter area (%g x %g m) must be positive and fit the table (%g x %g m)",
                         clutter_length, clutter_width, table.length, table.width);
  if (max_attempts < 1)
    return Status::Error(StatusCode::kInvalidArgument, "max_attempts must be >= 1");
  if (static_cast<int>(placement) >= kPlacementCount)
    return Status::Error(StatusCode::kInvalidArgument, "unknown placement family");
  if (!(touching_share >= 0.0 && touching_share <= 1.0 && occluded_share >= 0.0 &&
        occluded_share <= 1.0))
    return Status::Error(StatusCode::kInvalidArgument,
                         "touching_share (%g) and occluded_share (%g) must be in [0, 1]",
                         touching_share, occluded_share);
  return Status::Ok();
}

bool FootprintsSeparated(const SceneObject& a, const SceneObject& b) {
  const Footprint fa = ShapeFootprint(a.shape);
  const Footprint fb = ShapeFootprint(b.shape);
  for (int i = 0; i < fa.count; ++i) {
    for (int j = 0; j < fb.count; ++j) {
      if (!PiecesSeparated(fa.pieces[i], a.X_WO, fb.pieces[j], b.X_WO)) return false;
    }
  }
  return true;
}

const char* ToString(Placement placement) { return kPlacementNames[static_cast<int>(placement)]; }

bool ParsePlacement(std::string_view name, Placement* placement) {
  for (int i = 0; i < kPlacementCount; ++i) {
    if (name == kPlacementNames[i]) {
      *placement = static_cast<Placement>(i);
      return true;
    }
  }
  return false;
}

bool SolidsSeparated(const SceneObject& a, const SceneObject& b) {
  if ((a.X_WO.translation() - b.X_WO.translation()).norm() >
      BoundingRadius(a.shape) + BoundingRadius(b.shape))
    return true;
  WorldPiece pa[Hull::kMaxPieces], pb[Hull::kMaxPieces];
  const int na = WorldPieces(a, pa);
  const int nb = WorldPieces(b, pb);
  for (int i = 0; i < na; ++i) {
    for (int j = 0; j < nb; ++j) {
      if (!PiecesSeparated3d(pa[i], pb[j])) return false;
    }
  }
  return true;
}

namespace {

// The first hit of the ray origin_W + t dir_W with the object's true surface, or NaN.
double HitAlong(const SceneObject& o, const Eigen::Vector3d& origin_W, const Eigen::Vector3d& dir_W,
                double t_max) {
  const RigidTransform X_OW = o.X_WO.inverse();
  double t = 0.0;
  if (!IntersectRay(o.shape, X_OW * origin_W, X_OW.linear() * dir_W, 0.0, t_max, &t))
    return std::numeric_limits<double>::quiet_NaN();
  return t;
}

// Shortest |b_min - a_max| over a grid of lines along u through the square of half side
// `half` about `centre` (normal to u), refined twice about the best line.
double UpperGapAlong(const SceneObject& a, const SceneObject& b, const Eigen::Vector3d& u,
                     const Eigen::Vector3d& centre, double half, double far) {
  const Eigen::Vector3d t1 = u.unitOrthogonal();
  const Eigen::Vector3d t2 = u.cross(t1);
  double best = std::numeric_limits<double>::infinity();
  Eigen::Vector2d best_st(0.0, 0.0);
  Eigen::Vector2d mid(0.0, 0.0);
  for (int round = 0; round < 3; ++round) {
    constexpr int kGrid = 16;
    const double spacing = half / kGrid;
    for (int i = -kGrid; i <= kGrid; ++i) {
      for (int j = -kGrid; j <= kGrid; ++j) {
        const Eigen::Vector2d st = mid + spacing * Eigen::Vector2d(i, j);
        const Eigen::Vector3d line = centre + st.x() * t1 + st.y() * t2;
        const double ta = HitAlong(a, line + far * u, -u, 2.0 * far);
        if (!std::isfinite(ta)) continue;
        const double tb = HitAlong(b, line - far * u, u, 2.0 * far);
        if (!std::isfinite(tb)) continue;
        const double gap = std::abs((tb - far) - (far - ta));
        if (gap < best) best = gap, best_st = st;
      }
    }
    if (!std::isfinite(best)) break;
    mid = best_st;
    half /= 6.0;
  }
  return best;
}

ObjectGap Gap(const SceneObject& a, const SceneObject& b, double upper_below) {
  ObjectGap gap;
  gap.lower = std::numeric_limits<double>::infinity();
  gap.upper = std::numeric_limits<double>::infinity();
  WorldPiece pa[Hull::kMaxPieces], pb[Hull::kMaxPieces];
  const int na = WorldPieces(a, pa);
  const int nb = WorldPieces(b, pb);
  int best_i = 0, best_j = 0;
  Eigen::Vector3d best_axis = Eigen::Vector3d::UnitZ();
  for (int i = 0; i < na; ++i) {
    for (int j = 0; j < nb; ++j) {
      const double spheres = (pb[j].X_WP.translation() - pa[i].X_WP.translation()).norm() -
                             pa[i].radius - pb[j].radius;
      double lower = spheres;
      Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
      if (spheres <= gap.lower) {
        lower = std::max(
            spheres, BestSeparation(pa[i], pb[j], std::numeric_limits<double>::infinity(), &axis));
      }
      if (lower < gap.lower) gap.lower = lower, best_i = i, best_j = j, best_axis = axis;
    }
  }
  if (gap.lower > upper_below) return gap;
  const double far = (a.X_WO.translation() - b.X_WO.translation()).norm() +
                     BoundingRadius(a.shape) + BoundingRadius(b.shape) + 0.01;
  const Eigen::Vector3d centre =
      0.5 * (pa[best_i].X_WP.translation() + pb[best_j].X_WP.translation());
  const double half = std::min(pa[best_i].radius, pb[best_j].radius);
  gap.upper = UpperGapAlong(a, b, best_axis, centre, half, far);
  return gap;
}

}  // namespace

ObjectGap MeasureGap(const SceneObject& a, const SceneObject& b) {
  return Gap(a, b, std::numeric_limits<double>::infinity());
}

int TouchingObjects(const Scene& scene, double tolerance, std::vector<char>* touching) {
  const int n = static_cast<int>(scene.objects.size());
  touching->assign(static_cast<std::size_t>(n), 0);
  for (int a = 0; a < n; ++a) {
    for (int b = a + 1; b < n; ++b) {
      const SceneObject& A = scene.objects[a];
      const SceneObject& B = scene.objects[b];
      if ((A.X_WO.translation() - B.X_WO.translation()).norm() >
          BoundingRadius(A.shape) + BoundingRadius(B.shape) + tolerance)
        continue;
      if ((*touching)[a] && (*touching)[b]) continue;
      if (Gap(A, B, tolerance).upper <= tolerance) (*touching)[a] = (*touching)[b] = 1;
    }
  }
  return static_cast<int>(std::count(touching->begin(), touching->end(), 1));
}

void VisibleFractions(const Scene& scene, int stride, std::vector<double>* fraction) {
  const int n = static_cast<int>(scene.objects.size());
  std::vector<int> hit(static_cast<std::size_t>(n), 0), nearest(hit.size(), 0);
  std::vector<RigidTransform> X_OC(hit.size());
  std::vector<Eigen::Vector3d> centre_C(hit.size());
  std::vector<double> radius(hit.size());
  for (int k = 0; k < n; ++k) {
    X_OC[k] = scene.objects[k].X_WO.inverse() * scene.X_WC;
    centre_C[k] = X_OC[k].inverse().translation();
    radius[k] = BoundingRadius(scene.objects[k].shape);
  }
  const Intrinsics& in = scene.intrinsics;
  stride = std::max(1, stride);
  for (int v = 0; v < in.height; v += stride) {
    for (int u = 0; u < in.width; u += stride) {
      const Eigen::Vector3d d =
          Eigen::Vector3d((u - in.cx) / in.fx, (v - in.cy) / in.fy, 1.0).normalized();
      int best_k = -1;
      double best_t = std::numeric_limits<double>::infinity();
      for (int k = 0; k < n; ++k) {
        const double b = centre_C[k].dot(d);
        if (b * b - (centre_C[k].squaredNorm() - radius[k] * radius[k]) < 0.0) continue;
        double t = 0.0;
        if (!IntersectRay(scene.objects[k].shape, X_OC[k].translation(), X_OC[k].linear() * d, 0.0,
                          100.0, &t))
          continue;
        ++hit[k];
        if (t < best_t) best_t = t, best_k = k;
      }
      if (best_k >= 0) ++nearest[best_k];
    }
  }
  fraction->assign(hit.size(), std::numeric_limits<double>::quiet_NaN());
  for (int k = 0; k < n; ++k) {
    if (hit[k] > 0) (*fraction)[k] = static_cast<double>(nearest[k]) / hit[k];
  }
}

namespace {

// Every family but kUpright (see Placement).
Status PlaceFamily(const SceneOptions& options, std::uint64_t seed, Scene* scene) {
  ObjectKind kinds[kObjectKindCount];
  int kind_count = 0;
  for (int i = 0; i < kObjectKindCount; ++i) {
    if (options.kinds & (1u << i)) kinds[kind_count++] = static_cast<ObjectKind>(i);
  }
  const Placement family = options.placement;
  SplitMix64 rng(Mix64(seed ^ (0x2545f4914f6cdd1dULL * static_cast<std::uint64_t>(family))));
  const Table& table = options.table;
  constexpr double kTableMargin = 0.01;
  const int pairs =
      family == Placement::kStacked && options.objects >= 2 ? std::max(1, options.objects / 3) : 0;
  std::vector<double> yaws;  // of the objects placed so far
  std::vector<char> boxed;   // the object's axes are world-aligned up to its yaw (boxes)
  yaws.reserve(static_cast<std::size_t>(options.objects));
  boxed.reserve(yaws.capacity());
  enum class Role { kFree, kLower, kUpper, kAgainst, kInFront };
  for (int i = 0; i < options.objects; ++i) {
    Role role = Role::kFree;
    if (i < 2 * pairs) role = i % 2 == 0 ? Role::kLower : Role::kUpper;
    SceneObject object;
    object.kind = role == Role::kFree ? kinds[rng.UniformInt(kind_count)] : ObjectKind::kBox;
    object.shape = RandomShape(object.kind, rng);
    if (role == Role::kFree && i > 0) {
      if (family == Placement::kTouching && rng.Uniform() < options.touching_share)
        role = Role::kAgainst;
      if (family == Placement::kOccluded && options.has_viewpoint &&
          rng.Uniform() < options.occluded_share)
        role = Role::kInFront;
    }
    // Occluders stand (a lying object hides little from a camera above the table).
    const bool lying = family == Placement::kLying || role == Role::kLower ||
                       role == Role::kUpper ||
                       ((family == Placement::kTouching ||
                         (family == Placement::kOccluded && role != Role::kInFront)) &&
                        rng.Uniform() < 0.5);
    const Eigen::Matrix3d tilt = lying ? LyingTilt(object, rng) : Eigen::Matrix3d::Identity();
    const double lowest = LowestPoint(object.shape, tilt);  // a yaw keeps it
    const double r_object = BoundingRadius(object.shape);
    bool placed = false;
    double yaw = 0.0;
    for (int attempt = 0; attempt < options.max_attempts && !placed; ++attempt) {
      yaw = rng.Uniform(-kPi, kPi);
      Eigen::Vector3d p(table.center_W.x() + rng.Uniform(-0.5, 0.5) * options.clutter_length,
                        table.center_W.y() + rng.Uniform(-0.5, 0.5) * options.clutter_width,
                        table.height - lowest);
      const int other = i > 0 ? rng.UniformInt(i) : 0;
      if (role == Role::kUpper) {
        // On the box below: its centre within 0.35 of the lower's horizontal half sides.
        const SceneObject& lower = scene->objects[static_cast<std::size_t>(i - 1)];
        const Eigen::Matrix3d& R = lower.X_WO.linear();
        p = lower.X_WO.translation();
        for (int k = 0; k < 3; ++k) {
          if (std::abs(R(2, k)) > 0.5) continue;  // the vertical axis
          p += rng.Uniform(-0.35, 0.35) * lower.shape.superquadric.a[k] * R.col(k);
        }
        p.z() = lower.X_WO.translation().z() + HighestPoint(lower.shape, R) - lowest;
      }
      Eigen::Vector3d slide_dir = Eigen::Vector3d::Zero();
      Eigen::Vector3d slide_from = Eigen::Vector3d::Zero();
      double extra = 0.0;
      if (role == Role::kAgainst || role == Role::kInFront) {
        const SceneObject& A = scene->objects[static_cast<std::size_t>(other)];
        const double angle = rng.Uniform(-kPi, kPi);
        slide_dir = Eigen::Vector3d(std::cos(angle), std::sin(angle), 0.0);
        slide_from = Eigen::Vector3d(A.X_WO.translation().x(), A.X_WO.translation().y(), p.z());
        if (role == Role::kAgainst && boxed[other] && object.kind == ObjectKind::kBox &&
            rng.Uniform() < 0.5) {
          // Flush: the same yaw, slid along one of A's horizontal face normals.
          yaw = yaws[other];
          slide_dir =
              RotZ(yaw) * (rng.UniformInt(2) ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY());
          if (rng.UniformInt(2)) slide_dir = -slide_dir;
        }
        if (role == Role::kInFront) {
          Eigen::Vector3d towards = options.viewpoint_W - A.X_WO.translation();
          towards.z() = 0.0;
          if (towards.norm() < 1e-9) continue;
          slide_dir = towards.normalized();
          const Eigen::Vector3d side(-slide_dir.y(), slide_dir.x(), 0.0);
          slide_from += rng.Uniform(-0.5, 0.5) * (BoundingRadius(A.shape) + r_object) * side;
          extra = rng.Uniform(0.0, 0.02);
        }
      }
      object.X_WO = RigidTransform::Identity();
      object.X_WO.linear() = RotZ(yaw) * tilt;
      object.X_WO.translation() = p;
      if (role == Role::kAgainst || role == Role::kInFront) {
        // Slide from far out towards A until the solids touch (bisection on the 3-D test).
        const SceneObject& A = scene->objects[static_cast<std::size_t>(other)];
        double lo = 0.0, hi = BoundingRadius(A.shape) + r_object + 0.001;
        for (int it = 0; it < 30; ++it) {
          const double mid = 0.5 * (lo + hi);
          object.X_WO.translation() = slide_from + mid * slide_dir;
          (SolidsSeparated(A, object) ? hi : lo) = mid;
        }
        object.X_WO.translation() = slide_from + (hi + extra) * slide_dir;
      }
      if (!HullOnTable(object, table, kTableMargin)) continue;
      placed = std::all_of(scene->objects.begin(), scene->objects.end(),
                           [&](const SceneObject& o) { return SolidsSeparated(object, o); });
    }
    if (!placed)
      return Status::Error(StatusCode::kNotFound,
                           "could not place object %d of %d (a %s, %s scene) without "
                           "interpenetration in %d attempts; use fewer objects or a larger "
                           "clutter area",
                           i + 1, options.objects, ToString(object.kind), ToString(family),
                           options.max_attempts);
    scene->objects.push_back(object);
    yaws.push_back(yaw);
    boxed.push_back(object.kind == ObjectKind::kBox);
  }
  return Status::Ok();
}

}  // namespace

Status PlaceObjects(const SceneOptions& options, std::uint64_t seed, Scene* scene) {
  if (Status s = options.Validate(); !s.ok()) return s;
  scene->table = options.table;
  scene->objects.clear();
  scene->objects.reserve(static_cast<std::size_t>(options.objects));
  if (options.placement != Placement::kUpright) return PlaceFamily(options, seed, scene);
  ObjectKind kinds[kObjectKindCount];
  int kind_count = 0;
  for (int i = 0; i < kObjectKindCount; ++i) {
    if (options.kinds & (1u << i)) kinds[kind_count++] = static_cast<ObjectKind>(i);
  }
  SplitMix64 rng(seed);
  const Table& table = options.table;
  constexpr double kTableMargin = 0.01;
  for (int i = 0; i < options.objects; ++i) {
    SceneObject object;
    object.kind = kinds[rng.UniformInt(kind_count)];
    object.shape = RandomShape(object.kind, rng);
    // Every kind's box is symmetric in z about O, so the origin rests half its height up.
    const double rest_z = table.height + BoundingBox(object.shape).half_extents.z();
    bool placed = false;
    for (int attempt = 0; attempt < options.max_attempts && !placed; ++attempt) {
      const double yaw = rng.Uniform(-kPi, kPi);
      const double x = table.center_W.x() + rng.Uniform(-0.5, 0.5) * options.clutter_length;
      const double y = table.center_W.y() + rng.Uniform(-0.5, 0.5) * options.clutter_width;
      object.X_WO = RigidTransform::Identity();
      object.X_WO.translation() = Eigen::Vector3d(x, y, rest_z);
      object.X_WO.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      if (!FootprintOnTable(object, table, kTableMargin)) continue;
      placed =
          std::all_of(scene->objects.begin(), scene->objects.end(),
                      [&](const SceneObject& other) { return FootprintsSeparated(object, other); });
    }
    if (!placed)
      return Status::Error(StatusCode::kNotFound,
                           "could not place object %d of %d (a %s) without interpenetration in "
                           "%d attempts; use fewer objects or a larger clutter area",
                           i + 1, options.objects, ToString(object.kind), options.max_attempts);
    scene->objects.push_back(object);
  }
  return Status::Ok();
}

RigidTransform CameraLookingAt(const Eigen::Vector3d& target_W, const CameraPose& pose) {
  const double el = pose.elevation_deg * kDeg;
  const double yaw = pose.yaw_deg * kDeg;
  const Eigen::Vector3d p_WC =
      target_W + pose.distance * Eigen::Vector3d(std::cos(el) * std::sin(yaw),
                                                 -std::cos(el) * std::cos(yaw), std::sin(el));
  const Eigen::Vector3d z = (target_W - p_WC).normalized();
  // Image x stays horizontal (no roll), also when looking straight down.
  const Eigen::Vector3d x(std::cos(yaw), std::sin(yaw), 0.0);
  RigidTransform X_WC = RigidTransform::Identity();
  X_WC.linear().col(0) = x;
  X_WC.linear().col(1) = z.cross(x);
  X_WC.linear().col(2) = z;
  X_WC.translation() = p_WC;
  return X_WC;
}

Plane Scene::TablePlaneInCamera() const {
  // World plane z = height: n_W = +z, d_W = -height; p_W = R p_C + t.
  const Eigen::Vector3d n_W = Eigen::Vector3d::UnitZ();
  Plane plane;
  plane.n = X_WC.linear().transpose() * n_W;
  plane.d = n_W.dot(X_WC.translation()) - table.height;
  plane.OrientTowardsOrigin();
  return plane;
}

Status MakeScene(const SceneOptions& options, const CameraPose& pose, std::uint64_t seed,
                 Scene* scene) {
  if (!(pose.distance > 0.0) || !(pose.elevation_deg > 0.0 && pose.elevation_deg <= 90.0))
    return Status::Error(StatusCode::kInvalidArgument,
                         "camera distance must be > 0 and elevation in (0, 90] degrees (got %g m, "
                         "%g deg)",
                         pose.distance, pose.elevation_deg);
  scene->X_WC = CameraLookingAt(options.table.TopCenter(), pose);
  SceneOptions placing = options;
  if (!placing.has_viewpoint) {
    placing.has_viewpoint = true;
    placing.viewpoint_W = scene->X_WC.translation();
  }
  if (Status s = PlaceObjects(placing, seed, scene); !s.ok()) return s;
  if (scene->X_WC.translation().z() <= options.table.height)
    return Status::Error(StatusCode::kInvalidArgument, "camera below the table top");
  return Status::Ok();
}

Scene DemoScene() {
  Scene scene;
  const SceneOptions options;
  const CameraPose pose;
  // The demo seed is checked by a test to place all objects; a failure here is a bug.
  MakeScene(options, pose, kDemoSeed, &scene).IgnoreError();
  return scene;
}

// ---- the sensor ----

SensorOptions SensorOptions::KinectV1Uncalibrated() {
  SensorOptions o;
  o.depth_sigma_coefficient = kinect::kDepthSigmaCoefficient;
  o.correlated_noise = false;
  o.grazing_start_deg = 75.0;
  o.grazing_full_deg = 80.0;
  o.projector_baseline = 0.075;
  o.camera_occlusion = false;
  return o;
}

SensorOptions SensorOptions::Ideal() {
  SensorOptions o;
  o.disparity = false;
  o.disparity_noise = false;
  o.quantize = false;
  o.lateral_noise = false;
  o.grazing_dropout = false;
  o.projector_shadow = false;
  o.camera_occlusion = false;
  o.correlated_noise = false;
  o.min_range = 0.0;
  o.max_range = 0.0;
  return o;
}

Status SensorOptions::Validate() const {
  if ((disparity_noise || quantize) && !disparity)
    return Status::Error(StatusCode::kInvalidArgument,
                         "disparity noise and quantisation act on the raw disparity: switch "
                         "`disparity` on");
  if (!(depth_sigma_coefficient >= 0.0 && depth_sigma_coefficient < 0.1))
    return Status::Error(StatusCode::kInvalidArgument,
                         "depth_sigma_coefficient must be in [0, 0.1) (got %g)",
                         depth_sigma_coefficient);
  if (!(correlated_sigma_floor >= 0.0 && correlated_sigma_floor < 0.05 &&
        correlated_sigma_coefficient >= 0.0 && correlated_sigma_coefficient < 0.1))
    return Status::Error(StatusCode::kInvalidArgument,
                         "correlated noise needs 0 <= floor (%g) < 0.05 m and 0 <= coefficient "
                         "(%g) < 0.1",
                         correlated_sigma_floor, correlated_sigma_coefficient);
  if (!(correlated_cell_px >= 1.0 && correlated_cell_px <= 1000.0))
    return Status::Error(StatusCode::kInvalidArgument, "correlated_cell_px must be in [1, 1000]");
  if (correlated_noise && !disparity)
    return Status::Error(StatusCode::kInvalidArgument,
                         "correlated noise acts on the raw disparity: switch `disparity` on");
  if (!(std::abs(occlusion_baseline) <= 1.0))
    return Status::Error(StatusCode::kInvalidArgument, "occlusion_baseline must be within 1 m");
  if (!(lateral_sigma_px >= 0.0 && lateral_sigma_px <= 10.0))
    return Status::Error(StatusCode::kInvalidArgument, "lateral_sigma_px must be in [0, 10]");
  if (!(grazing_start_deg > 0.0 && grazing_start_deg <= grazing_full_deg &&
        grazing_full_deg <= 90.0))
    return Status::Error(StatusCode::kInvalidArgument,
                         "grazing angles need 0 < start (%g) <= full (%g) <= 90 degrees",
                         grazing_start_deg, grazing_full_deg);
  if (!(std::abs(projector_baseline) <= 1.0))
    return Status::Error(StatusCode::kInvalidArgument, "projector_baseline must be within 1 m");
  if (!(min_range >= 0.0) || !(max_range >= 0.0) || (max_range > 0.0 && max_range <= min_range))
    return Status::Error(StatusCode::kInvalidArgument,
                         "ranges need 0 <= min_range (%g) < max_range (%g; 0 = none)", min_range,
                         max_range);
  return Status::Ok();
}

SensorFrame::SensorFrame(const Intrinsics& in, int max_objects)
    : intrinsics(in), cloud(in.width, in.height, /*with_rgb=*/true) {
  const std::size_t n = static_cast<std::size_t>(in.width) * in.height;
  labels.assign(n, 0);
  rgb.assign(n, Rgb{});
  raw_disparity.assign(n, kinect::kNoReading);
  true_depth.assign(n, std::numeric_limits<float>::quiet_NaN());
  visible_pixels.assign(static_cast<std::size_t>(std::max(max_objects, 0)), 0);
}

Rgb ObjectColor(int k) {
  static constexpr Rgb kPalette[] = {
      {230, 60, 50},  {50, 160, 230}, {80, 200, 80},  {240, 190, 40}, {170, 80, 210},
      {250, 130, 30}, {40, 200, 190}, {230, 90, 160}, {140, 110, 60}, {120, 140, 240},
  };
  if (k == kHitTable) return kTableColor;
  if (k == kHitFloor) return kFloorColor;
  if (k < 0) return Rgb{};
  return kPalette[k % (sizeof(kPalette) / sizeof(kPalette[0]))];
}

SceneRenderer::SceneRenderer(int max_objects)
    : cache_(static_cast<std::size_t>(std::max(max_objects, 0))) {}

SceneRenderer::Hit SceneRenderer::Cast(const Scene& scene, const Eigen::Vector3d& o_C,
                                       const Eigen::Vector3d& d_C, double t_min, double t_max,
                                       bool need_normal) const {
  Hit best;
  best.t = t_max;
  best.object = kHitNothing;
  const RigidTransform& X_WC = scene.X_WC;
  const Eigen::Vector3d o_W = X_WC * o_C;
  const Eigen::Vector3d d_W = X_WC.linear() * d_C;
  double t = 0.0;
  Eigen::Vector3d n_W;
  if (IntersectTable(scene.table, o_W, d_W, t_min, best.t, &t, &n_W)) {
    best.t = t;
    best.object = kHitTable;
    best.normal_C = X_WC.linear().transpose() * n_W;
  }
  if (d_W.z() < 0.0) {
    t = -o_W.z() / d_W.z();
    if (t > t_min && t < best.t) {
      best.t = t;
      best.object = kHitFloor;
      best.normal_C = X_WC.linear().transpose() * Eigen::Vector3d::UnitZ();
    }
  }
  for (int k = 0; k < object_count_; ++k) {
    const ObjectCache& c = cache_[k];
    const Eigen::Vector3d oc = c.center_C - o_C;
    const double b = oc.dot(d_C);
    const double disc = b * b - (oc.squaredNorm() - c.radius * c.radius);
    if (disc < 0.0) continue;
    const double s = std::sqrt(disc);
    const double t_near = std::max(b - s, t_min);
    const double t_far = std::min(b + s, best.t);
    if (t_near >= t_far) continue;
    const Eigen::Vector3d o_O = c.X_OC * o_C;
    const Eigen::Vector3d d_O = c.X_OC.linear() * d_C;
    if (IntersectRay(scene.objects[k].shape, o_O, d_O, t_near, t_far, &t) && t < best.t) {
      best.t = t;
      best.object = k;
    }
  }
  if (need_normal && best.object >= 0) {
    const ObjectCache& c = cache_[best.object];
    const Eigen::Vector3d p_O = c.X_OC * (o_C + best.t * d_C);
    best.normal_C = c.X_OC.linear().transpose() * Normal(scene.objects[best.object].shape, p_O);
  }
  return best;
}

Status SceneRenderer::Render(const Scene& scene, const SensorOptions& options,
                             std::uint64_t noise_seed, SensorFrame* frame) {
  if (Status s = options.Validate(); !s.ok()) return s;
  const int n_objects = static_cast<int>(scene.objects.size());
  if (n_objects > static_cast<int>(cache_.size()) ||
      n_objects > static_cast<int>(frame->visible_pixels.size()))
    return Status::Error(StatusCode::kCapacityExceeded,
                         "scene has %d objects, renderer holds %zu and frame %zu", n_objects,
                         cache_.size(), frame->visible_pixels.size());
  const Intrinsics& in = scene.intrinsics;
  const std::size_t n = static_cast<std::size_t>(in.width) * in.height;
  if (n > frame->labels.size() || !frame->cloud.Reset(in.width, in.height))
    return Status::Error(StatusCode::kCapacityExceeded,
                         "frame of %dx%d does not fit the storage of %zu pixels", in.width,
                         in.height, frame->labels.size());
  frame->intrinsics = in;
  frame->object_count = n_objects;
  std::fill(frame->visible_pixels.begin(), frame->visible_pixels.end(), 0);

  const RigidTransform X_CW = scene.X_WC.inverse();
  object_count_ = n_objects;
  for (int k = 0; k < n_objects; ++k) {
    const SceneObject& object = scene.objects[k];
    const Aabb box = BoundingBox(object.shape);
    ObjectCache& c = cache_[k];
    c.X_OC = object.X_WO.inverse() * scene.X_WC;
    // The tighter of the sphere about O's origin and the one about the box.
    const double r_origin = BoundingRadius(object.shape);
    const double r_box = box.half_extents.norm();
    const Eigen::Vector3d center_O = r_box < r_origin ? box.center : Eigen::Vector3d::Zero();
    c.radius = std::min(r_origin, r_box) + 1e-6;
    c.center_C = X_CW * (object.X_WO * center_O);
  }

  const double raw_sigma =
      options.disparity_noise
          ? kinect::RawNoiseSigma(options.depth_sigma_coefficient, options.quantize)
          : 0.0;
  const double cos_start = std::cos(options.grazing_start_deg * kDeg);
  const double cos_full = std::cos(options.grazing_full_deg * kDeg);
  const Eigen::Vector3d projector_C(options.projector_baseline, 0.0, 0.0);
  const Eigen::Vector3d viewpoint_C(options.occlusion_baseline, 0.0, 0.0);
  const bool correlated = options.correlated_noise && (options.correlated_sigma_floor > 0.0 ||
                                                       options.correlated_sigma_coefficient > 0.0);
  constexpr double kFar = 100.0;
  constexpr double kShadowSlack = 1e-4;  // m short of the point: its own surface is not a blocker
  const float nan = std::numeric_limits<float>::quiet_NaN();

  for (int v = 0; v < in.height; ++v) {
    for (int u = 0; u < in.width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * in.width + u;
      // Each pixel has its own random stream, so a pixel's draws do not depend on the
      // others; what it draws depends only on the options.
      SplitMix64 rng = PixelRandom(noise_seed, i);
      double su = u;
      double sv = v;
      if (options.lateral_noise) {
        double jitter_u = 0.0, jitter_v = 0.0;
        rng.GaussianPair(&jitter_u, &jitter_v);
        su += options.lateral_sigma_px * jitter_u;
        sv += options.lateral_sigma_px * jitter_v;
      }
      const Eigen::Vector3d d_C =
          Eigen::Vector3d((su - in.cx) / in.fx, (sv - in.cy) / in.fy, 1.0).normalized();
      const Hit hit = Cast(scene, Eigen::Vector3d::Zero(), d_C, 0.0, kFar, true);

      frame->labels[i] = hit.object >= 0 ? static_cast<std::uint16_t>(hit.object + 1) : 0;
      const double cos_incidence = hit.object == kHitNothing ? 0.0 : -d_C.dot(hit.normal_C);
      frame->rgb[i] =
          hit.object == kHitNothing ? Rgb{} : Shade(ObjectColor(hit.object), cos_incidence);
      frame->raw_disparity[i] = kinect::kNoReading;
      frame->true_depth[i] = nan;
      if (hit.object == kHitNothing) continue;

      const Eigen::Vector3d p_C = hit.t * d_C;
      const double z = p_C.z();
      frame->true_depth[i] = static_cast<float>(z);
      if (options.min_range > 0.0 && z < options.min_range) continue;
      if (options.max_range > 0.0 && z > options.max_range) continue;
      if (options.grazing_dropout) {
        if (cos_incidence <= cos_full) continue;
        if (cos_incidence < cos_start &&
            rng.Uniform() < (cos_start - cos_incidence) / (cos_start - cos_full))
          continue;
      }
      if (options.projector_shadow) {
        const Eigen::Vector3d w = p_C - projector_C;
        const double length = w.norm();
        if (hit.normal_C.dot(-w) <= 0.0) continue;  // the surface faces away from the projector
        const Hit blocker = Cast(scene, projector_C, w / length, 0.0, length - kShadowSlack, false);
        if (blocker.object != kHitNothing) continue;
      }
      if (options.camera_occlusion) {
        const Eigen::Vector3d w = p_C - viewpoint_C;
        const double length = w.norm();
        if (hit.normal_C.dot(-w) <= 0.0) continue;
        const Hit blocker = Cast(scene, viewpoint_C, w / length, 0.0, length - kShadowSlack, false);
        if (blocker.object != kHitNothing) continue;
      }

      double z_out = z;
      std::uint16_t raw = kinect::kNoReading;
      if (options.disparity) {
        double raw_c = kinect::RawFromDepthContinuous(z);
        if (raw_sigma > 0.0) raw_c += raw_sigma * rng.Gaussian();
        if (correlated) {
          const double sigma_c =
              options.correlated_sigma_floor + options.correlated_sigma_coefficient * z * z;
          raw_c += sigma_c / kinect::RawStepAtDepth(z) *
                   CorrelatedField(noise_seed, u, v, options.correlated_cell_px);
        }
        if (options.quantize) raw_c = std::nearbyint(raw_c);
        if (!(raw_c >= 0.0 && raw_c <= kinect::kMaxValidRaw)) continue;
        z_out = kinect::DepthFromRawContinuous(raw_c);
        if (!(z_out > 0.0)) continue;
        raw = options.quantize ? static_cast<std::uint16_t>(raw_c) : kinect::RawFromDepth(z_out);
      } else {
        raw = kinect::RawFromDepth(z);
      }
      frame->raw_disparity[i] = raw;
      // The reading belongs to pixel (u, v) even when its ray was jittered.
      frame->cloud[i] = in.Unproject(u, v, z_out).cast<float>();
      frame->cloud.rgb(i) = frame->rgb[i];
      if (hit.object >= 0) ++frame->visible_pixels[hit.object];
    }
  }
  return Status::Ok();
}

}  // namespace sqgrasp
