// The layering of the tree: every project #include in include/, src/ and hal/ follows the
// README's "who may use whom" (section Architecture). A failure names the file, the line
// and the include that runs the wrong way.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;

// The layers each layer's code may include (itself included). The core layers only look
// down. io's configuration (io/config*, layer "config") assembles every library's options:
// it may include any layer, and only the runtime and the programs include it. The runtime
// may use the test bed (sim): the synthetic frame source of config/sim.yaml.
const std::map<std::string, std::set<std::string>>& Allowed() {
  static const std::map<std::string, std::set<std::string>> allowed = {
      {"base", {"base"}},
      {"core", {"base", "core"}},
      {"perception", {"base", "core", "perception"}},
      {"fit", {"base", "core", "fit"}},
      {"grasp", {"base", "core", "fit", "grasp"}},
      {"pipeline", {"base", "core", "perception", "fit", "grasp", "pipeline"}},
      {"capture", {"base", "core", "io", "capture"}},
      {"io", {"base", "core", "io"}},
      {"sim", {"base", "core", "io", "capture", "perception", "fit", "grasp", "sim"}},
      {"draw", {"base", "core", "perception", "fit", "grasp", "pipeline", "draw"}},
      {"robot", {"base", "core", "fit", "grasp", "hal", "robot"}},
      {"runtime",
       {"base", "core", "io", "capture", "perception", "fit", "grasp", "pipeline", "draw", "robot",
        "hal", "sim", "runtime"}},
      {"hal", {"base", "hal"}},
      {"config",
       {"base", "core", "io", "capture", "perception", "fit", "grasp", "pipeline", "sim", "hal",
        "robot", "runtime", "config"}},
  };
  return allowed;
}

struct Violation {
  std::string file;
  int line;
  std::string include;
};

// "config" for io's configuration files, else the folder's layer.
std::string RefineIo(const std::string& layer, const std::string& file) {
  return layer == "io" && file.rfind("config", 0) == 0 ? "config" : layer;
}

// The layer a file of the tree belongs to ("" when the rules do not cover it).
std::string LayerOf(const fs::path& relative) {
  const std::vector<std::string> parts(relative.begin(), relative.end());
  const std::string file = relative.filename().string();
  if (parts.size() >= 2 && parts[0] == "hal") return "hal";
  if (parts.size() >= 4 && parts[0] == "include" && parts[1] == "sqgrasp") {
    return RefineIo(parts[2], file);
  }
  if (parts.size() >= 3 && parts[0] == "src") return RefineIo(parts[1], file);
  return "";
}

// The layer an include names: "sqgrasp/<layer>/..." ("" for any other include).
std::string IncludedLayer(const std::string& include) {
  if (include.rfind("sqgrasp/", 0) != 0) return "";
  const std::size_t end = include.find('/', 8);
  if (end == std::string::npos) return "sqgrasp";
  return RefineIo(include.substr(8, end - 8), include.substr(include.rfind('/') + 1));
}

std::vector<Violation> FindViolations(const fs::path& root) {
  std::vector<Violation> found;
  for (const char* top : {"include", "src", "hal"}) {
    for (const auto& entry : fs::recursive_directory_iterator(root / top)) {
      if (!entry.is_regular_file()) continue;
      const std::string ext = entry.path().extension().string();
      if (ext != ".hpp" && ext != ".cpp" && ext != ".h") continue;
      const fs::path relative = fs::relative(entry.path(), root);
      const std::string layer = LayerOf(relative);
      if (layer.empty()) {
        found.push_back({relative.string(), 0, "(a file outside every layer folder)"});
        continue;
      }
      const auto rule = Allowed().find(layer);
      if (rule == Allowed().end()) {
        found.push_back({relative.string(), 0, "(layer '" + layer + "' has no rule)"});
        continue;
      }
      const std::set<std::string>& may = rule->second;
      std::ifstream in(entry.path());
      std::string text;
      for (int line = 1; std::getline(in, text); ++line) {
        if (text.find("#include <sqgrasp/") != std::string::npos ||
            text.find("#include \"../") != std::string::npos) {
          found.push_back(
              {relative.string(), line, text + " (include project headers as \"sqgrasp/...\")"});
          continue;
        }
        const std::size_t at = text.find("#include \"");
        if (at == std::string::npos) continue;
        const std::size_t begin = at + 10;
        const std::string include = text.substr(begin, text.find('"', begin) - begin);
        const std::string target = IncludedLayer(include);
        if (target.empty() || may.count(target)) continue;
        found.push_back({relative.string(), line, include});
      }
    }
  }
  return found;
}

TEST(LayoutTest, EveryIncludeFollowsTheLayering) {
  const fs::path root = SQGRASP_SOURCE_DIR;
  ASSERT_TRUE(fs::is_directory(root / "src")) << root << ": not the source tree";
  for (const Violation& v : FindViolations(root)) {
    ADD_FAILURE() << v.file << ":" << v.line << ": includes " << v.include
                  << ", against the layering (README, Architecture)";
  }
}

TEST(LayoutTest, OnlyTheSocketCanBackendIncludesLinuxCan) {
  const fs::path root = SQGRASP_SOURCE_DIR;
  for (const char* top : {"include", "src", "hal", "tools"}) {
    for (const auto& entry : fs::recursive_directory_iterator(root / top)) {
      if (!entry.is_regular_file()) continue;
      const fs::path relative = fs::relative(entry.path(), root);
      if (relative.begin()->string() == "hal" &&
          std::next(relative.begin())->string() == "socketcan")
        continue;
      std::ifstream in(entry.path());
      std::string text;
      for (int line = 1; std::getline(in, text); ++line) {
        EXPECT_EQ(text.find("#include <linux/can"), std::string::npos)
            << relative.string() << ":" << line << ": only hal/socketcan/ includes <linux/can.h>";
      }
    }
  }
}

}  // namespace
