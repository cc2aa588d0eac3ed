// map_server's YAML + image map format. The pixel rules follow ROS 1 map_server
// (image_loader.cpp, Noetic) bit for bit; see map_loader.hpp for the rules themselves.
#include "whereami/map/map_loader.hpp"

#include <sys/stat.h>
#include <yaml-cpp/yaml.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <vector>

#include "whereami/util/path.hpp"
#include "whereami/util/yaml_file.hpp"

namespace whereami::map {
namespace {

bool isRegularFile(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

const YAML::Node requireField(const YAML::Node& doc, const char* key, const std::string& file) {
  const YAML::Node node = doc[key];
  if (!node || node.IsNull()) throw MapError(file, std::string("missing field '") + key + "'");
  return node;
}

double readNumber(const YAML::Node& node, const std::string& what, const std::string& file) {
  if (!node.IsScalar()) throw MapError(file, "'" + what + "' must be a number");
  try {
    return node.as<double>();
  } catch (const YAML::Exception&) {
    throw MapError(file, "'" + what + "' must be a number, not '" + node.Scalar() + "'");
  }
}

bool readFlag(const YAML::Node& node, const std::string& file) {
  // map_server reads `negate` as an int; YAML booleans are accepted too.
  if (node.IsScalar()) {
    const std::string& s = node.Scalar();
    if (s == "0") return false;
    if (s == "1") return true;
    bool b;
    if (YAML::convert<bool>::decode(node, b)) return b;
  }
  throw MapError(file, "'negate' must be 0, 1, true or false");
}

}  // namespace

MapMode parseMapMode(const std::string& text) {
  if (text == "trinary") return MapMode::kTrinary;
  if (text == "scale") return MapMode::kScale;
  if (text == "raw") return MapMode::kRaw;
  throw std::invalid_argument("unknown mode '" + text + "' (expected trinary, scale or raw)");
}

const char* toString(MapMode mode) {
  switch (mode) {
    case MapMode::kTrinary:
      return "trinary";
    case MapMode::kScale:
      return "scale";
    case MapMode::kRaw:
      return "raw";
  }
  return "?";
}

void validate(const MapMetadata& meta, const std::string& source) {
  if (!std::isfinite(meta.resolution) || meta.resolution <= 0.0) {
    std::ostringstream msg;
    msg << "resolution must be a positive number of metres per cell, got " << meta.resolution;
    throw MapError(source, msg.str());
  }
  const auto in_unit_range = [](double v) { return v >= 0.0 && v <= 1.0; };
  if (!in_unit_range(meta.occupied_thresh)) {
    std::ostringstream msg;
    msg << "occupied_thresh must lie in [0, 1], got " << meta.occupied_thresh;
    throw MapError(source, msg.str());
  }
  if (!in_unit_range(meta.free_thresh)) {
    std::ostringstream msg;
    msg << "free_thresh must lie in [0, 1], got " << meta.free_thresh;
    throw MapError(source, msg.str());
  }
  if (meta.free_thresh >= meta.occupied_thresh) {
    std::ostringstream msg;
    msg << "free_thresh (" << meta.free_thresh << ") must be below occupied_thresh ("
        << meta.occupied_thresh << ")";
    throw MapError(source, msg.str());
  }
  if (!std::isfinite(meta.origin.x) || !std::isfinite(meta.origin.y) ||
      !std::isfinite(meta.origin.yaw)) {
    throw MapError(source, "origin must be three finite numbers [x, y, yaw]");
  }
}

namespace {

// The canonical form of a path, for telling whether two names are one file.
std::string canonical(const std::string& path) {
  std::error_code ec;
  const std::filesystem::path p = std::filesystem::weakly_canonical(path, ec);
  return ec ? path : p.string();
}

// readMapYaml, following world files to their map; `chain` holds the files read so far.
MapMetadata readMapYamlFollowing(const std::string& yaml_path, std::vector<std::string>* chain) {
  chain->push_back(canonical(yaml_path));
  YAML::Node doc;
  try {
    doc = util::readYamlMapping(yaml_path, "map file");
  } catch (const util::YamlFileProblem& e) {
    throw MapError(yaml_path, e.what());
  }
  // A whereami world file names its map: follow it, so one file serves world and map nodes.
  if (!doc["image"] && doc["map"] && doc["map"].IsScalar()) {
    const std::string map_path = util::resolveNextTo(yaml_path, doc["map"].Scalar());
    const std::string next = canonical(map_path);
    for (const std::string& seen : *chain) {
      if (seen == next) {
        throw MapError(yaml_path, next == chain->back()
                                      ? std::string("world file names itself as its map")
                                      : "its 'map' leads back to " + map_path + " (a loop)");
      }
    }
    return readMapYamlFollowing(map_path, chain);
  }

  MapMetadata meta;
  const YAML::Node image = requireField(doc, "image", yaml_path);
  if (!image.IsScalar() || image.Scalar().empty()) {
    throw MapError(yaml_path, "'image' must be a file name");
  }
  meta.image_path = util::resolveNextTo(yaml_path, image.Scalar());

  meta.resolution = readNumber(requireField(doc, "resolution", yaml_path), "resolution", yaml_path);

  const YAML::Node origin = requireField(doc, "origin", yaml_path);
  if (!origin.IsSequence() || origin.size() != 3) {
    throw MapError(yaml_path, "'origin' must be a list of three numbers [x, y, yaw]");
  }
  meta.origin.x = readNumber(origin[0], "origin[0]", yaml_path);
  meta.origin.y = readNumber(origin[1], "origin[1]", yaml_path);
  meta.origin.yaw = readNumber(origin[2], "origin[2]", yaml_path);

  meta.negate = readFlag(requireField(doc, "negate", yaml_path), yaml_path);
  meta.occupied_thresh =
      readNumber(requireField(doc, "occupied_thresh", yaml_path), "occupied_thresh", yaml_path);
  meta.free_thresh =
      readNumber(requireField(doc, "free_thresh", yaml_path), "free_thresh", yaml_path);

  if (const YAML::Node mode = doc["mode"]; mode && !mode.IsNull()) {
    if (!mode.IsScalar()) throw MapError(yaml_path, "'mode' must be trinary, scale or raw");
    try {
      meta.mode = parseMapMode(mode.Scalar());
    } catch (const std::invalid_argument& e) {
      throw MapError(yaml_path, e.what());
    }
  }

  validate(meta, yaml_path);
  return meta;
}

}  // namespace

MapMetadata readMapYaml(const std::string& yaml_path) {
  std::vector<std::string> chain;
  return readMapYamlFollowing(yaml_path, &chain);
}

OccupancyGrid gridFromImage(const Image8& image, const MapMetadata& meta) {
  const int n = image.channels;
  if (n < 1 || n > 4 || image.width < 0 || image.height < 0 ||
      image.pixels.size() != static_cast<std::size_t>(image.width) * image.height * n) {
    throw std::invalid_argument("gridFromImage: pixel buffer does not match its size");
  }
  OccupancyGrid grid(image.width, image.height, meta.resolution, meta.origin,
                     OccupancyGrid::kUnknown);
  // map_server: in trinary mode, or with no alpha channel, every channel is averaged.
  const int avg_channels = (meta.mode == MapMode::kTrinary || !image.has_alpha) ? n : n - 1;
  const double occ_range = meta.occupied_thresh - meta.free_thresh;

  for (int row = 0; row < image.height; ++row) {
    const uint8_t* px = image.pixels.data() + static_cast<std::size_t>(row) * image.width * n;
    const int cy = image.height - row - 1;  // image top row -> grid's last row
    for (int cx = 0; cx < image.width; ++cx, px += n) {
      int sum = 0;
      for (int k = 0; k < avg_channels; ++k) sum += px[k];
      double avg = sum / static_cast<double>(avg_channels);
      // map_server takes the last channel as alpha whenever there is more than one channel,
      // even for RGB images without alpha.
      const int alpha = n == 1 ? 1 : px[n - 1];
      if (meta.negate) avg = 255.0 - avg;

      int8_t value;
      if (meta.mode == MapMode::kRaw) {
        value = static_cast<int8_t>(static_cast<uint8_t>(avg));
      } else {
        const double occ = (255.0 - avg) / 255.0;
        if (occ > meta.occupied_thresh) {
          value = OccupancyGrid::kOccupied;
        } else if (occ < meta.free_thresh) {
          value = OccupancyGrid::kFree;
        } else if (meta.mode == MapMode::kTrinary || alpha < 1) {
          value = OccupancyGrid::kUnknown;
        } else {
          const double ratio = (occ - meta.free_thresh) / occ_range;
          value = static_cast<int8_t>(static_cast<uint8_t>(1.0 + 98.0 * ratio));
        }
      }
      grid.at(cx, cy) = value;
    }
  }
  return grid;
}

Image8 readImage(const std::string& path) {
  if (!isRegularFile(path)) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) {
      throw MapError(path, std::string("cannot open image file (") + std::strerror(errno) + ")");
    }
    throw MapError(path, "image is not a regular file");
  }
  cv::Mat mat;
  try {
    mat = cv::imread(path, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    throw MapError(path, std::string("not a readable image: ") + e.what());
  }
  if (mat.empty()) throw MapError(path, "not a readable image (unknown format or corrupt file)");

  if (mat.depth() == CV_16U) {
    // Keep the high byte, as libpng's strip_16 (used by map_server's SDL_image) does.
    cv::Mat high(mat.size(), CV_MAKETYPE(CV_8U, mat.channels()));
    const std::size_t n = mat.total() * static_cast<std::size_t>(mat.channels());
    const cv::Mat src = mat.isContinuous() ? mat : mat.clone();
    const uint16_t* in = src.ptr<uint16_t>();
    uint8_t* out = high.ptr<uint8_t>();
    for (std::size_t i = 0; i < n; ++i) out[i] = static_cast<uint8_t>(in[i] >> 8);
    mat = high;
  } else if (mat.depth() != CV_8U) {
    throw MapError(path, "unsupported pixel depth (expected 8- or 16-bit integer pixels)");
  }

  Image8 out;
  out.width = mat.cols;
  out.height = mat.rows;
  // Present channels in SDL's order (gray, RGB, RGBA), as map_server saw them.
  switch (mat.channels()) {
    case 1:
      out.channels = 1;
      break;
    case 2: {  // gray + alpha: SDL expands it to RGBA
      cv::Mat planes[2];
      cv::split(mat, planes);
      cv::Mat rgba;
      cv::merge(std::vector<cv::Mat>{planes[0], planes[0], planes[0], planes[1]}, rgba);
      mat = rgba;
      out.channels = 4;
      out.has_alpha = true;
      break;
    }
    case 3:
      cv::cvtColor(mat, mat, cv::COLOR_BGR2RGB);
      out.channels = 3;
      break;
    case 4:
      cv::cvtColor(mat, mat, cv::COLOR_BGRA2RGBA);
      out.channels = 4;
      out.has_alpha = true;
      break;
    default:
      throw MapError(path, "unsupported number of channels: " + std::to_string(mat.channels()));
  }
  if (out.width <= 0 || out.height <= 0) throw MapError(path, "image has no pixels");
  if (!mat.isContinuous()) mat = mat.clone();
  out.pixels.assign(mat.data, mat.data + mat.total() * mat.elemSize());
  return out;
}

OccupancyGrid loadMap(const std::string& yaml_path, MapMetadata* meta_out) {
  const MapMetadata meta = readMapYaml(yaml_path);
  const Image8 image = readImage(meta.image_path);
  if (meta_out) *meta_out = meta;
  return gridFromImage(image, meta);
}

}  // namespace whereami::map
