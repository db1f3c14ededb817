// Grasp synthesis: conventions of the output, Algorithm 1's filters (approach angle,
// width, finger reach), the collision checks against the table and neighbours, the
// ranking, the candidate order, frame invariance and the absence of heap allocation.
#include "sqgrasp/grasp/planner.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "sqgrasp/core/capacities.hpp"

namespace sqgrasp {
namespace {

const Plane kTable{{0.0, 0.0, 1.0}, 0.0};  // z = 0, up = +z
const Eigen::Vector3d kUp = Eigen::Vector3d::UnitZ();

// A superquadric standing upright on the table at (x, y), yawed.
Superquadric OnTable(const SuperquadricShape& s, double x, double y, double yaw = 0.0) {
  Superquadric q;
  q.shape = s;
  q.X_FS = RigidTransform::Identity();
  q.X_FS.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  q.X_FS.translation() = Eigen::Vector3d(x, y, s.a.z());
  return q;
}

const SuperquadricShape kBox{{0.05, 0.025, 0.03}, 0.1, 0.1};     // 100 x 50 x 60 mm
const SuperquadricShape kBall{{0.035, 0.035, 0.035}, 1.0, 1.0};  // 70 mm ball
const SuperquadricShape kCan{{0.023, 0.023, 0.075}, 0.1, 1.0};   // toy cylinder

Capacities Caps() { return Capacities{}; }

GraspSet PlanOne(GraspPlanner& planner, const Superquadric* objects, int n, int target,
                 const Plane& plane = kTable, const Eigen::Vector3d& up = kUp) {
  EXPECT_TRUE(planner.SetScene(objects, n, plane, up).ok());
  GraspSet set;
  planner.Plan(target, &set).IgnoreError();
  return set;
}

void ExpectConventions(const GripperOptions& g, const Grasp& grasp, const Superquadric& sq) {
  EXPECT_NEAR(grasp.approach_F.norm(), 1.0, 1e-9);
  EXPECT_NEAR(grasp.closing_F.norm(), 1.0, 1e-9);
  EXPECT_NEAR(grasp.approach_F.dot(grasp.closing_F), 0.0, 1e-9);
  EXPECT_NEAR((grasp.position_F - 0.5 * (grasp.contacts_F[0] + grasp.contacts_F[1])).norm(), 0.0,
              1e-9);
  EXPECT_NEAR(grasp.width, (grasp.contacts_F[1] - grasp.contacts_F[0]).norm(), 1e-9);
  EXPECT_NEAR((grasp.contacts_F[1] - grasp.contacts_F[0]).normalized().dot(grasp.closing_F), 1.0,
              1e-6);
  EXPECT_LE(grasp.width, g.max_opening);
  EXPECT_NEAR(grasp.opening >= g.max_opening - 1e-12 ? g.max_opening : grasp.opening,
              std::min(grasp.width + g.clearance, g.max_opening), 1e-12);
  EXPECT_GT(grasp.opening, grasp.width);
  EXPECT_NEAR(
      (grasp.pregrasp_F - (grasp.position_F - g.pregrasp_distance * grasp.approach_F)).norm(), 0.0,
      1e-12);
  EXPECT_LE(grasp.approach_F.dot(kUp), 1e-9);  // never from below
  const RigidTransform X_SF = sq.X_FS.inverse();
  for (int k = 0; k < 2; ++k)
    EXPECT_NEAR(InsideOutside(sq.shape, X_SF * grasp.contacts_F[k]), 1.0, 1e-6);
  EXPECT_GE(grasp.score, 0.0);
  EXPECT_LE(grasp.score, 1.0);
}

TEST(GraspTest, BoxOnTableGetsATopGraspAcrossItsShortSide) {
  GripperOptions g;
  GraspPlanner planner(g, GraspOptions{}, Caps());
  ASSERT_TRUE(planner.Check().ok());
  // 100 x 50 x 50 mm: its top is within reach of centred contacts (25 <= 40 - 5 - 10 mm).
  const Superquadric box = OnTable({{0.05, 0.025, 0.025}, 0.1, 0.1}, 0.3, 0.1, 0.4);
  const GraspSet set = PlanOne(planner, &box, 1, 0);
  ASSERT_TRUE(set.status.ok()) << set.status.reason();
  ASSERT_GT(set.count, 0);
  for (int i = 0; i < set.count; ++i) ExpectConventions(g, set.grasps[i], box);
  for (int i = 1; i < set.count; ++i) EXPECT_GE(set.grasps[i - 1].score, set.grasps[i].score);
  const Grasp& best = set.grasps[0];
  EXPECT_NEAR(best.approach_F.dot(-kUp), 1.0, 1e-9);  // top grasp
  EXPECT_NEAR(best.width, 0.05, 1e-6);                // across the 50 mm side
  EXPECT_NEAR(std::abs(best.closing_F.dot(box.X_FS.linear().col(1))), 1.0, 1e-9);
  EXPECT_NEAR((best.position_F - box.X_FS.translation()).norm(), 0.0, 1e-9);
  EXPECT_NEAR(best.opening, 0.05 + g.clearance, 1e-12);
  // The fingertips stop above the table and the palm above the box top.
  OrientedBox boxes[kGripperPartCount];
  GripperBoxes(g, GraspFrame(best.position_F, best.approach_F, best.closing_F), best.opening,
               best.tip_offset, 0.0, boxes);
  for (const OrientedBox& b : boxes) EXPECT_GE(b.LowestAbove(kTable), 0.003 - 1e-9);
  EXPECT_GE(boxes[kPalm].LowestAbove(kTable), 0.05 + 0.01 - 1e-9);
  EXPECT_EQ(set.candidates, planner.candidate_count());
  int rejected = 0;
  for (int r : set.rejected) rejected += r;
  int accepted = 0;
  for (int i = 0; i < planner.candidate_count(); ++i) accepted += planner.candidate(i).accepted();
  EXPECT_EQ(accepted + rejected, set.candidates);
  EXPECT_GT(set.rejected[static_cast<int>(RejectReason::kApproachAngle)], 0);  // from below
}

TEST(GraspTest, CandidateOrderStartsWithTheShortestAxis) {
  // The paper's order: the min(a_i) approach axis first, then its tilts, then the next axis.
  GraspPlanner planner(GripperOptions{}, GraspOptions{}, Caps());
  const Superquadric box = OnTable({{0.03, 0.02, 0.04}, 0.1, 0.1}, 0.0, 0.0);
  PlanOne(planner, &box, 1, 0);
  ASSERT_GT(planner.candidate_count(), 10);
  EXPECT_EQ(planner.candidate(0).grasp.axis, 1);  // a2 = 20 mm
  EXPECT_EQ(planner.candidate(0).grasp.tilt_rad, 0.0);
  EXPECT_GT(std::abs(planner.candidate(1).grasp.tilt_rad), 0.0);
  int last_axis_change = 0, changes = 0;
  for (int i = 1; i < planner.candidate_count(); ++i) {
    if (planner.candidate(i).grasp.axis != planner.candidate(i - 1).grasp.axis) {
      ++changes, last_axis_change = i;
    }
  }
  EXPECT_EQ(changes, 2);  // 1 -> 0 -> 2
  EXPECT_EQ(planner.candidate(last_axis_change).grasp.axis, 2);
}

TEST(GraspTest, ObjectTooWideYieldsNoGraspAndSaysWhy) {
  GraspPlanner planner(GripperOptions{}, GraspOptions{}, Caps());
  const Superquadric big = OnTable({{0.10, 0.08, 0.06}, 0.1, 0.1}, 0.0, 0.0);  // 160 mm min side
  const GraspSet set = PlanOne(planner, &big, 1, 0);
  EXPECT_EQ(set.count, 0);
  EXPECT_EQ(set.status.code(), StatusCode::kNotFound);
  EXPECT_NE(std::string(set.status.reason()).find("too_wide"), std::string::npos)
      << set.status.reason();
  EXPECT_GT(set.rejected[static_cast<int>(RejectReason::kTooWide)], 0);
  for (int i = 0; i < planner.candidate_count(); ++i) {
    const GraspCandidate& c = planner.candidate(i);
    EXPECT_FALSE(c.accepted());
    EXPECT_TRUE(c.rejection == RejectReason::kTooWide ||
                c.rejection == RejectReason::kApproachAngle)
        << ToString(*c.rejection);
  }
}

TEST(GraspTest, GraspsThroughTheTableAreRejected) {
  GripperOptions g;
  GraspPlanner planner(g, GraspOptions{}, Caps());
  // A flat box: side grasps would put the fingers (22 mm wide) into the table.
  const Superquadric flat = OnTable({{0.06, 0.03, 0.008}, 0.1, 0.1}, 0.0, 0.0);
  const GraspSet set = PlanOne(planner, &flat, 1, 0);
  EXPECT_GT(set.rejected[static_cast<int>(RejectReason::kTable)], 0);
  for (int i = 0; i < planner.candidate_count(); ++i) {
    const GraspCandidate& c = planner.candidate(i);
    if (!c.accepted()) continue;
    OrientedBox boxes[kGripperPartCount];
    GripperBoxes(g, GraspFrame(c.grasp.position_F, c.grasp.approach_F, c.grasp.closing_F),
                 c.grasp.opening, c.grasp.tip_offset, g.pregrasp_distance, boxes);
    for (const OrientedBox& b : boxes) EXPECT_GT(b.LowestAbove(kTable), 0.0);
  }
  // The same object sunk half into a raised table: every grasp would go through it.
  const Plane raised{{0.0, 0.0, 1.0}, -0.008};
  const GraspSet sunk = PlanOne(planner, &flat, 1, 0, raised);
  EXPECT_EQ(sunk.count, 0);
  EXPECT_NE(std::string(sunk.status.reason()).find("table"), std::string::npos)
      << sunk.status.reason();
}

TEST(GraspTest, GraspIntoANeighbourIsRejected) {
  GripperOptions g;
  GraspPlanner planner(g, GraspOptions{}, Caps());
  // 60 x 50 x 60 mm: graspable across either side.
  const Superquadric box = OnTable({{0.03, 0.025, 0.03}, 0.1, 0.1}, 0.0, 0.0);
  const GraspSet alone = PlanOne(planner, &box, 1, 0);
  ASSERT_GT(alone.count, 0);
  const Grasp best_alone = alone.grasps[0];
  EXPECT_NEAR(best_alone.width, 0.05, 1e-6);
  // A 50 mm tall neighbour where the best grasp's finger 1 goes: 8 mm beyond the contact.
  const Eigen::Vector3d where = best_alone.contacts_F[1] + (0.008 + 0.02) * best_alone.closing_F;
  Superquadric objects[2] = {box, OnTable({{0.02, 0.02, 0.025}, 0.1, 1.0}, where.x(), where.y())};
  const GraspSet set = PlanOne(planner, objects, 2, 0);
  EXPECT_GT(set.rejected[static_cast<int>(RejectReason::kNeighbourAtGrasp)], 0)
      << set.status.reason();
  // The first candidate (the one chosen alone) is now rejected for the neighbour.
  for (int i = 0; i < planner.candidate_count(); ++i) {
    const GraspCandidate& c = planner.candidate(i);
    if ((c.grasp.approach_F - best_alone.approach_F).norm() < 1e-9 &&
        (c.grasp.closing_F - best_alone.closing_F).norm() < 1e-9) {
      EXPECT_FALSE(c.accepted());
      EXPECT_EQ(c.rejection, RejectReason::kNeighbourAtGrasp);
    }
  }
  // No surviving grasp's boxes (at the grasp or on the approach) touch the neighbour.
  for (int i = 0; i < set.count; ++i) {
    const Grasp& gr = set.grasps[i];
    OrientedBox boxes[kGripperPartCount];
    GripperBoxes(g, GraspFrame(gr.position_F, gr.approach_F, gr.closing_F), gr.opening,
                 gr.tip_offset, g.pregrasp_distance, boxes);
    for (int s = 0; s < planner.sample_count(1); ++s) {
      for (const OrientedBox& b : boxes) EXPECT_FALSE(b.Contains(planner.sample(1, s)));
    }
  }
  // Clearance enters the score: the survivors score below the isolated best.
  ASSERT_GT(set.count, 0) << set.status.reason();
  EXPECT_LT(set.grasps[0].score, best_alone.score);
  // The untilted top grasp across the free side passes the neighbour at less than the
  // clearance reference; tilting away from the neighbour scores higher.
  double least = 1.0;
  for (int i = 0; i < set.count; ++i) least = std::min(least, set.grasps[i].clearance);
  EXPECT_LT(least, 0.03);
  EXPECT_NEAR(std::abs(set.grasps[0].closing_F.dot(best_alone.closing_F)), 0.0, 1e-6);
}

TEST(GraspTest, NeighbourOverTheApproachPathIsRejected) {
  GripperOptions g;
  GraspPlanner planner(g, GraspOptions{}, Caps());
  const Superquadric box = OnTable(kBox, 0.0, 0.0);
  // A "shelf" floating 120 mm above the box: top grasps hit it between pre-grasp and grasp.
  Superquadric shelf;
  shelf.shape = {{0.15, 0.15, 0.005}, 0.1, 0.1};
  shelf.X_FS.translation() = Eigen::Vector3d(0.0, 0.0, 0.06 + 0.12);
  Superquadric objects[2] = {box, shelf};
  const GraspSet set = PlanOne(planner, objects, 2, 0);
  EXPECT_GT(set.rejected[static_cast<int>(RejectReason::kNeighbourOnApproach)], 0);
  for (int i = 0; i < set.count; ++i) EXPECT_LT(set.grasps[i].approach_F.dot(-kUp), 0.99);
}

TEST(GraspTest, ApproachAngleLimitAlpha) {
  GripperOptions g;
  g.max_approach_angle_rad = 20.0 * kPi / 180.0;
  GraspPlanner planner(g, GraspOptions{}, Caps());
  const Superquadric can = OnTable(kCan, 0.0, 0.0);
  const GraspSet set = PlanOne(planner, &can, 1, 0);
  ASSERT_GT(set.count, 0);
  for (int i = 0; i < planner.candidate_count(); ++i) {
    const GraspCandidate& c = planner.candidate(i);
    if (c.accepted()) {
      EXPECT_LE(AngleBetween(c.grasp.approach_F, -kUp), g.max_approach_angle_rad + 1e-9);
    }
  }
}

TEST(GraspTest, TallObjectTopGraspNearTheTopByDefaultNotWithThePaperRule) {
  GripperOptions g;
  g.max_approach_angle_rad = 10.0 * kPi / 180.0;     // top grasps only
  const Superquadric can = OnTable(kCan, 0.0, 0.0);  // 150 mm tall, fingers 40 mm deep
  GraspPlanner surface(g, GraspOptions{}, Caps());
  const GraspSet set = PlanOne(surface, &can, 1, 0);
  ASSERT_GT(set.count, 0) << set.status.reason();
  const Grasp& best = set.grasps[0];
  const double top = 0.15;
  // Contacts within the finger depth of the top, and the palm above the top.
  for (int k = 0; k < 2; ++k) {
    EXPECT_LE(top - best.contacts_F[k].z(), g.finger_depth);
    EXPECT_NEAR(best.normals_F[k].z(), 0.0, 0.05);
  }
  EXPECT_NEAR(best.width, 0.046, 1e-4);
  GraspOptions paper;
  paper.reach_rule = GraspOptions::ReachRule::kPaper;
  GraspPlanner strict(g, paper, Caps());
  const GraspSet none = PlanOne(strict, &can, 1, 0);
  EXPECT_EQ(none.count, 0);
  EXPECT_GT(none.rejected[static_cast<int>(RejectReason::kFingerReach)], 0);
}

TEST(GraspTest, AntipodalContactsOnRoundedShapes) {
  GraspPlanner planner(GripperOptions{}, GraspOptions{}, Caps());
  const Superquadric s = OnTable({{0.04, 0.02, 0.015}, 0.5, 1.6}, 0.0, 0.0, 0.3);
  const GraspSet set = PlanOne(planner, &s, 1, 0);
  ASSERT_GT(set.count, 0);
  bool saw_antipodal = false;
  for (int i = 0; i < planner.candidate_count(); ++i) {
    const GraspCandidate& c = planner.candidate(i);
    // The pairs of the search itself: contact line through the centre (not moved for reach).
    if (!c.accepted() || c.grasp.rule != ContactRule::kAntipodal ||
        (c.grasp.position_F - s.X_FS.translation()).norm() > 1e-9) {
      continue;
    }
    saw_antipodal = true;
    EXPECT_LT(AngleBetween(c.grasp.normals_F[0], -c.grasp.closing_F), 2.0 * kPi / 180.0);
    EXPECT_LT(AngleBetween(c.grasp.normals_F[1], c.grasp.closing_F), 2.0 * kPi / 180.0);
  }
  EXPECT_TRUE(saw_antipodal);
}

TEST(GraspTest, SameGraspsInAnotherFrame) {
  // The scene seen from a camera: plane, up and objects moved by X_CW; the grasps move too.
  RigidTransform X_CW = RigidTransform::Identity();
  X_CW.linear() = (Eigen::AngleAxisd(2.2, Eigen::Vector3d::UnitX()) *
                   Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()))
                      .toRotationMatrix();
  X_CW.translation() = Eigen::Vector3d(0.1, 0.2, 0.9);
  Superquadric world[3] = {OnTable(kBox, 0.0, 0.0, 0.2), OnTable(kBall, 0.09, 0.0),
                           OnTable(kCan, -0.02, 0.07)};
  Superquadric camera[3];
  for (int k = 0; k < 3; ++k) camera[k] = {world[k].shape, X_CW * world[k].X_FS};
  Plane table_C;
  table_C.n = X_CW.linear() * kTable.n;
  table_C.d = -table_C.n.dot(X_CW.translation());
  GraspPlanner a(GripperOptions{}, GraspOptions{}, Caps()),
      b(GripperOptions{}, GraspOptions{}, Caps());
  for (int target = 0; target < 3; ++target) {
    const GraspSet in_w = PlanOne(a, world, 3, target);
    const GraspSet in_c = PlanOne(b, camera, 3, target, table_C, X_CW.linear() * kUp);
    ASSERT_EQ(in_w.count, in_c.count);
    ASSERT_EQ(in_w.rejected, in_c.rejected);
    for (int i = 0; i < in_w.count; ++i) {
      EXPECT_NEAR((X_CW * in_w.grasps[i].position_F - in_c.grasps[i].position_F).norm(), 0.0, 1e-6);
      EXPECT_NEAR((X_CW.linear() * in_w.grasps[i].approach_F - in_c.grasps[i].approach_F).norm(),
                  0.0, 1e-6);
      EXPECT_NEAR(in_w.grasps[i].score, in_c.grasps[i].score, 1e-6);
    }
  }
}

TEST(GraspTest, CapacityIsReportedNotExceeded) {
  Capacities caps;
  caps.max_grasp_candidates = 10;
  GraspPlanner planner(GripperOptions{}, GraspOptions{}, caps);
  const Superquadric box = OnTable(kBox, 0.0, 0.0);
  const GraspSet set = PlanOne(planner, &box, 1, 0);
  EXPECT_EQ(planner.candidate_count(), 10);
  EXPECT_GT(set.rejected[static_cast<int>(RejectReason::kCapacity)], 0);
  EXPECT_EQ(set.candidates, 10 + set.rejected[static_cast<int>(RejectReason::kCapacity)]);
}

TEST(GraspTest, BadInputIsAStatusNotACrash) {
  GraspPlanner planner(GripperOptions{}, GraspOptions{}, Caps());
  const Superquadric box = OnTable(kBox, 0.0, 0.0);
  ASSERT_TRUE(planner.SetScene(&box, 1, kTable, kUp).ok());
  GraspSet set;
  EXPECT_EQ(planner.Plan(3, &set).code(), StatusCode::kInvalidArgument);
  Superquadric broken = box;
  broken.shape.a.x() = std::nan("");
  ASSERT_TRUE(planner.SetScene(&broken, 1, kTable, kUp).ok());
  EXPECT_EQ(planner.Plan(0, &set).code(), StatusCode::kInvalidArgument);
  Capacities caps;
  caps.max_objects = 2;
  GraspPlanner small(GripperOptions{}, GraspOptions{}, caps);
  Superquadric many[3] = {box, box, box};
  EXPECT_EQ(small.SetScene(many, 3, kTable, kUp).code(), StatusCode::kCapacityExceeded);
  GripperOptions bad;
  bad.palm_length = 0.05;
  EXPECT_FALSE(GraspPlanner(bad, GraspOptions{}, Caps()).Check().ok());
}

// Points of the surface of a superquadric (frame F), as a camera would give them.
std::vector<Point3f> SurfacePoints(const Superquadric& q, const Eigen::Vector3d& shift) {
  std::vector<Point3f> points;
  for (double eta = -1.5; eta <= 1.5; eta += 0.1) {
    for (double w = -3.1; w <= 3.1; w += 0.1) {
      points.push_back((q.X_FS * SurfacePoint(q.shape, eta, w) + shift).cast<float>());
    }
  }
  return points;
}

// The surface samples, as the planner's contract defines them: a grid on each face of
// the bounding box [-a, a] (the spacing grown so that at most `cap` samples are taken),
// each grid point q projected radially, q F(q)^(-e1/2), computed here directly.
std::vector<Eigen::Vector3d> ReferenceSamples(const Superquadric& sq, const GraspOptions& o) {
  const SuperquadricShape& s = sq.shape;
  const Eigen::Vector3d& a = s.a;
  const int cap = o.max_samples_per_object;
  const double area = 8.0 * (a.x() * a.y() + a.y() * a.z() + a.x() * a.z());
  const double spacing = std::max(o.sample_spacing, std::sqrt(area / (0.5 * cap)));
  std::vector<Eigen::Vector3d> out;
  for (int axis = 0; axis < 3; ++axis) {
    const int i = (axis + 1) % 3, j = (axis + 2) % 3;
    const int ni = std::max(2, static_cast<int>(std::ceil(2.0 * a[i] / spacing)) + 1);
    const int nj = std::max(2, static_cast<int>(std::ceil(2.0 * a[j] / spacing)) + 1);
    for (int side = -1; side <= 1; side += 2) {
      for (int u = 0; u < ni; ++u) {
        for (int v = 0; v < nj; ++v) {
          if (static_cast<int>(out.size()) >= cap) break;
          Eigen::Vector3d q;
          q[axis] = side * a[axis];
          q[i] = a[i] * (-1.0 + 2.0 * u / (ni - 1));
          q[j] = a[j] * (-1.0 + 2.0 * v / (nj - 1));
          out.push_back(sq.X_FS * (q * std::pow(InsideOutside(s, q), -s.e1 / 2.0)));
        }
      }
    }
  }
  return out;
}

TEST(GraspTest, SurfaceSamplesAreTheProjectedFaceGridToTheBit) {
  // Box-like, round, a cylinder, and a long bar whose samples hit the cap mid-face.
  const SuperquadricShape bar{{0.30, 0.02, 0.015}, 0.3, 0.7};
  const Superquadric scene[] = {OnTable(kBox, 0.0, 0.0, 0.3), OnTable(kBall, 0.4, 0.0),
                                OnTable(kCan, 0.0, 0.5, -1.0), OnTable(bar, 2.0, 2.0, 0.7)};
  for (int cap : {3000, 64}) {
    GraspOptions options;
    options.max_samples_per_object = cap;
    GraspPlanner planner(GripperOptions{}, options, Caps());
    ASSERT_TRUE(planner.SetScene(scene, 4, kTable, kUp).ok());
    // Plan the box first: the far bar is then sampled only when asked for.
    GraspSet set;
    planner.Plan(0, &set).IgnoreError();
    for (int k = 0; k < 4; ++k) {
      const std::vector<Eigen::Vector3d> want = ReferenceSamples(scene[k], options);
      ASSERT_EQ(planner.sample_count(k), static_cast<int>(want.size())) << "object " << k;
      for (int i = 0; i < planner.sample_count(k); ++i) {
        ASSERT_EQ(planner.sample(k, i), want[i]) << "object " << k << " sample " << i;
        EXPECT_NEAR(InsideOutside(scene[k].shape, scene[k].X_FS.inverse() * want[i]), 1.0, 1e-9);
      }
    }
  }
}

TEST(GraspTest, MeasuredPointsMustLieBetweenThePads) {
  GraspPlanner planner(GripperOptions{}, GraspOptions{}, Caps());
  const Superquadric box = OnTable({{0.04, 0.025, 0.025}, 0.1, 0.1}, 0.0, 0.0);
  ASSERT_TRUE(planner.SetScene(&box, 1, kTable, kUp).ok());
  // The object's points agree with its superquadric (here: the planner's own evenly
  // spread surface samples): no candidate lacks evidence.
  std::vector<Point3f> on;
  for (int i = 0; i < planner.sample_count(0); ++i)
    on.push_back(planner.sample(0, i).cast<float>());
  ASSERT_TRUE(
      planner.SetObjectPoints(0, on.data(), static_cast<int>(on.size()), RigidTransform::Identity())
          .ok());
  GraspSet set;
  ASSERT_TRUE(planner.Plan(0, &set).ok()) << set.status.reason();
  EXPECT_EQ(set.rejected[static_cast<int>(RejectReason::kEmpty)], 0);
  // The points say the object is 30 cm away from the superquadric (a bad fit): no grasp
  // would close on anything, and each says so.
  std::vector<Point3f> off = on;
  for (Point3f& p : off) p.x() += 0.3f;
  ASSERT_TRUE(planner.SetScene(&box, 1, kTable, kUp).ok());
  ASSERT_TRUE(
      planner
          .SetObjectPoints(0, off.data(), static_cast<int>(off.size()), RigidTransform::Identity())
          .ok());
  EXPECT_FALSE(planner.Plan(0, &set).ok());
  EXPECT_EQ(set.count, 0);
  EXPECT_GT(set.rejected[static_cast<int>(RejectReason::kEmpty)], 0);
  EXPECT_NE(std::string(set.status.reason()).find("empty"), std::string::npos);
}

TEST(GraspTest, PalmClearsMeasuredPointsAboveAFitThatIsTooShort) {
  // A real bottle's fit is shorter than its points (the neck and cap above the body): the
  // points of a 100 x 50 x 60 mm box, 18 mm more of them on top (a 30 x 30 mm cap), and a
  // superquadric fitted to the body only. The palm goes palm_clearance above the measured
  // top, not the fit's, so the top grasp no longer drives the palm into the cap.
  GripperOptions g;
  GraspPlanner planner(g, GraspOptions{}, Caps());
  const Superquadric body = OnTable({{0.05, 0.025, 0.03}, 0.1, 0.1}, 0.0, 0.0);
  ASSERT_TRUE(planner.SetScene(&body, 1, kTable, kUp).ok());
  std::vector<Point3f> points;
  for (int i = 0; i < planner.sample_count(0); ++i)
    points.push_back(planner.sample(0, i).cast<float>());
  for (double x = -0.015; x <= 0.015 + 1e-9; x += 0.003) {
    for (double y = -0.015; y <= 0.015 + 1e-9; y += 0.003) {
      for (double z = 0.060; z <= 0.078 + 1e-9; z += 0.006) {
        if (std::abs(x) > 0.0149 || std::abs(y) > 0.0149 || z > 0.0779) {
          points.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z));
        }
      }
    }
  }
  ASSERT_TRUE(planner
                  .SetObjectPoints(0, points.data(), static_cast<int>(points.size()),
                                   RigidTransform::Identity())
                  .ok());
  GraspSet set;
  ASSERT_TRUE(planner.Plan(0, &set).ok()) << set.status.reason();
  bool top = false;
  for (int i = 0; i < set.count; ++i) {
    const Grasp& grasp = set.grasps[i];
    if (grasp.approach_F.dot(-kUp) < 0.99) continue;
    top = true;
    OrientedBox boxes[kGripperPartCount];
    GripperBoxes(g, GraspFrame(grasp.position_F, grasp.approach_F, grasp.closing_F), grasp.opening,
                 grasp.tip_offset, 0.0, boxes);
    // The palm stays palm_clearance (10 mm) above the cap's top at 78 mm.
    EXPECT_GE(boxes[kPalm].LowestAbove(kTable), 0.078 + 0.01 - 1e-6);
    // And the pads close on the cap: contacts within the finger depth of its top.
    EXPECT_GT(grasp.position_F.z(), 0.078 - g.finger_depth);
  }
  EXPECT_TRUE(top) << "no top grasp";
}

