#include <gtest/gtest.h>

#include <cmath>

#include "whereami/ros/conversions.hpp"

using whereami::geometry::Pose2;
using whereami::map::OccupancyGrid;
namespace conv = whereami::ros_conv;

TEST(Conversions, PoseRoundTrip) {
  for (double yaw : {0.0, 0.7, -2.9, M_PI}) {
    const Pose2 back = conv::fromPoseMsg(conv::toPoseMsg(Pose2{1.5, -0.25, yaw}));
    EXPECT_DOUBLE_EQ(back.x, 1.5);
    EXPECT_DOUBLE_EQ(back.y, -0.25);
    EXPECT_NEAR(std::remainder(back.yaw - yaw, 2 * M_PI), 0.0, 1e-12);
  }
}

TEST(Conversions, TransformRoundTripDropsHeight) {
  const geometry_msgs::Transform t = conv::toTransformMsg(Pose2{-3.0, 0.5, -2.5});
  EXPECT_DOUBLE_EQ(t.translation.z, 0.0);
  EXPECT_NEAR(t.rotation.z * t.rotation.z + t.rotation.w * t.rotation.w, 1.0, 1e-12);
  geometry_msgs::Transform raised = t;
  raised.translation.z = 0.7;
  const Pose2 back = conv::fromTransformMsg(raised);
  EXPECT_DOUBLE_EQ(back.x, -3.0);
  EXPECT_DOUBLE_EQ(back.y, 0.5);
  EXPECT_NEAR(back.yaw, -2.5, 1e-12);
}

TEST(Conversions, CovarianceGoesToTheXYYawEntries) {
  Eigen::Matrix3d c;
  c << 1, 2, 3, 2, 4, 5, 3, 5, 6;
  const auto m = conv::toCovarianceMsg(c);
  EXPECT_EQ(m[0], 1);
  EXPECT_EQ(m[1], 2);
  EXPECT_EQ(m[5], 3);   // x-yaw
  EXPECT_EQ(m[7], 4);   // y-y
  EXPECT_EQ(m[30], 3);  // yaw-x
  EXPECT_EQ(m[35], 6);  // yaw-yaw
  EXPECT_EQ(m[14], 0);  // z-z untouched
  EXPECT_EQ(conv::fromCovarianceMsg(m), c);
}

TEST(Conversions, OccupancyGridRoundTrip) {
  OccupancyGrid g(3, 2, 0.05, Pose2{-1.0, 2.0, 0.0}, OccupancyGrid::kFree);
  g.at(2, 1) = OccupancyGrid::kOccupied;
  g.at(0, 1) = OccupancyGrid::kUnknown;
  const auto msg = conv::toOccupancyGridMsg(g, "map", ros::Time(12, 5));
  EXPECT_EQ(msg.header.frame_id, "map");
  EXPECT_EQ(msg.info.width, 3u);
  EXPECT_EQ(msg.info.height, 2u);
  EXPECT_FLOAT_EQ(msg.info.resolution, 0.05f);
  EXPECT_EQ(msg.data[5], 100);
  EXPECT_EQ(msg.data[3], -1);
  const OccupancyGrid back = conv::fromOccupancyGridMsg(msg);
  EXPECT_EQ(back.data(), g.data());
  EXPECT_DOUBLE_EQ(back.origin().x, -1.0);
}

TEST(Conversions, MismatchedGridMessageIsRejected) {
  nav_msgs::OccupancyGrid msg;
  msg.info.width = 3;
  msg.info.height = 3;
  msg.data.assign(4, 0);
  EXPECT_THROW(conv::fromOccupancyGridMsg(msg), std::invalid_argument);
}

TEST(Conversions, AGridMessageClaimingHugeSizesIsRejectedBeforeAllocating) {
  // Seen writing fuzz_occupancy_grid: 65535 x 65535 cells claimed, 12 carried, took 4 GB before
  // the sizes were compared; and a width above INT_MAX wrapped negative.
  nav_msgs::OccupancyGrid msg;
  msg.info.width = 65535;
  msg.info.height = 65535;
  msg.info.resolution = 0.05f;
  msg.data.assign(12, 0);
  try {
    conv::fromOccupancyGridMsg(msg);
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("65535 x 65535"), std::string::npos) << e.what();
  }
  msg.info.width = 0x80000001u;
  msg.info.height = 0;
  msg.data.clear();
  EXPECT_THROW(conv::fromOccupancyGridMsg(msg), std::invalid_argument);
}
