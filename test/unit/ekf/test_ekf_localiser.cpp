// The EKF localiser as a whole on the arena map: odometry with noise, scans ray-cast from the
// true pose, landmark detections from the true geometry. And the shipped config/ekf.yaml
// against the node's parameter table.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <random>
#include <set>
#include <string>

#include "whereami/ekf/ekf_localiser.hpp"
#include "whereami/ekf/ekf_params.hpp"
#include "whereami/map/map_loader.hpp"
#include "whereami/mcl/likelihood_map.hpp"
#include "whereami/sim/world.hpp"

namespace {

using whereami::geometry::normalizeAngle;
using whereami::geometry::Pose2;
namespace ekf = whereami::ekf;
namespace mcl = whereami::mcl;

const std::string kSource = WHEREAMI_SOURCE_DIR;

/// The arena, its ray caster, and a robot driving a rounded rectangle through its open middle
/// with noisy wheel odometry (seeded).
struct Arena {
  whereami::map::OccupancyGrid grid = whereami::map::loadMap(kSource + "/maps/arena.yaml");
  mcl::LikelihoodMap field{grid};
  Pose2 laser_in_base{0.1, 0.0, 0.0};
  Pose2 camera_in_base{0.2, 0.0, 0.0};
  std::mt19937_64 rng{7};

  std::vector<float> scanAt(const Pose2& base_in_map, int beams = 360) {
    const Pose2 laser = base_in_map.compose(laser_in_base);
    std::normal_distribution<double> noise(0.0, 0.01);
    std::vector<float> r(beams);
    for (int i = 0; i < beams; ++i) {
      const double a = -M_PI + 2.0 * M_PI * i / beams;
      const double range = field.castRay(laser.x, laser.y, laser.yaw + a, 12.0);
      r[i] = range >= 12.0 ? INFINITY : static_cast<float>(range + noise(rng));
    }
    return r;
  }
  ekf::LaserRanges laser(const std::vector<float>& ranges, int beams = 360) const {
    ekf::LaserRanges l;
    l.ranges = &ranges;
    l.angle_min = -M_PI;
    l.angle_increment = 2.0 * M_PI / beams;
    l.range_min = 0.05;
    l.range_max = 12.0;
    l.laser_in_base = laser_in_base;
    return l;
  }
  std::vector<Eigen::Vector2d> points(const std::vector<float>& ranges) const {
    const auto l = laser(ranges);
    return ekf::scanToPoints(ranges, l.angle_min, l.angle_increment, l.range_min, l.range_max,
                             laser_in_base);
  }
};

/// A step of the drive: forward `v` m, turning `w` rad.
Pose2 step(double v, double w) { return {v * std::cos(w / 2), v * std::sin(w / 2), w}; }

/// Odometry that slips: each increment scaled and turned a little (seeded).
struct NoisyOdometry {
  Pose2 pose;
  double yaw_bias = 0.0;  ///< rad added to every step's turn (a wheel-diameter mismatch)
  std::mt19937_64 rng{11};
  void move(const Pose2& d) {
    std::normal_distribution<double> n(0.0, 1.0);
    pose = pose.compose({d.x * (1.0 + 0.02 * n(rng)), d.y,
                         d.yaw + yaw_bias + 0.01 * std::fabs(d.x) * n(rng) + 0.003 * n(rng)});
  }
};

/// The loop: 2.6 m east along y = -0.7, a half turn, back along y = 0.5, a half turn.
Pose2 loopStep(int k) {
  const int phase = k % 96;  // 40 straight, 8 turning, 40 straight, 8 turning (0.1 s steps)
  if (phase < 40 || (phase >= 48 && phase < 88)) return step(0.065, 0.0);
  return step(0.6 * M_PI / 8, M_PI / 8);  // a half circle of radius 0.6 m in 8 steps
}

ekf::EkfLocaliserParams defaults() { return ekf::EkfLocaliserParams{}; }

Eigen::Matrix3d smallCov() { return Eigen::Vector3d(1e-4, 1e-4, 1e-4).asDiagonal(); }

}  // namespace

