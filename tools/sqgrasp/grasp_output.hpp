// How `sqgrasp detect` prints grasps (JSON, documented in docs/output.md, "Grasps"): per
// object its grasps best first and the rejected candidates counted by reason, and the
// frame's best grasp.
#pragma once

#include "sqgrasp/grasp/planner.hpp"
#include "sqgrasp/io/json.hpp"
#include "sqgrasp/pipeline/pipeline.hpp"

namespace sqgrasp::cli {

// "grasps": [...], "rejected": {reason: count}, "grasp_reason": null or text.
inline void WriteGraspsJson(io::JsonWriter& w, const GraspSet& set) {
  w.Key("grasps").BeginArray();
  for (int i = 0; i < set.count; ++i) {
    const Grasp& g = set.grasps[i];
    w.BeginObject();
    w.Field("position", g.position_F).Field("approach", g.approach_F).Field("closing", g.closing_F);
    w.Field("width", g.width).Field("opening", g.opening).Field("pregrasp", g.pregrasp_F);
    w.Key("contacts").BeginArray().Value(g.contacts_F[0]).Value(g.contacts_F[1]).EndArray();
    w.Field("score", g.score).Field("tip_offset", g.tip_offset);
    w.Field("rule", ToString(g.rule));
    w.EndObject();
  }
  w.EndArray();
  w.Key("rejected").BeginObject();
  for (int r = 0; r < kRejectReasonCount; ++r) {
    w.Field(ToString(static_cast<RejectReason>(r)), set.rejected[r]);
  }
  w.EndObject();
  if (set.count > 0) {
    w.NullField("grasp_reason");
  } else {
    w.Field("grasp_reason", set.status.reason());
  }
}

// "best": {"object", "grasp"} or null, and "best_reason": null or text.
inline void WriteBestJson(io::JsonWriter& w, const FrameResult& frame) {
  if (frame.best_object >= 0) {
    w.Key("best").BeginObject();
    w.Field("object", frame.best_object).Field("grasp", frame.best_grasp);
    w.EndObject();
    w.NullField("best_reason");
  } else {
    w.NullField("best");
    w.Field("best_reason", frame.best_status.reason());
  }
}

}  // namespace sqgrasp::cli
