#include "whereami/util/time_scale.hpp"

#include <cmath>
#include <cstdlib>
#include <stdexcept>

namespace whereami::util {

double parseTimeScale(const std::string& text) {
  if (text.empty()) return 1.0;
  const auto bad = [&](const char* why) {
    return std::invalid_argument(std::string(kTimeScaleVariable) + "='" + text + "' " + why);
  };
  std::size_t used = 0;
  double scale = 0.0;
  try {
    scale = std::stod(text, &used);
  } catch (const std::exception&) {
    throw bad("is not a number");
  }
  if (used != text.size()) throw bad("is not a number");
  if (!(scale > 0.0 && scale <= 1.0)) throw bad("must be in (0, 1]");
  return scale;
}

double timeScaleFromEnvironment() {
  const char* text = std::getenv(kTimeScaleVariable);
  return parseTimeScale(text ? text : "");
}

}  // namespace whereami::util
