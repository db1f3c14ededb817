// Whole-file reads and writes with one-line errors, for the format readers and writers.
#include "sqgrasp/io/file_bytes.hpp"

#include <sys/stat.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>

#include "sqgrasp/io/format_error.hpp"

namespace sqgrasp::io::internal {
namespace {

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};
using File = std::unique_ptr<std::FILE, FileCloser>;

[[noreturn]] void Fail(const std::string& path, const char* what, int err) {
  throw FormatError(path + ": " + what + " (" + std::strerror(err) + ")");
}

}  // namespace

std::string ReadFileBytes(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) Fail(path, "cannot open", errno);
  if (!S_ISREG(st.st_mode)) throw FormatError(path + ": not a regular file");
  File f(std::fopen(path.c_str(), "rb"));
  if (!f) Fail(path, "cannot open", errno);
  std::string bytes;
  // The size from stat is a hint only (the file may change under us): read to the end.
  bytes.reserve(static_cast<std::size_t>(st.st_size));
  char buf[1 << 16];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof(buf), f.get())) > 0) bytes.append(buf, n);
  if (std::ferror(f.get())) Fail(path, "read error", errno);
  return bytes;
}

void WriteFileBytes(const std::string& path, std::string_view bytes) {
  File f(std::fopen(path.c_str(), "wb"));
  if (!f) Fail(path, "cannot open for writing", errno);
  if (std::fwrite(bytes.data(), 1, bytes.size(), f.get()) != bytes.size()) {
    Fail(path, "write error", errno);
  }
  if (std::fclose(f.release()) != 0) Fail(path, "write error", errno);
}

}  // namespace sqgrasp::io::internal
