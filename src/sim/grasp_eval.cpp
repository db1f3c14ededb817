// The ground-truth grasp evaluator (see grasp_eval.hpp).
#include "sqgrasp/sim/grasp_eval.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace sqgrasp::eval {
namespace {

// Points on the surface of a box of half extents `half` (box coordinates), spacing about
// `spacing` (at least the corners and edges of every face).
void SampleBoxSurface(const Eigen::Vector3d& half, double spacing,
                      std::vector<Eigen::Vector3d>* out) {
  for (int axis = 0; axis < 3; ++axis) {
    const int i = (axis + 1) % 3, j = (axis + 2) % 3;
    const int ni = std::max(2, static_cast<int>(std::ceil(2.0 * half[i] / spacing)) + 1);
    const int nj = std::max(2, static_cast<int>(std::ceil(2.0 * half[j] / spacing)) + 1);
    for (int side = -1; side <= 1; side += 2) {
      for (int u = 0; u < ni; ++u) {
        for (int v = 0; v < nj; ++v) {
          Eigen::Vector3d q;
          q[axis] = side * half[axis];
          q[i] = half[i] * (-1.0 + 2.0 * u / (ni - 1));
          q[j] = half[j] * (-1.0 + 2.0 * v / (nj - 1));
          out->push_back(q);
        }
      }
    }
  }
}

struct Body {
  const Shape* shape;
  RigidTransform X_OW;
  Eigen::Vector3d centre_W;
  double radius;
};

}  // namespace

const char* ToString(Failure failure) {
  switch (failure) {
    case Failure::kNone:
      return "none";
    case Failure::kApproachTable:
      return "approach_table";
    case Failure::kApproachObject:
      return "approach_object";
    case Failure::kFingerMissed:
      return "finger_missed";
    case Failure::kTouchesOther:
      return "touches_other";
    case Failure::kTooWide:
      return "too_wide";
    case Failure::kFriction:
      return "friction";
    case Failure::kContactDepth:
      return "contact_depth";
    case Failure::kCount:
      break;
  }
  return "unknown";
}

Grasp TransformGrasp(const RigidTransform& X_WF, const Grasp& g) {
  Grasp out = g;
  const Eigen::Matrix3d& R = X_WF.linear();
  out.position_F = X_WF * g.position_F;
  out.pregrasp_F = X_WF * g.pregrasp_F;
  out.approach_F = R * g.approach_F;
  out.closing_F = R * g.closing_F;
  for (int k = 0; k < 2; ++k) {
    out.contacts_F[k] = X_WF * g.contacts_F[k];
    out.normals_F[k] = R * g.normals_F[k];
  }
  return out;
}