// A round body lying along F x on the table: its superquadric (a cylinder, S z along F x)
// and seen points of its surface (radius r(x) = r0 + x tan(slant), a cone for slant > 0)
// on a grid of `spacing` along x and along the arc, only where z is at least `z_min` above
// the axis (the camera sees it from above).
struct LyingBody {
  Superquadric sq;
  std::vector<Point3f> points;
};
LyingBody Lying(double r0, double half_length, double slant_rad, double z_min, double spacing) {
  LyingBody b;
  b.sq.shape = {{r0, r0, half_length}, 0.1, 1.0};
  b.sq.X_FS = RigidTransform::Identity();
  b.sq.X_FS.linear() =
      Eigen::AngleAxisd(kPi / 2.0, Eigen::Vector3d::UnitY()).toRotationMatrix();  // S z = F x
  b.sq.X_FS.translation() = Eigen::Vector3d(0.0, 0.0, r0);
  for (double x = -half_length; x <= half_length + 1e-9; x += spacing) {
    const double r = r0 + x * std::tan(slant_rad);
    for (double t = 0.0; t < 2.0 * kPi; t += spacing / r) {
      const double y = r * std::cos(t), z = r * std::sin(t);
      if (z < z_min) continue;
      b.points.emplace_back(static_cast<float>(x), static_cast<float>(y),
                            static_cast<float>(r0 + z));
    }
  }
  return b;
}

