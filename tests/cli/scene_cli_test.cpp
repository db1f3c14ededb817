// `sqgrasp scene`, run as a user runs it: two runs with the same arguments write identical
// files; the files agree with each other and with the library (cloud, labels, ground
// truth); bad flags are one stderr line and exit code 2.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "cli_runner.hpp"
#include "sqgrasp/io/config.hpp"
#include "sqgrasp/io/config_file.hpp"
#include "sqgrasp/io/pcd.hpp"
#include "sqgrasp/io/png.hpp"
#include "sqgrasp/sim/ground_truth.hpp"
#include "sqgrasp/sim/scene.hpp"

namespace sqgrasp::testing {
namespace {

const char* kFiles[] = {"scene.pcd", "rgb.png", "labels.png", "ground_truth.json"};

TEST(SceneCli, SameArgumentsSameBytes) {
  const std::string args = " --seed 12 --objects 6 --distance 1.1 --elevation 60 --yaw 25";
  const std::string a = TempDir() + "/a", b = TempDir() + "/b", c = TempDir() + "/c";
  ASSERT_EQ(RunSqgrasp("scene --out " + a + args).exit_code, 0);
  const CommandResult rb = RunSqgrasp("scene --out " + b + args);
  ASSERT_EQ(rb.exit_code, 0) << rb.err;
  EXPECT_NE(rb.out.find("\"schema\": \"sqgrasp/1\""), std::string::npos);
  EXPECT_TRUE(rb.err.empty()) << rb.err;
  ASSERT_EQ(RunSqgrasp("scene --out " + c +
                       " --seed 13 --objects 6 --distance 1.1 "
                       "--elevation 60 --yaw 25")
                .exit_code,
            0);
  for (const char* f : kFiles) {
    const std::string fa = Slurp(a + "/" + f);
    EXPECT_GT(fa.size(), 100u) << f;
    EXPECT_EQ(fa, Slurp(b + "/" + f)) << f << " differs between two identical runs";
    EXPECT_NE(fa, Slurp(c + "/" + f)) << f << " is the same for another seed";
  }
}

TEST(SceneCli, FilesAgreeWithTheLibraryAndEachOther) {
  const std::string dir = TempDir() + "/demo";
  const CommandResult r = RunSqgrasp("scene --out " + dir + " --noise off --preview");
  ASSERT_EQ(r.exit_code, 0) << r.err;

  // The default command is the library's demo scene.
  const Scene scene = DemoScene();
  SensorFrame frame(scene.intrinsics, 32);
  SceneRenderer renderer(32);
  ASSERT_TRUE(renderer.Render(scene, SensorOptions::Ideal(), kDemoSeed, &frame).ok());

  const io::PcdData pcd = io::ReadPcdFile(dir + "/scene.pcd");
  ASSERT_EQ(pcd.cloud.width(), 640);
  ASSERT_EQ(pcd.cloud.height(), 480);
  EXPECT_EQ(pcd.header.encoding, io::PcdEncoding::kBinary);
  const io::PngImage labels = io::ReadPngFile(dir + "/labels.png");
  ASSERT_EQ(labels.bit_depth, 16);
  ASSERT_EQ(labels.channels, 1);
  const io::PngImage rgb = io::ReadPngFile(dir + "/rgb.png");
  ASSERT_EQ(rgb.channels, 3);
  ASSERT_EQ(rgb.width, 640);
  int visible[5] = {0, 0, 0, 0, 0};
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      const std::size_t i = pcd.cloud.Index(u, v);
      ASSERT_EQ(labels.at(u, v), frame.labels[i]);
      ASSERT_EQ(rgb.at(u, v, 1), frame.rgb[i].g);
      const Point3f& p = pcd.cloud[i];
      ASSERT_EQ(IsFinite(p), IsFinite(frame.cloud[i]));
      if (!IsFinite(p)) continue;
      ASSERT_EQ(p, frame.cloud[i]);
      if (labels.at(u, v) > 0) ++visible[labels.at(u, v) - 1];
    }
  }
  io::SceneProvenance provenance;
  provenance.seed = kDemoSeed;
  provenance.noise = false;
  provenance.noise_seed = kDemoSeed;
  const std::string json = Slurp(dir + "/ground_truth.json");
  EXPECT_EQ(json, io::GroundTruthJson(scene, frame, SensorOptions::Ideal(), provenance) + "\n");
  for (int k = 0; k < 5; ++k) {
    EXPECT_EQ(visible[k], frame.visible_pixels[k]);
    const std::string needle = "\"visible_pixels\": " + std::to_string(visible[k]);
    EXPECT_NE(json.find(needle), std::string::npos) << needle;
  }
  EXPECT_NE(json.find("\"schema\": \"sqgrasp/1\""), std::string::npos);
  EXPECT_NE(json.find("\"plane_camera\""), std::string::npos);
  EXPECT_GT(Slurp(dir + "/depth_preview.png").size(), 1000u);
}

