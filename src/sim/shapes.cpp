// Exact geometry of the scene's object kinds (see shapes.hpp for the frames).
#include "sqgrasp/sim/shapes.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace sqgrasp {
namespace {

// sqrt(x^2 + y^2) without std::hypot's overflow care, which costs several times more and
// is not needed at scene scales.
inline double Length2(double x, double y) { return std::sqrt(x * x + y * y); }

// ---- signed-distance primitives (exact) ----

// A capped cylinder about an axis: radial distance rho from the axis, axial coordinate
// relative to the centre, radius r, half length h.
double SdCappedCylinder(double rho, double axial, double r, double h) {
  const double dx = rho - r;
  const double dy = std::abs(axial) - h;
  return std::min(std::max(dx, dy), 0.0) + Length2(std::max(dx, 0.0), std::max(dy, 0.0));
}

double Cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

// Exact signed distance of a 2-D point to a counter-clockwise triangle.
double SdTriangle(const Eigen::Vector2d& p, const Eigen::Vector2d& p0, const Eigen::Vector2d& p1,
                  const Eigen::Vector2d& p2) {
  const Eigen::Vector2d e0 = p1 - p0, e1 = p2 - p1, e2 = p0 - p2;
  const Eigen::Vector2d v0 = p - p0, v1 = p - p1, v2 = p - p2;
  const Eigen::Vector2d pq0 = v0 - e0 * std::clamp(v0.dot(e0) / e0.dot(e0), 0.0, 1.0);
  const Eigen::Vector2d pq1 = v1 - e1 * std::clamp(v1.dot(e1) / e1.dot(e1), 0.0, 1.0);
  const Eigen::Vector2d pq2 = v2 - e2 * std::clamp(v2.dot(e2) / e2.dot(e2), 0.0, 1.0);
  const double d = std::sqrt(std::min({pq0.squaredNorm(), pq1.squaredNorm(), pq2.squaredNorm()}));
  // Inside when the point is left of all three edges.
  const bool inside = Cross2(e0, v0) > 0.0 && Cross2(e1, v1) > 0.0 && Cross2(e2, v2) > 0.0;
  return inside ? -d : d;
}

// ---- superellipsoid ----

// Radius of a ball about the centre that the (convex, e <= 1.9) superellipsoid contains:
// for e1, e2 <= 1 it contains the ellipsoid of the same semi-axes, so min(a); otherwise
// it contains the octahedron |x/a1| + |y/a2| + |z/a3| <= 1 (lp norms with p >= 1 are
// below the l1 norm), whose inradius is 1 / |(1/a1, 1/a2, 1/a3)|.
double SuperquadricInradius(const SuperquadricShape& s) {
  if (s.e1 <= 1.0 && s.e2 <= 1.0) return s.a.minCoeff();
  return 1.0 / s.a.cwiseInverse().norm();
}

// The gauge G = F^(e1/2): homogeneous of degree one, G = 1 on the surface, convex.
double Gauge(const SuperquadricShape& s, const Eigen::Vector3d& p) {
  return std::pow(InsideOutside(s, p), s.e1 / 2.0);
}

bool IntersectSuperquadric(const SuperquadricShape& s, const Eigen::Vector3d& o,
                           const Eigen::Vector3d& d, double t0, double t1, double* t_hit) {
  // Along the ray g(t) = G(o + t d) - 1 is convex, so Newton's method started where
  // g > 0 stays on the near side of the first root and climbs to it monotonically; a
  // non-negative slope while g > 0 means the ray has passed the body.
  double t = t0;
  for (int it = 0; it < 100; ++it) {
    const Eigen::Vector3d p = o + t * d;
    const double F = InsideOutside(s, p);
    const double g = std::pow(F, s.e1 / 2.0) - 1.0;
    if (g <= 0.0) {
      *t_hit = t;
      return true;
    }
    const double dF = InsideOutsideGradient(s, p).dot(d);
    const double dg = (s.e1 / 2.0) * std::pow(F, s.e1 / 2.0 - 1.0) * dF;
    if (!(dg < 0.0)) return false;
    const double step = -g / dg;
    t += step;
    if (t > t1) return false;
    if (step < 0.1 * kRayTolerance) {
      *t_hit = t;
      return true;
    }
  }
  return false;  // grazing the silhouette: no convergence means no reliable hit
}

// ---- the other kinds: signed distances in O ----

double SdCone(const ConeShape& c, const Eigen::Vector3d& p) {
  const double rho = Length2(p.x(), p.y());
  const double h = c.height / 2.0;
  return SdTriangle({rho, p.z()}, {-c.radius, -h}, {c.radius, -h}, {0.0, h});
}

double SdMug(const MugShape& m, const Eigen::Vector3d& p) {
  const double rho = Length2(p.x(), p.y());
  const double h = m.height / 2.0;
  const double body = SdCappedCylinder(rho, p.z(), m.radius, h);
  // The hole runs from the floor of the cup to above the rim, so the top is open.
  const double hole_lo = -h + m.bottom;
  const double hole_hi = h + m.wall + 0.01;
  const double hole = SdCappedCylinder(rho, p.z() - 0.5 * (hole_lo + hole_hi), m.radius - m.wall,
                                       0.5 * (hole_hi - hole_lo));
  const double cup = std::max(body, -hole);
  // Half torus in the x-z plane centred on the outer wall at x = radius; cut at
  // x = radius - wall/2 so it joins inside the wall and never reaches the hole.
  const double ring = Length2(p.x() - m.radius, p.z()) - m.handle_radius;
  const double torus = Length2(ring, p.y()) - m.handle_tube;
  const double handle = std::max(torus, (m.radius - 0.5 * m.wall) - p.x());
  return std::min(cup, handle);
}

// Banana geometry: arc centre c0 (in O) and half angle; the arc is
// c0 + bend_radius (sin t, cos t, 0), |t| <= arc_angle / 2.
struct BananaFrame {
  Eigen::Vector2d c0;
  double half_angle;
};

BananaFrame BananaGeometry(const BananaShape& b) {
  const double half = b.arc_angle / 2.0;
  const double y_mid = b.bend_radius * (1.0 + std::cos(half)) / 2.0;
  return {Eigen::Vector2d(0.0, -y_mid), half};
}

double SdBanana(const BananaShape& b, const Eigen::Vector3d& p) {
  const BananaFrame f = BananaGeometry(b);
  const Eigen::Vector2d q = p.head<2>() - f.c0;
  const double angle = std::atan2(q.x(), q.y());
  double dist = 0.0;
  if (std::abs(angle) <= f.half_angle) {
    dist = Length2(q.norm() - b.bend_radius, p.z());
  } else {
    const double sx = b.bend_radius * std::sin(f.half_angle);
    const double cy = b.bend_radius * std::cos(f.half_angle);
    const Eigen::Vector3d e_plus(f.c0.x() + sx, f.c0.y() + cy, 0.0);
    const Eigen::Vector3d e_minus(f.c0.x() - sx, f.c0.y() + cy, 0.0);
    dist = std::min((p - e_plus).norm(), (p - e_minus).norm());
  }
  return dist - b.tube_radius;
}

struct ScrewdriverLayout {
  double handle_center_x;
  double shaft_center_x;
};

ScrewdriverLayout ScrewdriverGeometry(const ScrewdriverShape& s) {
  const double total = s.handle_length + s.shaft_length;
  return {-total / 2.0 + s.handle_length / 2.0, total / 2.0 - s.shaft_length / 2.0};
}

double SdScrewdriver(const ScrewdriverShape& s, const Eigen::Vector3d& p) {
  const ScrewdriverLayout l = ScrewdriverGeometry(s);
  const double rho = Length2(p.y(), p.z());
  const double handle =
      SdCappedCylinder(rho, p.x() - l.handle_center_x, s.handle_radius, s.handle_length / 2.0);
  const double shaft =
      SdCappedCylinder(rho, p.x() - l.shaft_center_x, s.shaft_radius, s.shaft_length / 2.0);
  return std::min(handle, shaft);
}

double SdNonSuperquadric(const Shape& shape, const Eigen::Vector3d& p) {
  switch (shape.kind) {
    case ShapeKind::kCone:
      return SdCone(shape.cone, p);
    case ShapeKind::kMug:
      return SdMug(shape.mug, p);
    case ShapeKind::kBanana:
      return SdBanana(shape.banana, p);
    case ShapeKind::kScrewdriver:
      return SdScrewdriver(shape.screwdriver, p);
    case ShapeKind::kSuperellipsoid:
      break;
  }
  return 0.0;
}

// Clips the ray to the box; false when it misses it within [t0, t1].
bool ClipToBox(const Aabb& box, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double* t0,
               double* t1) {
  double lo = *t0;
  double hi = *t1;
  for (int k = 0; k < 3; ++k) {
    const double bmin = box.center[k] - box.half_extents[k];
    const double bmax = box.center[k] + box.half_extents[k];
    if (std::abs(d[k]) < 1e-300) {
      if (o[k] < bmin || o[k] > bmax) return false;
      continue;
    }
    const double inv = 1.0 / d[k];
    double ta = (bmin - o[k]) * inv;
    double tb = (bmax - o[k]) * inv;
    if (ta > tb) std::swap(ta, tb);
    lo = std::max(lo, ta);
    hi = std::min(hi, tb);
    if (lo > hi) return false;
  }
  *t0 = lo;
  *t1 = hi;
  return true;
}

bool SphereTrace(const Shape& shape, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t0,
                 double t1, double* t_hit) {
  double t = t0;
  for (int it = 0; it < 256; ++it) {
    const double s = SdNonSuperquadric(shape, o + t * d);
    if (s < kRayTolerance) {
      *t_hit = t;
      return true;
    }
    t += s;
    if (t > t1) return false;
  }
  return false;
}

}  // namespace

