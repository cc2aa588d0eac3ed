// The time scale of slow builds: WHEREAMI_TIME_SCALE=s (0 < s <= 1) runs every paced world at
// s times its real_time_factor, so that a build whose nodes are several times slower (the
// sanitizers' build) still sees as much wall time per simulated second as the normal build,
// and the tests' gates in simulated time keep their meaning. The test scripts scale their
// wall-time limits by 1 / s too. Unset or empty: 1.
#pragma once

#include <string>

namespace whereami::util {

constexpr const char* kTimeScaleVariable = "WHEREAMI_TIME_SCALE";

/// The scale written in `text`: a number in (0, 1]; "" is 1. Throws std::invalid_argument
/// naming the variable and what is wrong.
double parseTimeScale(const std::string& text);

/// parseTimeScale of the environment's WHEREAMI_TIME_SCALE (1 when unset).
double timeScaleFromEnvironment();

}  // namespace whereami::util
