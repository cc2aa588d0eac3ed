// Reading a node's parameter table (a vector of {name, pointer-to-field} with the field a
// std::variant of pointers, as ekf::paramTable and nav::paramTable) from the parameter server,
// and naming the private parameters the table does not know (most likely typos).
#pragma once

#include <ros/ros.h>

#include <set>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

namespace whereami::ros_conv {

namespace detail {
inline bool readOne(const ros::NodeHandle& nh, const std::string& name, double* v) {
  return nh.getParam(name, *v);  // (an integer is read as a real too)
}
inline bool readOne(const ros::NodeHandle& nh, const std::string& name, int* v) {
  return nh.getParam(name, *v);
}
inline bool readOne(const ros::NodeHandle& nh, const std::string& name, bool* v) {
  return nh.getParam(name, *v);
}
inline bool readOne(const ros::NodeHandle& nh, const std::string& name, std::string* v) {
  return nh.getParam(name, *v);
}
inline bool readOne(const ros::NodeHandle& nh, const std::string& name, std::size_t* v) {
  int i = 0;
  if (!nh.getParam(name, i) || i < 0) return false;
  *v = static_cast<std::size_t>(i);
  return true;
}
}  // namespace detail

/// Read every parameter of `table` that is set under `nh` (with `prefix` before each name);
/// throws std::invalid_argument naming a parameter of the wrong type (or a negative count).
template <typename Ref>
void readParamTable(const ros::NodeHandle& nh, const std::vector<Ref>& table,
                    const std::string& prefix = "") {
  for (const Ref& ref : table) {
    const std::string name = prefix + ref.name;
    if (!nh.hasParam(name)) continue;
    const bool ok =
        std::visit([&](auto* field) { return detail::readOne(nh, name, field); }, ref.field);
    if (!ok) throw std::invalid_argument(name + " has the wrong type (or is negative)");
  }
}

/// The parameters under `nh`'s namespace that `table` does not name (fully resolved names),
/// leaving out those starting with any of `other_prefixes` (read by another table).
template <typename Ref>
std::vector<std::string> unknownParams(const ros::NodeHandle& nh, const std::vector<Ref>& table,
                                       const std::vector<std::string>& other_prefixes = {}) {
  std::set<std::string> known;
  for (const auto& ref : table) known.insert(nh.resolveName(ref.name));
  std::vector<std::string> names, unknown;
  ros::param::getParamNames(names);
  const std::string ns = nh.getNamespace() + "/";
  for (const auto& n : names) {
    if (n.rfind(ns, 0) != 0 || known.count(n)) continue;
    bool other = false;
    for (const auto& p : other_prefixes) other = other || n.rfind(ns + p, 0) == 0;
    if (!other) unknown.push_back(n);
  }
  return unknown;
}

}  // namespace whereami::ros_conv