const char* ToString(ShapeKind kind) {
  switch (kind) {
    case ShapeKind::kSuperellipsoid:
      return "superellipsoid";
    case ShapeKind::kCone:
      return "cone";
    case ShapeKind::kMug:
      return "mug";
    case ShapeKind::kBanana:
      return "banana";
    case ShapeKind::kScrewdriver:
      return "screwdriver";
  }
  return "unknown";
}

Shape Shape::Superellipsoid(const SuperquadricShape& s) {
  Shape shape;
  shape.kind = ShapeKind::kSuperellipsoid;
  shape.superquadric = s;
  return shape;
}
Shape Shape::Cone(const ConeShape& s) {
  Shape shape;
  shape.kind = ShapeKind::kCone;
  shape.cone = s;
  return shape;
}
Shape Shape::Mug(const MugShape& s) {
  Shape shape;
  shape.kind = ShapeKind::kMug;
  shape.mug = s;
  return shape;
}
Shape Shape::Banana(const BananaShape& s) {
  Shape shape;
  shape.kind = ShapeKind::kBanana;
  shape.banana = s;
  return shape;
}
Shape Shape::Screwdriver(const ScrewdriverShape& s) {
  Shape shape;
  shape.kind = ShapeKind::kScrewdriver;
  shape.screwdriver = s;
  return shape;
}

