// Pictures of a processed frame (see picture_output.hpp).
#include "picture_output.hpp"

#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include "sqgrasp/draw/overlay.hpp"
#include "sqgrasp/io/png.hpp"

namespace sqgrasp::cli {
namespace {

Rgb Lighter(Rgb c) {
  return {static_cast<std::uint8_t>((c.r + 255) / 2), static_cast<std::uint8_t>((c.g + 255) / 2),
          static_cast<std::uint8_t>((c.b + 255) / 2)};
}

// A box as 8 vertices and 12 triangles, counter-clockwise seen from outside.
void AppendBox(const OrientedBox& box, Rgb color, io::PlyData* ply) {
  const auto base = static_cast<std::uint32_t>(ply->vertices.size());
  Eigen::Vector3d corners[8];
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d s((c & 1) ? 1.0 : -1.0, (c & 2) ? 1.0 : -1.0, (c & 4) ? 1.0 : -1.0);
    corners[c] = box.center + box.R * s.cwiseProduct(box.half);
    ply->vertices.push_back(corners[c].cast<float>());
    ply->colors.push_back(color);
  }
  static constexpr int kFaces[6][4] = {{0, 2, 6, 4}, {1, 3, 7, 5}, {0, 1, 5, 4},
                                       {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 5, 7, 6}};
  for (const auto& f : kFaces) {
    const Eigen::Vector3d normal =
        (corners[f[1]] - corners[f[0]]).cross(corners[f[2]] - corners[f[0]]);
    const Eigen::Vector3d out = 0.5 * (corners[f[0]] + corners[f[2]]) - box.center;
    const bool flip = normal.dot(out) < 0.0;
    const std::uint32_t q[4] = {base + f[0], base + f[1], base + f[2], base + f[3]};
    if (flip) {
      ply->triangles.push_back({q[0], q[2], q[1]});
      ply->triangles.push_back({q[0], q[3], q[2]});
    } else {
      ply->triangles.push_back({q[0], q[1], q[2]});
      ply->triangles.push_back({q[0], q[2], q[3]});
    }
  }
}

void AppendGripper(const GripperOptions& gripper, const Grasp& g, const Eigen::Vector3d& at_F,
                   Rgb color, io::PlyData* ply) {
  OrientedBox boxes[kGripperPartCount];
  GripperBoxes(gripper, GraspFrame(at_F, g.approach_F, g.closing_F), g.opening, g.tip_offset, 0.0,
               boxes);
  for (const OrientedBox& box : boxes) AppendBox(box, color, ply);
}

// A bar of 2 mm square section from a to b.
void AppendBar(const Eigen::Vector3d& a, const Eigen::Vector3d& b, Rgb color, io::PlyData* ply) {
  const Eigen::Vector3d d = b - a;
  if (d.norm() < 1e-6) return;
  OrientedBox bar;
  bar.center = 0.5 * (a + b);
  const Eigen::Vector3d z = d.normalized();
  const Eigen::Vector3d x =
      (std::abs(z.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY())
          .cross(z)
          .normalized();
  bar.R.col(0) = x;
  bar.R.col(1) = z.cross(x);
  bar.R.col(2) = z;
  bar.half = Eigen::Vector3d(0.001, 0.001, 0.5 * d.norm());
  AppendBox(bar, color, ply);
}

}  // namespace

void WritePictureIfAsked(const Args& args, const OrganizedCloud& cloud, const FrameResult& frame,
                         const PipelineOptions& options, const Intrinsics* stated) {
  const auto path = args.Get(kPictureValueFlag);
  if (!path) return;
  Intrinsics intrinsics;
  if (stated != nullptr) {
    intrinsics = *stated;
  } else {
    const Status recovered = draw::RecoverIntrinsics(cloud, &intrinsics);
    if (!recovered.ok()) throw InputError(std::string("--png: ") + recovered.reason());
  }
  draw::OverlayOptions overlay;
  overlay.rejected = args.Has("--png-rejected");
  overlay.timing = args.Has("--png-timing");
  if (args.Has("--png-small")) overlay.background_levels = 4;
  std::vector<draw::RejectedGrasp> rejected;
  if (overlay.rejected) rejected = draw::ReplanRejected(options, frame);
  Capacities capacities = options.capacities;
  capacities.frame_width = std::max(capacities.frame_width, cloud.width());
  capacities.frame_height = std::max(capacities.frame_height, cloud.height());
  draw::OverlayRenderer renderer(capacities, options.gripper);
  const Status drawn = renderer.Render(cloud, frame, intrinsics, overlay, rejected.data(),
                                       static_cast<int>(rejected.size()));
  if (!drawn.ok()) throw InputError(std::string("--png: ") + drawn.reason());
  const draw::Image& image = renderer.image();
  const std::vector<Rgb> pixels(
      image.data(), image.data() + static_cast<std::size_t>(image.width()) * image.height());
  try {
    io::WritePngRgb(*path, image.width(), image.height(), pixels);
  } catch (const io::FormatError& e) {
    throw InputError(std::string("--png: ") + e.what());
  }
}

void AppendGraspMeshes(const FrameResult& frame, const GripperOptions& gripper, io::PlyData* ply) {
  // Other grasps: a thin gripper (finger and palm boxes a few millimetres across).
  GripperOptions thin = gripper;
  thin.finger_width = 0.004;
  thin.finger_thickness = 0.003;
  thin.palm_width = 0.004;
  thin.palm_height = 0.006;
  for (int k = 0; k < frame.object_count; ++k) {
    const GraspSet& set = frame.objects[k].grasps;
    for (int i = 0; i < set.count; ++i) {
      if (k == frame.best_object && i == frame.best_grasp) continue;
      AppendGripper(thin, set.grasps[i], set.grasps[i].position_F, draw::kGraspColor, ply);
    }
  }
  if (frame.best_object < 0 || frame.best_grasp < 0) return;
  const Grasp& best = frame.objects[frame.best_object].grasps.grasps[frame.best_grasp];
  AppendGripper(gripper, best, best.position_F, draw::kBestGraspColor, ply);
  AppendGripper(gripper, best, best.pregrasp_F, Lighter(draw::kBestGraspColor), ply);
  AppendBar(best.pregrasp_F, best.position_F, draw::kBestGraspColor, ply);
}

}  // namespace sqgrasp::cli
