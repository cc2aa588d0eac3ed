// Reading a YAML file that must hold a mapping, with one-line reasons when it cannot be read.
// Shared by the map and world loaders, which wrap the reason in their own error types.
#pragma once

#include <yaml-cpp/yaml.h>

#include <stdexcept>
#include <string>

namespace whereami::util {

/// Why a YAML file could not be read; what() is the problem only (the caller names the file).
class YamlFileProblem : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Load `path` and check that it holds a mapping. `kind` names the file in messages
/// ("map file" -> "cannot open map file (No such file or directory)").
/// Throws YamlFileProblem: cannot open, not a regular file, does not parse (with the line),
/// not a mapping.
YAML::Node readYamlMapping(const std::string& path, const std::string& kind);

}  // namespace whereami::util