Status ValidateShape(const Shape& shape) {
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  switch (shape.kind) {
    case ShapeKind::kSuperellipsoid: {
      const SuperquadricShape& s = shape.superquadric;
      if (!positive(s.a.x()) || !positive(s.a.y()) || !positive(s.a.z()))
        return Status::Error(StatusCode::kInvalidArgument,
                             "superellipsoid semi-axes must be positive (got %g, %g, %g)", s.a.x(),
                             s.a.y(), s.a.z());
      if (!(s.e1 >= kMinExponent && s.e1 <= kMaxExponent && s.e2 >= kMinExponent &&
            s.e2 <= kMaxExponent))
        return Status::Error(StatusCode::kInvalidArgument,
                             "superellipsoid exponents must be in [%g, %g] (got e1 %g, e2 %g)",
                             kMinExponent, kMaxExponent, s.e1, s.e2);
      return Status::Ok();
    }
    case ShapeKind::kCone:
      if (!positive(shape.cone.radius) || !positive(shape.cone.height))
        return Status::Error(StatusCode::kInvalidArgument, "cone radius and height must be > 0");
      return Status::Ok();
    case ShapeKind::kMug: {
      const MugShape& m = shape.mug;
      if (!positive(m.radius) || !positive(m.height) || !positive(m.wall) || !positive(m.bottom) ||
          !positive(m.handle_radius) || !positive(m.handle_tube))
        return Status::Error(StatusCode::kInvalidArgument, "mug dimensions must be > 0");
      if (m.wall >= m.radius || m.bottom >= m.height)
        return Status::Error(StatusCode::kInvalidArgument,
                             "mug wall (%g) must be below its radius (%g) and bottom (%g) below "
                             "its height (%g)",
                             m.wall, m.radius, m.bottom, m.height);
      if (m.handle_tube >= m.handle_radius || m.handle_radius + m.handle_tube > m.height / 2.0)
        return Status::Error(StatusCode::kInvalidArgument,
                             "mug handle (radius %g, tube %g) must fit within half the height %g",
                             m.handle_radius, m.handle_tube, m.height / 2.0);
      return Status::Ok();
    }
    case ShapeKind::kBanana: {
      const BananaShape& b = shape.banana;
      if (!positive(b.bend_radius) || !positive(b.tube_radius) || !positive(b.arc_angle) ||
          b.arc_angle > kPi || b.tube_radius >= b.bend_radius)
        return Status::Error(StatusCode::kInvalidArgument,
                             "banana needs 0 < tube radius (%g) < bend radius (%g) and arc angle "
                             "in (0, pi] (got %g)",
                             b.tube_radius, b.bend_radius, b.arc_angle);
      return Status::Ok();
    }
    case ShapeKind::kScrewdriver: {
      const ScrewdriverShape& s = shape.screwdriver;
      if (!positive(s.handle_radius) || !positive(s.handle_length) || !positive(s.shaft_radius) ||
          !positive(s.shaft_length) || s.shaft_radius >= s.handle_radius)
        return Status::Error(StatusCode::kInvalidArgument,
                             "screwdriver sizes must be > 0 with shaft radius (%g) below handle "
                             "radius (%g)",
                             s.shaft_radius, s.handle_radius);
      return Status::Ok();
    }
  }
  return Status::Error(StatusCode::kInvalidArgument, "unknown shape kind");
}

