// The real point clouds of ../shared/data (read in place, never copied into the project).
// Every test that needs one asks for it here, so that a missing file fails the test the
// same way everywhere: one line naming the file and where the folder is looked for.
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>

namespace sqgrasp::testing {

// The path of `name` in the shared data folder. When the file is not there it throws, so
// the test stops there and fails (never skips) with that one line. Call it inside a test.
inline std::string SharedData(const std::string& name) {
  const std::string path = std::string(SQGRASP_DATA_DIR) + "/" + name;
  if (!std::filesystem::is_regular_file(path)) {
    throw std::runtime_error(path +
                             ": shared data missing (the real clouds live in ../shared/data "
                             "beside the checkout; point the build at them with "
                             "-DSQGRASP_DATA_DIR=...)");
  }
  return path;
}

}  // namespace sqgrasp::testing
