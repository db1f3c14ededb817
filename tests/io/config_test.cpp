// Configuration loading: defaults, the shipped file, and every kind of bad value.
#include <gtest/gtest.h>
#include <malloc.h>
// AddressSanitizer: GCC says so by __SANITIZE_ADDRESS__, clang by __has_feature.
#if defined(__SANITIZE_ADDRESS__)
#define SQGRASP_CONFIG_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SQGRASP_CONFIG_TEST_ASAN 1
#endif
#endif
#ifdef SQGRASP_CONFIG_TEST_ASAN
#include <sanitizer/allocator_interface.h>
#endif
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <string>

#include "sqgrasp/io/config_file.hpp"
#include "sqgrasp/pipeline/pipeline.hpp"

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
  EXPECT_EQ(file.orientation_hypotheses, def.orientation_hypotheses);
  EXPECT_EQ(file.hypothesis_misfit, def.hypothesis_misfit);
  EXPECT_EQ(file.hypothesis_completed_misfit, def.hypothesis_completed_misfit);
  EXPECT_EQ(file.hypothesis_noise_floor, def.hypothesis_noise_floor);
  EXPECT_EQ(file.hypothesis_iterations, def.hypothesis_iterations);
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
  EXPECT_EQ(file.work_budget, def.work_budget);
  EXPECT_EQ(file.hold_at_bounds, def.hold_at_bounds);
}

// The fit's work bound and the bounds' active set are read from the fit section and
// range-checked like the other keys.
TEST(ConfigTest, FitWorkBudgetAndHoldAtBoundsAreReadAndChecked) {
  const FitOptions fit =
      LoadConfigText("fit:\n  work_budget: 25000\n  hold_at_bounds: true\n", "t.yaml").pipeline.fit;
  EXPECT_EQ(fit.work_budget, 25000);
  EXPECT_TRUE(fit.hold_at_bounds);
  const FitOptions def = LoadConfigText("fit:\n  mode: full\n", "t.yaml").pipeline.fit;
  EXPECT_EQ(def.work_budget, FitOptions{}.work_budget);
  EXPECT_EQ(def.hold_at_bounds, FitOptions{}.hold_at_bounds);
  EXPECT_EQ(ErrorOf("fit:\n  work_budget: 0\n"),
            "test.yaml:2: fit.work_budget: must be in [1, 1073741824], got 0");
  EXPECT_NE(ErrorOf("fit:\n  work_budget: 2000000000\n").find("must be in"), std::string::npos);
  EXPECT_NE(ErrorOf("fit:\n  work_budget: 1.5\n").find("whole number"), std::string::npos);
  EXPECT_NE(ErrorOf("fit:\n  hold_at_bounds: 2\n").find("fit.hold_at_bounds"), std::string::npos);
}

// The orientation hypotheses (on by default) and their thresholds are read from the fit
// section and range-checked like the other keys.
TEST(ConfigTest, FitOrientationHypothesesAreReadAndChecked) {
  const FitOptions fit =
      LoadConfigText(
          "fit:\n  orientation_hypotheses: true\n  hypothesis_misfit: 0.2\n"
          "  hypothesis_completed_misfit: 0.05\n  hypothesis_noise_floor: 0.002\n"
          "  hypothesis_iterations: 20\n",
          "t.yaml")
          .pipeline.fit;
  EXPECT_TRUE(fit.orientation_hypotheses);
  EXPECT_EQ(fit.hypothesis_misfit, 0.2);
  EXPECT_EQ(fit.hypothesis_completed_misfit, 0.05);
  EXPECT_EQ(fit.hypothesis_noise_floor, 0.002);
  EXPECT_EQ(fit.hypothesis_iterations, 20);
  EXPECT_TRUE(FitOptions{}.orientation_hypotheses);
  EXPECT_FALSE(LoadConfigText("fit:\n  orientation_hypotheses: false\n", "t.yaml")
                   .pipeline.fit.orientation_hypotheses);
  const FitOptions def = LoadConfigText("fit:\n  mode: full\n", "t.yaml").pipeline.fit;
  EXPECT_EQ(def.orientation_hypotheses, FitOptions{}.orientation_hypotheses);
  EXPECT_EQ(def.hypothesis_iterations, FitOptions{}.hypothesis_iterations);
  EXPECT_EQ(ErrorOf("fit:\n  hypothesis_iterations: 0\n"),
            "test.yaml:2: fit.hypothesis_iterations: must be in [1, 10000], got 0");
  EXPECT_NE(ErrorOf("fit:\n  hypothesis_misfit: -0.1\n").find("fit.hypothesis_misfit: must be in"),
            std::string::npos);
  EXPECT_NE(ErrorOf("fit:\n  hypothesis_noise_floor: 2\n").find("must be in"), std::string::npos);
  EXPECT_NE(ErrorOf("fit:\n  orientation_hypotheses: 2\n").find("fit.orientation_hypotheses"),
            std::string::npos);
  const std::string e = ErrorOf("fit:\n  hypothesis_completed_misfit: x\n");
  EXPECT_NE(e.find("fit.hypothesis_completed_misfit"), std::string::npos) << e;
  EXPECT_EQ(e.find('\n'), std::string::npos) << e;
}