double SignedDistanceBound(const Shape& shape, const Eigen::Vector3d& p_O) {
  if (shape.kind == ShapeKind::kSuperellipsoid) {
    const SuperquadricShape& s = shape.superquadric;
    return (Gauge(s, p_O) - 1.0) * SuperquadricInradius(s);
  }
  return SdNonSuperquadric(shape, p_O);
}

bool Inside(const Shape& shape, const Eigen::Vector3d& p_O) {
  if (shape.kind == ShapeKind::kSuperellipsoid) return InsideOutside(shape.superquadric, p_O) < 1.0;
  return SdNonSuperquadric(shape, p_O) < 0.0;
}

Eigen::Vector3d Normal(const Shape& shape, const Eigen::Vector3d& p_O) {
  if (shape.kind == ShapeKind::kSuperellipsoid) return SurfaceNormal(shape.superquadric, p_O);
  // Central differences of the signed distance: its gradient is the outward unit normal.
  constexpr double h = 1e-6;
  Eigen::Vector3d g;
  for (int k = 0; k < 3; ++k) {
    Eigen::Vector3d a = p_O, b = p_O;
    a[k] += h;
    b[k] -= h;
    g[k] = SdNonSuperquadric(shape, a) - SdNonSuperquadric(shape, b);
  }
  const double n = g.norm();
  if (!(n > 0.0)) return Eigen::Vector3d::UnitZ();
  return g / n;
}

bool IntersectRay(const Shape& shape, const Eigen::Vector3d& origin_O, const Eigen::Vector3d& dir_O,
                  double t_min, double t_max, double* t) {
  double t0 = t_min;
  double t1 = t_max;
  Aabb box = BoundingBox(shape);
  box.half_extents.array() += 1e-9;  // keep surface points exactly on the box inside it
  if (!ClipToBox(box, origin_O, dir_O, &t0, &t1)) return false;
  if (shape.kind == ShapeKind::kSuperellipsoid)
    return IntersectSuperquadric(shape.superquadric, origin_O, dir_O, t0, t1, t);
  return SphereTrace(shape, origin_O, dir_O, t0, t1, t);
}

