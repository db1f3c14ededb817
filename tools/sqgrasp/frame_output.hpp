// JSON pieces of a processed frame that more than one subcommand prints (docs/output.md).
#pragma once

#include "sqgrasp/io/json.hpp"
#include "sqgrasp/pipeline/pipeline.hpp"

namespace sqgrasp::cli {

// "timing_ms": wall time of each stage of the frame, ms.
inline void WriteTimingJson(io::JsonWriter& w, const StageTiming& t) {
  w.Key("timing_ms").BeginObject();
  w.Field("plane", t.plane_ms)
      .Field("normals", t.normals_ms)
      .Field("segment", t.segment_ms)
      .Field("outliers", t.outliers_ms)
      .Field("pose", t.pose_ms)
      .Field("mirror", t.mirror_ms)
      .Field("fit", t.fit_ms)
      .Field("grasp", t.grasp_ms)
      .Field("total", t.total_ms);
  w.EndObject();
}

}  // namespace sqgrasp::cli
