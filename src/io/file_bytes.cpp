// Whole-file reads and writes with one-line errors, for the format readers and writers.
#include "sqgrasp/io/file_bytes.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "sqgrasp/io/format_error.hpp"

namespace sqgrasp::io {

std::string ShownPath(std::string_view path) {
  bool plain = !path.empty();
  for (const char ch : path) {
    const auto c = static_cast<unsigned char>(ch);
    if (c <= 0x20 || c >= 0x7f || c == '\'' || c == '"' || c == '\\') plain = false;
  }
  if (plain) return std::string(path);
  std::string out = "'";
  for (const char ch : path) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '\'' || c == '\\') {
      out += '\\';
      out += ch;
    } else if (c < 0x20 || c >= 0x7f) {
      AppendEscapedByte(&out, c);
    } else {
      out += ch;
    }
  }
  out += "'";
  return out;
}

void AppendEscapedByte(std::string* out, unsigned char c) {
  static constexpr char kHex[] = "0123456789abcdef";
  if (c == '\n') {
    *out += "\\n";
  } else if (c == '\t') {
    *out += "\\t";
  } else if (c == '\r') {
    *out += "\\r";
  } else {
    *out += "\\x";
    *out += kHex[c >> 4];
    *out += kHex[c & 0xf];
  }
}

}  // namespace sqgrasp::io

namespace sqgrasp::io::internal {
namespace {

[[noreturn]] void Fail(const std::string& path, const char* what, int err) {
  throw FormatError(ShownPath(path) + ": " + what + " (" + std::strerror(err) + ")");
}

class Descriptor {
 public:
  explicit Descriptor(int fd) : fd_(fd) {}
  ~Descriptor() {
    if (fd_ >= 0) ::close(fd_);
  }
  Descriptor(const Descriptor&) = delete;
  Descriptor& operator=(const Descriptor&) = delete;
  int get() const { return fd_; }
  void release() { fd_ = -1; }

 private:
  int fd_;
};

const char* KindOf(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

// Opens without blocking (a FIFO opened for reading would wait for a writer) and checks
// that what was opened is a regular file; returns its size.
std::size_t OpenRegular(const std::string& path, Descriptor& fd) {
  if (fd.get() < 0) Fail(path, "cannot open", errno);
  struct stat st {};
  if (::fstat(fd.get(), &st) != 0) Fail(path, "cannot open", errno);
  if (!S_ISREG(st.st_mode)) {
    throw FormatError(ShownPath(path) + ": " + KindOf(st.st_mode) + ", not a regular file");
  }
  return static_cast<std::size_t>(st.st_size);
}

// Reads up to `limit` bytes (and one more, to tell whether there is more).
std::string ReadUpTo(const std::string& path, int fd, std::size_t hint, std::size_t limit) {
  std::string bytes;
  bytes.reserve(std::min(hint, limit));
  char buf[1 << 16];
  while (bytes.size() <= limit) {
    const std::size_t want = std::min(sizeof(buf), limit + 1 - bytes.size());
    const ssize_t n = ::read(fd, buf, want);
    if (n < 0) {
      if (errno == EINTR) continue;
      Fail(path, "read error", errno);
    }
    if (n == 0) break;
    bytes.append(buf, static_cast<std::size_t>(n));
  }
  return bytes;
}

}  // namespace

std::string ReadFileBytes(const std::string& path, std::size_t max_bytes, const char* what) {
  Descriptor fd(::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY));
  const std::size_t size = OpenRegular(path, fd);
  auto too_large = [&](const std::string& size_text) {
    throw FormatError(ShownPath(path) + ": " + what + " of " + size_text +
                      " bytes, more than the limit of " + std::to_string(max_bytes));
  };
  if (size > max_bytes) too_large(std::to_string(size));
  std::string bytes = ReadUpTo(path, fd.get(), size, max_bytes);
  if (bytes.size() > max_bytes) too_large("over " + std::to_string(max_bytes));
  return bytes;
}

std::string ReadFilePrefix(const std::string& path, std::size_t max_bytes) {
  Descriptor fd(::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY));
  const std::size_t size = OpenRegular(path, fd);
  std::string bytes = ReadUpTo(path, fd.get(), size, max_bytes);
  if (bytes.size() > max_bytes) bytes.resize(max_bytes);
  return bytes;
}

void WriteFileBytes(const std::string& path, std::string_view bytes) {
  Descriptor fd(
      ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC | O_NOCTTY | O_NOFOLLOW, 0644));
  if (fd.get() < 0 && errno == ELOOP) {
    throw FormatError(ShownPath(path) + ": a symbolic link, not written through");
  }
  if (fd.get() < 0) Fail(path, "cannot open for writing", errno);
  std::size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::write(fd.get(), bytes.data() + written, bytes.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) Fail(path, "write error", n < 0 ? errno : EIO);
    written += static_cast<std::size_t>(n);
  }
  const int descriptor = fd.get();
  fd.release();
  if (::close(descriptor) != 0) Fail(path, "write error", errno);
}

}  // namespace sqgrasp::io::internal