// Whether the planner keeps a top grasp closing across the body (along F y).
bool HasTopGraspAcross(const LyingBody& b) {
  GraspPlanner planner(GripperOptions{}, GraspOptions{}, Caps());
  EXPECT_TRUE(planner.SetScene(&b.sq, 1, kTable, kUp).ok());
  EXPECT_TRUE(planner
                  .SetObjectPoints(0, b.points.data(), static_cast<int>(b.points.size()),
                                   RigidTransform::Identity())
                  .ok());
  GraspSet set;
  planner.Plan(0, &set).IgnoreError();
  for (int i = 0; i < set.count; ++i) {
    const Grasp& g = set.grasps[i];
    if (g.approach_F.dot(-kUp) > 0.99 && std::abs(g.closing_F.y()) > 0.99) return true;
  }
  return false;
}

TEST(GraspTest, AConesSlantedSideUnderThePadIsRejected) {
  // A cone lying on its side: under a pad closing across it the surface slants along the
  // pad's width by the half-angle, and the pad meets it at its edge. With 35 degrees (more
  // than max_contact_normal), seen from above (8 mm apart), the measured surface rejects
  // the grasp the cylinder-shaped superquadric allows; the same body without the slant (a
  // cylinder) keeps it.
  const double slant = 35.0 * kPi / 180.0;
  EXPECT_FALSE(HasTopGraspAcross(Lying(0.022, 0.03, slant, 0.0, 0.008)));
  EXPECT_TRUE(HasTopGraspAcross(Lying(0.022, 0.03, 0.0, 0.0, 0.008)));
}

