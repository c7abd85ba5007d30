#pragma once

#include <charconv>
#include <concepts>
#include <cstdio>
#include <string>
#include <string_view>

namespace evowalk {

// Shortest text that reads back as exactly `v` ("0.1", "1e-05", "inf", "nan").
inline std::string to_text(double v) {
  char buf[32];
  const auto result = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, result.ptr);
}

inline std::string to_text(std::string_view s) { return std::string(s); }
inline std::string to_text(const char* s) { return std::string(s); }
inline std::string to_text(const std::string& s) { return s; }
inline std::string to_text(char c) { return std::string(1, c); }
inline std::string to_text(bool b) { return b ? "true" : "false"; }
template <std::integral T>
requires(!std::same_as<T, bool> && !std::same_as<T, char>) std::string to_text(T v) {
  return std::to_string(v);
}

// Concatenates the text of every argument: cat("gene ", 3, " is ", 0.5).
template <typename... Args>
std::string cat(const Args&... args) {
  std::string out;
  (out += ... += to_text(args));
  return out;
}

// `s` with every control character (NUL, ESC, newline, tab, DEL, ...) written as an escape
// (\n, \t, \x1b), so that user text quoted in a message can neither cut nor garble it.
inline std::string printable(std::string_view s) {
  std::string out;
  for (char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '\n') {
      out += "\\n";
    } else if (c == '\t') {
      out += "\\t";
    } else if (u < 0x20 || u == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", u);
      out += buf;
    } else {
      out += c;
    }
  }
  return out;
}

}  // namespace evowalk
