// Small text helpers shared by the format readers and writers: tokens, whole-token numbers
// that do not depend on the locale, quoting of untrusted input so an error message stays one
// line, and appending numbers as text or raw bytes.
#pragma once

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

namespace sqgrasp::io::internal {

// Untrusted text for a message: printable ASCII only (so the message stays one line),
// shortened.
inline std::string Quote(std::string_view s) {
  constexpr std::size_t kMax = 24;
  std::string out = "'";
  for (std::size_t i = 0; i < s.size() && i < kMax; ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    out += (c >= 0x20 && c < 0x7f) ? static_cast<char>(c) : '?';
  }
  if (s.size() > kMax) out += "...";
  out += "'";
  return out;
}

inline bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

// Splits a line on blanks into `out` (cleared first; reuses its storage). Stops after
// max_tokens + 1 tokens, so a caller expecting at most max_tokens sees the excess while a
// huge garbage line cannot make the list grow with it.
inline void Tokenize(std::string_view line, std::vector<std::string_view>& out,
                     std::size_t max_tokens = 1024) {
  out.clear();
  std::size_t i = 0;
  while (i < line.size() && out.size() <= max_tokens) {
    while (i < line.size() && IsSpace(line[i])) ++i;
    const std::size_t start = i;
    while (i < line.size() && !IsSpace(line[i])) ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
}

// Whole-token integer parse; nullopt when not an integer of type T.
template <typename T>
std::optional<T> ParseInteger(std::string_view s) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  T v{};
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size() || s.empty()) return std::nullopt;
  return v;
}

// Whole-token floating-point parse (accepts nan, inf); nullopt when not a number.
template <typename T>
std::optional<T> ParseReal(std::string_view s) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return std::nullopt;
  T v{};
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (end != s.data() + s.size()) return std::nullopt;
  if (ec == std::errc()) return v;
  if (ec == std::errc::result_out_of_range) {
    // Subnormal or beyond T's range (the syntax was valid): strtod gives the nearest
    // value, 0 or inf, as a C reader would.
    const std::string copy(s);
    return static_cast<T>(std::strtod(copy.c_str(), nullptr));
  }
  return std::nullopt;
}

// The shortest text that reads back to the same float, independent of the locale; "nan"
// for NaN.
inline void AppendFloatText(std::string& out, float v) {
  if (std::isnan(v)) {
    out += "nan";
    return;
  }
  char buf[32];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof(buf), v);
  out.append(buf, ec == std::errc() ? end : buf);
}

// The object's bytes in host order (little-endian on every target).
template <typename T>
void AppendBytes(std::string& out, const T& v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof(T));
}

}  // namespace sqgrasp::io::internal