TEST(EkfLocaliser, TracksTheArenaLoopWithTheLaser) {
  Arena a;
  ekf::EkfLocaliser loc(defaults());
  loc.setMap(a.grid);
  Pose2 truth{-1.2, -0.7, 0.0};
  NoisyOdometry odom;
  ASSERT_TRUE(loc.initialise(truth, smallCov()));
  loc.predict(odom.pose, 0.0);  // the odometry reference at the initial pose
  double sum2 = 0.0, sum2_yaw = 0.0, worst = 0.0;
  int n = 0;
  for (int k = 0; k < 600; ++k) {
    const Pose2 d = loopStep(k);
    truth = truth.compose(d);
    odom.move(d);
    const auto ranges = a.scanAt(truth);
    const auto u = loc.updateLaser(odom.pose, 0.1 * k, a.points(ranges), {0.1, 0.0});
    ASSERT_TRUE(u.attempted);
    const Pose2 e = loc.pose();
    const double ep = std::hypot(e.x - truth.x, e.y - truth.y);
    sum2 += ep * ep;
    sum2_yaw += std::pow(normalizeAngle(e.yaw - truth.yaw), 2);
    worst = std::max(worst, ep);
    ++n;
  }
  EXPECT_LT(std::sqrt(sum2 / n), 0.02);
  EXPECT_LT(std::sqrt(sum2_yaw / n), 0.01);
  EXPECT_LT(worst, 0.05);
  EXPECT_TRUE(loc.tracking()) << loc.health().reason();
  EXPECT_GT(loc.counters().laser_accepted, 550u);
  EXPECT_EQ(loc.counters().laser_failed, 0u);
}

TEST(EkfLocaliser, OdometryAloneDriftsSoTheTrackingTestMeansSomething) {
  // The same drive without corrections: the odometry error alone exceeds what the tracking
  // test allows, so that test's bound measures the corrections.
  Pose2 truth{-1.2, -0.7, 0.0};
  NoisyOdometry odom;
  odom.pose = truth;
  double worst = 0.0;
  for (int k = 0; k < 600; ++k) {
    const Pose2 d = loopStep(k);
    truth = truth.compose(d);
    odom.move(d);
    worst = std::max(worst, std::hypot(odom.pose.x - truth.x, odom.pose.y - truth.y));
  }
  EXPECT_GT(worst, 0.1);  // twice the tracking test's bound
}

namespace {

/// Detections of the world's landmarks as a perfect detector would report them from `truth`
/// (60° field of view, bearing noise 0.2°, not through the map's walls).
std::vector<ekf::LandmarkDetection> detect(const std::vector<ekf::Landmark>& landmarks,
                                           const mcl::LikelihoodMap& field,
                                           const Pose2& base_in_map, const Pose2& camera_in_base,
                                           std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 0.0035);
  const Pose2 cam = base_in_map.compose(camera_in_base);
  std::vector<ekf::LandmarkDetection> out;
  for (std::size_t i = 0; i < landmarks.size(); ++i) {
    const auto& l = landmarks[i];
    const double d = std::hypot(l.x - cam.x, l.y - cam.y);
    const double b = normalizeAngle(std::atan2(l.y - cam.y, l.x - cam.x) - cam.yaw);
    if (std::fabs(b) > M_PI / 6 || d < 0.4) continue;
    // Hidden behind a wall of the map?
    if (field.castRay(cam.x, cam.y, cam.yaw + b, d) < d - l.radius - 0.05) continue;
    ekf::LandmarkDetection det;
    det.landmark = i;
    det.bearing = b + n(rng);
    det.bearing_stddev = 0.0035;
    det.angular_width = 2.0 * std::asin(l.radius / d);
    out.push_back(det);
  }
  return out;
}

}  // namespace