// Found by fuzz_config: a plain scalar folded over lines ("box,mug" then "ects:24") put a
// newline into the quoted value of the error, which then took two lines.
TEST(ConfigTest, ErrorQuotingAValueWithANewlineStaysOneLine) {
  const std::string e = ErrorOf("scene:\n  kinds: box,mug\n \n   ects:24\n");
  EXPECT_NE(e.find("test.yaml:"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown kind 'mug\\nects:24'"), std::string::npos) << e;
  EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  EXPECT_EQ(ConfigError(std::string("a\x01"
                                    "b\tc"))
                .what(),
            std::string("a\\x01b\\tc"));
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

// The region pass (perception/regions.hpp): the shipped keys are the defaults, values are
// read and range-checked.
TEST(ConfigTest, RegionsSectionIsReadAndChecked) {
  const RegionOptions file =
      LoadConfigFile(SQGRASP_SOURCE_DIR "/config/sqgrasp.yaml").pipeline.regions;
  const RegionOptions def;
  EXPECT_EQ(file.enabled, def.enabled);
  EXPECT_EQ(file.min_step, def.min_step);
  EXPECT_EQ(file.top_angle_deg, def.top_angle_deg);
  EXPECT_EQ(file.min_top_pixels, def.min_top_pixels);
  EXPECT_EQ(file.min_top_width, def.min_top_width);
  EXPECT_EQ(file.outside_share, def.outside_share);
  EXPECT_EQ(file.margin, def.margin);
  EXPECT_EQ(file.min_object_pixels, def.min_object_pixels);
  EXPECT_EQ(file.max_splits, def.max_splits);
  const Config c = LoadConfigText("regions:\n  enabled: false\n  min_step: 0.03\n", "r.yaml");
  EXPECT_FALSE(c.pipeline.regions.enabled);
  EXPECT_EQ(c.pipeline.regions.min_step, 0.03);
  EXPECT_EQ(ErrorOf("regions:\n  max_splits: 9\n"),
            "test.yaml:2: regions.max_splits: must be in [0, 8], got 9");
  EXPECT_NE(ErrorOf("regions:\n  margin: -0.1\n"), "");
  EXPECT_NE(ErrorOf("regions:\n  split: true\n"), "");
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

// --- issue 18: what an outside probe found ---------------------------------------------

std::string FileErrorOf(const std::string& path) {
  try {
    LoadConfigFile(path);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

std::string TempDir() {
  static const std::string dir = [] {
    char tmpl[] = "/tmp/sqgrasp_config_test.XXXXXX";
    const char* d = mkdtemp(tmpl);
    return std::string(d ? d : "/tmp");
  }();
  return dir;
}

TEST(ConfigTest, KeyOrSectionGivenTwiceIsRefused) {
  EXPECT_EQ(ErrorOf("camera:\n  fx: 500\n  fx: 600\n"),
            "test.yaml:3: camera.fx: given twice (first on line 2)");
  // An override appended to a file is refused, not silently ignored.
  EXPECT_EQ(ErrorOf("capacities:\n  max_objects: 8\ncamera:\n  fx: 1\ncapacities:\n  bogus: 1\n"),
            "test.yaml:5: capacities: given twice (first on line 1)");
  EXPECT_EQ(ErrorOf("hal:\n  joints:\n    count: 6\n    count: 6\n"),
            "test.yaml:4: hal.joints.count: given twice (first on line 3)");
  EXPECT_EQ(ErrorOf("camera: {fx: 1, fx: 2}\n"),
            "test.yaml:1: camera.fx: given twice (first on line 1)");
}

TEST(ConfigTest, ListOrMappingAsAKeyIsOneLine) {
  EXPECT_EQ(ErrorOf("[x]: 1\n"), "test.yaml:1: (top): a list cannot be a key");
  EXPECT_EQ(ErrorOf("camera:\n  {a: 1}: 2\n"), "test.yaml:2: camera: a mapping cannot be a key");
  EXPECT_EQ(ErrorOf("? [a, b]\n: 1\n"), "test.yaml:1: (top): a list cannot be a key");
}

TEST(ConfigTest, UnclosedQuoteIsRefused) {
  EXPECT_EQ(ErrorOf("hal:\n  interface: \"can0\n  udp_port: 1\n"),
            "test.yaml:2: unclosed double quote (the string never ends)");
  EXPECT_EQ(ErrorOf("hal:\n  interface: 'can0\n"),
            "test.yaml:2: unclosed single quote (the string never ends)");
  EXPECT_EQ(ErrorOf("scene:\n  kinds: [\"box\n"),
            "test.yaml:2: unclosed double quote (the string never ends)");
  // Closed quotes, escapes, apostrophes in plain text, comments and block scalars are fine.
  EXPECT_EQ(LoadConfigText("hal:\n  interface: \"ca\\\"n0\"\n", "q.yaml").hal.interface, "ca\"n0");
  EXPECT_EQ(LoadConfigText("hal:\n  interface: 'it''s'\n", "q.yaml").hal.interface, "it's");
  EXPECT_EQ(LoadConfigText("hal:\n  interface: can's # it's \"x\n", "q.yaml").hal.interface,
            "can's");
  EXPECT_EQ(
      LoadConfigText("# don't \"\nhal:\n  interface: \"two\n    lines\"\n", "q.yaml").hal.interface,
      "two lines");
  EXPECT_EQ(LoadConfigText("hal:\n  interface: |\n    'x\n  udp_port: 7\n", "q.yaml").hal.udp_port,
            7);
}

TEST(ConfigTest, OnlyARegularFileOfBoundedSizeIsRead) {
  EXPECT_NE(FileErrorOf(TempDir()).find(": a directory, not a regular file"), std::string::npos);
  EXPECT_NE(FileErrorOf("/dev/zero").find("/dev/zero: a character device, not a regular file"),
            std::string::npos);
  EXPECT_NE(FileErrorOf("/proc/self/mem").find("/proc/self/mem: read error"), std::string::npos)
      << FileErrorOf("/proc/self/mem");
  const std::string fifo = TempDir() + "/fifo.yaml";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_NE(FileErrorOf(fifo).find("a FIFO, not a regular file"), std::string::npos);

  // The probe's 48 MB file: refused from its size, before a byte is parsed.
  const std::string big = TempDir() + "/big.yaml";
  {
    std::ofstream out(big, std::ios::binary);
    const std::string line = "# comment line of a large configuration file\n";
    for (std::size_t n = 0; n < (48u << 20); n += line.size()) out << line;
  }
  const auto start = std::chrono::steady_clock::now();
  const std::string e = FileErrorOf(big);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_NE(e.find("big.yaml: configuration file of 50331"), std::string::npos) << e;
  EXPECT_NE(e.find("more than the limit of 1048576"), std::string::npos) << e;
  EXPECT_LT(s, 1.0) << "seconds to refuse a 48 MB file";
  EXPECT_NE(ErrorOf(std::string("camera:\n  fx: 5\0", 16)).find("NUL byte"), std::string::npos);
}

TEST(ConfigTest, NestingIsBounded) {
  std::string deep = "camera:\n  fx: ";
  for (int i = 0; i < 100; ++i) deep += "[";
  for (int i = 0; i < 100; ++i) deep += "]";
  EXPECT_NE(ErrorOf(deep + "\n").find("nested more than 64 levels deep"), std::string::npos);
}

TEST(ConfigTest, AliasesCannotExpandWithoutBound) {
  // "Billion laughs": nine levels of nine aliases each would be 387 million nodes.
  std::string yaml = "l0: &l0 [x, x, x, x, x, x, x, x, x]\n";
  for (int i = 1; i < 9; ++i) {
    const std::string p = "*l" + std::to_string(i - 1);
    yaml += "l" + std::to_string(i) + ": &l" + std::to_string(i) + " [" + p + ", " + p + ", " + p +
            ", " + p + ", " + p + ", " + p + ", " + p + ", " + p + ", " + p + "]\n";
  }
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(ErrorOf(yaml),
            "test.yaml: more than 100000 YAML nodes (aliases included): not a configuration");
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 2.0);
  // Thousands of keys in one mapping are checked for duplicates quickly.
  std::string many = "camera:\n";
  for (int i = 0; i < 20000; ++i) many += "  k" + std::to_string(i) + ": 1\n";
  EXPECT_NE(ErrorOf(many).find("camera.k0: unknown key"), std::string::npos);
}

TEST(ConfigTest, PathsWithNewlinesStayOneLine) {
  const std::string e = FileErrorOf(TempDir() + "/a\nb.yaml");
  EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  EXPECT_NE(e.find("a\\nb.yaml': cannot open"), std::string::npos) << e;
}

TEST(ConfigTest, CapacitiesBeyondTheMemoryBudgetAreRefusedSayingWhatTheyNeed) {
  const std::string e =
      ErrorOf("capacities:\n  max_objects: 1024\n  max_points_per_object: 4194304\n");
  EXPECT_NE(e.find("test.yaml:"), std::string::npos) << e;
  EXPECT_NE(e.find("capacities.memory_budget_mb: these capacities need about"), std::string::npos)
      << e;
  EXPECT_NE(e.find("1024 objects of 4194304 points), more than the budget of 4096 MiB"),
            std::string::npos)
      << e;
  EXPECT_NE(ErrorOf("capacities:\n  frame_width: 8192\n  frame_height: 8192\n")
                .find("(frame 8192x8192, 32 objects of 40000 points), more than the budget"),
            std::string::npos);
  // The shipped capacities fit the default budget; a smaller budget refuses them.
  EXPECT_EQ(ErrorOf(""), "");
  EXPECT_NE(ErrorOf("capacities:\n  memory_budget_mb: 16\n").find("more than the budget of 16"),
            std::string::npos);
}

// Bytes the heap holds now (the sanitizers' allocator keeps its own count).
std::size_t HeapBytes() {
#ifdef SQGRASP_CONFIG_TEST_ASAN
  return __sanitizer_get_current_allocated_bytes();
#else
  const struct mallinfo2 m = mallinfo2();
  return m.uordblks + m.hblkhd;
#endif
}

// The estimate is an upper bound of what the pipeline really allocates, and not a wild one.
TEST(ConfigTest, MemoryEstimateBoundsThePipelinesAllocation) {
  for (const char* yaml : {"", "capacities:\n  max_objects: 64\n  max_points_per_object: 100000\n",
                           "capacities:\n  frame_width: 1280\n  frame_height: 960\n"
                           "camera:\n  width: 1280\n  height: 960\n"}) {
    const Config c = LoadConfigText(yaml, "m.yaml");
    const std::size_t before = HeapBytes();
    std::size_t used = 0;
    {
      const Pipeline pipeline(c.pipeline);
      const FrameResult result = pipeline.MakeResult();
      used = HeapBytes() - before;
    }
    const std::uint64_t estimate = EstimateMemoryBytes(c.pipeline);
    std::printf("memory: estimate %llu, allocated %zu\n", static_cast<unsigned long long>(estimate),
                used);
    EXPECT_GE(estimate, used) << yaml;
    EXPECT_LE(estimate, 3 * used + (16u << 20)) << yaml;
  }
}

TEST(ConfigTest, FitWorkPerFrameIsBounded) {
  // The probe's settings at their limits: 350 s for one frame. Refused at start now.
  const std::string e = ErrorOf(
      "fit:\n  point_budget: 1048576\n  max_iterations: 10000\n  step_tolerance: 0\n"
      "  cost_tolerance: 0\n  gradient_tolerance: 0\ncapacities:\n  max_points_per_object: "
      "4194304\n  max_objects: 1\n");
  EXPECT_NE(e.find("fit.point_budget: the fit's work per frame"), std::string::npos) << e;
  EXPECT_NE(e.find("exceeds the limit of 20000000"), std::string::npos) << e;
  EXPECT_NE(ErrorOf("fit:\n  max_iterations: 10000\n").find("exceeds the limit"),
            std::string::npos);
  EXPECT_EQ(ErrorOf("fit:\n  step_tolerance: 0\n  cost_tolerance: 0\n"), "");
  EXPECT_LE(FitWorkPerFrame(Config{}.pipeline), kMaxFitWorkPerFrame / 4);
}

TEST(ConfigTest, GripperOpeningsAndContradictoryKeysAreRefused) {
  EXPECT_EQ(ErrorOf("hal:\n  selftest:\n    gripper_open: 0\n    gripper_close: 0\n"),
            "test.yaml:3: hal.selftest.gripper_open: must be a positive opening, got 0");
  EXPECT_NE(ErrorOf("hal:\n  selftest:\n    gripper_open: -0.01\n").find("must be in [0, 0.5]"),
            std::string::npos);
  EXPECT_EQ(ErrorOf("hal:\n  selftest:\n    gripper_open: 0.01\n    gripper_close: 0.02\n"),
            "test.yaml:3: hal.selftest.gripper_open: must be wider than gripper_close (0.02)");
  EXPECT_NE(ErrorOf("gripper:\n  max_opening: -0.1\n").find("must be in"), std::string::npos);
  EXPECT_NE(ErrorOf("gripper:\n  max_opening: 0\n").find("must be in"), std::string::npos);
  EXPECT_EQ(ErrorOf("gripper:\n  max_opening: 0.1\n"),
            "test.yaml:2: gripper.max_opening: 0.1 m is wider than the hardware opens "
            "(hal.gripper.max_opening 0.085 m)");
  EXPECT_NE(ErrorOf("pick:\n  missed_opening: 0.09\n")
                .find("pick.missed_opening: must be below gripper.max_opening (0.085 m)"),
            std::string::npos);
}

// The perception keys of 2026-12-18 are read and their bounds refused at load, naming the key.
TEST(ConfigTest, SubsetStrideAndStackedKeysAreReadAndBounded) {
  EXPECT_EQ(ErrorOf("outliers:\n  max_points: 0\nplane:\n  refine_stride: 1\nsegment:\n"
                    "  stacked_apart: false\n  stacked_min_height: 0.05\n  stacked_colour: 0.1\n"),
            "");
  EXPECT_EQ(ErrorOf("outliers:\n  max_points: 10\n"),
            "test.yaml:2: outliers.max_points: outliers.max_points must be 0 (no bound) or >= 64, "
            "got 10");
  EXPECT_NE(
      ErrorOf("plane:\n  refine_stride: 0\n").find("test.yaml:2: plane.refine_stride: must be in"),
      std::string::npos);
  EXPECT_NE(ErrorOf("plane:\n  refine_stride: 17\n").find("plane.refine_stride: must be in"),
            std::string::npos);
}

// The side seams and the stacked heights' quantile (f-stack) are read and bounded at load.
TEST(ConfigTest, SideSeamAndStackedQuantileAreReadAndBounded) {
  EXPECT_EQ(ErrorOf("segment:\n  side_seam_deg: 0\n  stacked_quantile: 0\n"), "");
  EXPECT_EQ(ErrorOf("segment:\n  side_seam_deg: 25\n  stacked_quantile: 0.1\n"), "");
  EXPECT_NE(ErrorOf("segment:\n  side_seam_deg: -1\n").find("segment.side_seam_deg: must be in"),
            std::string::npos);
  EXPECT_NE(
      ErrorOf("segment:\n  stacked_quantile: 0.5\n").find("segment.stacked_quantile: must be in"),
      std::string::npos);
}

// Configuration safety (issue 18): targets outside the workspace, a SYNC period below the
// configured minimum or not expressible to the drives, a frame deadline the capture rate
// contradicts, offsets longer than the workspace, inverted ranges.
TEST(ConfigTest, UnsafeTargetsPeriodsAndDeadlinesAreRefused) {
  // The arm stretched out at zero: the gripper at x = -0.82 m, beyond a box from -0.8 m.
  const std::string box = "arm:\n  safety_box_min: [-0.8, -0.95, -0.05]\n";
  EXPECT_NE(ErrorOf(box + "pick:\n  home_joints: [0, 0, 0, 0, 0, 0]\n")
                .find("test.yaml:4: pick.home_joints: the gripper there is at (-0.8172, "),
            std::string::npos)
      << ErrorOf(box + "pick:\n  home_joints: [0, 0, 0, 0, 0, 0]\n");
  EXPECT_NE(ErrorOf(box + "pick:\n  place_joints: [0, 0, 0, 0, 0, 0]\n")
                .find("m in the base frame, outside arm.safety_box_min/max"),
            std::string::npos);
  EXPECT_EQ(ErrorOf(box), "");
  EXPECT_NE(ErrorOf("pick:\n  home_joints: [7, -1.9, 1.9, -1.571, -1.571, 0]\n")
                .find("joint 1 outside arm.position_min/max"),
            std::string::npos);
  EXPECT_EQ(ErrorOf("hal:\n  sync_period_us: 800\n"),
            "test.yaml:2: hal.sync_period_us: 800 us is below hal.min_sync_period_us (1000 us), "
            "the shortest period this machine is taken to keep");
  EXPECT_EQ(ErrorOf("hal:\n  sync_period_us: 800\n  min_sync_period_us: 500\n"), "");
  EXPECT_NE(ErrorOf("hal:\n  sync_period_us: 1550\n")
                .find("hal.sync_period_us: must be a whole multiple of 100 us"),
            std::string::npos);
  EXPECT_NE(ErrorOf("hal:\n  sync_period_us: 30500\n").find("of 1000 us above 25500 us"),
            std::string::npos);
  EXPECT_EQ(ErrorOf("capture:\n  source: kinect\nloop:\n  deadline_ms: 40\n"),
            "test.yaml:4: loop.deadline_ms: 40 ms is longer than the Kinect's frame period "
            "(33.3333 ms at 30 Hz): the loop could not take every frame");
  EXPECT_EQ(ErrorOf("capture:\n  source: kinect\nloop:\n  deadline_ms: 33.3\n"), "");
  // Recorded and synthetic frames wait for the loop: any deadline suits them.
  EXPECT_EQ(ErrorOf("loop:\n  deadline_ms: 50\ncapture:\n  pcd:\n    rate_hz: 100\n"), "");
  EXPECT_NE(ErrorOf("gripper:\n  pregrasp_distance: 0.99\narm:\n  safety_box_max: [0.95, 0.95, "
                    "0.9]\n")
                .find("gripper.pregrasp_distance: 0.99 m is not shorter than the arm's safety box"),
            std::string::npos);
  EXPECT_NE(ErrorOf("pick:\n  lift_height: 0.9\narm:\n  safety_box_max: [0.95, 0.95, 0.5]\n"
                    "  safety_box_min: [-0.95, -0.95, -0.05]\n")
                .find("is not shorter than the arm's safety box is high"),
            std::string::npos);
  // min > max anywhere it can be given.
  for (const char* yaml : {
           "hal:\n  joints:\n    position_min: [1, -6, -3, -6, -6, -6]\n    position_max: [0, 6, "
           "3, 6, 6, 6]\n",
           "hal:\n  gripper:\n    min_force: 100\n    max_force: 50\n",
           "arm:\n  safety_box_min: [0.5, -0.95, -0.05]\n  safety_box_max: [0.4, 0.95, 1.1]\n",
           "arm:\n  position_min: [1, -6, -3, -6, -6, -6]\n  position_max: [0, 6, 3, 6, 6, 6]\n",
           "workspace:\n  max_height: 0.01\n  min_height: 0.02\n",
           "fit:\n  min_axis: 0.5\n  max_axis: 0.1\n",
           "capture:\n  synthetic:\n    distance: [1.0, 0.8]\n",
           "hal:\n  heartbeat_producer_ms: 500\n  heartbeat_consumer_ms: 400\n",
       }) {
    EXPECT_NE(ErrorOf(yaml), "") << yaml;
  }
  // The shipped files pass.
  for (const char* f : {"sqgrasp.yaml", "sim.yaml", "sim-perception.yaml", "replay-real.yaml"}) {
    EXPECT_NO_THROW(LoadConfigFile(std::string(SQGRASP_SOURCE_DIR "/config/") + f)) << f;
  }
}

}  // namespace
}  // namespace sqgrasp::io