Aabb BoundingBox(const Shape& shape) {
  Aabb box;
  switch (shape.kind) {
    case ShapeKind::kSuperellipsoid:
      box.half_extents = shape.superquadric.a;
      break;
    case ShapeKind::kCone:
      box.half_extents = {shape.cone.radius, shape.cone.radius, shape.cone.height / 2.0};
      break;
    case ShapeKind::kMug: {
      const MugShape& m = shape.mug;
      const double reach = m.handle_radius + m.handle_tube;  // beyond the body's radius
      box.center = {reach / 2.0, 0.0, 0.0};
      box.half_extents = {m.radius + reach / 2.0, m.radius, m.height / 2.0};
      break;
    }
    case ShapeKind::kBanana: {
      const BananaShape& b = shape.banana;
      const double half = b.arc_angle / 2.0;
      box.half_extents = {b.bend_radius * std::sin(half) + b.tube_radius,
                          b.bend_radius * (1.0 - std::cos(half)) / 2.0 + b.tube_radius,
                          b.tube_radius};
      break;
    }
    case ShapeKind::kScrewdriver: {
      const ScrewdriverShape& s = shape.screwdriver;
      box.half_extents = {(s.handle_length + s.shaft_length) / 2.0, s.handle_radius,
                          s.handle_radius};
      break;
    }
  }
  return box;
}

double BoundingRadius(const Shape& shape) {
  switch (shape.kind) {
    case ShapeKind::kSuperellipsoid: {
      const SuperquadricShape& s = shape.superquadric;
      // With e1, e2 >= 1 the body lies inside the ellipsoid of the same semi-axes.
      if (s.e1 >= 1.0 && s.e2 >= 1.0) return s.a.maxCoeff();
      return s.a.norm();
    }
    case ShapeKind::kCone:
      return std::max(Length2(shape.cone.radius, shape.cone.height / 2.0), shape.cone.height / 2.0);
    default: {
      const Aabb box = BoundingBox(shape);
      return box.center.norm() + box.half_extents.norm();
    }
  }
}

double ShapeVolume(const Shape& shape) {
  switch (shape.kind) {
    case ShapeKind::kSuperellipsoid:
      return Volume(shape.superquadric);
    case ShapeKind::kCone:
      return kPi * shape.cone.radius * shape.cone.radius * shape.cone.height / 3.0;
    case ShapeKind::kMug: {
      const MugShape& m = shape.mug;
      const double inner = m.radius - m.wall;
      const double cup =
          kPi * (m.radius * m.radius * m.height - inner * inner * (m.height - m.bottom));
      const double half_torus =
          0.5 * (kPi * m.handle_tube * m.handle_tube) * (2.0 * kPi * m.handle_radius);
      return cup + half_torus;
    }
    case ShapeKind::kBanana: {
      const BananaShape& b = shape.banana;
      const double r = b.tube_radius;
      return kPi * r * r * b.bend_radius * b.arc_angle + 4.0 / 3.0 * kPi * r * r * r;
    }
    case ShapeKind::kScrewdriver: {
      const ScrewdriverShape& s = shape.screwdriver;
      return kPi * (s.handle_radius * s.handle_radius * s.handle_length +
                    s.shaft_radius * s.shaft_radius * s.shaft_length);
    }
  }
  return 0.0;
}

double FootprintPiece::Support(const Eigen::Vector2d& u) const {
  switch (type) {
    case Type::kSuperellipse: {
      // Support of |x/a1|^p + |y/a2|^p <= 1 (p = 2/e2 >= 1) is the dual q-norm of
      // (a1 ux, a2 uy), 1/p + 1/q = 1, so q = 2 / (2 - e2).
      const double q = 2.0 / (2.0 - exponent);
      const double sx = std::abs(half.x() * u.x());
      const double sy = std::abs(half.y() * u.y());
      const double m = std::max(sx, sy);
      if (m == 0.0) return u.dot(p0);
      return u.dot(p0) + m * std::pow(std::pow(sx / m, q) + std::pow(sy / m, q), 1.0 / q);
    }
    case Type::kCapsule:
      return std::max(u.dot(p0), u.dot(p1)) + radius;
    case Type::kRectangle:
      return u.dot(p0) + std::abs(u.x()) * half.x() + std::abs(u.y()) * half.y();
  }
  return 0.0;
}

