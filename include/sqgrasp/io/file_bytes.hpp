// Whole-file reads and writes for the format readers and writers (sqgrasp_io, the scene
// ground truth, the command line). Failures are FormatError lines
// "PATH: cannot open (No such file or directory)", PATH as ShownPath() shows it.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace sqgrasp::io {

// A path as one-line messages show it: unchanged when it is printable ASCII without
// spaces or quotes, else single-quoted with each control or non-ASCII byte, quote and
// backslash escaped (\n, \t, \', \\, \xNN), so that no path can break a message in two.
std::string ShownPath(std::string_view path);

// Appends byte `c` escaped for a one-line message: \n, \t, \r, else \xNN.
void AppendEscapedByte(std::string* out, unsigned char c);

}  // namespace sqgrasp::io

namespace sqgrasp::io::internal {

// The largest file ReadFileBytes reads unless told otherwise (1 GiB).
inline constexpr std::size_t kMaxFileBytes = std::size_t{1} << 30;

// Reads a regular file whole. A directory, FIFO, device or socket is refused before
// anything is read (the file is opened non-blocking, so a FIFO never blocks), and so is
// a file larger than max_bytes ("PATH: 48000000 bytes, more than the limit of ...",
// `what` names the kind of file in that message). A file that grows while being read
// past max_bytes is refused too; a read error (EIO on /proc/self/mem) is a FormatError.
std::string ReadFileBytes(const std::string& path, std::size_t max_bytes = kMaxFileBytes,
                          const char* what = "file");
// Reads at most the first max_bytes of a regular file (the same checks as above, except
// that a longer file is not an error).
std::string ReadFilePrefix(const std::string& path, std::size_t max_bytes);
// Creates or truncates the file and writes the bytes. A symbolic link at `path` is refused
// ("PATH: a symbolic link, not written through"), never followed: a link planted in an
// output folder cannot redirect the write elsewhere.
void WriteFileBytes(const std::string& path, std::string_view bytes);

}  // namespace sqgrasp::io::internal
