// World files and map extrusion.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "whereami/map/map_loader.hpp"
#include "whereami/sim/world.hpp"

namespace fs = std::filesystem;
using whereami::geometry::Pose2;
using whereami::map::OccupancyGrid;
using namespace whereami::sim;

TEST(Extrusion, BoxesCoverExactlyTheOccupiedCells) {
  OccupancyGrid g(7, 5, 0.1, Pose2{-0.3, 0.2, 0.0}, OccupancyGrid::kFree);
  // An L of occupied cells plus a lone cell and an unknown cell (not solid).
  for (int x = 0; x < 7; ++x) g.at(x, 0) = 100;
  for (int y = 0; y < 5; ++y) g.at(0, y) = 100;
  g.at(4, 3) = 100;
  g.at(5, 3) = -1;
  const auto boxes = extrudeOccupied(g, 1.5, Colour{});
  EXPECT_LE(boxes.size(), 3u);
  // Every cell centre is inside some box iff it is occupied.
  for (int y = 0; y < 5; ++y) {
    for (int x = 0; x < 7; ++x) {
      double wx, wy;
      g.cellCentre(x, y, &wx, &wy);
      int inside = 0;
      for (const auto& b : boxes) {
        const Eigen::Vector3d local = b.pose.inverse() * Eigen::Vector3d(wx, wy, 0.75);
        if ((local.array().abs() <= b.size.array() / 2 + 1e-9).all()) ++inside;
      }
      EXPECT_EQ(inside, g.at(x, y) == 100 ? 1 : 0) << x << "," << y;
    }
  }
  for (const auto& b : boxes) {
    EXPECT_DOUBLE_EQ(b.size.z(), 1.5);
    EXPECT_DOUBLE_EQ(b.pose.translation().z(), 0.75);
  }
}

TEST(Extrusion, ShippedArenaMergesIntoFewBoxes) {
  const auto grid = whereami::map::loadMap(std::string(WHEREAMI_SOURCE_DIR) + "/maps/arena.yaml");
  const auto boxes = extrudeOccupied(grid, 1.0, Colour{});
  EXPECT_LT(boxes.size(), 200u);
  EXPECT_GT(boxes.size(), 8u);
}

class WorldFile : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string tmpl = (fs::temp_directory_path() / "whereami_world_XXXXXX").string();
    ASSERT_NE(mkdtemp(tmpl.data()), nullptr);
    dir_ = tmpl;
    std::ofstream(dir_ / "m.pgm", std::ios::binary) << "P5\n2 2\n255\n"
                                                    << std::string("\0\xfe\xfe\xfe", 4);
    std::ofstream(dir_ / "m.yaml") << "image: m.pgm\nresolution: 0.5\norigin: [0, 0, 0]\n"
                                      "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& text) {
    std::ofstream(dir_ / "w.yaml") << text;
    return (dir_ / "w.yaml").string();
  }
  void expectError(const std::string& text, const std::string& needle) {
    const std::string path = write(text);
    try {
      loadWorld(path);
      ADD_FAILURE() << "expected error containing '" << needle << "'";
    } catch (const std::exception& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
    }
  }
  fs::path dir_;
};

TEST_F(WorldFile, FullWorld) {
  const World w = loadWorld(
      write("map: m.yaml\nwall_height: 0.8\nspawn: [0.5, 0.25, 1.0]\nsolids:\n"
            "  - name: crate\n    box: [0.4, 0.2, 0.3]\n    at: [1.0, 2.0, 0.5]\n"
            "    colour: [1, 0, 0]\n"
            "  - name: post\n    cylinder: [0.1, 1.2]\n    at: [3, 4]\n    landmark: true\n"));
  EXPECT_DOUBLE_EQ(w.wall_height, 0.8);
  EXPECT_DOUBLE_EQ(w.spawn.yaw, 1.0);
  ASSERT_EQ(w.solids.size(), 2u);
  EXPECT_EQ(w.solids[0].name, "crate");
  EXPECT_DOUBLE_EQ(w.solids[0].pose.translation().z(), 0.15);  // standing on the floor
  EXPECT_FLOAT_EQ(w.solids[0].colour.r, 1.0f);
  EXPECT_EQ(w.solids[1].shape, SolidShape::kCylinder);
  EXPECT_DOUBLE_EQ(w.solids[1].size.x(), 0.2);
  EXPECT_TRUE(w.solids[1].landmark);
  EXPECT_EQ(w.map.width(), 2);
  const Scene scene = buildScene(w);
  EXPECT_EQ(scene.solids.size(), 3u);  // one wall cell + two solids
}

TEST_F(WorldFile, PlainMapServerYamlIsAWorld) {
  const World w = loadWorld((dir_ / "m.yaml").string());
  EXPECT_TRUE(w.solids.empty());
  EXPECT_EQ(buildScene(w).solids.size(), 1u);
}