TEST(EkfLocaliser, LandmarksAloneKeepTheArenaLoopWithin15Cm) {
  Arena a;
  const auto world = whereami::sim::loadWorld(kSource + "/worlds/arena.yaml");
  auto params = defaults();
  params.use_laser = false;
  ekf::EkfLocaliser loc(params);
  loc.setMap(a.grid);
  loc.setLandmarks(ekf::landmarksFromWorld(world));
  ASSERT_GE(loc.landmarks().size(), 4u);
  // Circles of radius 0.8 m round (-0.5, -0.5): the camera sweeps round, and about half the
  // time no post is in view past the arena's barriers, so odometry must bridge the gaps.
  Pose2 truth{0.3, -0.5, M_PI / 2};
  const Pose2 start = truth;
  NoisyOdometry odom;
  odom.yaw_bias = 0.001;  // biased, so that odometry alone leaves the bound (checked below)
  ASSERT_TRUE(loc.initialise(truth, smallCov()));
  loc.predict(odom.pose, 0.0);  // the odometry reference at the initial pose
  std::mt19937_64 rng(5);
  double worst = 0.0;
  std::size_t ranged = 0, seen = 0;
  for (int k = 0; k < 600; ++k) {
    const Pose2 d = step(0.8 * 2 * M_PI / 72, 2 * M_PI / 72);
    truth = truth.compose(d);
    odom.move(d);
    // The scan sees the posts too: they are in the world, not the map, so cast them in.
    auto ranges = a.scanAt(truth);
    const Pose2 laser = truth.compose(a.laser_in_base);
    for (int i = 0; i < 360; ++i) {
      const double ang = laser.yaw - M_PI + 2.0 * M_PI * i / 360;
      for (const auto& l : loc.landmarks()) {
        // ray-circle intersection
        const double dx = l.x - laser.x, dy = l.y - laser.y;
        const double t = dx * std::cos(ang) + dy * std::sin(ang);
        const double off2 = dx * dx + dy * dy - t * t;
        if (t > 0 && off2 < l.radius * l.radius) {
          const double hit = t - std::sqrt(l.radius * l.radius - off2);
          if (!(ranges[i] < hit)) ranges[i] = static_cast<float>(hit);
        }
      }
    }
    const auto dets = detect(loc.landmarks(), a.field, truth, a.camera_in_base, rng);
    const auto updates =
        loc.updateLandmarks(odom.pose, 0.1 * k, dets, a.camera_in_base, a.laser(ranges));
    for (const auto& u : updates) {
      ++seen;
      ranged += u.ranged;
    }
    const Pose2 e = loc.pose();
    worst = std::max(worst, std::hypot(e.x - truth.x, e.y - truth.y));
  }
  EXPECT_LT(worst, 0.15);
  const Pose2 dead_reckoned = start.compose(odom.pose);
  EXPECT_GT(std::hypot(dead_reckoned.x - truth.x, dead_reckoned.y - truth.y), 0.3)
      << "odometry alone would have met the bound: the test would not test the landmarks";
  EXPECT_GT(seen, 100u) << "the loop hardly saw a landmark";
  EXPECT_GT(ranged, seen * 8 / 10) << "the laser gave few landmark ranges";
  EXPECT_EQ(loc.counters().laser_accepted + loc.counters().laser_failed, 0u);
}

TEST(EkfLocaliser, KidnappedTurnsLostWithinFiveSeconds) {
  Arena a;
  ekf::EkfLocaliser loc(defaults());
  loc.setMap(a.grid);
  Pose2 truth{-1.2, -0.7, 0.0};
  NoisyOdometry odom;
  ASSERT_TRUE(loc.initialise(truth, smallCov()));
  loc.predict(odom.pose, 0.0);  // the odometry reference at the initial pose
  int k = 0;
  for (; k < 100; ++k) {
    const Pose2 d = loopStep(k);
    truth = truth.compose(d);
    odom.move(d);
    loc.updateLaser(odom.pose, 0.1 * k, a.points(a.scanAt(truth)), {0.1, 0.0});
  }
  ASSERT_TRUE(loc.tracking());
  truth = Pose2{3.5, 2.0, 2.0};  // teleported > 2 m; odometry does not notice
  const double kidnapped_at = 0.1 * k;
  double lost_at = -1.0;
  for (; k < 200 && lost_at < 0; ++k) {
    const Pose2 d = step(0.03, 0.02);
    truth = truth.compose(d);
    odom.move(d);
    loc.updateLaser(odom.pose, 0.1 * k, a.points(a.scanAt(truth)), {0.1, 0.0});
    if (!loc.tracking()) lost_at = 0.1 * k;
  }
  ASSERT_GE(lost_at, 0.0) << "never lost";
  EXPECT_LE(lost_at - kidnapped_at, 5.0);
  EXPECT_FALSE(loc.health().reason().empty());
}