TEST(GraspTest, ARoundHandleSeenOnlyAboveItsEquatorKeepsItsGraspAcross) {
  // A 15 mm handle lying on the table, seen only from 3 mm above its axis up (its lower
  // half hidden): the seen band under each pad is an arc above the line the pad meets,
  // whose plane tilts by half the arc (about 28 degrees). The pad meets the crest, so the
  // grasp across it stands.
  EXPECT_TRUE(HasTopGraspAcross(Lying(0.015, 0.05, 0.0, 0.003, 0.003)));
}

// The collision checks skip runs of samples and points by bounding spheres and stop
// measuring beyond the clearance found so far; each kept grasp's clearance must still be
// the least distance from its boxes at the grasp to every neighbour sample and point
// (capped at the reference), found here by brute force, and no box may touch one.
TEST(GraspTest, ClearanceIsTheLeastDistanceToEveryNeighbourSampleAndPoint) {
  GripperOptions g;
  GraspOptions o;
  GraspPlanner planner(g, o, Caps());
  Superquadric objects[4] = {OnTable(kBox, 0.0, 0.0), OnTable(kBall, 0.0, 0.085),
                             OnTable(kCan, 0.0, -0.075),
                             OnTable({{0.03, 0.02, 0.04}, 0.5, 1.6}, 0.1, -0.06, 0.4)};
  ASSERT_TRUE(planner.SetScene(objects, 4, kTable, kUp).ok());
  std::vector<Eigen::Vector3d> points[4];
  for (int k = 1; k < 4; ++k) {
    const std::vector<Point3f> p = SurfacePoints(objects[k], Eigen::Vector3d(0.0, 0.0, 0.003));
    ASSERT_TRUE(
        planner.SetObjectPoints(k, p.data(), static_cast<int>(p.size()), RigidTransform::Identity())
            .ok());
    // The planner keeps every stride-th point (evenly strided down to max_cloud_points).
    const int n = static_cast<int>(p.size());
    const int stride = (n + o.max_cloud_points - 1) / o.max_cloud_points;
    for (int i = 0; i < n; i += stride) points[k].push_back(p[i].cast<double>());
  }
  GraspSet set;
  planner.Plan(0, &set).IgnoreError();
  ASSERT_GT(set.count, 1) << set.status.reason();
  int measured = 0;
  for (int i = 0; i < set.count; ++i) {
    const Grasp& gr = set.grasps[i];
    OrientedBox boxes[kGripperPartCount];
    GripperBoxes(g, GraspFrame(gr.position_F, gr.approach_F, gr.closing_F), gr.opening,
                 gr.tip_offset, 0.0, boxes);
    double least = o.clearance_reference;
    for (int k = 1; k < 4; ++k) {
      for (int s = 0; s < planner.sample_count(k); ++s) {
        for (const OrientedBox& b : boxes)
          least = std::min(least, b.Distance(planner.sample(k, s)));
      }
      for (const Eigen::Vector3d& p : points[k]) {
        for (const OrientedBox& b : boxes) least = std::min(least, b.Distance(p));
      }
    }
    EXPECT_GT(least, o.collision_margin);
    EXPECT_NEAR(gr.clearance, least, 1e-12) << "grasp " << i;
    measured += least < o.clearance_reference;
  }
  EXPECT_GT(measured, 0);  // some grasp passes a neighbour closer than the reference
}