EvalResult EvaluateGrasp(const Scene& scene, int target, const GripperOptions& gripper,
                         const Grasp& grasp, const EvalOptions& options) {
  EvalResult result;
  const int n_objects = static_cast<int>(scene.objects.size());
  std::vector<Body> bodies;
  bodies.reserve(n_objects);
  for (const SceneObject& o : scene.objects) {
    bodies.push_back({&o.shape, o.X_WO.inverse(), o.X_WO.translation(), BoundingRadius(o.shape)});
  }
  const RigidTransform X_WG = GraspFrame(grasp.position_F, grasp.approach_F, grasp.closing_F);
  const Eigen::Vector3d approach = X_WG.linear().col(2);
  const Eigen::Vector3d closing = X_WG.linear().col(0);
  const double table_z = scene.table.height;

  // 1. The approach, from the pre-grasp (sigma = distance back along the approach) to 0.
  OrientedBox boxes[kGripperPartCount];
  GripperBoxes(gripper, X_WG, grasp.opening, grasp.tip_offset, 0.0, boxes);
  std::vector<Eigen::Vector3d> local[kGripperPartCount];
  for (int b = 0; b < kGripperPartCount; ++b) {
    SampleBoxSurface(boxes[b].half, b == kPalm ? options.palm_spacing : options.finger_spacing,
                     &local[b]);
  }
  const double distance = std::max(0.0, (grasp.position_F - grasp.pregrasp_F).norm());
  const int steps = std::max(1, static_cast<int>(std::ceil(distance / options.approach_step)));
  for (int s = 0; s <= steps; ++s) {
    const double sigma = distance * (1.0 - static_cast<double>(s) / steps);
    const Eigen::Vector3d shift = -sigma * approach;
    bool table = false, object = false;
    for (int b = 0; b < kGripperPartCount && !table && !object; ++b) {
      result.hit_part = b;
      result.hit_distance = sigma;
      const Eigen::Vector3d c = boxes[b].center + shift;
      const double r_box = boxes[b].half.norm();
      if (c.z() - r_box < table_z) {
        for (const Eigen::Vector3d& q : local[b]) {
          if ((c + boxes[b].R * q).z() < table_z) {
            table = true;
            break;
          }
        }
      }
      for (int k = 0; k < n_objects && !table && !object; ++k) {
        if ((c - bodies[k].centre_W).norm() > r_box + bodies[k].radius) continue;
        for (const Eigen::Vector3d& q : local[b]) {
          if (Inside(*bodies[k].shape, bodies[k].X_OW * (c + boxes[b].R * q))) {
            object = true;
            result.hit_object = k;
            break;
          }
        }
      }
    }
    if (table) {
      result.failure = Failure::kApproachTable;
      return result;
    }
    if (object) {
      result.failure = Failure::kApproachObject;
      return result;
    }
  }

  // 2. Closing: rays from every pad sample along the finger's motion.
  const double travel = 0.5 * grasp.opening;
  const int ny =
      std::max(2, static_cast<int>(std::ceil(gripper.finger_width / options.pad_spacing)) + 1);
  const int nz =
      std::max(2, static_cast<int>(std::ceil(gripper.finger_depth / options.pad_spacing)) + 1);
  for (int f = 0; f < 2; ++f) {
    const double side = f == 0 ? -1.0 : 1.0;      // finger 0 sits at -x_G
    const Eigen::Vector3d dir = -side * closing;  // and moves towards +x_G
    std::vector<double> hit_t(static_cast<std::size_t>(ny) * nz,
                              std::numeric_limits<double>::infinity());
    std::vector<int> hit_k(hit_t.size(), -1);
    std::vector<Eigen::Vector3d> origin(hit_t.size());
    double best = std::numeric_limits<double>::infinity();
    int best_k = -1;
    for (int iy = 0; iy < ny; ++iy) {
      for (int iz = 0; iz < nz; ++iz) {
        const double y = gripper.finger_width * (-0.5 + static_cast<double>(iy) / (ny - 1));
        const double z =
            grasp.tip_offset - gripper.finger_depth * static_cast<double>(iz) / (nz - 1);
        const std::size_t idx = static_cast<std::size_t>(iy) * nz + iz;
        origin[idx] = X_WG * Eigen::Vector3d(side * travel, y, z);
        for (int k = 0; k < n_objects; ++k) {
          // Skip objects whose bounding sphere the ray cannot reach.
          const Eigen::Vector3d oc = bodies[k].centre_W - origin[idx];
          const double along = std::clamp(oc.dot(dir), 0.0, travel);
          if ((oc - along * dir).norm() > bodies[k].radius) continue;
          double t = 0.0;
          const Eigen::Vector3d o_O = bodies[k].X_OW * origin[idx];
          const Eigen::Vector3d d_O = bodies[k].X_OW.linear() * dir;
          if (IntersectRay(*bodies[k].shape, o_O, d_O, 0.0, travel, &t) && t < hit_t[idx]) {
            hit_t[idx] = t;
            hit_k[idx] = k;
          }
        }
        if (hit_t[idx] < best) best = hit_t[idx], best_k = hit_k[idx];
      }
    }
    result.touched[f] = best_k;
    if (best_k < 0) {
      result.failure = Failure::kFingerMissed;
      return result;
    }
    if (best_k != target) {
      result.failure = Failure::kTouchesOther;
      return result;
    }
    Eigen::Vector3d p = Eigen::Vector3d::Zero(), n = Eigen::Vector3d::Zero();
    int count = 0;
    for (std::size_t idx = 0; idx < hit_t.size(); ++idx) {
      if (hit_k[idx] != best_k || hit_t[idx] > best + options.contact_band) continue;
      const Eigen::Vector3d q = origin[idx] + hit_t[idx] * dir;
      p += q;
      n += bodies[best_k].X_OW.linear().transpose() *
           Normal(*bodies[best_k].shape, bodies[best_k].X_OW * q);
      ++count;
    }
    result.contacts_W[f] = p / count;
    result.normals_W[f] = n.normalized();
  }

  // 3. The checks on the contacts.
  result.width = (result.contacts_W[1] - result.contacts_W[0]).dot(closing);
  if (result.width > gripper.max_opening) {
    result.failure = Failure::kTooWide;
    return result;
  }
  const double cone = std::atan(options.friction_coefficient);
  result.normal_angle_rad[0] = AngleBetween(result.normals_W[0], -closing);
  result.normal_angle_rad[1] = AngleBetween(result.normals_W[1], closing);
  if (std::max(result.normal_angle_rad[0], result.normal_angle_rad[1]) > cone) {
    result.failure = Failure::kFriction;
    return result;
  }
  const Eigen::Vector3d tip = grasp.position_F + grasp.tip_offset * approach;
  for (int f = 0; f < 2; ++f) {
    const double depth = (tip - result.contacts_W[f]).dot(approach);
    if (depth < -1e-6 || depth > gripper.finger_depth + 1e-6) {
      result.failure = Failure::kContactDepth;
      return result;
    }
  }
  result.success = true;
  return result;
}

}  // namespace sqgrasp::eval