TEST(EkfLocaliser, AFailedRegistrationIsCountedAndNeverApplied) {
  Arena a;
  ekf::EkfLocaliser loc(defaults());
  loc.setMap(a.grid);
  ASSERT_TRUE(loc.initialise({0.0, 0.0, 0.0}, smallCov()));
  loc.predict({0.0, 0.0, 0.0}, 0.0);
  const Pose2 before = loc.pose();
  const Eigen::Matrix3d cov_before = loc.covariance();
  const auto u = loc.updateLaser({0.0, 0.0, 0.0}, 0.1, {}, {0.1, 0.0});  // no points
  EXPECT_TRUE(u.attempted);
  EXPECT_FALSE(u.match.converged);
  EXPECT_EQ(u.update.status, ekf::UpdateStatus::kFailed);
  EXPECT_EQ(loc.counters().laser_failed, 1u);
  EXPECT_EQ(loc.pose().x, before.x);
  EXPECT_EQ(loc.pose().y, before.y);
  // Only the prediction's small process noise may have grown the covariance.
  EXPECT_LT((loc.covariance() - cov_before).norm(), 1e-4);
}

TEST(EkfLocaliser, BadInitialPosesAndInputsAreRefused) {
  Arena a;
  ekf::EkfLocaliser loc(defaults());
  loc.setMap(a.grid);
  std::string why;
  EXPECT_FALSE(loc.initialise({NAN, 0.0, 0.0}, smallCov(), &why));
  EXPECT_FALSE(why.empty());
  Eigen::Matrix3d bad = smallCov();
  bad(0, 0) = -1.0;
  EXPECT_FALSE(loc.initialise({0.0, 0.0, 0.0}, bad, &why));
  EXPECT_FALSE(loc.initialised());
  ASSERT_TRUE(loc.initialise({0.0, 0.0, 0.0}, smallCov()));
  EXPECT_TRUE(loc.predict({0.0, 0.0, 0.0}, 0.0));
  EXPECT_FALSE(loc.predict({NAN, 0.0, 0.0}, 0.1));
  EXPECT_TRUE(std::isfinite(loc.pose().x));
  EXPECT_THROW(loc.setMap(whereami::map::OccupancyGrid{}), std::invalid_argument);
  EXPECT_TRUE(loc.hasMap());  // the old map kept
  ekf::EkfLocaliserParams p;
  p.landmark_range_tolerance = 0.5;
  EXPECT_THROW(loc.setParams(p), std::invalid_argument);
}

TEST(EkfLocaliser, TimeGoingBackResetsTheOdometryReference) {
  Arena a;
  ekf::EkfLocaliser loc(defaults());
  loc.setMap(a.grid);
  ASSERT_TRUE(loc.initialise({0.0, 0.0, 0.0}, smallCov()));
  loc.predict({5.0, 5.0, 0.0}, 10.0);
  // The world was reset: odometry starts again at zero. Without a reset of the reference the
  // filter would jump by -5 m.
  loc.resetOdometry();
  loc.predict({0.0, 0.0, 0.0}, 0.0);
  EXPECT_NEAR(loc.pose().x, 0.0, 1e-9);
  loc.predict({0.5, 0.0, 0.0}, 0.5);
  EXPECT_NEAR(loc.pose().x, 0.5, 1e-9);
}

// --- the shipped configuration --------------------------------------------------------------

TEST(EkfShippedConfig, EkfYamlHoldsEveryParameterAtItsDefault) {
  const YAML::Node y = YAML::LoadFile(kSource + "/config/ekf.yaml");
  ekf::EkfNodeParams defaults;
  std::set<std::string> names;
  for (const auto& ref : ekf::paramTable(&defaults)) {
    names.insert(ref.name);
    ASSERT_TRUE(y[ref.name]) << ref.name << " is not in config/ekf.yaml";
    const YAML::Node v = y[ref.name];
    if (auto* d = std::get_if<double*>(&ref.field)) {
      EXPECT_DOUBLE_EQ(v.as<double>(), **d) << ref.name;
    } else if (auto* i = std::get_if<int*>(&ref.field)) {
      EXPECT_EQ(v.as<int>(), **i) << ref.name;
    } else if (auto* b = std::get_if<bool*>(&ref.field)) {
      EXPECT_EQ(v.as<bool>(), **b) << ref.name;
    } else if (auto* n = std::get_if<std::size_t*>(&ref.field)) {
      EXPECT_EQ(v.as<std::size_t>(), **n) << ref.name;
    } else if (auto* s = std::get_if<std::string*>(&ref.field)) {
      EXPECT_EQ(v.as<std::string>(), **s) << ref.name;
    }
  }
  for (const auto& kv : y) {
    const auto key = kv.first.as<std::string>();
    EXPECT_TRUE(names.count(key)) << key << " in config/ekf.yaml is not a parameter of the node";
  }
  EXPECT_NO_THROW(ekf::validate(defaults));
}

