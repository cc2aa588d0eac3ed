// Camera landmarks: world-file landmarks, colour segmentation of the camera image into one
// bearing per post, image encoding conversion and the laser range along a bearing. The
// geometry (why the mean of the edge bearings is the axis bearing) is in the header.
#include "whereami/ekf/landmarks.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

#include "whereami/geometry/pose2.hpp"

namespace whereami::ekf {
namespace {

constexpr uint8_t kNoLandmark = 255;  // label of unclassified pixels; so at most 255 landmarks

struct Hsv {
  double hue_deg = 0.0;  // [0, 360)
  double saturation = 0.0;
  double value = 0.0;
};

Hsv hsvOf(const sim::Colour& c) {
  const double r = c.r, g = c.g, b = c.b;
  const double mx = std::max({r, g, b}), mn = std::min({r, g, b}), d = mx - mn;
  Hsv h;
  h.value = mx;
  h.saturation = mx > 0.0 ? d / mx : 0.0;
  if (d <= 0.0) return h;
  if (mx == r)
    h.hue_deg = 60.0 * (g - b) / d;
  else if (mx == g)
    h.hue_deg = 60.0 * (2.0 + (b - r) / d);
  else
    h.hue_deg = 60.0 * (4.0 + (r - g) / d);
  if (h.hue_deg < 0.0) h.hue_deg += 360.0;
  return h;
}

double hueDistanceDeg(double a, double b) {
  const double d = std::fmod(std::abs(a - b), 360.0);
  return std::min(d, 360.0 - d);
}

std::string degrees(double deg) {
  std::ostringstream s;
  s.precision(3);
  s << deg << " deg";
  return s.str();
}

void requireFinite(double v, bool ok, const char* name, const char* what) {
  if (!std::isfinite(v) || !ok) {
    throw std::invalid_argument(std::string("landmark detector: ") + name + " must be " + what);
  }
}

}  // namespace

void validate(const LandmarkDetectorParams& p) {
  requireFinite(p.hue_tolerance_deg, p.hue_tolerance_deg > 0.0 && p.hue_tolerance_deg < 90.0,
                "hue_tolerance_deg", "in (0, 90) deg");
  requireFinite(p.saturation_min, p.saturation_min > 0.0 && p.saturation_min <= 1.0,
                "saturation_min", "in (0, 1]");
  requireFinite(p.value_min, p.value_min > 0.0 && p.value_min <= 1.0, "value_min", "in (0, 1]");
  if (p.opening_kernel_px < 1 || p.opening_kernel_px % 2 == 0) {
    throw std::invalid_argument(
        "landmark detector: opening_kernel_px must be odd and >= 1 (1: no opening)");
  }
  if (p.min_area_px < 1) {
    throw std::invalid_argument("landmark detector: min_area_px must be >= 1");
  }
  requireFinite(p.min_aspect, p.min_aspect >= 0.0, "min_aspect", ">= 0");
  requireFinite(p.min_fill, p.min_fill >= 0.0 && p.min_fill <= 1.0, "min_fill", "in [0, 1]");
  requireFinite(p.ambiguous_area_ratio, p.ambiguous_area_ratio > 0.0, "ambiguous_area_ratio",
                "> 0 (above 1: never ambiguous)");
  if (p.border_margin_px < 0) {
    throw std::invalid_argument("landmark detector: border_margin_px must be >= 0");
  }
  requireFinite(p.edge_stddev_px, p.edge_stddev_px >= 0.0, "edge_stddev_px", ">= 0");
  requireFinite(p.bearing_stddev_min, p.bearing_stddev_min > 0.0, "bearing_stddev_min",
                "> 0 rad (the EKF needs a positive variance)");
}

std::vector<Landmark> landmarksFromWorld(const sim::World& world,
                                         const LandmarkDetectorParams& params) {
  validate(params);
  std::vector<Landmark> landmarks;
  for (const sim::Solid& s : world.solids) {
    if (!s.landmark) continue;
    if (s.shape != sim::SolidShape::kCylinder) {
      throw std::invalid_argument("landmark '" + s.name +
                                  "' is not a cylinder: the detector's bearing assumes a "
                                  "vertical post");
    }
    const Hsv hsv = hsvOf(s.colour);
    if (hsv.saturation < params.saturation_min || hsv.value < params.value_min) {
      std::ostringstream msg;
      msg << "landmark '" << s.name << "' cannot be told from grey: its colour has saturation "
          << hsv.saturation << " and value " << hsv.value << ", the detector needs at least "
          << params.saturation_min << " (saturation_min) and " << params.value_min
          << " (value_min)";
      throw std::invalid_argument(msg.str());
    }
    Landmark l;
    l.name = s.name;
    l.x = s.pose.translation().x();
    l.y = s.pose.translation().y();
    l.radius = 0.5 * std::abs(s.size.x());
    l.height = std::abs(s.size.z());
    l.colour = s.colour;
    landmarks.push_back(l);
  }

  // Two landmarks whose hue windows overlap would share pixels: neither is identified.
  for (std::size_t i = 0; i < landmarks.size(); ++i) {
    const double hi = hsvOf(landmarks[i].colour).hue_deg;
    for (std::size_t j = i + 1; j < landmarks.size(); ++j) {
      const double hj = hsvOf(landmarks[j].colour).hue_deg;
      const double d = hueDistanceDeg(hi, hj);
      if (d <= 2.0 * params.hue_tolerance_deg) {
        throw std::invalid_argument("landmarks '" + landmarks[i].name + "' (hue " + degrees(hi) +
                                    ") and '" + landmarks[j].name + "' (hue " + degrees(hj) +
                                    ") are too close in hue to tell apart: " + degrees(d) +
                                    " apart, the detector needs more than " +
                                    degrees(2.0 * params.hue_tolerance_deg) +
                                    " (2 hue_tolerance_deg)");
      }
    }
  }

  // Anything else the camera sees whose colour passes a landmark's test is a false detection
  // waiting to happen (shape tests alone cannot be trusted to reject it).
  struct Other {
    std::string name;
    sim::Colour colour;
  };
  std::vector<Other> others{{"the walls", world.wall_colour}};
  for (const sim::Solid& s : world.solids) {
    if (!s.landmark) others.push_back({"solid '" + s.name + "'", s.colour});
  }
  for (const Other& o : others) {
    const Hsv ho = hsvOf(o.colour);
    if (ho.saturation < params.saturation_min || ho.value < params.value_min) continue;
    for (const Landmark& l : landmarks) {
      const double hl = hsvOf(l.colour).hue_deg;
      if (hueDistanceDeg(ho.hue_deg, hl) <= params.hue_tolerance_deg) {
        throw std::invalid_argument(o.name + " (hue " + degrees(ho.hue_deg) +
                                    ") would be detected as landmark '" + l.name + "' (hue " +
                                    degrees(hl) + "): change its colour or the detector's " +
                                    "hue_tolerance_deg / saturation_min");
      }
    }
  }
  return landmarks;
}

double bearingOfColumn(double u, const PinholeIntrinsics& k) {
  return std::atan2(-(u - k.cx), k.fx);
}

double distanceFromWidth(double radius, double angular_width) {
  return radius / std::sin(0.5 * angular_width);
}

std::vector<LandmarkDetection> detectLandmarks(const uint8_t* rgb, int width, int height,
                                               std::size_t step, const PinholeIntrinsics& k,
                                               const std::vector<Landmark>& landmarks,
                                               const LandmarkDetectorParams& params) {
  validate(params);
  if (rgb == nullptr) throw std::invalid_argument("detectLandmarks: image is null");
  if (width <= 0 || height <= 0) {
    throw std::invalid_argument("detectLandmarks: image size must be positive, got " +
                                std::to_string(width) + "x" + std::to_string(height));
  }
  if (step < 3 * static_cast<std::size_t>(width)) {
    throw std::invalid_argument("detectLandmarks: step " + std::to_string(step) +
                                " is less than 3 * width = " + std::to_string(3 * width));
  }
  if (!(k.fx > 0.0) || !(k.fy > 0.0) || !std::isfinite(k.fx) || !std::isfinite(k.fy) ||
      !std::isfinite(k.cx) || !std::isfinite(k.cy)) {
    throw std::invalid_argument("detectLandmarks: intrinsics must be finite with fx, fy > 0");
  }
  if (landmarks.size() >= kNoLandmark) {
    throw std::invalid_argument("detectLandmarks: at most 254 landmarks");
  }
  std::vector<LandmarkDetection> detections;
  if (landmarks.empty()) return detections;

  // Hue code (OpenCV's full-range 8-bit hue, 256 codes per turn) -> nearest landmark within
  // its window. A table keeps the per-pixel work to two compares and a lookup.
  std::array<uint8_t, 256> hue_to_landmark;
  hue_to_landmark.fill(kNoLandmark);
  std::vector<double> landmark_hue(landmarks.size());
  for (std::size_t i = 0; i < landmarks.size(); ++i) {
    landmark_hue[i] = hsvOf(landmarks[i].colour).hue_deg;
  }
  for (int code = 0; code < 256; ++code) {
    const double hue = code * 360.0 / 256.0;
    double best = params.hue_tolerance_deg;
    for (std::size_t i = 0; i < landmarks.size(); ++i) {
      const double d = hueDistanceDeg(hue, landmark_hue[i]);
      if (d <= best) {
        best = d;
        hue_to_landmark[code] = static_cast<uint8_t>(i);
      }
    }
  }
  const int s_min = static_cast<int>(std::ceil(params.saturation_min * 255.0 - 1e-9));
  const int v_min = static_cast<int>(std::ceil(params.value_min * 255.0 - 1e-9));

  const cv::Mat image(height, width, CV_8UC3, const_cast<uint8_t*>(rgb), step);
  cv::Mat hsv;
  cv::cvtColor(image, hsv, cv::COLOR_RGB2HSV_FULL);
  // Label every pixel with its landmark, counting each landmark's pixels and their extent.
  struct Extent {
    int count = 0;
    int u0 = std::numeric_limits<int>::max(), v0 = std::numeric_limits<int>::max();
    int u1 = -1, v1 = -1;  // inclusive
  };
  std::vector<Extent> extent(landmarks.size());
  cv::Mat labels(height, width, CV_8UC1);
  for (int r = 0; r < height; ++r) {
    const uint8_t* in = hsv.ptr<uint8_t>(r);
    uint8_t* out = labels.ptr<uint8_t>(r);
    for (int c = 0; c < width; ++c, in += 3) {
      uint8_t label = kNoLandmark;
      if (in[1] >= s_min && in[2] >= v_min) label = hue_to_landmark[in[0]];
      out[c] = label;
      if (label != kNoLandmark) {
        Extent& e = extent[label];
        ++e.count;
        e.u0 = std::min(e.u0, c);
        e.u1 = std::max(e.u1, c);
        e.v0 = std::min(e.v0, r);
        e.v1 = std::max(e.v1, r);
      }
    }
  }

  const cv::Mat kernel = cv::getStructuringElement(
      cv::MORPH_RECT, cv::Size(params.opening_kernel_px, params.opening_kernel_px));
  cv::Mat mask, components, stats, centroids;
  for (std::size_t i = 0; i < landmarks.size(); ++i) {
    const Extent& e = extent[i];
    if (e.count < params.min_area_px) continue;  // most landmarks are out of view: skip early
    // Work in the landmark's pixels' bounding rectangle, grown by the kernel so that the
    // opening inside it equals the opening of the whole image.
    const int grow = params.opening_kernel_px;
    const int u0 = std::max(0, e.u0 - grow), v0 = std::max(0, e.v0 - grow);
    const cv::Rect roi(u0, v0, std::min(width - 1, e.u1 + grow) - u0 + 1,
                       std::min(height - 1, e.v1 + grow) - v0 + 1);
    cv::compare(labels(roi), cv::Scalar(static_cast<double>(i)), mask, cv::CMP_EQ);
    if (params.opening_kernel_px > 1) cv::morphologyEx(mask, mask, cv::MORPH_OPEN, kernel);
    const int n = cv::connectedComponentsWithStats(mask, components, stats, centroids, 8, CV_32S);
    int best = -1, best_area = 0, second_area = 0;
    for (int c = 1; c < n; ++c) {  // component 0 is the background
      const int area = stats.at<int>(c, cv::CC_STAT_AREA);
      if (area > best_area) {
        second_area = best_area;
        best_area = area;
        best = c;
      } else if (area > second_area) {
        second_area = area;
      }
    }
    if (best < 0 || best_area < params.min_area_px) continue;
    // A rival blob of the same colour: the post is split by something thin in front of it, or
    // something else wears its colour. Either way the largest blob's edges are not its edges.
    if (second_area >= params.min_area_px &&
        second_area >= params.ambiguous_area_ratio * best_area) {
      continue;
    }
    const PixelBox box{
        roi.x + stats.at<int>(best, cv::CC_STAT_LEFT), roi.y + stats.at<int>(best, cv::CC_STAT_TOP),
        stats.at<int>(best, cv::CC_STAT_WIDTH), stats.at<int>(best, cv::CC_STAT_HEIGHT)};
    if (box.x < params.border_margin_px || box.x + box.width > width - params.border_margin_px) {
      continue;  // an edge may lie beyond the image: the silhouette's middle is unknown
    }
    if (box.height < params.min_aspect * box.width) continue;
    if (best_area < params.min_fill * box.width * box.height) continue;

    // The silhouette's edges lie half a pixel outside its outermost pixel centres.
    const double u_left = box.x - 0.5, u_right = box.x + box.width - 0.5;
    const double b_left = bearingOfColumn(u_left, k), b_right = bearingOfColumn(u_right, k);
    // d bearing / du = -fx / (fx^2 + (u - cx)^2) at each edge; the bearing is their mean.
    auto slope = [&](double u) { return k.fx / (k.fx * k.fx + (u - k.cx) * (u - k.cx)); };
    const double sigma_edges =
        0.5 * params.edge_stddev_px * std::hypot(slope(u_left), slope(u_right));

    LandmarkDetection d;
    d.landmark = i;
    d.bearing = 0.5 * (b_left + b_right);
    d.bearing_stddev = std::hypot(sigma_edges, params.bearing_stddev_min);
    d.angular_width = b_left - b_right;
    d.centroid_u = roi.x + centroids.at<double>(best, 0);
    d.centroid_v = roi.y + centroids.at<double>(best, 1);
    d.area = best_area;
    d.box = box;
    detections.push_back(d);
  }
  return detections;
}

bool toRgb8(const std::string& encoding, const uint8_t* data, std::size_t size, int width,
            int height, std::size_t step, std::vector<uint8_t>* rgb, std::string* error) {
  auto fail = [&](const std::string& why) {
    if (error != nullptr) *error = why;
    return false;
  };
  std::size_t channels = 0;
  bool swap_red_blue = false;
  if (encoding == "rgb8") {
    channels = 3;
  } else if (encoding == "bgr8") {
    channels = 3;
    swap_red_blue = true;
  } else if (encoding == "rgba8") {
    channels = 4;
  } else if (encoding == "bgra8") {
    channels = 4;
    swap_red_blue = true;
  } else {
    const bool colourless = encoding.rfind("mono", 0) == 0 || encoding.rfind("bayer_", 0) == 0 ||
                            encoding == "8UC1" || encoding == "16UC1" || encoding == "32FC1";
    return fail("camera image encoding '" + encoding + "' " +
                (colourless ? "has no colour per pixel, and landmarks are found by their colour"
                            : "is not supported") +
                ": publish rgb8 or bgr8 (rgba8 and bgra8 are accepted too)");
  }
  if (rgb == nullptr) return fail("toRgb8: output is null");
  if (width <= 0 || height <= 0) {
    return fail("camera image is empty (" + std::to_string(width) + "x" + std::to_string(height) +
                ")");
  }
  const std::size_t w = static_cast<std::size_t>(width), h = static_cast<std::size_t>(height);
  if (step < w * channels) {
    return fail("camera image step " + std::to_string(step) + " is less than width * " +
                std::to_string(channels) + " = " + std::to_string(w * channels) + " for " +
                encoding);
  }
  if (data == nullptr || size < step * h) {
    return fail("camera image data holds " + std::to_string(data == nullptr ? 0 : size) +
                " bytes, step * height = " + std::to_string(step * h) + " expected");
  }
  rgb->resize(w * h * 3);
  uint8_t* out = rgb->data();
  const std::size_t r = swap_red_blue ? 2 : 0, b = swap_red_blue ? 0 : 2;
  for (std::size_t row = 0; row < h; ++row) {
    const uint8_t* in = data + row * step;
    for (std::size_t col = 0; col < w; ++col, in += channels, out += 3) {
      out[0] = in[r];
      out[1] = in[1];
      out[2] = in[b];
    }
  }
  return true;
}

std::optional<double> rangeAlongBearing(const std::vector<float>& ranges, double angle_min,
                                        double angle_increment, double range_min, double range_max,
                                        double bearing_in_laser, double half_window_rad,
                                        RangeReduction reduction) {
  if (!std::isfinite(angle_increment) || angle_increment == 0.0 || !std::isfinite(angle_min)) {
    throw std::invalid_argument(
        "rangeAlongBearing: angle_min must be finite and angle_increment finite and non-zero");
  }
  if (!std::isfinite(half_window_rad) || half_window_rad < 0.0) {
    throw std::invalid_argument("rangeAlongBearing: half_window_rad must be finite and >= 0");
  }
  if (!std::isfinite(bearing_in_laser)) {
    throw std::invalid_argument("rangeAlongBearing: bearing_in_laser must be finite");
  }
  // A beam computed to lie exactly on the window's edge may miss it by a rounding error.
  const double reach = half_window_rad + 1e-9;
  std::vector<double> valid;
  for (std::size_t i = 0; i < ranges.size(); ++i) {
    const double angle = angle_min + static_cast<double>(i) * angle_increment;
    if (std::abs(geometry::normalizeAngle(angle - bearing_in_laser)) > reach) continue;
    const double r = ranges[i];
    if (std::isfinite(r) && r >= range_min && r < range_max) valid.push_back(r);
  }
  if (valid.empty()) return std::nullopt;
  if (reduction == RangeReduction::kMin) return *std::min_element(valid.begin(), valid.end());
  const std::size_t mid = valid.size() / 2;
  std::nth_element(valid.begin(), valid.begin() + mid, valid.end());
  const double upper = valid[mid];
  if (valid.size() % 2 == 1) return upper;
  const double lower = *std::max_element(valid.begin(), valid.begin() + mid);
  return 0.5 * (lower + upper);
}

}  // namespace whereami::ekf
