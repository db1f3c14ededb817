// The ground truth of a synthetic scene as JSON (schema "sqgrasp/1"): what `sqgrasp
// scene` writes to ground_truth.json. Every field, unit and frame is documented in
// docs/output.md, section "sqgrasp scene".
#pragma once

#include <cstdint>
#include <string>

#include "sqgrasp/sim/scene.hpp"

namespace sqgrasp::io {

// How the scene was made, echoed into the file so that it can be made again.
struct SceneProvenance {
  std::uint64_t seed{0};
  std::uint32_t kinds{kAllObjectKinds};
  Placement placement{Placement::kUpright};
  CameraPose camera;
  bool noise{true};
  std::uint64_t noise_seed{0};
};

// The ground truth of `scene` rendered as `frame` with `sensor`. Pretty-printed with
// two spaces; the same inputs give the same bytes.
std::string GroundTruthJson(const Scene& scene, const SensorFrame& frame,
                            const SensorOptions& sensor, const SceneProvenance& provenance);

// Writes GroundTruthJson plus a final newline; throws FormatError "PATH: ..." on failure.
void WriteGroundTruthFile(const std::string& path, const Scene& scene, const SensorFrame& frame,
                          const SensorOptions& sensor, const SceneProvenance& provenance);

}  // namespace sqgrasp::io