Footprint ShapeFootprint(const Shape& shape) {
  Footprint f;
  auto add = [&f](const FootprintPiece& piece) {
    if (f.count < Footprint::kMaxPieces) f.pieces[f.count++] = piece;
  };
  switch (shape.kind) {
    case ShapeKind::kSuperellipsoid: {
      FootprintPiece p;
      p.type = FootprintPiece::Type::kSuperellipse;
      p.half = shape.superquadric.a.head<2>();
      p.exponent = shape.superquadric.e2;
      add(p);
      break;
    }
    case ShapeKind::kCone: {
      FootprintPiece p;
      p.type = FootprintPiece::Type::kSuperellipse;
      p.half = {shape.cone.radius, shape.cone.radius};
      p.exponent = 1.0;
      add(p);
      break;
    }
    case ShapeKind::kMug: {
      const MugShape& m = shape.mug;
      FootprintPiece body;
      body.type = FootprintPiece::Type::kSuperellipse;
      body.half = {m.radius, m.radius};
      body.exponent = 1.0;
      add(body);
      const double x0 = m.radius - 0.5 * m.wall;
      const double x1 = m.radius + m.handle_radius + m.handle_tube;
      FootprintPiece handle;
      handle.type = FootprintPiece::Type::kRectangle;
      handle.p0 = {0.5 * (x0 + x1), 0.0};
      handle.half = {0.5 * (x1 - x0), m.handle_tube};
      add(handle);
      break;
    }
    case ShapeKind::kBanana: {
      // The arc split into pieces; each piece's tube lies within a capsule about its
      // chord whose radius adds the chord's sagitta.
      const BananaShape& b = shape.banana;
      const BananaFrame g = BananaGeometry(b);
      constexpr int kPieces = 4;
      const double step = b.arc_angle / kPieces;
      const double sagitta = b.bend_radius * (1.0 - std::cos(step / 2.0));
      for (int i = 0; i < kPieces; ++i) {
        const double ta = -g.half_angle + i * step;
        const double tb = ta + step;
        FootprintPiece p;
        p.type = FootprintPiece::Type::kCapsule;
        p.p0 = g.c0 + b.bend_radius * Eigen::Vector2d(std::sin(ta), std::cos(ta));
        p.p1 = g.c0 + b.bend_radius * Eigen::Vector2d(std::sin(tb), std::cos(tb));
        p.radius = b.tube_radius + sagitta;
        add(p);
      }
      break;
    }
    case ShapeKind::kScrewdriver: {
      const ScrewdriverShape& s = shape.screwdriver;
      const ScrewdriverLayout l = ScrewdriverGeometry(s);
      FootprintPiece handle;
      handle.type = FootprintPiece::Type::kRectangle;
      handle.p0 = {l.handle_center_x, 0.0};
      handle.half = {s.handle_length / 2.0, s.handle_radius};
      add(handle);
      FootprintPiece shaft;
      shaft.type = FootprintPiece::Type::kRectangle;
      shaft.p0 = {l.shaft_center_x, 0.0};
      shaft.half = {s.shaft_length / 2.0, s.shaft_radius};
      add(shaft);
      break;
    }
  }
  return f;
}

}  // namespace sqgrasp

