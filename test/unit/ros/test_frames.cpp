// The tf helpers the nodes share (whereami/ros/frames.hpp), on a tf2_ros::Buffer filled by hand:
// no roscore, no network.
#include <gtest/gtest.h>
#include <ros/time.h>
#include <tf2_ros/buffer.h>

#include <string>
#include <vector>

#include "whereami/ros/conversions.hpp"
#include "whereami/ros/frames.hpp"

using whereami::geometry::Pose2;
namespace conv = whereami::ros_conv;
using Step = conv::TimeJumpDetector::Step;

namespace {

// The throttled warnings read ros::Time::now().
class RosTime : public ::testing::Environment {
 public:
  void SetUp() override { ros::Time::init(); }
};
const auto* const kRosTime = ::testing::AddGlobalTestEnvironment(new RosTime);

void put(tf2_ros::Buffer* tf, const std::string& parent, const std::string& child,
         const Pose2& child_in_parent, double stamp, bool is_static = false) {
  geometry_msgs::TransformStamped t;
  t.header.stamp = ros::Time(stamp);
  t.header.frame_id = parent;
  t.child_frame_id = child;
  t.transform = conv::toTransformMsg(child_in_parent);
  ASSERT_TRUE(tf->setTransform(t, "test", is_static));
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

}  // namespace

TEST(MountCache, LooksUpOnceUntilCleared) {
  tf2_ros::Buffer tf;
  put(&tf, "base_link", "laser", Pose2{0.2, 0.0, 0.0}, 10.0);
  std::vector<std::string> fresh;
  conv::MountCache mounts(
      tf, "test",
      [&](const std::string& frame, const geometry_msgs::Transform&) { fresh.push_back(frame); });
  geometry_msgs::Transform m;
  ASSERT_TRUE(mounts.lookup("base_link", "laser", ros::Time(10.0), "scan", &m));
  EXPECT_DOUBLE_EQ(m.translation.x, 0.2);
  EXPECT_EQ(mounts.size(), 1u);

  // tf says something else later (and then forgets it all): the cache still answers.
  put(&tf, "base_link", "laser", Pose2{0.5, 0.0, 0.0}, 11.0);
  ASSERT_TRUE(mounts.lookup("base_link", "laser", ros::Time(11.0), "scan", &m));
  EXPECT_DOUBLE_EQ(m.translation.x, 0.2);
  EXPECT_EQ(fresh, std::vector<std::string>{"laser"});

  mounts.clear();
  EXPECT_EQ(mounts.size(), 0u);
  ASSERT_TRUE(mounts.lookup("base_link", "laser", ros::Time(11.0), "scan", &m));
  EXPECT_DOUBLE_EQ(m.translation.x, 0.5);
  EXPECT_EQ(fresh.size(), 2u);

  tf.clear();
  EXPECT_TRUE(mounts.lookup("base_link", "laser", ros::Time(11.0), "scan", &m));
  mounts.clear();
  EXPECT_FALSE(mounts.lookup("base_link", "laser", ros::Time(11.0), "scan", &m));
  EXPECT_EQ(mounts.size(), 0u);
}

TEST(MountCache, KeysOnTheBaseFrameToo) {
  tf2_ros::Buffer tf;
  put(&tf, "base_link", "laser", Pose2{0.2, 0.0, 0.0}, 0.0, true);
  put(&tf, "base_footprint", "base_link", Pose2{0.0, 0.1, 0.0}, 0.0, true);
  conv::MountCache mounts(tf, "test");
  geometry_msgs::Transform m;
  ASSERT_TRUE(mounts.lookup("base_link", "laser", ros::Time(5.0), "scan", &m));
  ASSERT_TRUE(mounts.lookup("base_footprint", "laser", ros::Time(5.0), "scan", &m));
  EXPECT_DOUBLE_EQ(m.translation.y, 0.1);
  EXPECT_EQ(mounts.size(), 2u);
}

TEST(LookupPose2, FindsThePoseOfTheSourceInTheTarget) {
  tf2_ros::Buffer tf;
  put(&tf, "odom", "base_link", Pose2{1.0, 2.0, 0.5}, 10.0);
  put(&tf, "odom", "base_link", Pose2{2.0, 2.0, 0.5}, 11.0);
  Pose2 p;
  std::string error;
  ASSERT_TRUE(conv::lookupPose2(tf, "odom", "base_link", ros::Time(10.5), &p, &error)) << error;
  EXPECT_NEAR(p.x, 1.5, 1e-9);
  EXPECT_NEAR(p.y, 2.0, 1e-9);
  EXPECT_NEAR(p.yaw, 0.5, 1e-9);
  ASSERT_TRUE(conv::lookupPose2(tf, "odom", "base_link", ros::Time(0), &p, &error)) << error;
  EXPECT_NEAR(p.x, 2.0, 1e-9);  // zero: the latest
}

TEST(LookupPose2, AMissingFrameFailsNamingTheFrames) {
  tf2_ros::Buffer tf;
  put(&tf, "map", "odom", Pose2{}, 10.0);
  Pose2 p;
  std::string error;
  EXPECT_FALSE(conv::lookupPose2(tf, "odom", "base_link", ros::Time(10.0), &p, &error));
  EXPECT_TRUE(contains(error, "odom <- base_link")) << error;
  EXPECT_TRUE(contains(error, "10.000 s")) << error;
  error.clear();
  EXPECT_FALSE(conv::lookupLatestPose2(tf, "map", "base_link", ros::Time(10.0), ros::Duration(1.0),
                                       &p, &error));
  EXPECT_TRUE(contains(error, "map <- base_link")) << error;
}

TEST(LookupPose2, AnOutOfRangeStampFails) {
  tf2_ros::Buffer tf;
  put(&tf, "odom", "base_link", Pose2{}, 10.0);
  put(&tf, "odom", "base_link", Pose2{}, 11.0);
  Pose2 p;
  std::string error;
  EXPECT_FALSE(conv::lookupPose2(tf, "odom", "base_link", ros::Time(12.0), &p, &error));
  EXPECT_TRUE(contains(error, "odom <- base_link at 12.000 s")) << error;
}

TEST(LookupLatestPose2, AStaleTransformFailsSayingHowOld) {
  tf2_ros::Buffer tf;
  for (double t : {9.9, 10.2}) put(&tf, "map", "odom", Pose2{1.0, 0.0, 0.0}, t);  // post-dated
  for (double t : {9.8, 10.0}) put(&tf, "odom", "base_link", Pose2{0.5, 0.0, 0.0}, t);
  Pose2 p;
  std::string error;
  // The chain's latest common time is the odometry's, 10.0 s.
  ASSERT_TRUE(conv::lookupLatestPose2(tf, "map", "base_link", ros::Time(10.4), ros::Duration(0.5),
                                      &p, &error))
      << error;
  EXPECT_NEAR(p.x, 1.5, 1e-9);
  EXPECT_FALSE(conv::lookupLatestPose2(tf, "map", "base_link", ros::Time(12.5), ros::Duration(0.5),
                                       &p, &error));
  EXPECT_TRUE(contains(error, "map <- base_link")) << error;
  EXPECT_TRUE(contains(error, "2.500 s old")) << error;
  // Stamped ahead of now (post-dated) is not stale.
  EXPECT_TRUE(
      conv::lookupLatestPose2(tf, "map", "odom", ros::Time(10.0), ros::Duration(0.1), &p, &error))
      << error;
}

TEST(LookupLatestPose2, StaticTransformsAreNeverStale) {
  tf2_ros::Buffer tf;
  put(&tf, "base_link", "laser", Pose2{0.2, 0.0, 0.0}, 0.0, true);
  Pose2 p;
  std::string error;
  EXPECT_TRUE(conv::lookupLatestPose2(tf, "base_link", "laser", ros::Time(1000.0),
                                      ros::Duration(0.5), &p, &error))
      << error;
  EXPECT_NEAR(p.x, 0.2, 1e-9);
}

TEST(BaseInOdomAt, FindsTheOdometryAtTheStampOrFails) {
  tf2_ros::Buffer tf;
  put(&tf, "odom", "base_link", Pose2{1.0, 0.0, 0.0}, 10.0);
  put(&tf, "odom", "base_link", Pose2{2.0, 0.0, 0.0}, 11.0);
  Pose2 p;
  ASSERT_TRUE(conv::baseInOdomAt(tf, "odom", "base_link", ros::Time(10.25), "test", "scan", &p));
  EXPECT_NEAR(p.x, 1.25, 1e-9);
  EXPECT_FALSE(conv::baseInOdomAt(tf, "odom", "base_link", ros::Time(9.0), "test", "scan", &p));
  EXPECT_FALSE(conv::baseInOdomAt(tf, "odom", "base", ros::Time(10.0), "test", "scan", &p));
}

TEST(TimeJumpDetector, ForwardBehindAndJumpedBack) {
  conv::TimeJumpDetector time;
  EXPECT_TRUE(time.latest().isZero());
  EXPECT_EQ(time.observe(ros::Time(20.0)), Step::kForward);  // the first
  EXPECT_EQ(time.observe(ros::Time(20.1)), Step::kForward);
  EXPECT_EQ(time.observe(ros::Time(20.1)), Step::kForward);  // the same stamp again
  EXPECT_EQ(time.latest(), ros::Time(20.1));

  // Slightly behind (a late message): not a jump, and the latest stays.
  EXPECT_EQ(time.observe(ros::Time(19.6)), Step::kBehind);
  EXPECT_EQ(time.observe(ros::Time(19.1)), Step::kBehind);  // exactly 1 s: not more
  EXPECT_EQ(time.latest(), ros::Time(20.1));
  EXPECT_EQ(time.observe(ros::Time(20.2)), Step::kForward);

  // More than a second back: a world reset.
  EXPECT_EQ(time.observe(ros::Time(3.0)), Step::kJumpedBack);
  EXPECT_EQ(time.jumpedFrom(), ros::Time(20.2));
  EXPECT_EQ(time.latest(), ros::Time(3.0));
  EXPECT_EQ(time.observe(ros::Time(2.5)), Step::kBehind);
  EXPECT_EQ(time.observe(ros::Time(3.1)), Step::kForward);
  EXPECT_EQ(time.latest(), ros::Time(3.1));
}

TEST(TimeJumpDetector, TheThresholdIsAParameter) {
  conv::TimeJumpDetector time(ros::Duration(0.2));
  time.observe(ros::Time(5.0));
  EXPECT_EQ(time.observe(ros::Time(4.9)), Step::kBehind);
  EXPECT_EQ(time.observe(ros::Time(4.7)), Step::kJumpedBack);
}

TEST(MapOdomBroadcaster, SendsEstimateTimesInverseOdometryPostDated) {
  std::vector<geometry_msgs::TransformStamped> sent;
  conv::MapOdomBroadcaster map_odom(
      [&](const geometry_msgs::TransformStamped& t) { sent.push_back(t); });
  const ros::Duration tolerance(0.1);
  EXPECT_FALSE(map_odom.due(ros::Time(10.0), tolerance));  // nothing to send yet
  EXPECT_FALSE(map_odom.send(ros::Time(10.0), tolerance, "map", "odom"));

  const Pose2 base_in_map{1.0, 2.0, M_PI / 2}, base_in_odom{0.5, 0.25, 0.3};
  map_odom.update(base_in_map, base_in_odom);
  ASSERT_TRUE(map_odom.haveTransform());
  const Pose2 back = map_odom.odomInMap().compose(base_in_odom);
  EXPECT_NEAR(back.x, base_in_map.x, 1e-12);
  EXPECT_NEAR(back.y, base_in_map.y, 1e-12);
  EXPECT_NEAR(back.yaw, base_in_map.yaw, 1e-12);

  ASSERT_TRUE(map_odom.send(ros::Time(10.0), tolerance, "map", "odom"));
  ASSERT_EQ(sent.size(), 1u);
  EXPECT_EQ(sent[0].header.stamp, ros::Time(10.1));
  EXPECT_EQ(sent[0].header.frame_id, "map");
  EXPECT_EQ(sent[0].child_frame_id, "odom");
  const Pose2 odom_in_map = conv::fromTransformMsg(sent[0].transform);
  EXPECT_NEAR(odom_in_map.x, map_odom.odomInMap().x, 1e-12);
  EXPECT_NEAR(odom_in_map.yaw, map_odom.odomInMap().yaw, 1e-12);
}

TEST(MapOdomBroadcaster, NeverSendsTheSameOrAnOlderStampTwice) {
  std::vector<ros::Time> sent;
  conv::MapOdomBroadcaster map_odom(
      [&](const geometry_msgs::TransformStamped& t) { sent.push_back(t.header.stamp); });
  const ros::Duration tolerance(0.1);
  map_odom.update(Pose2{}, Pose2{});
  EXPECT_TRUE(map_odom.send(ros::Time(10.0), tolerance, "map", "odom"));
  EXPECT_FALSE(map_odom.due(ros::Time(10.0), tolerance));  // the same stamp
  EXPECT_FALSE(map_odom.send(ros::Time(10.0), tolerance, "map", "odom"));
  EXPECT_FALSE(map_odom.send(ros::Time(9.95), tolerance, "map", "odom"));  // older
  EXPECT_FALSE(map_odom.send(ros::Time(10.0), ros::Duration(0.0), "map", "odom"));
  EXPECT_TRUE(map_odom.due(ros::Time(10.01), tolerance));
  EXPECT_TRUE(map_odom.send(ros::Time(10.01), tolerance, "map", "odom"));
  EXPECT_EQ(sent, (std::vector<ros::Time>{ros::Time(10.1), ros::Time(10.11)}));

  // A new initial pose: nothing until the next estimate, and the last stamp still holds.
  map_odom.invalidate();
  EXPECT_FALSE(map_odom.send(ros::Time(11.0), tolerance, "map", "odom"));
  map_odom.update(Pose2{}, Pose2{});
  EXPECT_FALSE(map_odom.send(ros::Time(10.0), tolerance, "map", "odom"));
  EXPECT_TRUE(map_odom.send(ros::Time(11.0), tolerance, "map", "odom"));

  // Time jumped back: forgotten, the earlier stamps go out again after the next estimate.
  map_odom.reset();
  EXPECT_FALSE(map_odom.haveTransform());
  EXPECT_FALSE(map_odom.send(ros::Time(2.0), tolerance, "map", "odom"));
  map_odom.update(Pose2{}, Pose2{});
  EXPECT_TRUE(map_odom.send(ros::Time(2.0), tolerance, "map", "odom"));
  EXPECT_EQ(sent.size(), 4u);
}
