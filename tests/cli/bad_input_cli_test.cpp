// Bad input through the `sqgrasp` command as a hostile user gives it (issue 18's outside
// probe): every case is one line on stderr and exit code 2, quickly, with no signal and
// no allocation failure; objects beyond the capacity are reported, not dropped silently.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>

#include "cli_runner.hpp"
#include "shared_data.hpp"

namespace sqgrasp::testing {
namespace {

int Lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

// One stderr line, exit 2, no signal, nothing on stdout; returns the line.
std::string ExpectUsageError(const std::string& args, double max_seconds = 10.0) {
  const auto start = std::chrono::steady_clock::now();
  const CommandResult r = RunSqgrasp(args);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_FALSE(r.signalled) << args;
  EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.err;
  EXPECT_EQ(Lines(r.err), 1) << args << "\n" << r.err;
  EXPECT_TRUE(r.out.empty()) << args << "\n" << r.out;
  EXPECT_LT(s, max_seconds) << args;
  return r.err;
}

std::string PcdHeader(long width, const std::string& data) {
  return "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH " + std::to_string(width) +
         "\nHEIGHT 1\nPOINTS " + std::to_string(width) + "\nDATA " + data + "\n";
}

TEST(BadInputCliTest, HugeDeclaredCloudsAreRefusedFromTheHeader) {
  // 50 M points in a 6.9 MB binary_compressed file: refused before anything is inflated.
  const std::string path = TempDir() + "/fifty_million.pcd";
  std::string block(8, '\0');
  const std::uint32_t sizes[2] = {6'900'000, 600'000'000};
  block.replace(0, 8, reinterpret_cast<const char*>(sizes), 8);
  Spit(path, PcdHeader(50'000'000, "binary_compressed") + block + std::string(6'900'000, 'a'));
  for (const char* cmd : {"detect", "fit"}) {
    const std::string e = ExpectUsageError(std::string(cmd) + " --input '" + path + "'", 5.0);
    EXPECT_NE(e.find("50000000 points (50000000x1) exceed the capacity of 307200 "
                     "(capacities.frame_width x frame_height)"),
              std::string::npos)
        << e;
  }
}

TEST(BadInputCliTest, BadFlagValuesAreUsageErrors) {
  EXPECT_NE(ExpectUsageError("fit --input x.pcd --up 1e200,0,0")
                .find("--up: each number must be in [-1e+06, 1e+06], got '1e200,0,0'"),
            std::string::npos);
  ExpectUsageError("fit --input x.pcd --up 1e999,0,0");
  ExpectUsageError("fit --input x.pcd --up 1,0,");
  ExpectUsageError("fit --input x.pcd --up 0,0,0");
  // A malformed --sim-fault is a usage error at once, not a hardware fault after 3 s.
  for (const char* spec : {"bogus", "overcurrent", "overcurrent:x", "overcurrent:0",
                           "overcurrent:200", "overcurrent:2:flying", "no-sdo:2:3",
                           "silent-heartbeat:2:-5", "gripper-empty:3", "", ":"}) {
    const std::string e =
        ExpectUsageError(std::string("hal --sim-fault '") + spec +
                             "' --config '" SQGRASP_SOURCE_DIR "/config/sim.yaml' selftest",
                         2.0);
    EXPECT_NE(e.find("sqgrasp hal: --sim-fault '"), std::string::npos) << e;
  }
  // A flag or value with a newline stays one line.
  // (/bin/sh's printf makes the newline.)
  EXPECT_NE(ExpectUsageError("fit --input x.pcd --up \"$(printf '1\\n2')\"").find("'1\\n2'"),
            std::string::npos);
  ExpectUsageError("detect \"$(printf -- '--in\\nput')\" x");
}

// Every file and link under `root` (not following links) with its size and change time.
std::map<std::string, std::string> Tree(const std::string& root) {
  namespace fs = std::filesystem;
  std::map<std::string, std::string> tree;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    struct stat st {};
    if (::lstat(e.path().c_str(), &st) != 0) continue;
    tree[fs::relative(e.path(), root).string()] =
        std::to_string(st.st_mode) + " " + std::to_string(st.st_size) + " " +
        std::to_string(st.st_mtim.tv_sec) + "." + std::to_string(st.st_mtim.tv_nsec);
  }
  return tree;
}

// Input files with hostile names and a link out of their folder change nothing but the
// configured output folder, whose files are named by frame number alone; a command without
// an output folder writes nothing.
TEST(BadInputCliTest, InputFilesWriteNothingOutsideTheOutputFolder) {
  namespace fs = std::filesystem;
  const std::string box = TempDir() + "/confined_" + std::to_string(::getpid());
  fs::remove_all(box);
  fs::create_directories(box + "/in");
  fs::create_directories(box + "/secret");
  const std::string cloud = PcdHeader(4, "ascii") + "0 0 1\n0.1 0 1\n0 0.1 1\n0.1 0.1 1\n";
  for (const char* name : {"a\nb.pcd", "..pcd", "-o.pcd", " spaced .pcd", "%s%n.pcd"}) {
    Spit(box + "/in/" + name, cloud);
  }
  Spit(box + "/secret/victim.pcd", cloud);
  fs::create_symlink("../secret/victim.pcd", box + "/in/link.pcd");
  Spit(box + "/capture.yaml", "capture:\n  source: pcd\n  pcd:\n    folder: '" + box + "/in'\n");
  const std::map<std::string, std::string> before = Tree(box);

  const CommandResult r =
      RunSqgrasp("capture --config '" + box + "/capture.yaml' --frames 6 --out '" + box + "/out'");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  std::map<std::string, std::string> after = Tree(box);
  int written = 0;
  for (auto it = after.begin(); it != after.end();) {
    if (it->first == "out") {
      it = after.erase(it);
    } else if (it->first.rfind("out/", 0) == 0) {
      ++written;
      EXPECT_TRUE(fs::is_regular_file(fs::symlink_status(box + "/" + it->first))) << it->first;
      EXPECT_EQ(it->first.size(), std::string("out/000000.pcd").size()) << it->first;
      it = after.erase(it);
    } else {
      ++it;
    }
  }
  EXPECT_EQ(written, 6);
  EXPECT_EQ(after, before) << "a file outside out/ was written";

  // detect and info read the same files and write nothing at all.
  const std::map<std::string, std::string> again = Tree(box);
  for (const char* name : {"a\nb.pcd", "link.pcd", "%s%n.pcd"}) {
    RunSqgrasp(std::string("detect --input '") + box + "/in/" + name + "'");
    RunSqgrasp(std::string("info '") + box + "/in/" + name + "'");
  }
  EXPECT_EQ(Tree(box), again);
  fs::remove_all(box);
}

// A symbolic link planted in the output folder under the name of a file the command writes
// is refused in one line (exit 2), never followed: the file it points to stays as it was.
TEST(BadInputCliTest, SymlinkPlantedInTheOutputFolderIsRefused) {
  namespace fs = std::filesystem;
  const std::string box = TempDir() + "/planted_" + std::to_string(::getpid());
  fs::remove_all(box);
  fs::create_directories(box + "/in");
  fs::create_directories(box + "/out");
  fs::create_directories(box + "/secret");
  const std::string cloud = PcdHeader(4, "ascii") + "0 0 1\n0.1 0 1\n0 0.1 1\n0.1 0.1 1\n";
  Spit(box + "/in/a.pcd", cloud);
  Spit(box + "/secret/victim.txt", "untouched\n");
  fs::create_symlink("../secret/victim.txt", box + "/out/000000.pcd");
  Spit(box + "/capture.yaml", "capture:\n  source: pcd\n  pcd:\n    folder: '" + box + "/in'\n");
  const std::string e = ExpectUsageError("capture --config '" + box +
                                         "/capture.yaml' --frames 1 --out '" + box + "/out'");
  EXPECT_NE(e.find("000000.pcd: a symbolic link, not written through"), std::string::npos) << e;
  std::ifstream victim(box + "/secret/victim.txt");
  const std::string kept((std::istreambuf_iterator<char>(victim)),
                         std::istreambuf_iterator<char>());
  EXPECT_EQ(kept, "untouched\n");
  EXPECT_TRUE(fs::is_symlink(box + "/out/000000.pcd"));
  fs::remove_all(box);
}

TEST(BadInputCliTest, PathsWithNewlinesGiveOneLine) {
  const std::string e = ExpectUsageError("info \"$(printf '" + TempDir() + "/a\\nb.pcd')\"");
  EXPECT_NE(e.find("a\\nb.pcd': cannot open (No such file or directory)"), std::string::npos) << e;
  ExpectUsageError("detect --input x.pcd --config \"$(printf '" + TempDir() + "/a\\nb.yaml')\"");
}

TEST(BadInputCliTest, ConfigurationThatIsNotARegularFileIsRefused) {
  const std::string fifo = TempDir() + "/config.fifo";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  for (const std::string& path :
       {TempDir(), std::string("/proc/self/mem"), std::string("/dev/zero"), fifo}) {
    ExpectUsageError("detect --input x.pcd --config '" + path + "'", 2.0);
  }
  const std::string dup = TempDir() + "/dup.yaml";
  Spit(dup, "capacities:\n  max_objects: 8\ncapacities:\n  max_objects: 9\n");
  EXPECT_NE(ExpectUsageError("detect --input x.pcd --config '" + dup + "'")
                .find("dup.yaml:3: capacities: given twice (first on line 1)"),
            std::string::npos);
  const std::string key = TempDir() + "/key.yaml";
  Spit(key, "[a, b]: 1\n");
  ExpectUsageError("detect --input x.pcd --config '" + key + "'");
  const std::string big = TempDir() + "/capacity.yaml";
  Spit(big, "capacities:\n  max_objects: 1024\n  max_points_per_object: 4194304\n");
  EXPECT_NE(ExpectUsageError("detect --input x.pcd --config '" + big + "'")
                .find("these capacities need about"),
            std::string::npos);
}

TEST(BadInputCliTest, ObjectsBeyondTheCapacityAreReported) {
  const std::string config = TempDir() + "/one_object.yaml";
  Spit(config, "capacities:\n  max_objects: 1\n");
  const CommandResult r =
      RunSqgrasp("detect --input '" + SharedData("milk_cartoon_all_small_clorox.pcd") +
                 "' --config '" + config + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("\"dropped_objects\": {\"count\": "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("than capacities.max_objects = 1 (the largest are kept)"), std::string::npos)
      << r.out;
  const CommandResult all =
      RunSqgrasp("detect --input '" + SharedData("milk_cartoon_all_small_clorox.pcd") + "'");
  ASSERT_EQ(all.exit_code, 0) << all.err;
  EXPECT_NE(all.out.find("\"dropped_objects\": {\"count\": 0, \"reason\": null}"),
            std::string::npos);
}

}  // namespace
}  // namespace sqgrasp::testing
