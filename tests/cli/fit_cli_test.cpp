// `sqgrasp fit`, run as a user runs it: the authors' segmented Kinect objects give one
// fitted superquadric per colour segment, finite and inside the bounds, and a PLY file;
// bad flags and missing files give one stderr line and exit code 2.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "cli_runner.hpp"
#include "shared_data.hpp"
#include "sqgrasp/io/ply.hpp"

namespace sqgrasp::testing {
namespace {

TEST(FitCliTest, FitsEachSegmentOfTheAuthorsCloud) {
  const std::string ply = "/tmp/sqgrasp_fit_cli_test.ply";
  const CommandResult r =
      RunSqgrasp("fit --input '" + testing::SharedData("segmented_objects.pcd") +
                 "' --split-by-rgb --up -0.027,-0.629,-0.777 "
                 "--ply " +
                 ply);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << r.err;
  EXPECT_NE(r.out.find("\"schema\": \"sqgrasp/1\""), std::string::npos);
  EXPECT_EQ(CountOf(r.out, "\"superquadric\": "), 7);  // the README's seven segments
  EXPECT_EQ(CountOf(r.out, "\"status\": \"ok\""), 7);
  EXPECT_NE(r.out.find("\"fitted\": 7"), std::string::npos);
  EXPECT_NE(r.out.find("\"color\": \"#d664c7\", \"points\": 8644"), std::string::npos);
  EXPECT_EQ(r.out.find("\"a\": null"), std::string::npos);  // no object without a shape
  // Each says how its final solve ended.
  EXPECT_EQ(CountOf(r.out, "\"termination\": \""), 7);
  EXPECT_EQ(CountOf(r.out, "\"initial_cost\": "), 7);
  // The PLY holds the points, their mirrors and seven meshes.
  const io::PlyData data = io::ReadPlyBuffer(Slurp(ply), ply);
  EXPECT_GT(data.vertices.size(), 2u * 18884u);
  EXPECT_GT(data.triangles.size(), 7u * 100u);
  // The same input gives the same bytes.
  EXPECT_EQ(RunSqgrasp("fit --input '" + testing::SharedData("segmented_objects.pcd") +
                       "' --split-by-rgb --up -0.027,-0.629,-0.777 --ply " + ply)
                .out,
            r.out);
}

TEST(FitCliTest, WholeCloudIsOneObject) {
  const CommandResult r =
      RunSqgrasp("fit --input '" + testing::SharedData("segmented_objects.pcd") + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(CountOf(r.out, "\"superquadric\": "), 1);
  EXPECT_NE(r.out.find("\"color\": null"), std::string::npos);
}

TEST(FitCliTest, BadInputIsOneLineAndExitTwo) {
  for (const std::string& args :
       {std::string("fit"), std::string("fit --input /nonexistent.pcd"),
        "fit --input '" + testing::SharedData("segmented_objects.pcd") + "' --up 0,0,0",
        "fit --input '" + testing::SharedData("segmented_objects.pcd") + "' --up 1,2",
        "fit --input '" + testing::SharedData("segmented_objects.pcd") + "' --bogus"}) {
    const CommandResult r = RunSqgrasp(args);
    EXPECT_EQ(r.exit_code, 2) << args;
    EXPECT_EQ(CountOf(r.err, "\n"), 1) << args << ": " << r.err;
    EXPECT_TRUE(r.out.empty()) << args;
  }
}

TEST(FitCliTest, HelpExitsZero) {
  const CommandResult r = RunSqgrasp("fit --help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("--split-by-rgb"), std::string::npos);
}

}  // namespace
}  // namespace sqgrasp::testing
