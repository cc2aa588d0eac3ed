// libFuzzer: a parameter file (the input, YAML as rosparam loads it) through the EKF's and the
// navigation node's parameter tables, as the nodes read them: each name the table knows set from
// the file when its type fits (as ros::NodeHandle::getParam would), then the checks. The result
// must be a validated set, or std::invalid_argument naming the parameter; nothing else.
#include <yaml-cpp/yaml.h>

#include <map>
#include <string>
#include <type_traits>
#include <variant>

#include "whereami/ekf/ekf_params.hpp"
#include "whereami/nav/nav_params.hpp"

namespace {

void flatten(const YAML::Node& node, const std::string& prefix,
             std::map<std::string, YAML::Node>* out, int depth = 0) {
  if (depth > 8 || !node.IsMap()) return;
  for (const auto& kv : node) {
    if (!kv.first.IsScalar()) continue;
    const std::string key = prefix + kv.first.Scalar();
    if (kv.second.IsMap()) {
      flatten(kv.second, key + "/", out, depth + 1);
    } else {
      (*out)[key] = kv.second;
    }
  }
}

// getParam's rules: a double takes an int or a double, an int only an int, a size_t a
// non-negative int, a bool a bool, a string a string.
template <typename T>
bool setFrom(const YAML::Node& v, T* field) {
  if (!v.IsScalar()) return false;
  try {
    if constexpr (std::is_same_v<T, std::size_t>) {
      const int i = v.as<int>();
      if (i < 0) return false;
      *field = static_cast<std::size_t>(i);
    } else {
      *field = v.as<T>();
    }
    return true;
  } catch (const YAML::Exception&) {
    return false;
  }
}

template <typename Table>
void applyValues(const Table& table, const std::map<std::string, YAML::Node>& values) {
  for (const auto& ref : table) {
    const auto it = values.find(ref.name);
    if (it == values.end()) continue;
    std::visit([&](auto* field) { setFrom(it->second, field); }, ref.field);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::map<std::string, YAML::Node> values;
  try {
    flatten(YAML::Load(std::string(reinterpret_cast<const char*>(data), size)), "", &values);
  } catch (const YAML::Exception&) {
    return 0;  // rosparam refuses the file before a node sees it
  }
  {
    whereami::ekf::EkfNodeParams p;
    applyValues(whereami::ekf::paramTable(&p), values);
    try {
      whereami::ekf::validate(p);
    } catch (const std::invalid_argument&) {
    }
  }
  {
    whereami::nav::NavNodeParams p = whereami::nav::defaultNavParams();
    applyValues(whereami::nav::paramTable(&p), values);
    try {
      whereami::nav::shareSettings(&p);
      whereami::nav::validate(p);
    } catch (const std::invalid_argument&) {
    }
  }
  return 0;
}