TEST_F(WorldFile, BadInput) {
  expectError("solids: []\n", "missing field 'map'");
  expectError("map: nope.yaml\n", "nope.yaml");
  expectError("map: m.yaml\nsolids:\n  - name: a\n    at: [0, 0]\n", "exactly one of 'box' or");
  expectError("map: m.yaml\nsolids:\n  - box: [1, 1]\n    at: [0, 0]\n", "list of 3 numbers");
  expectError("map: m.yaml\nsolids:\n  - box: [1, 1, 1]\n", "needs 'at");
  expectError("map: m.yaml\nsolids:\n  - box: [1, -1, 1]\n    at: [0, 0]\n", "positive size");
  expectError("map: m.yaml\nwall_colour: [2, 0, 0]\n", "in [0, 1]");
  expectError("map: m.yaml\nspawn: [1]\n", "'spawn' must be a list of 2 to 3 numbers");
  expectError("map: [unclosed\n", "YAML does not parse");
  const std::string missing = (dir_ / "absent.yaml").string();
  try {
    loadWorld(missing);
    ADD_FAILURE();
  } catch (const WorldError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot open world file"), std::string::npos);
  }
}

TEST(ShippedWorlds, EveryWorldLoads) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(fs::path(WHEREAMI_SOURCE_DIR) / "worlds")) {
    if (e.path().extension() != ".yaml") continue;
    SCOPED_TRACE(e.path().string());
    const World w = loadWorld(e.path().string());
    EXPECT_FALSE(buildScene(w).solids.empty());
    ++n;
  }
  EXPECT_GE(n, 1);
}

TEST_F(WorldFile, PeopleAndConditions) {
  const World w = loadWorld(write(
      "map: m.yaml\nlaser: {dropout_probability: 0.02, spurious_probability: 0.01}\n"
      "odometry: {slip_burst_rate: 0.1, slip_burst_gain: 0.5}\nsolids:\n"
      "  - {name: walker, cylinder: [0.25, 1.7], path: [[1, 1], [3, 1], [3, 2]], speed: 1.2}\n"));
  ASSERT_EQ(w.solids.size(), 1u);
  const Solid& p = w.solids[0];
  ASSERT_EQ(p.path.size(), 3u);
  EXPECT_DOUBLE_EQ(p.speed, 1.2);
  EXPECT_DOUBLE_EQ(p.pose.translation().x(), 1.0) << "starts at the first waypoint";
  EXPECT_DOUBLE_EQ(p.pose.translation().z(), 0.85);
  EXPECT_DOUBLE_EQ(*w.conditions.laser_dropout_probability, 0.02);
  EXPECT_DOUBLE_EQ(*w.conditions.laser_spurious_probability, 0.01);
  EXPECT_FALSE(w.conditions.laser_no_return_probability.has_value());
  EXPECT_DOUBLE_EQ(*w.conditions.slip_burst_rate, 0.1);
  EXPECT_DOUBLE_EQ(*w.conditions.slip_burst_gain, 0.5);
  EXPECT_FALSE(w.conditions.slip_stddev.has_value());
  // Along the closed loop (perimeter 2 + 1 + sqrt 5): start, corner, back on the first leg.
  EXPECT_TRUE(pointOnLoop(p.path, 0.0).isApprox(Eigen::Vector2d(1, 1)));
  EXPECT_TRUE(pointOnLoop(p.path, 2.5).isApprox(Eigen::Vector2d(3, 1.5)));
  EXPECT_TRUE(pointOnLoop(p.path, 3.0 + std::sqrt(5.0) + 0.5).isApprox(Eigen::Vector2d(1.5, 1)));
}

TEST_F(WorldFile, BadPeopleAndConditions) {
  expectError("map: m.yaml\nsolids:\n  - {cylinder: [0.2, 1], path: [[0, 0]], speed: 1}\n",
              "at least two [x, y] waypoints");
  expectError("map: m.yaml\nsolids:\n  - {cylinder: [0.2, 1], path: [[0, 0], [1, 0]]}\n",
              "no 'speed'");
  expectError("map: m.yaml\nsolids:\n  - {cylinder: [0.2, 1], path: [[0, 0], [1, 0]], speed: 9}\n",
              "speed must be in (0, 5]");
  expectError("map: m.yaml\nsolids:\n  - {cylinder: [0.2, 1], at: [0, 0], speed: 1}\n",
              "a 'speed' but no 'path'");
  expectError(
      "map: m.yaml\nsolids:\n  - {cylinder: [0.2, 1], at: [0, 0], path: [[0, 0], [1, 0]], "
      "speed: 1}\n",
      "both 'at' and 'path'");
  expectError("map: m.yaml\nlaser: {dropout_probability: 1.5}\n",
              "laser.dropout_probability must be in [0, 1]");
  expectError("map: m.yaml\nlaser: {drop: 0.1}\n", "unknown field 'laser.drop'");
  expectError("map: m.yaml\nodometry: [1, 2]\n", "'odometry' must be a mapping");
  expectError("map: m.yaml\nodometry: {slip_burst_duration: 0}\n",
              "odometry.slip_burst_duration must be in");
}
