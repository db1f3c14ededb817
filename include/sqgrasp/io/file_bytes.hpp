// Whole-file reads and writes for the format readers and writers (sqgrasp_io, the scene
// ground truth). Failures
// are FormatError lines "PATH: cannot open (No such file or directory)".
#pragma once

#include <string>
#include <string_view>

namespace sqgrasp::io::internal {

// Reads a regular file whole (a directory or a FIFO is refused, so a read never blocks).
std::string ReadFileBytes(const std::string& path);
// Creates or truncates the file and writes the bytes.
void WriteFileBytes(const std::string& path, std::string_view bytes);

}  // namespace sqgrasp::io::internal
