// A frame's grasp output written out exactly (hex floats), so two builds' grasps can be
// compared to the bit: `--grasp-dump FILE` of bench_frames and bench_grasp. Per object the
// GraspSet (kept grasps in rank order with every field, the candidate count, the rejection
// counts by reason, the status), the superquadric it was planned on, and the frame's best.
// Header-only; off the timed path (written after the frame's runs).
#pragma once

#include <cstdio>

#include "sqgrasp/pipeline/pipeline.hpp"

namespace sqgrasp::bench {

// The file of `--grasp-dump PATH`, or null after a one-line error naming `program`.
inline std::FILE* OpenGraspDump(const char* program, const char* path) {
  std::FILE* f = std::fopen(path, "w");
  if (f == nullptr) std::fprintf(stderr, "%s: cannot write %s\n", program, path);
  return f;
}

inline void DumpVector(std::FILE* f, const Eigen::Vector3d& v) {
  std::fprintf(f, " %a %a %a", v.x(), v.y(), v.z());
}

inline void DumpGrasps(std::FILE* f, const char* frame, const FrameResult& r) {
  std::fprintf(f, "frame %s objects %d best %d %d [%s]\n", frame, r.object_count, r.best_object,
               r.best_grasp, r.best_status.reason());
  for (int k = 0; k < r.object_count; ++k) {
    const DetectedObject& o = r.objects[k];
    const GraspSet& s = o.grasps;
    const SuperquadricShape& q = o.sq_F.shape;
    std::fprintf(f, " object %d sq", k);
    DumpVector(f, q.a);
    std::fprintf(f, " %a %a", q.e1, q.e2);
    DumpVector(f, o.sq_F.X_FS.translation());
    std::fprintf(f, " grasps %d candidates %d rejected", s.count, s.candidates);
    for (int n : s.rejected) std::fprintf(f, " %d", n);
    std::fprintf(f, " status %d [%s]\n", static_cast<int>(s.status.code()), s.status.reason());
    for (int i = 0; i < s.count; ++i) {
      const Grasp& g = s.grasps[i];
      std::fprintf(f, "  grasp %d", i);
      for (const Eigen::Vector3d* v :
           {&g.position_F, &g.approach_F, &g.closing_F, &g.pregrasp_F, &g.contacts_F[0],
            &g.contacts_F[1], &g.normals_F[0], &g.normals_F[1]}) {
        DumpVector(f, *v);
      }
      for (double d : {g.width, g.opening, g.tip_offset, g.score, g.centre_term, g.curvature_term,
                       g.clearance_term, g.vertical_term, g.view_term, g.clearance, g.tilt_rad}) {
        std::fprintf(f, " %a", d);
      }
      std::fprintf(f, " rule %d axis %d sign %d\n", static_cast<int>(g.rule), g.axis, g.sign);
    }
  }
}

}  // namespace sqgrasp::bench
