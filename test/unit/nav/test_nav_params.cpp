// The navigation node's parameter table against the shipped config/nav.yaml (same names, the
// built-in defaults, nothing extra), and its checks.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <map>
#include <set>

#include "whereami/nav/nav_params.hpp"

namespace nav = whereami::nav;

namespace {

void flatten(const YAML::Node& node, const std::string& prefix,
             std::map<std::string, YAML::Node>* out) {
  for (const auto& kv : node) {
    const std::string key = prefix + kv.first.as<std::string>();
    if (kv.second.IsMap()) {
      flatten(kv.second, key + "/", out);
    } else {
      (*out)[key] = kv.second;
    }
  }
}

}  // namespace

TEST(NavParams, ShippedConfigEqualsTheDefaults) {
  const YAML::Node y = YAML::LoadFile(std::string(WHEREAMI_SOURCE_DIR) + "/config/nav.yaml");
  std::map<std::string, YAML::Node> flat;
  flatten(y, "", &flat);
  nav::NavNodeParams defaults = nav::defaultNavParams();
  std::set<std::string> names;
  for (const auto& ref : nav::paramTable(&defaults)) {
    names.insert(ref.name);
    ASSERT_TRUE(flat.count(ref.name)) << ref.name << " is not in config/nav.yaml";
    const YAML::Node& v = flat[ref.name];
    if (auto* d = std::get_if<double*>(&ref.field)) {
      EXPECT_DOUBLE_EQ(v.as<double>(), **d) << ref.name;
    } else if (auto* i = std::get_if<int*>(&ref.field)) {
      EXPECT_EQ(v.as<int>(), **i) << ref.name;
    } else if (auto* b = std::get_if<bool*>(&ref.field)) {
      EXPECT_EQ(v.as<bool>(), **b) << ref.name;
    } else if (auto* s = std::get_if<std::string*>(&ref.field)) {
      EXPECT_EQ(v.as<std::string>(), **s) << ref.name;
    }
  }
  for (const auto& kv : flat) {
    EXPECT_TRUE(names.count(kv.first)) << kv.first << " in config/nav.yaml is not a parameter";
  }
}

TEST(NavParams, Table3ValuesAreTheDefaults) {
  const nav::NavNodeParams p = nav::defaultNavParams();
  EXPECT_EQ(p.supervisor.controller_frequency, 10.0);
  for (const auto* c : {&p.global_costmap, &p.local_costmap}) {
    EXPECT_EQ(c->update_frequency, 20.0);
    EXPECT_EQ(c->publish_frequency, 20.0);
    EXPECT_EQ(c->transform_tolerance, 0.2);
    EXPECT_EQ(c->inflation.inflation_radius, 0.3);
    EXPECT_EQ(c->obstacles.obstacle_range, 8.0);
    EXPECT_EQ(c->obstacles.raytrace_range, 10.0);
  }
  EXPECT_GT(p.supervisor.oscillation_timeout, 0.0) << "progress checks are on by default";
  EXPECT_NO_THROW(nav::validate(p));
}

TEST(NavParams, BadValuesNameTheParameter) {
  auto expectBad = [](auto change, const std::string& name) {
    nav::NavNodeParams p = nav::defaultNavParams();
    change(p);
    nav::shareSettings(&p);
    try {
      nav::validate(p);
      ADD_FAILURE() << "accepted a bad " << name;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  };
  expectBad([](nav::NavNodeParams& p) { p.planner = "navfn"; }, "planner");
  expectBad([](nav::NavNodeParams& p) { p.controller = "teb"; }, "controller");
  expectBad([](nav::NavNodeParams& p) { p.supervisor.controller_frequency = 0; },
            "controller_frequency");
  expectBad([](nav::NavNodeParams& p) { p.local_costmap.width = -1; }, "local_costmap/width");
  expectBad([](nav::NavNodeParams& p) { p.global_costmap.obstacles.raytrace_range = 0; },
            "global_costmap/raytrace_range");
  expectBad([](nav::NavNodeParams& p) { p.dwa.limits.max_vel_x = 0; }, "max_vel_x");
}
