// URDF -> RobotModel for both shipped robots, and the errors for unusable URDFs.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <sstream>

#include "whereami/sim/robot_model.hpp"

using whereami::sim::parseRobotModel;
using whereami::sim::RobotModel;
using whereami::sim::RobotModelError;

namespace {

std::string readFile(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::string urdf(const std::string& robot) {
  return readFile(std::string(WHEREAMI_SOURCE_DIR) + "/urdf/" + robot + ".urdf");
}

void expectError(const std::string& xml, const std::string& needle) {
  try {
    parseRobotModel(xml, "robot.urdf");
    ADD_FAILURE() << "expected an error containing '" << needle << "'";
  } catch (const RobotModelError& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind("robot.urdf: ", 0), 0u) << what;
    EXPECT_NE(what.find(needle), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  }
}

}  // namespace

TEST(RobotModel, BenchmarkHasThePapersDimensions) {
  const RobotModel r = parseRobotModel(urdf("benchmark"), "benchmark.urdf");
  EXPECT_EQ(r.name, "benchmark");
  EXPECT_DOUBLE_EQ(r.wheel_radius, 0.1);                 // Table 1
  EXPECT_NEAR(r.wheel_separation, 0.26, 1e-9);           // 0.2 chassis + gaps + wheel width
  EXPECT_NEAR(r.axle_centre_in_base.norm(), 0.0, 1e-9);  // base_footprint under the axle
  // Wheels at the chassis centre: the chassis box is centred on the axle.
  bool found_chassis = false;
  for (const auto& part : r.collision) {
    if (part.link == "chassis_link" && part.type == whereami::sim::CollisionPart::Type::kBox &&
        std::abs(part.size.x() - 0.4) < 1e-9) {
      found_chassis = true;
      EXPECT_NEAR(part.pose_in_base.translation().x(), 0.0, 1e-9);
      EXPECT_NEAR(part.size.y(), 0.2, 1e-9);
      EXPECT_NEAR(part.size.z(), 0.1, 1e-9);
      EXPECT_NEAR(part.pose_in_base.translation().z(), 0.1, 1e-9);  // axle height = radius
    }
  }
  EXPECT_TRUE(found_chassis);
  // Laser on top towards the camera (front).
  EXPECT_GT(r.laser_in_base.translation().x(), 0.1);
  EXPECT_NEAR(r.laser_in_base.translation().z(), 0.17, 1e-9);
  EXPECT_GT(r.mass, 5.0);
  EXPECT_GT(r.yaw_inertia, 0.0);
}

TEST(RobotModel, AlternativeHasRearWheelsAndAHigherLaser) {
  const RobotModel alt = parseRobotModel(urdf("alternative"), "alternative.urdf");
  const RobotModel bench = parseRobotModel(urdf("benchmark"), "benchmark.urdf");
  EXPECT_DOUBLE_EQ(alt.wheel_radius, 0.1);  // Table 2
  // Wheels at the rear: the chassis centre lies 0.15 m ahead of the axle.
  bool chassis_ahead = false;
  for (const auto& part : alt.collision)
    if (part.link == "chassis_link" && std::abs(part.size.x() - 0.4) < 1e-9)
      chassis_ahead = std::abs(part.pose_in_base.translation().x() - 0.15) < 1e-9;
  EXPECT_TRUE(chassis_ahead);
  EXPECT_GT(alt.laser_in_base.translation().z(), bench.laser_in_base.translation().z() + 0.1);
}

TEST(RobotModel, CameraOpticalFrameLooksForward) {
  const RobotModel r = parseRobotModel(urdf("benchmark"), "benchmark.urdf");
  // Optical z axis (viewing direction) = robot's +x; optical x (image right) = robot's -y.
  const Eigen::Vector3d z = r.camera_in_base.rotation() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d x = r.camera_in_base.rotation() * Eigen::Vector3d::UnitX();
  EXPECT_NEAR(z.x(), 1.0, 1e-9);
  EXPECT_NEAR(x.y(), -1.0, 1e-9);
  EXPECT_GT(r.camera_in_base.translation().x(), 0.2);
}

TEST(RobotModel, BadInput) {
  expectError("", "empty robot description");
  expectError("<robot name='x'><link name='a'>", "URDF does not parse");
  const std::string good = urdf("benchmark");
  std::string no_wheel = good;
  no_wheel.replace(no_wheel.find("left_wheel_joint"), 16, "left_whee1_joint");
  expectError(no_wheel, "no joint named 'left_wheel_joint'");
  std::string no_laser = good;
  for (std::size_t at; (at = no_laser.find("laser_link")) != std::string::npos;)
    no_laser.replace(at, 10, "lidar_link");
  expectError(no_laser, "no link named 'laser_link'");
}

TEST(RobotModel, TwoRootLinksAreRefused) {
  // Found by fuzz_urdf (as a leak inside urdfdom, which it leaves half built when it refuses:
  // scripts/sanitizers/lsan.supp): the camera's optical frame cut loose from its joint makes a
  // second root. Under the sanitizers this test also proves nothing of ours leaks with it.
  std::string two_roots = urdf("benchmark");
  const std::size_t joint = two_roots.find("<joint name=\"camera_optical_joint\"");
  ASSERT_NE(joint, std::string::npos);
  const std::size_t end = two_roots.find("</joint>", joint);
  two_roots.erase(joint, end + 8 - joint);
  expectError(two_roots, "URDF does not parse");
}

TEST(RobotModel, APercentSignOutsideCommentsIsRefusedBeforeUrdfdomSeesIt) {
  // Found by fuzz_urdf: a joint named "camera_joi%nt" crashed urdfdom 3.0, which hands its
  // error messages (quoting the names) to console_bridge as printf formats.
  std::string bad = urdf("benchmark");
  const std::size_t at = bad.find("camera_joint");
  ASSERT_NE(at, std::string::npos);
  bad.replace(at, 12, "camera_joi%nt");
  const int line = 1 + static_cast<int>(std::count(bad.begin(), bad.begin() + at, '\n'));
  expectError(bad, "a '%' at line " + std::to_string(line));
  // In a comment it is harmless, and kept.
  std::string commented = urdf("benchmark");
  commented.insert(commented.find("<robot"), "<!-- 100% of the robot -->\n");
  EXPECT_NO_THROW(parseRobotModel(commented, "robot.urdf"));
}

TEST(RobotModel, TextThatIsNotUtf8IsRefusedBeforeTinyXmlReadsPastIt) {
  // Found by fuzz_urdf: a 4-byte UTF-8 lead byte (0xF4) two bytes before the end made TinyXML
  // 2.6 read past the text (ASan: heap-buffer-overflow in TiXmlBase::ReadName).
  std::string bad = urdf("benchmark");
  const std::size_t end = bad.rfind("</robot>");
  ASSERT_NE(end, std::string::npos);
  bad.erase(end);
  bad += "robo\xf4 \n";
  const int lines = 1 + static_cast<int>(std::count(bad.begin(), bad.end() - 3, '\n'));
  expectError(bad, "not valid UTF-8 at line " + std::to_string(lines));
  expectError("<robot name='r\xc3'/>", "not valid UTF-8 at line 1");  // cut short
  expectError("<robot name='\xc0\xaf'/>", "not valid UTF-8");         // overlong
  // Well-formed UTF-8 (a name in Greek, in a comment) is fine.
  std::string greek = urdf("benchmark");
  greek.insert(greek.find("<robot"), "<!-- \xce\xb1\xce\xb2 -->\n");
  EXPECT_NO_THROW(parseRobotModel(greek, "robot.urdf"));
}