namespace sqgrasp {
namespace {

// The q-norm of (x, y), scaled against overflow.
double NormQ(double x, double y, double q) {
  x = std::abs(x);
  y = std::abs(y);
  const double m = std::max(x, y);
  if (m == 0.0) return 0.0;
  return m * std::pow(std::pow(x / m, q) + std::pow(y / m, q), 1.0 / q);
}

// min over |t| <= half of B cos t + C sin t (half in [0, pi]).
double MinSinusoidOnArc(double B, double C, double half) {
  const double t_star = std::atan2(-C, -B);  // where the unconstrained minimum lies
  if (std::abs(t_star) <= half) return -Length2(B, C);
  return B * std::cos(half) - std::abs(C) * std::sin(half);
}

// min over the piece of w . p_O: -h(-w) in the piece's frame.
double PieceLowest(const HullPiece& piece, const Eigen::Vector3d& w_O) {
  const Eigen::Matrix3d& R = piece.X_OP.linear();
  return w_O.dot(piece.X_OP.translation()) - piece.Support(-(R.transpose() * w_O));
}

}  // namespace

double HullPiece::Support(const Eigen::Vector3d& u) const {
  const double radial = Length2(u.x(), u.y());
  switch (type) {
    case Type::kSuperellipsoid: {
      // The dual of the nested gauge ||(||(x/a1, y/a2)||_p2, z/a3)||_p1 (p = 2/e) is the
      // nested norm with the conjugate exponents q = p / (p - 1) = 2 / (2 - e).
      const double q1 = 2.0 / (2.0 - e1);
      const double q2 = 2.0 / (2.0 - e2);
      return NormQ(NormQ(half.x() * u.x(), half.y() * u.y(), q2), half.z() * u.z(), q1);
    }
    case Type::kCylinder:
      return half_length * std::abs(u.z()) + radius * radial;
    case Type::kCone:
      return std::max(half_length * u.z(), -half_length * u.z() + radius * radial);
    case Type::kCapsule:
      return half_length * std::abs(u.z()) + radius;
    case Type::kBox:
      return half.x() * std::abs(u.x()) + half.y() * std::abs(u.y()) + half.z() * std::abs(u.z());
  }
  return 0.0;
}

double HullPiece::BoundingRadius() const {
  switch (type) {
    case Type::kSuperellipsoid:
      return e1 >= 1.0 && e2 >= 1.0 ? half.maxCoeff() : half.norm();
    case Type::kCylinder:
    case Type::kCone:
      return Length2(half_length, radius);
    case Type::kCapsule:
      return half_length + radius;
    case Type::kBox:
      return half.norm();
  }
  return 0.0;
}

Hull ShapeHull(const Shape& shape) {
  Hull hull;
  auto add = [&hull](const HullPiece& piece) {
    if (hull.count < Hull::kMaxPieces) hull.pieces[hull.count++] = piece;
  };
  // P's z axis along O's x (screwdriver parts).
  Eigen::Matrix3d z_along_x;
  z_along_x.col(0) = Eigen::Vector3d::UnitY();
  z_along_x.col(1) = Eigen::Vector3d::UnitZ();
  z_along_x.col(2) = Eigen::Vector3d::UnitX();
  switch (shape.kind) {
    case ShapeKind::kSuperellipsoid: {
      HullPiece p;
      p.type = HullPiece::Type::kSuperellipsoid;
      p.half = shape.superquadric.a;
      p.e1 = shape.superquadric.e1;
      p.e2 = shape.superquadric.e2;
      add(p);
      break;
    }
    case ShapeKind::kCone: {
      HullPiece p;
      p.type = HullPiece::Type::kCone;
      p.radius = shape.cone.radius;
      p.half_length = shape.cone.height / 2.0;
      add(p);
      break;
    }
    case ShapeKind::kMug: {
      const MugShape& m = shape.mug;
      HullPiece body;
      body.type = HullPiece::Type::kCylinder;
      body.radius = m.radius;
      body.half_length = m.height / 2.0;
      add(body);
      const double x0 = m.radius - 0.5 * m.wall;
      const double x1 = m.radius + m.handle_radius + m.handle_tube;
      HullPiece handle;
      handle.type = HullPiece::Type::kBox;
      handle.X_OP.translation() = Eigen::Vector3d(0.5 * (x0 + x1), 0.0, 0.0);
      handle.half = {0.5 * (x1 - x0), m.handle_tube, m.handle_radius + m.handle_tube};
      add(handle);
      break;
    }
    case ShapeKind::kBanana: {
      const BananaShape& b = shape.banana;
      const BananaFrame g = BananaGeometry(b);
      const double step = b.arc_angle / kHullArcPieces;
      const double sagitta = b.bend_radius * (1.0 - std::cos(step / 2.0));
      for (int i = 0; i < kHullArcPieces; ++i) {
        const double ta = -g.half_angle + i * step;
        const double tb = ta + step;
        const Eigen::Vector2d pa =
            g.c0 + b.bend_radius * Eigen::Vector2d(std::sin(ta), std::cos(ta));
        const Eigen::Vector2d pb =
            g.c0 + b.bend_radius * Eigen::Vector2d(std::sin(tb), std::cos(tb));
        const Eigen::Vector2d d = (pb - pa).normalized();
        HullPiece p;
        p.type = HullPiece::Type::kCapsule;
        p.X_OP.translation() =
            Eigen::Vector3d(0.5 * (pa.x() + pb.x()), 0.5 * (pa.y() + pb.y()), 0.0);
        const Eigen::Vector3d z_P(d.x(), d.y(), 0.0);
        const Eigen::Vector3d x_P = Eigen::Vector3d::UnitZ();
        p.X_OP.linear().col(0) = x_P;
        p.X_OP.linear().col(1) = z_P.cross(x_P);
        p.X_OP.linear().col(2) = z_P;
        p.half_length = 0.5 * (pb - pa).norm();
        p.radius = b.tube_radius + sagitta;
        add(p);
      }
      break;
    }
    case ShapeKind::kScrewdriver: {
      const ScrewdriverShape& s = shape.screwdriver;
      const ScrewdriverLayout l = ScrewdriverGeometry(s);
      for (int part = 0; part < 2; ++part) {
        HullPiece p;
        p.type = HullPiece::Type::kCylinder;
        p.X_OP.linear() = z_along_x;
        p.X_OP.translation() =
            Eigen::Vector3d(part == 0 ? l.handle_center_x : l.shaft_center_x, 0.0, 0.0);
        p.radius = part == 0 ? s.handle_radius : s.shaft_radius;
        p.half_length = (part == 0 ? s.handle_length : s.shaft_length) / 2.0;
        add(p);
      }
      break;
    }
  }
  return hull;
}

double LowestPoint(const Shape& shape, const Eigen::Matrix3d& R) {
  // World up in O: (R p).z = w . p.
  const Eigen::Vector3d w = R.transpose() * Eigen::Vector3d::UnitZ();
  const Hull hull = ShapeHull(shape);
  switch (shape.kind) {
    case ShapeKind::kSuperellipsoid:
    case ShapeKind::kCone:
    case ShapeKind::kScrewdriver: {
      // Exact pieces: the lowest of them.
      double lowest = std::numeric_limits<double>::infinity();
      for (int i = 0; i < hull.count; ++i)
        lowest = std::min(lowest, PieceLowest(hull.pieces[i], w));
      return lowest;
    }
    case ShapeKind::kMug: {
      // The cup reaches as low as its body cylinder (its rims are solid). The handle is
      // the torus about (radius, 0, 0) in the x-z plane cut at x = radius - wall/2; the
      // sweep of its tube over the centre-line angles whose ball can reach that cut
      // contains it, and the rest of that sweep lies inside the body cylinder.
      const MugShape& m = shape.mug;
      const double body = PieceLowest(hull.pieces[0], w);
      const double reach_back = (0.5 * m.wall + m.handle_tube) / m.handle_radius;
      const double half = reach_back >= 1.0 ? kPi : std::acos(-reach_back);
      const double handle =
          m.radius * w.x() +
          MinSinusoidOnArc(m.handle_radius * w.x(), m.handle_radius * w.z(), half) - m.handle_tube;
      return std::min(body, handle);
    }
    case ShapeKind::kBanana: {
      // The sweep of a ball along the arc c0 + R (sin t, cos t, 0).
      const BananaShape& b = shape.banana;
      const BananaFrame g = BananaGeometry(b);
      return w.x() * g.c0.x() + w.y() * g.c0.y() +
             MinSinusoidOnArc(b.bend_radius * w.y(), b.bend_radius * w.x(), g.half_angle) -
             b.tube_radius;
    }
  }
  return 0.0;
}

double HighestPoint(const Shape& shape, const Eigen::Matrix3d& R) {
  // A half turn about x negates z.
  const Eigen::Matrix3d flip = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
  return -LowestPoint(shape, flip * R);
}

}  // namespace sqgrasp
