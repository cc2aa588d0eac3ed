// map_server format: pixel rules, modes, thresholds, row flip, origin, and every bad input.
// Each case writes a small hand-made image and YAML, and spells out the grid it expects
// (grid rows listed bottom row first, i.e. the image's rows in reverse).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "whereami/map/map_loader.hpp"

namespace fs = std::filesystem;
using whereami::map::loadMap;
using whereami::map::MapError;
using whereami::map::MapMetadata;
using whereami::map::MapMode;
using whereami::map::OccupancyGrid;

namespace {

class MapLoaderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string tmpl = (fs::temp_directory_path() / "whereami_map_test_XXXXXX").string();
    ASSERT_NE(mkdtemp(tmpl.data()), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  std::string writeText(const std::string& name, const std::string& text) const {
    std::ofstream(path(name)) << text;
    return path(name);
  }

  /// Gray image from rows listed top first.
  std::string writeGray(const std::string& name, const std::vector<std::vector<int>>& rows) const {
    cv::Mat m(static_cast<int>(rows.size()), static_cast<int>(rows[0].size()), CV_8UC1);
    for (int r = 0; r < m.rows; ++r)
      for (int c = 0; c < m.cols; ++c) m.at<uint8_t>(r, c) = static_cast<uint8_t>(rows[r][c]);
    EXPECT_TRUE(cv::imwrite(path(name), m));
    return path(name);
  }

  /// One-row colour PNG; pixels given as {R, G, B} or {R, G, B, A}.
  std::string writeColourRow(const std::string& name, const std::vector<std::vector<int>>& px) {
    const int ch = static_cast<int>(px[0].size());
    cv::Mat m(1, static_cast<int>(px.size()), ch == 4 ? CV_8UC4 : CV_8UC3);
    for (int c = 0; c < m.cols; ++c) {
      // OpenCV stores BGR(A).
      uint8_t* p = m.ptr<uint8_t>(0) + c * ch;
      p[0] = static_cast<uint8_t>(px[c][2]);
      p[1] = static_cast<uint8_t>(px[c][1]);
      p[2] = static_cast<uint8_t>(px[c][0]);
      if (ch == 4) p[3] = static_cast<uint8_t>(px[c][3]);
    }
    EXPECT_TRUE(cv::imwrite(path(name), m));
    return path(name);
  }

  std::string writeYaml(const std::string& image, const std::string& extra = "", double occ = 0.65,
                        double free = 0.196, const std::string& negate = "0") {
    std::ostringstream y;
    y << "image: " << image << "\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\n"
      << "occupied_thresh: " << occ << "\nfree_thresh: " << free << "\nnegate: " << negate << "\n"
      << extra;
    return writeText("map.yaml", y.str());
  }

  /// The grid's rows, bottom row first.
  static std::vector<std::vector<int>> rowsOf(const OccupancyGrid& g) {
    std::vector<std::vector<int>> rows(g.height(), std::vector<int>(g.width()));
    for (int y = 0; y < g.height(); ++y)
      for (int x = 0; x < g.width(); ++x) rows[y][x] = g.at(x, y);
    return rows;
  }

  /// Expects loading `yaml` to fail naming `file`, with a problem containing `needle`.
  static void expectError(const std::string& yaml, const std::string& file,
                          const std::string& needle) {
    try {
      loadMap(yaml);
      ADD_FAILURE() << "expected MapError containing '" << needle << "'";
    } catch (const MapError& e) {
      EXPECT_EQ(e.file(), file);
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << "one line: " << e.what();
      EXPECT_EQ(std::string(e.what()).rfind(file, 0), 0u) << "starts with the file: " << e.what();
    }
  }

  fs::path dir_;
};

TEST_F(MapLoaderTest, TrinaryDefaultThresholdsAndRowFlip) {
  // occ = (255 - p) / 255:  0 -> 1.0, 254 -> 0.004, 205 -> 0.19608 (just above 0.196),
  // 255 -> 0, 100 -> 0.608, 50 -> 0.804.
  writeGray("m.pgm", {{0, 254, 205},     // image top row    -> grid row 1
                      {255, 100, 50}});  // image bottom row -> grid row 0
  const OccupancyGrid g = loadMap(writeYaml("m.pgm"));
  ASSERT_EQ(g.width(), 3);
  ASSERT_EQ(g.height(), 2);
  const std::vector<std::vector<int>> expected = {{0, -1, 100},   // grid row 0 (bottom)
                                                  {100, 0, -1}};  // grid row 1 (top)
  EXPECT_EQ(rowsOf(g), expected);
}

TEST_F(MapLoaderTest, ThresholdEdgesAreExclusive) {
  // occupied_thresh 0.6: p = 102 gives occ = 0.6 exactly (not above) -> unknown; 101 -> occupied.
  // free_thresh 0.2:     p = 204 gives occ = 0.2 exactly (not below) -> unknown; 205 -> free.
  writeGray("m.pgm", {{102, 101, 204, 205}});
  const OccupancyGrid g = loadMap(writeYaml("m.pgm", "", 0.6, 0.2));
  const std::vector<std::vector<int>> expected = {{-1, 100, -1, 0}};
  EXPECT_EQ(rowsOf(g), expected);
}

TEST_F(MapLoaderTest, ThresholdsAtTheEndsOfTheUnitRange) {
  // occupied_thresh 1: nothing is above it; free_thresh 0: nothing is below it.
  writeGray("m.pgm", {{0, 128, 255}});
  const OccupancyGrid g = loadMap(writeYaml("m.pgm", "", 1.0, 0.0));
  const std::vector<std::vector<int>> expected = {{-1, -1, -1}};
  EXPECT_EQ(rowsOf(g), expected);
}

TEST_F(MapLoaderTest, NegateSwapsBlackAndWhite) {
  writeGray("m.pgm", {{0, 255, 205, 100}});
  // negated averages: 255, 0, 50, 155 -> occ 0, 1, 0.804, 0.392
  const OccupancyGrid g = loadMap(writeYaml("m.pgm", "", 0.65, 0.196, "1"));
  const std::vector<std::vector<int>> expected = {{0, 100, 100, -1}};
  EXPECT_EQ(rowsOf(g), expected);
  // YAML booleans are accepted too.
  EXPECT_EQ(rowsOf(loadMap(writeYaml("m.pgm", "", 0.65, 0.196, "true"))), expected);
}

TEST_F(MapLoaderTest, ExplicitTrinaryModeEqualsDefault) {
  writeGray("m.pgm", {{0, 128, 255}});
  const std::vector<std::vector<int>> expected = {{100, -1, 0}};
  EXPECT_EQ(rowsOf(loadMap(writeYaml("m.pgm", "mode: trinary\n"))), expected);
}

TEST_F(MapLoaderTest, ScaleModeInterpolatesBetweenThresholds) {
  // thresholds free 0.2, occupied 0.6; value = trunc(1 + 98 * (occ - 0.2) / 0.4)
  // p=150: occ 0.41176 -> 52.88 -> 52;  p=200: occ 0.21569 -> 4.84 -> 4;
  // p=110: occ 0.56863 -> 91.31 -> 91;  p=0 -> 100;  p=255 -> 0.
  writeGray("m.pgm", {{150, 200, 110, 0, 255}});
  const OccupancyGrid g = loadMap(writeYaml("m.pgm", "mode: scale\n", 0.6, 0.2));
  const std::vector<std::vector<int>> expected = {{52, 4, 91, 100, 0}};
  EXPECT_EQ(rowsOf(g), expected);
}

TEST_F(MapLoaderTest, ScaleModeNegatesBeforeScaling) {
  // the pixels of the test above, inverted: 255 - p gives back 150, 200, 110, 0, 255
  writeGray("m.pgm", {{105, 55, 145, 255, 0}});
  const OccupancyGrid g = loadMap(writeYaml("m.pgm", "mode: scale\n", 0.6, 0.2, "1"));
  const std::vector<std::vector<int>> expected = {{52, 4, 91, 100, 0}};
  EXPECT_EQ(rowsOf(g), expected);
}

TEST_F(MapLoaderTest, RawModeNegatesTheValue) {
  // as map_server: value = 255 - p, stored as a signed byte (245 -> -11, 155 -> -101)
  writeGray("m.pgm", {{255, 10, 100, 0}});
  const OccupancyGrid g = loadMap(writeYaml("m.pgm", "mode: raw\n", 0.65, 0.196, "1"));
  const std::vector<std::vector<int>> expected = {{0, -11, -101, -1}};
  EXPECT_EQ(rowsOf(g), expected);
}

TEST_F(MapLoaderTest, ScaleModeTransparentPixelsAreUnknownAndAlphaIsNotAveraged) {
  writeColourRow("m.png", {{150, 150, 150, 0},      // between thresholds, transparent -> -1
                           {0, 0, 0, 0},            // occupied colour wins over alpha -> 100
                           {150, 150, 150, 255},    // opaque: (0.41176 - 0.2)/0.4 -> 52
                           {255, 255, 255, 255}});  // free
  const OccupancyGrid g = loadMap(writeYaml("m.png", "mode: scale\n", 0.6, 0.2));
  const std::vector<std::vector<int>> expected = {{-1, 100, 52, 0}};
  EXPECT_EQ(rowsOf(g), expected);
}

TEST_F(MapLoaderTest, TrinaryModeAveragesAlphaWithColour) {
  // map_server averages alpha in with the colour channels in trinary mode:
  // (255,255,255,0) -> avg 191.25 -> occ 0.25 -> unknown; (0,0,0,255) -> avg 63.75 -> occupied.
  writeColourRow("m.png", {{255, 255, 255, 0}, {0, 0, 0, 255}, {255, 255, 255, 255}});
  const OccupancyGrid g = loadMap(writeYaml("m.png"));
  const std::vector<std::vector<int>> expected = {{-1, 100, 0}};
  EXPECT_EQ(rowsOf(g), expected);
}

TEST_F(MapLoaderTest, ColourPixelsAreAveraged) {
  // (30,60,90) -> 60 -> occ 0.765 -> occupied; (200,220,240) -> 220 -> free;
  // (255,0,100) -> 118.33 -> occ 0.536 -> unknown.
  writeColourRow("m.png", {{30, 60, 90}, {200, 220, 240}, {255, 0, 100}});
  const OccupancyGrid g = loadMap(writeYaml("m.png"));
  const std::vector<std::vector<int>> expected = {{100, 0, -1}};
  EXPECT_EQ(rowsOf(g), expected);
}

TEST_F(MapLoaderTest, ScaleModeRgbTakesBlueAsAlphaLikeMapServer) {
  // map_server reads the last channel as alpha whenever there are several: an RGB pixel
  // between the thresholds with blue == 0 is unknown in scale mode; with blue != 0 it scales.
  // (150,150,0)->avg 100->occ 0.608->between; (100,100,100)->occ 0.608 -> 1+98*0.902 = 89.
  writeColourRow("m.png", {{150, 150, 0}, {100, 100, 100}});
  const OccupancyGrid g = loadMap(writeYaml("m.png", "mode: scale\n", 0.65, 0.196));
  const std::vector<std::vector<int>> expected = {{-1, 89}};
  EXPECT_EQ(rowsOf(g), expected);
}

TEST_F(MapLoaderTest, RawModeCopiesValuesAsSignedBytes) {
  writeGray("m.pgm", {{0, 100, 101, 255}});
  const std::vector<std::vector<int>> expected = {{0, 100, 101, -1}};
  EXPECT_EQ(rowsOf(loadMap(writeYaml("m.pgm", "mode: raw\n"))), expected);
  // negate applies before the copy: 255 - {0, 100, 101, 255}
  const std::vector<std::vector<int>> negated = {{-1, -101, -102, 0}};
  EXPECT_EQ(rowsOf(loadMap(writeYaml("m.pgm", "mode: raw\n", 0.65, 0.196, "1"))), negated);
}

TEST_F(MapLoaderTest, SixteenBitImagesKeepTheHighByte) {
  cv::Mat m(1, 3, CV_16UC1);
  m.at<uint16_t>(0, 0) = 0;
  m.at<uint16_t>(0, 1) = 65535;
  m.at<uint16_t>(0, 2) = 100 * 256 + 255;  // high byte 100 -> occ 0.608 -> unknown
  ASSERT_TRUE(cv::imwrite(path("m.png"), m));
  const std::vector<std::vector<int>> expected = {{100, 0, -1}};
  EXPECT_EQ(rowsOf(loadMap(writeYaml("m.png"))), expected);
}

TEST_F(MapLoaderTest, OriginResolutionAndMetadata) {
  writeGray("m.pgm", {{0, 0}, {255, 255}, {255, 0}});
  writeText("map.yaml",
            "image: m.pgm\nresolution: 0.1\norigin: [-1.5, 2.0, 0.3]\n"
            "occupied_thresh: 0.65\nfree_thresh: 0.196\nnegate: 0\n");
  MapMetadata meta;
  const OccupancyGrid g = loadMap(path("map.yaml"), &meta);
  EXPECT_DOUBLE_EQ(g.resolution(), 0.1);
  EXPECT_DOUBLE_EQ(g.origin().x, -1.5);
  EXPECT_DOUBLE_EQ(g.origin().y, 2.0);
  EXPECT_DOUBLE_EQ(g.origin().yaw, 0.3);
  EXPECT_EQ(meta.image_path, path("m.pgm"));
  EXPECT_EQ(meta.mode, MapMode::kTrinary);
  // Cell (0, 0) is the image's bottom-left pixel (255 -> free); (1, 0) its bottom-right (0).
  EXPECT_EQ(g.at(0, 0), 0);
  EXPECT_EQ(g.at(1, 0), 100);
  EXPECT_EQ(g.at(0, 2), 100);
  // The centre of cell (1, 0) lies 0.15 m along the grid's x axis and 0.05 m along its y axis,
  // both rotated by the origin's yaw.
  double x, y;
  g.cellCentre(1, 0, &x, &y);
  EXPECT_NEAR(x, -1.5 + 0.15 * std::cos(0.3) - 0.05 * std::sin(0.3), 1e-12);
  EXPECT_NEAR(y, 2.0 + 0.15 * std::sin(0.3) + 0.05 * std::cos(0.3), 1e-12);
  int cx = -1, cy = -1;
  ASSERT_TRUE(g.worldToCell(x, y, &cx, &cy));
  EXPECT_EQ(cx, 1);
  EXPECT_EQ(cy, 0);
}

TEST_F(MapLoaderTest, ImagePathsAreRelativeToTheYamlOrAbsolute) {
  fs::create_directories(dir_ / "sub");
  writeGray("sub/m.pgm", {{0}});
  const std::string yaml =
      writeText("sub/map.yaml",
                "image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
                "occupied_thresh: 0.65\nfree_thresh: 0.196\n");
  EXPECT_EQ(loadMap(yaml).at(0, 0), 100);
  writeText("abs.yaml", "image: " + path("sub/m.pgm") +
                            "\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
                            "occupied_thresh: 0.65\nfree_thresh: 0.196\n");
  EXPECT_EQ(loadMap(path("abs.yaml")).at(0, 0), 100);
}

TEST_F(MapLoaderTest, AWorldFileLeadsToItsMap) {
  writeGray("m.pgm", {{0, 255}});
  writeYaml("m.pgm");
  const std::string world = writeText("world.yaml", "map: map.yaml\nsolids: []\n");
  MapMetadata meta;
  const OccupancyGrid g = loadMap(world, &meta);
  EXPECT_EQ(meta.image_path, path("m.pgm"));
  EXPECT_EQ(g.at(0, 0), 100);
}

// ---- bad input: one line naming the file and the problem ----

TEST_F(MapLoaderTest, WorldFilesThatLeadInALoopAreRefused) {
  // naming itself by another spelling, and two files naming each other
  const std::string self = writeText("self.yaml", "map: ./self.yaml\n");
  expectError(self, self, "names itself as its map");
  const std::string a = writeText("a.yaml", "map: b.yaml\n");
  const std::string b = writeText("b.yaml", "map: ./a.yaml\n");
  expectError(a, b, "a loop");
}

TEST(MapError, IsOneLine) {
  const whereami::map::MapError e("f.pgm", "not a readable image: first\nsecond\n");
  EXPECT_STREQ(e.what(), "f.pgm: not a readable image: first second");
}

TEST_F(MapLoaderTest, MissingYaml) {
  expectError(path("nope.yaml"), path("nope.yaml"), "cannot open map file");
}

TEST_F(MapLoaderTest, YamlThatDoesNotParse) {
  const std::string y = writeText("map.yaml", "image: [unclosed\nresolution: 0.05\n");
  expectError(y, y, "YAML does not parse");
}

TEST_F(MapLoaderTest, YamlThatIsNotAMapping) {
  const std::string y = writeText("map.yaml", "just a string\n");
  expectError(y, y, "expected a YAML mapping");
  const std::string empty = writeText("empty.yaml", "");
  expectError(empty, empty, "expected a YAML mapping");
}

TEST_F(MapLoaderTest, EachMissingFieldIsNamed) {
  writeGray("m.pgm", {{0}});
  const std::vector<std::pair<std::string, std::string>> fields = {
      {"image", "m.pgm"}, {"resolution", "0.05"},      {"origin", "[0, 0, 0]"},
      {"negate", "0"},    {"occupied_thresh", "0.65"}, {"free_thresh", "0.196"}};
  for (const auto& skip : fields) {
    std::string text;
    for (const auto& f : fields)
      if (f.first != skip.first) text += f.first + ": " + f.second + "\n";
    const std::string y = writeText("map.yaml", text);
    SCOPED_TRACE(skip.first);
    expectError(y, y, "missing field '" + skip.first + "'");
  }
}

TEST_F(MapLoaderTest, UnknownMode) {
  writeGray("m.pgm", {{0}});
  const std::string y = writeYaml("m.pgm", "mode: fuzzy\n");
  expectError(y, y, "unknown mode 'fuzzy'");
}

TEST_F(MapLoaderTest, NonPositiveOrNonNumericResolution) {
  writeGray("m.pgm", {{0}});
  for (const std::string res : {"0", "-0.05", ".nan"}) {
    const std::string y = writeText("map.yaml", "image: m.pgm\nresolution: " + res +
                                                    "\norigin: [0, 0, 0]\nnegate: 0\n"
                                                    "occupied_thresh: 0.65\nfree_thresh: 0.1\n");
    SCOPED_TRACE(res);
    expectError(y, y, "resolution must be a positive number");
  }
  const std::string y = writeText("map.yaml",
                                  "image: m.pgm\nresolution: fine\norigin: [0, 0, 0]\nnegate: 0\n"
                                  "occupied_thresh: 0.65\nfree_thresh: 0.1\n");
  expectError(y, y, "'resolution' must be a number");
}

TEST_F(MapLoaderTest, ThresholdsOutsideTheUnitRange) {
  writeGray("m.pgm", {{0}});
  std::string y = writeYaml("m.pgm", "", 1.5, 0.196);
  expectError(y, y, "occupied_thresh must lie in [0, 1]");
  y = writeYaml("m.pgm", "", 0.65, -0.1);
  expectError(y, y, "free_thresh must lie in [0, 1]");
}

TEST_F(MapLoaderTest, FreeThresholdNotBelowOccupied) {
  writeGray("m.pgm", {{0}});
  std::string y = writeYaml("m.pgm", "", 0.6, 0.7);
  expectError(y, y, "must be below occupied_thresh");
  y = writeYaml("m.pgm", "", 0.5, 0.5);
  expectError(y, y, "must be below occupied_thresh");
}

TEST_F(MapLoaderTest, MalformedOriginAndNegate) {
  writeGray("m.pgm", {{0}});
  std::string y = writeText("map.yaml",
                            "image: m.pgm\nresolution: 0.05\norigin: [0, 0]\nnegate: 0\n"
                            "occupied_thresh: 0.65\nfree_thresh: 0.196\n");
  expectError(y, y, "'origin' must be a list of three numbers");
  y = writeText("map.yaml",
                "image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: maybe\n"
                "occupied_thresh: 0.65\nfree_thresh: 0.196\n");
  expectError(y, y, "'negate' must be 0, 1, true or false");
}

TEST_F(MapLoaderTest, MissingImageNamesTheImage) {
  const std::string y = writeYaml("absent.pgm");
  expectError(y, path("absent.pgm"), "cannot open image file");
}

TEST_F(MapLoaderTest, FileThatIsNotAnImage) {
  writeText("bogus.pgm", "this is not a picture\n");
  const std::string y = writeYaml("bogus.pgm");
  expectError(y, path("bogus.pgm"), "not a readable image");
}

// ---- shipped maps: every YAML under maps/ loads and has free space ----

TEST(ShippedMaps, EveryShippedMapLoads) {
  int count = 0;
  for (const auto& entry : fs::directory_iterator(fs::path(WHEREAMI_SOURCE_DIR) / "maps")) {
    if (entry.path().extension() != ".yaml") continue;
    SCOPED_TRACE(entry.path().string());
    const OccupancyGrid g = loadMap(entry.path().string());
    EXPECT_DOUBLE_EQ(g.resolution(), 0.05);
    EXPECT_GT(g.count(OccupancyGrid::kFree), g.data().size() / 4);
    EXPECT_GT(g.count(OccupancyGrid::kOccupied), 0u);
    ++count;
  }
  EXPECT_GE(count, 2);
}

TEST(ShippedMaps, OfficeIsAtLeastThirtyByTwentyMetres) {
  const OccupancyGrid g = loadMap(std::string(WHEREAMI_SOURCE_DIR) + "/maps/office.yaml");
  EXPECT_GE(g.width() * g.resolution(), 30.0);
  EXPECT_GE(g.height() * g.resolution(), 20.0);
}

}  // namespace
