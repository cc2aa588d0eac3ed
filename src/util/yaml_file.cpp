#include "whereami/util/yaml_file.hpp"

#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <fstream>

namespace whereami::util {

YAML::Node readYamlMapping(const std::string& path, const std::string& kind) {
  {
    std::ifstream probe(path);
    if (!probe) {
      const int err = errno;
      throw YamlFileProblem("cannot open " + kind + " (" + std::strerror(err) + ")");
    }
  }
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) {
    throw YamlFileProblem("not a regular file");
  }
  YAML::Node doc;
  try {
    doc = YAML::LoadFile(path);
  } catch (const YAML::ParserException& e) {
    throw YamlFileProblem("YAML does not parse: line " + std::to_string(e.mark.line + 1) + ": " +
                          e.msg);
  } catch (const YAML::Exception& e) {
    throw YamlFileProblem(std::string("cannot read YAML: ") + e.what());
  }
  if (!doc.IsMap()) throw YamlFileProblem("expected a YAML mapping of " + kind + " fields");
  return doc;
}

}  // namespace whereami::util
