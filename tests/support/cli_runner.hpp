// Running the `sqgrasp` binary from a test as a user runs it: stdout, stderr and the exit
// code of one invocation. Each test process gets its own temporary folder, so the cases
// that ctest runs in parallel never share a file.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

namespace sqgrasp::testing {

struct CommandResult {
  int exit_code{-1};
  bool signalled{false};  // ended by a signal (a crash), not an exit
  std::string out;
  std::string err;
};

// A folder of this process's own, made once.
inline const std::string& TempDir() {
  static const std::string dir = [] {
    char tmpl[] = "/tmp/sqgrasp_test.XXXXXX";
    const char* d = mkdtemp(tmpl);
    if (d == nullptr) std::abort();
    return std::string(d);
  }();
  return dir;
}

inline std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

inline void Spit(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

// How often `what` occurs in `text` (overlapping occurrences counted).
inline int CountOf(const std::string& text, const std::string& what) {
  int n = 0;
  for (std::size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

// The last non-empty line of a command's output, without its newline.
inline std::string LastLine(const std::string& out) {
  const std::size_t end = out.find_last_not_of('\n');
  if (end == std::string::npos) return "";
  const std::size_t start = out.rfind('\n', end);
  return out.substr(start == std::string::npos ? 0 : start + 1, end - start);
}

// Runs `sqgrasp ARGS` (ARGS as a shell would split them); `env`, when given, is a list of
// NAME=value assignments the command runs with (`env ENV sqgrasp ARGS`).
inline CommandResult RunSqgrasp(const std::string& args, const std::string& env = "") {
  const std::string err_path = TempDir() + "/stderr.txt";
  const std::string cmd = (env.empty() ? std::string() : "env " + env + " ") + "'" +
                          SQGRASP_BINARY + "' " + args + " 2>'" + err_path + "'";
  CommandResult r;
  std::FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  char buf[4096];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof(buf), p)) > 0) r.out.append(buf, n);
  const int status = pclose(p);
  // popen runs through /bin/sh, which reports a child killed by signal N as 128 + N.
  r.signalled = WIFSIGNALED(status) || (WIFEXITED(status) && WEXITSTATUS(status) > 128);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.err = Slurp(err_path);
  return r;
}

}  // namespace sqgrasp::testing