TEST(GraspTest, SetSceneAndPlanDoNotAllocate) {
  GraspPlanner planner(GripperOptions{}, GraspOptions{}, Caps());
  Superquadric objects[4] = {OnTable(kBox, 0.0, 0.0), OnTable(kBall, 0.09, 0.0),
                             OnTable(kCan, -0.02, 0.07),
                             OnTable({{0.03, 0.02, 0.04}, 0.5, 1.6}, 0.0, -0.08)};
  GraspSet set;
  const std::vector<Point3f> points = SurfacePoints(objects[0], Eigen::Vector3d::Zero());
  ASSERT_TRUE(planner.SetScene(objects, 4, kTable, kUp).ok());  // warm-up
  sqgrasp::testing::AllocationScope scope;
  planner.SetScene(objects, 4, kTable, kUp).IgnoreError();
  planner
      .SetObjectPoints(0, points.data(), static_cast<int>(points.size()),
                       RigidTransform::Identity(), 100)
      .IgnoreError();
  planner.SetViewpoint(Eigen::Vector3d(0.0, -0.6, 0.7));
  for (int k = 0; k < 4; ++k) planner.Plan(k, &set).IgnoreError();
  EXPECT_EQ(scope.count(), 0u);
}

}  // namespace
}  // namespace sqgrasp