TEST(SceneCli, ShippedSceneAndSensorSectionsEqualTheBuiltInDefaults) {
  const Config file = io::LoadConfigFile(SQGRASP_SOURCE_DIR "/config/sqgrasp.yaml");
  const SceneOptions scene;
  const CameraPose camera;
  const SensorOptions sensor;
  EXPECT_EQ(file.scene.objects, scene.objects);
  EXPECT_EQ(file.scene.kinds, scene.kinds);
  EXPECT_EQ(file.scene.table.length, scene.table.length);
  EXPECT_EQ(file.scene.table.width, scene.table.width);
  EXPECT_EQ(file.scene.table.height, scene.table.height);
  EXPECT_EQ(file.scene.table.thickness, scene.table.thickness);
  EXPECT_EQ(file.scene.clutter_length, scene.clutter_length);
  EXPECT_EQ(file.scene.clutter_width, scene.clutter_width);
  EXPECT_EQ(file.scene.max_attempts, scene.max_attempts);
  EXPECT_EQ(file.scene_camera.distance, camera.distance);
  EXPECT_EQ(file.scene_camera.elevation_deg, camera.elevation_deg);
  EXPECT_EQ(file.scene_camera.yaw_deg, camera.yaw_deg);
  EXPECT_EQ(file.sensor.disparity, sensor.disparity);
  EXPECT_EQ(file.sensor.disparity_noise, sensor.disparity_noise);
  EXPECT_EQ(file.sensor.depth_sigma_coefficient, sensor.depth_sigma_coefficient);
  EXPECT_EQ(file.sensor.quantize, sensor.quantize);
  EXPECT_EQ(file.sensor.lateral_noise, sensor.lateral_noise);
  EXPECT_EQ(file.sensor.lateral_sigma_px, sensor.lateral_sigma_px);
  EXPECT_EQ(file.sensor.grazing_dropout, sensor.grazing_dropout);
  EXPECT_EQ(file.sensor.grazing_start_deg, sensor.grazing_start_deg);
  EXPECT_EQ(file.sensor.grazing_full_deg, sensor.grazing_full_deg);
  EXPECT_EQ(file.sensor.projector_shadow, sensor.projector_shadow);
  EXPECT_EQ(file.sensor.projector_baseline, sensor.projector_baseline);
  EXPECT_EQ(file.sensor.min_range, sensor.min_range);
  EXPECT_EQ(file.sensor.max_range, sensor.max_range);
}

TEST(SceneCli, ConfigSectionsSetTheDefaults) {
  // Every defect switched off in the sensor section gives the same cloud as --noise off;
  // the scene section's camera and object count act like the flags.
  const std::string cfg = TempDir() + "/ideal.yaml";
  std::ofstream(cfg) << "scene:\n  objects: 4\n  camera:\n    distance: 1.0\n"
                        "sensor:\n  disparity: false\n  disparity_noise: false\n"
                        "  quantize: false\n  lateral_noise: false\n  grazing_dropout: false\n"
                        "  projector_shadow: false\n  camera_occlusion: false\n"
                        "  correlated_noise: false\n  min_range: 0\n  max_range: 0\n";
  const std::string a = TempDir() + "/cfg_a", b = TempDir() + "/cfg_b";
  const CommandResult ra = RunSqgrasp("scene --out " + a + " --config " + cfg);
  ASSERT_EQ(ra.exit_code, 0) << ra.err;
  const CommandResult rb =
      RunSqgrasp("scene --out " + b + " --objects 4 --distance 1.0 --noise off");
  ASSERT_EQ(rb.exit_code, 0) << rb.err;
  EXPECT_EQ(Slurp(a + "/scene.pcd"), Slurp(b + "/scene.pcd"));
  EXPECT_EQ(Slurp(a + "/labels.png"), Slurp(b + "/labels.png"));
  std::ofstream(cfg) << "sensor:\n  grazing_start_deg: 89\n";  // beyond grazing_full_deg
  const CommandResult bad = RunSqgrasp("scene --out " + a + " --config " + cfg);
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("sensor.grazing_start_deg"), std::string::npos) << bad.err;
}

TEST(SceneCli, BadFlagsAreOneLineAndExit2) {
  const std::string out = " --out " + TempDir() + "/bad";
  for (const std::string& args :
       {std::string("scene"), "scene --kinds teapot" + out, "scene --elevation 95" + out,
        "scene --objects -1" + out, "scene --noise maybe" + out, "scene --frobnicate" + out,
        "scene --objects 30 --kinds banana" + out}) {
    const CommandResult r = RunSqgrasp(args);
    EXPECT_EQ(r.exit_code, 2) << args;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << ": " << r.err;
    EXPECT_EQ(r.err.rfind("sqgrasp scene: ", 0), 0u) << r.err;
    EXPECT_TRUE(r.out.empty()) << args;
  }
  const CommandResult help = RunSqgrasp("scene --help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("--elevation"), std::string::npos);
}

}  // namespace
}  // namespace sqgrasp::testing