TEST(EkfShippedConfig, TheTableHasNoDuplicateNames) {
  ekf::EkfNodeParams p;
  std::set<std::string> names;
  for (const auto& ref : ekf::paramTable(&p))
    EXPECT_TRUE(names.insert(ref.name).second) << ref.name;
}

TEST(EkfLocaliser, ALandmarkRangeFromAnEarlierScanIsTakenWhereTheRobotWasThen) {
  // The scan was taken at x = 0, the image 0.3 m further on: the post at (3, 0) is 2.5 m from
  // the camera (0.2 m ahead of the base) at the image's time.
  Arena a;  // only for its map; the post stands in open space here
  ekf::EkfLocaliser loc(defaults());
  loc.setMap(a.grid);
  ekf::Landmark post;
  post.name = "post";
  post.x = 3.0;
  post.y = 0.0;
  post.radius = 0.12;
  post.height = 1.0;
  loc.setLandmarks({post});
  ASSERT_TRUE(loc.initialise({0.3, 0.0, 0.0}, smallCov()));
  std::vector<float> ranges(360, INFINITY);
  for (int i = 0; i < 360; ++i) {  // a laser at the base origin, beams hitting the post only
    const double ang = -M_PI + 2.0 * M_PI * i / 360;
    const double t = 3.0 * std::cos(ang), off2 = 9.0 - t * t;
    if (t > 0 && off2 < post.radius * post.radius) {
      ranges[i] = static_cast<float>(t - std::sqrt(post.radius * post.radius - off2));
    }
  }
  ekf::LaserRanges laser;
  laser.ranges = &ranges;
  laser.angle_min = -M_PI;
  laser.angle_increment = 2.0 * M_PI / 360;
  laser.range_min = 0.05;
  laser.range_max = 12.0;
  laser.image_base_in_scan_base = Pose2{0.3, 0.0, 0.0};
  ekf::LandmarkDetection d;
  d.landmark = 0;
  d.bearing = 0.0;
  d.bearing_stddev = 0.0035;
  d.angular_width = 2.0 * std::asin(post.radius / 2.5);
  loc.predict({0.0, 0.0, 0.0}, 0.0);
  const auto u = loc.updateLandmarks({0.0, 0.0, 0.0}, 0.1, {d}, {0.2, 0.0, 0.0}, laser);
  ASSERT_EQ(u.size(), 1u);
  ASSERT_TRUE(u[0].ranged);
  EXPECT_NEAR(u[0].range, 2.5, 0.02);
  // Taken as if the scan were the image's: 0.3 m too long.
  laser.image_base_in_scan_base = Pose2{};
  const auto wrong = loc.updateLandmarks({0.0, 0.0, 0.0}, 0.2, {d}, {0.2, 0.0, 0.0}, laser);
  ASSERT_EQ(wrong.size(), 1u);
  EXPECT_GT(std::fabs(wrong[0].range - 2.5), 0.2);
}

TEST(EkfLocaliser, MeasurementsStampedBehindTheOdometryDoNotClearLost) {
  // Scans and images lag the odometry that ticks the monitor; a lagging gated update must not
  // read as a jump back in time (which resets the monitor to tracking).
  Arena a;
  ekf::EkfLocaliser loc(defaults());
  loc.setMap(a.grid);
  Pose2 truth{-1.2, -0.7, 0.0};
  ASSERT_TRUE(loc.initialise(truth, smallCov()));
  loc.predict({0.0, 0.0, 0.0}, 0.0);
  const Pose2 elsewhere{3.5, 2.0, 2.0};  // the robot is not where the filter thinks
  double t = 0.0;
  for (int k = 1; k <= 100 && loc.tracking(); ++k) {
    t = 0.1 * k;
    loc.tick(t + 0.05);  // the odometry is ahead of the scan
    loc.updateLaser({0.0, 0.0, 0.0}, t, a.points(a.scanAt(elsewhere)), {0.1, 0.0});
  }
  ASSERT_FALSE(loc.tracking()) << "never lost";
  for (int k = 1; k <= 20; ++k) {
    loc.tick(t + 0.1 * k + 0.05);
    loc.updateLaser({0.0, 0.0, 0.0}, t + 0.1 * k, a.points(a.scanAt(elsewhere)), {0.1, 0.0});
    EXPECT_FALSE(loc.tracking()) << "cleared by a late scan, step " << k;
  }
  EXPECT_EQ(loc.health().timeJumps(), 0u);
}
