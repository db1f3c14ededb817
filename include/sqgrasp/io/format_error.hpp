// The error every file-format reader and writer of sqgrasp_io throws (PCD, PLY, PNG).
//
// Its message is one line, "PATH: what is wrong" ("milk.pcd: truncated binary data: 307200
// points need 4915200 bytes, 1000 after the header"), so a command can print it as it is
// and exit 2. Formats are read at the edges (start-up, replay, tools), never per frame, so
// throwing here is fine.
#pragma once

#include <stdexcept>

namespace sqgrasp::io {

class FormatError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace sqgrasp::io
