// The real point clouds of ../shared/data (read in place, never copied into the project).
// Every test that needs one asks for it here, so that a missing file fails the test the
// same way everywhere: one line naming the file and where the folder is looked for.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace sqgrasp::testing {

// The path of `name` in the shared data folder; a test failure (not a skip) when the file
// is not there. Call it inside a test body.
inline std::string SharedData(const std::string& name) {
  const std::string path = std::string(SQGRASP_DATA_DIR) + "/" + name;
  if (!std::filesystem::is_regular_file(path)) {
    ADD_FAILURE() << path
                  << ": shared data missing (the real clouds live in ../shared/data beside the "
                     "checkout; point the build at them with -DSQGRASP_DATA_DIR=...)";
  }
  return path;
}

}  // namespace sqgrasp::testing
