// File-path helpers shared by the loaders: paths inside a file are relative to that file.
#pragma once

#include <string>

namespace whereami::util {

/// The folder holding `path` ("." for a bare file name, "/" for a file in the root).
inline std::string directoryOf(const std::string& path) {
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

/// `path` as written inside `file`: absolute paths stay, relative ones are taken from
/// the folder holding `file`.
inline std::string resolveNextTo(const std::string& file, const std::string& path) {
  if (path.empty() || path[0] == '/') return path;
  return directoryOf(file) + "/" + path;
}

}  // namespace whereami::util
