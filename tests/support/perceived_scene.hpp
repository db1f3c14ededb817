// A seeded synthetic clutter scene rendered with every sensor defect and perceived by a
// Pipeline with the scene's camera pose as extrinsics (outputs in the world frame): the
// starting point of the tests that act on a frame's grasps.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <memory>

#include "sqgrasp/pipeline/pipeline.hpp"
#include "sqgrasp/sim/scene.hpp"

namespace sqgrasp::testing {

// Perceives `cloud` seen from X_WC (the camera pose as extrinsics) with the default options;
// returns the pipeline, which owns the views in `result`. A failed frame is a test failure.
[[nodiscard]] inline std::unique_ptr<Pipeline> PerceiveFromCamera(const OrganizedCloud& cloud,
                                                                  const RigidTransform& X_WC,
                                                                  FrameResult* result) {
  PipelineOptions po;
  po.camera.has_extrinsics = true;
  po.camera.X_WC = X_WC;
  auto pipeline = std::make_unique<Pipeline>(po);
  *result = pipeline->MakeResult();
  EXPECT_TRUE(pipeline->ProcessFrame(cloud, result).ok()) << result->status.reason();
  return pipeline;
}

// Makes and perceives the scene; returns the pipeline, which owns the views (object pixels)
// in `result`. Failures are test failures.
[[nodiscard]] inline std::unique_ptr<Pipeline> PerceiveScene(std::uint64_t seed, int objects,
                                                             Scene* scene, FrameResult* result) {
  SceneOptions so;
  so.objects = objects;
  EXPECT_TRUE(MakeScene(so, CameraPose{}, seed, scene).ok());
  SceneRenderer renderer(static_cast<int>(scene->objects.size()));
  SensorFrame frame(scene->intrinsics, static_cast<int>(scene->objects.size()));
  EXPECT_TRUE(renderer.Render(*scene, SensorOptions{}, seed, &frame).ok());
  return PerceiveFromCamera(frame.cloud, scene->X_WC, result);
}

}  // namespace sqgrasp::testing
