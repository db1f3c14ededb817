// How `sqgrasp detect` and `sqgrasp fit` print a fitted superquadric (JSON, documented in
// docs/output.md, "Superquadric") and draw it in a PLY file (a closed mesh whose x-y
// cross-section follows e2 and vertical profile e1, as superquadric.hpp defines them).
#pragma once

#include <cstdint>
#include <string>

#include "sqgrasp/base/status.hpp"
#include "sqgrasp/draw/overlay.hpp"
#include "sqgrasp/fit/fitter.hpp"
#include "sqgrasp/io/json.hpp"
#include "sqgrasp/io/ply.hpp"

namespace sqgrasp::cli {

// "superquadric": {...}; sq_F is fit.sq expressed in the output frame.
inline void WriteSuperquadricJson(io::JsonWriter& w, const FitResult& fit,
                                  const Superquadric& sq_F) {
  w.Key("superquadric").BeginObject();
  if (fit.status.ok()) {
    w.Field("a", sq_F.shape.a);
    w.Key("e").BeginArray().Value(sq_F.shape.e1).Value(sq_F.shape.e2).EndArray();
    w.Field("pose", sq_F.X_FS);
    w.Field("cost", fit.cost);
    w.Field("rms_residual", fit.rms_residual);
  } else {
    w.NullField("a").NullField("e").NullField("pose").NullField("cost").NullField("rms_residual");
  }
  w.Field("iterations", fit.iterations);
  w.Field("starts", fit.starts);
  w.Field("points", fit.points_used);
  w.Field("refined", fit.refined);
  // The solve that produced the fit (FitSolveSummary).
  if (fit.status.ok()) {
    w.Field("solve", ToString(fit.final_solve.solve));
    w.Field("termination", ToString(fit.final_solve.termination));
    w.Field("initial_cost", fit.final_solve.initial_cost);
    w.Field("final_cost", fit.final_solve.final_cost);
    w.Field("solve_iterations", fit.final_solve.iterations);
  } else {
    w.NullField("solve").NullField("termination").NullField("initial_cost");
    w.NullField("final_cost").NullField("solve_iterations");
  }
  w.Field("status", ToString(fit.status.code()));  // "ok", "degenerate", ...
  if (fit.status.ok()) {
    w.NullField("reason");
  } else {
    w.Field("reason", fit.status.reason());
  }
  w.EndObject();
}

// Appends the superquadric's surface mesh (vertices about `spacing` apart) in `color`.
inline void AppendSuperquadricMesh(const Superquadric& sq, Rgb color, double spacing,
                                   io::PlyData* ply) {
  const SurfaceMesh mesh = MeshSurface(sq.shape, spacing);
  const auto base = static_cast<std::uint32_t>(ply->vertices.size());
  for (const Eigen::Vector3d& v : mesh.vertices) {
    ply->vertices.push_back((sq.X_FS * v).cast<float>());
    ply->colors.push_back(color);
  }
  for (const auto& t : mesh.triangles) {
    ply->triangles.push_back({base + static_cast<std::uint32_t>(t[0]),
                              base + static_cast<std::uint32_t>(t[1]),
                              base + static_cast<std::uint32_t>(t[2])});
  }
}

// Distinct mesh colours per object index: the object's colour in the PNG overlay.
inline Rgb MeshColor(int k) { return draw::ObjectColor(k); }

inline constexpr Rgb kMirroredColor{255, 0, 255};  // magenta: points made by mirroring
inline constexpr Rgb kSceneColor{160, 160, 160};   // scene points without their own colour

}  // namespace sqgrasp::cli
