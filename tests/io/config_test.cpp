// Configuration loading: defaults, the shipped file, and every kind of bad value.
#include <gtest/gtest.h>

#include <string>

#include "sqgrasp/io/config_file.hpp"

namespace sqgrasp::io {
namespace {

std::string ErrorOf(const std::string& yaml) {
  try {
    LoadConfigText(yaml, "test.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(ConfigTest, ShippedFileEqualsBuiltInDefaults) {
  const Config file = LoadConfigFile(SQGRASP_SOURCE_DIR "/config/sqgrasp.yaml");
  const Config def;
  EXPECT_EQ(file.pipeline.camera.intrinsics.fx, def.pipeline.camera.intrinsics.fx);
  EXPECT_EQ(file.pipeline.camera.intrinsics.cy, def.pipeline.camera.intrinsics.cy);
  EXPECT_EQ(file.pipeline.camera.intrinsics.width, def.pipeline.camera.intrinsics.width);
  EXPECT_FALSE(file.pipeline.camera.has_extrinsics);
  EXPECT_EQ(file.pipeline.capacities.max_objects, def.pipeline.capacities.max_objects);
  EXPECT_EQ(file.pipeline.capacities.max_points_per_object,
            def.pipeline.capacities.max_points_per_object);
}

// Every fit key: the benchmarks measure Config{} as "the shipped configuration".
TEST(ConfigTest, ShippedFitSectionEqualsBuiltInDefaults) {
  const FitOptions file = LoadConfigFile(SQGRASP_SOURCE_DIR "/config/sqgrasp.yaml").pipeline.fit;
  const FitOptions def;
  EXPECT_EQ(file.mode, def.mode);
  EXPECT_EQ(file.residual, def.residual);
  EXPECT_EQ(file.loss, def.loss);
  EXPECT_EQ(file.loss_scale, def.loss_scale);
  EXPECT_EQ(file.init, def.init);
  EXPECT_EQ(file.point_budget, def.point_budget);
  EXPECT_EQ(file.max_iterations, def.max_iterations);
  EXPECT_EQ(file.exponent_starts, def.exponent_starts);
  EXPECT_EQ(file.axis_permutations, def.axis_permutations);
  EXPECT_EQ(file.start_iterations, def.start_iterations);
  EXPECT_EQ(file.switching, def.switching);
  EXPECT_EQ(file.switch_iterations, def.switch_iterations);
  EXPECT_EQ(file.diamond_check, def.diamond_check);
  EXPECT_EQ(file.step_tolerance, def.step_tolerance);
  EXPECT_EQ(file.cost_tolerance, def.cost_tolerance);
  EXPECT_EQ(file.gradient_tolerance, def.gradient_tolerance);
  EXPECT_EQ(file.initial_damping, def.initial_damping);
  EXPECT_EQ(file.min_axis, def.min_axis);
  EXPECT_EQ(file.max_axis, def.max_axis);
  EXPECT_EQ(file.max_centre_shift, def.max_centre_shift);
  EXPECT_EQ(file.support_weight, def.support_weight);
  EXPECT_EQ(file.refine_visible, def.refine_visible);
  EXPECT_EQ(file.refine_max_shift, def.refine_max_shift);
  EXPECT_EQ(file.refine_max_axis_change, def.refine_max_axis_change);
  EXPECT_EQ(file.refine_iterations, def.refine_iterations);
  EXPECT_EQ(file.refine_mirrored_weight, def.refine_mirrored_weight);
  EXPECT_EQ(file.refine_round, def.refine_round);
  EXPECT_EQ(file.round_axis_ratio, def.round_axis_ratio);
  EXPECT_EQ(file.round_max_e2_deviation, def.round_max_e2_deviation);
  EXPECT_EQ(file.round_max_axis_change, def.round_max_axis_change);
}

TEST(ConfigTest, EmptyTextGivesDefaults) {
  const Config c = LoadConfigText("", "empty.yaml");
  EXPECT_EQ(c.pipeline.camera.intrinsics.fx, Intrinsics{}.fx);
}

TEST(ConfigTest, ReadsValuesAndExtrinsics) {
  const Config c = LoadConfigText(R"(
camera:
  fx: 525
  extrinsics:
    translation: [0.1, 0.2, 0.9]
    rotation: [[1, 0, 0], [0, -1, 0], [0, 0, -1]]
capacities:
  max_objects: 8
)",
                                  "t.yaml");
  EXPECT_EQ(c.pipeline.camera.intrinsics.fx, 525.0);
  EXPECT_TRUE(c.pipeline.camera.has_extrinsics);
  EXPECT_NEAR(c.pipeline.camera.X_WC.translation().z(), 0.9, 1e-12);
  EXPECT_NEAR(c.pipeline.camera.X_WC.linear()(1, 1), -1.0, 1e-12);
  EXPECT_EQ(c.pipeline.capacities.max_objects, 8);
}

TEST(ConfigTest, MissingFileNamesIt) {
  try {
    LoadConfigFile("/nonexistent/x.yaml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/x.yaml"), std::string::npos);
  }
}

TEST(ConfigTest, UnknownKeyNamesKeyAndLine) {
  const std::string e = ErrorOf("camera:\n  fx: 500\n  fz: 3\n");
  EXPECT_EQ(e, "test.yaml:3: camera.fz: unknown key");
}

TEST(ConfigTest, UnknownTopLevelSection) {
  EXPECT_EQ(ErrorOf("cameras:\n  fx: 1\n"), "test.yaml:1: cameras: unknown key");
}

TEST(ConfigTest, WrongType) {
  const std::string e = ErrorOf("camera:\n  fx: fast\n");
  EXPECT_NE(e.find("camera.fx"), std::string::npos) << e;
  EXPECT_NE(e.find("expected a number"), std::string::npos) << e;
  EXPECT_NE(ErrorOf("capacities:\n  max_objects: 2.5\n").find("whole number"), std::string::npos);
  EXPECT_NE(ErrorOf("camera: 3\n").find("expected a mapping"), std::string::npos);
}

TEST(ConfigTest, NanAndInfinityRejected) {
  EXPECT_NE(ErrorOf("camera:\n  fx: .nan\n").find("finite"), std::string::npos);
  EXPECT_NE(ErrorOf("camera:\n  cx: .inf\n").find("finite"), std::string::npos);
}

TEST(ConfigTest, OutOfRange) {
  const std::string e = ErrorOf("capacities:\n  max_objects: 0\n");
  EXPECT_EQ(e, "test.yaml:2: capacities.max_objects: must be in [1, 1024], got 0");
}

TEST(ConfigTest, ReachBoxAndBallAroundTheArmBase) {
  const Config off = LoadConfigText("", "t.yaml");
  EXPECT_FALSE(off.pipeline.workspace.reach.enabled());
  const Config c = LoadConfigText(R"(
camera:
  extrinsics: {translation: [0, -0.6, 0.9], rotation: [[1,0,0],[0,0,1],[0,-1,0]]}
workspace:
  reach: {box_min: [-0.5, -0.4, -0.1], box_max: [0.5, 0.4, 0.6], radius: 0.85, margin: 0.05}
arm:
  base: [0.1, 0.45, 0.0, 0.0, 0.0, 0.0]
)",
                                  "t.yaml");
  const ReachOptions& r = c.pipeline.workspace.reach;
  EXPECT_TRUE(r.box);
  EXPECT_EQ(r.box_min_F, Eigen::Vector3d(-0.5, -0.4, -0.1));
  EXPECT_EQ(r.box_max_F, Eigen::Vector3d(0.5, 0.4, 0.6));
  EXPECT_EQ(r.radius, 0.85);
  EXPECT_EQ(r.margin, 0.05);
  EXPECT_EQ(r.centre_F, Eigen::Vector3d(0.1, 0.45, 0.0));  // arm.base
  EXPECT_TRUE(r.Contains(Eigen::Vector3d(0.1, 0.0, 0.1), 0.0));
  EXPECT_FALSE(r.Contains(Eigen::Vector3d(0.45, -0.35, 0.1), 0.0));  // in the box, 0.91 m off
  EXPECT_TRUE(r.Contains(Eigen::Vector3d(0.45, -0.35, 0.1), 0.1));   // within the margin given
  EXPECT_FALSE(r.Contains(Eigen::Vector3d(0.0, 0.0, 0.7), 0.05));    // above the box
  EXPECT_EQ(ErrorOf("workspace:\n  reach:\n    box_min: [0, 0, 0]\n"),
            "test.yaml:3: workspace.reach.box_max: give both box_min and box_max");
  EXPECT_NE(ErrorOf("workspace:\n  reach:\n    box_min: [0, 0, 0]\n    box_max: [1, 0, 1]\n")
                .find("workspace.reach.box_max: must exceed box_min"),
            std::string::npos);
  EXPECT_NE(ErrorOf("workspace:\n  reach:\n    radius: 0.8\n")
                .find("workspace.reach.radius: needs camera.extrinsics"),
            std::string::npos);
  EXPECT_NE(ErrorOf("camera:\n  extrinsics: {translation: [0, 0, 1], rotation: "
                    "[[1,0,0],[0,1,0],[0,0,1]]}\nworkspace:\n  reach: {radius: 0.8}\n"
                    "arm:\n  base_on_plane: true\n")
                .find("arm.base_on_plane places the base per frame"),
            std::string::npos);
  EXPECT_NE(ErrorOf("workspace:\n  reach:\n    margin: -1\n").find("workspace.reach.margin"),
            std::string::npos);
}

TEST(ConfigTest, BadExtrinsics) {
  EXPECT_NE(ErrorOf("camera:\n  extrinsics:\n    translation: [0, 0]\n    rotation: "
                    "[[1,0,0],[0,1,0],[0,0,1]]\n")
                .find("camera.extrinsics.translation: expected a list of 3"),
            std::string::npos);
  EXPECT_NE(ErrorOf("camera:\n  extrinsics:\n    translation: [0, 0, 1]\n    rotation: "
                    "[[1,0,0],[0,1,0],[0,0,2]]\n")
                .find("not a rotation"),
            std::string::npos);
  EXPECT_NE(
      ErrorOf("camera:\n  extrinsics:\n    translation: [0, 0, 1]\n").find("rotation: missing"),
      std::string::npos);
}

TEST(ConfigTest, FrameCapacitySmallerThanCamera) {
  EXPECT_NE(ErrorOf("capacities:\n  frame_width: 320\n").find("smaller than the camera"),
            std::string::npos);
}

TEST(ConfigTest, SyntaxErrorHasLine) {
  const std::string e = ErrorOf("camera:\n  fx: [1, 2\n");
  EXPECT_NE(e.find("test.yaml:"), std::string::npos);
  EXPECT_NE(e.find("YAML syntax error"), std::string::npos);
}

}  // namespace
}  // namespace sqgrasp::io
