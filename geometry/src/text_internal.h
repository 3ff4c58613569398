// Small text helpers shared by the geometry sources (not part of the public API).
#pragma once

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <string>

namespace insp::geometry::internal {

inline std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

/// The lower-case extension of a path, with its dot (".stl"), or "".
inline std::string Extension(const std::string& path) {
  return Lower(std::filesystem::path(path).extension().string());
}

}  // namespace insp::geometry::internal
