// WHEREAMI_TIME_SCALE: the pace of slow builds.
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "whereami/util/time_scale.hpp"

using whereami::util::parseTimeScale;

TEST(TimeScale, UnsetOrEmptyIsOne) { EXPECT_EQ(parseTimeScale(""), 1.0); }

TEST(TimeScale, AScaleInRangeIsTaken) {
  EXPECT_DOUBLE_EQ(parseTimeScale("0.4"), 0.4);
  EXPECT_DOUBLE_EQ(parseTimeScale("1"), 1.0);
}

TEST(TimeScale, BadValuesNameTheVariable) {
  for (const std::string text : {"0", "-0.5", "1.5", "nan", "inf", "fast", "0.5x", " "}) {
    try {
      parseTimeScale(text);
      ADD_FAILURE() << "'" << text << "' was taken";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("WHEREAMI_TIME_SCALE"), std::string::npos) << e.what();
    }
  }
}
