// Loading maps in ROS map_server's format: a YAML file naming an image (PGM, PNG, ...)
// and how its pixels become occupancy values.
//
// The pixel rules are map_server's (ROS 1 map_server, image_loader.cpp), reproduced exactly:
//  * the pixel's channels are averaged (in trinary mode, or for images without alpha, the
//    alpha channel takes part in the average; otherwise it is left out);
//  * `negate` flips the average: avg = 255 - avg;
//  * raw:      value = (uint8) avg, stored as the grid's int8 (so 255 reads back as -1);
//  * otherwise occ = (255 - avg) / 255 and
//      occ > occupied_thresh            -> 100
//      occ < free_thresh                -> 0
//      trinary, or alpha == 0           -> -1 (unknown)
//      scale                            -> 1 + 98 * (occ - free) / (occupied - free), truncated;
//  * image row 0 is the top of the picture, grid row 0 the bottom (cell (0, 0) is the image's
//    bottom-left pixel).
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "whereami/geometry/pose2.hpp"
#include "whereami/map/occupancy_grid.hpp"

namespace whereami::map {

/// A map that could not be loaded. what() is one line: "<file>: <problem>".
class MapError : public std::runtime_error {
 public:
  MapError(const std::string& file, const std::string& problem)
      : std::runtime_error(file + ": " + oneLine(problem)),
        file_(file),
        problem_(oneLine(problem)) {}
  const std::string& file() const { return file_; }
  const std::string& problem() const { return problem_; }

 private:
  // Error text is printed as one line: a library's multi-line message (OpenCV's) is folded.
  static std::string oneLine(std::string s) {
    while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
    for (char& c : s) {
      if (c == '\n' || c == '\r') c = ' ';
    }
    return s;
  }
  std::string file_;
  std::string problem_;
};

enum class MapMode { kTrinary, kScale, kRaw };

/// "trinary" | "scale" | "raw"; throws std::invalid_argument otherwise.
MapMode parseMapMode(const std::string& text);
const char* toString(MapMode mode);

/// What a map_server YAML says.
struct MapMetadata {
  std::string image_path;         ///< resolved: relative paths are taken from the YAML's folder
  double resolution = 0.05;       ///< m / cell, > 0
  geometry::Pose2 origin;         ///< pose of cell (0, 0)'s outer corner in the map frame
  bool negate = false;            ///< true: white is occupied
  double occupied_thresh = 0.65;  ///< occupancy probability above which a cell is occupied
  double free_thresh = 0.196;     ///< occupancy probability below which a cell is free
  MapMode mode = MapMode::kTrinary;
};

/// 8-bit pixels, row-major, top row first; `channels` 1..4 interleaved, with the last one
/// alpha when `has_alpha`.
struct Image8 {
  int width = 0;
  int height = 0;
  int channels = 1;
  bool has_alpha = false;
  std::vector<uint8_t> pixels;  ///< width * height * channels bytes
};

/// Read and validate a map_server YAML. Throws MapError naming `yaml_path`.
MapMetadata readMapYaml(const std::string& yaml_path);

/// Check the values of `meta` (resolution, thresholds, finite origin).
/// Throws MapError naming `source`.
void validate(const MapMetadata& meta, const std::string& source);

/// Apply map_server's pixel rules to `image`.
OccupancyGrid gridFromImage(const Image8& image, const MapMetadata& meta);

/// Read an image file (anything OpenCV reads: PGM, PNG, BMP, JPEG...; 16-bit images are scaled
/// to 8 bits). Throws MapError naming `path` when it is missing or not an image.
Image8 readImage(const std::string& path);

/// readMapYaml + readImage + gridFromImage.
OccupancyGrid loadMap(const std::string& yaml_path, MapMetadata* meta_out = nullptr);

}  // namespace whereami::map
