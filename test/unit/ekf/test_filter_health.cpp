// The tracking / lost monitor: steady under consistent measurements with outliers, lost within
// 5 s once every measurement gates out (a teleport) or fails, or when only a few still pass;
// sticky until a run of accepted ones; reset when time goes backwards.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "whereami/ekf/filter_health.hpp"
#include "whereami/ekf/kalman.hpp"
#include "whereami/mcl/random.hpp"

using namespace whereami::ekf;
using whereami::mcl::gaussian;
using whereami::mcl::Rng;
using whereami::mcl::uniform;

namespace {

constexpr double kScanPeriod = 0.1;  // s: the scan matcher's pose measurements at 10 Hz

// A chi-square draw with `dof` degrees of freedom: what the NIS of a consistent filter is.
double chiSquareDraw(Rng& rng, int dof) {
  double s = 0.0;
  for (int i = 0; i < dof; ++i) s += std::pow(gaussian(rng, 1.0), 2);
  return s;
}

// A measurement as the EKF would report it: gated above the 0.999 gate for its dof.
HealthState reportNis(FilterHealth* health, double time, double nis, int dof) {
  const UpdateStatus status =
      nis > chiSquareQuantile(0.999, dof) ? UpdateStatus::kGated : UpdateStatus::kAccepted;
  return health->report(time, status, nis, dof);
}

// `seconds` of consistent tracking from `t0`: 10 Hz pose measurements (3 dof) and, in between,
// landmarks (2 dof) and bearings (1 dof); returns how many reports said lost.
int trackConsistently(FilterHealth* health, Rng& rng, double t0, double seconds,
                      double outlier_fraction = 0.0) {
  int lost = 0;
  for (double t = t0; t < t0 + seconds; t += kScanPeriod) {
    const struct {
      double dt;
      int dof;
    } measurements[] = {{0.0, 3}, {0.03, 2}, {0.06, 1}};
    for (const auto& m : measurements) {
      const bool outlier = uniform(rng, 0.0, 1.0) < outlier_fraction;
      const double nis = outlier ? 1e4 : chiSquareDraw(rng, m.dof);
      if (reportNis(health, t + m.dt, nis, m.dof) == HealthState::kLost) ++lost;
    }
  }
  return lost;
}

}  // namespace

TEST(FilterHealth, StartsTrackingAndStaysSoUnderConsistentMeasurements) {
  FilterHealth health;
  EXPECT_TRUE(health.tracking());
  EXPECT_EQ(toString(health.state()), "tracking");
  Rng rng(11);
  EXPECT_EQ(trackConsistently(&health, rng, 0.0, 600.0), 0);  // ten minutes, 18,000 reports
  EXPECT_TRUE(health.tracking());
  EXPECT_TRUE(health.reason().empty());
  // The window's mean NIS per dof is about 1 for a consistent filter.
  EXPECT_NEAR(health.windowNisPerDof(), 1.0, 0.5);
}

TEST(FilterHealth, OutliersDoNotMakeItFlap) {
  FilterHealth health;
  Rng rng(12);
  // 5 % of the measurements wild (gated, NIS 1e4): neither a streak nor half a window.
  EXPECT_EQ(trackConsistently(&health, rng, 0.0, 600.0, 0.05), 0);
  EXPECT_TRUE(health.tracking());
}

TEST(FilterHealth, LostWithinFiveSecondsWhenEveryMeasurementGatesOut) {
  FilterHealth health;
  Rng rng(13);
  ASSERT_EQ(trackConsistently(&health, rng, 0.0, 60.0), 0);
  // Teleported at t = 60 s: from now on every pose measurement is 2 m off.
  double lost_at = -1.0;
  for (double t = 60.0; t < 70.0; t += kScanPeriod) {
    if (health.report(t, UpdateStatus::kGated, 2e4, 3) == HealthState::kLost && lost_at < 0) {
      lost_at = t;
    }
  }
  ASSERT_GE(lost_at, 60.0);
  EXPECT_LT(lost_at - 60.0, 5.0);
  EXPECT_FALSE(health.reason().empty());
  EXPECT_EQ(toString(health.state()), "lost");
}

TEST(FilterHealth, LostWithinFiveSecondsWhenTheScanMatcherKeepsFailing) {
  FilterHealth health;
  Rng rng(14);
  ASSERT_EQ(trackConsistently(&health, rng, 0.0, 30.0), 0);
  double lost_at = -1.0;
  for (double t = 30.0; t < 40.0 && lost_at < 0; t += kScanPeriod) {
    if (health.report(t, UpdateStatus::kFailed, std::nan(""), 3) == HealthState::kLost) {
      lost_at = t;
    }
  }
  ASSERT_GE(lost_at, 30.0);
  EXPECT_LT(lost_at - 30.0, 5.0);
  EXPECT_FALSE(health.reason().empty());
}

TEST(FilterHealth, LostWhenOnlyAFewMeasurementsStillPass) {
  // After a kidnapping one measurement in three happens to fall inside the gate, so the
  // rejections never run 20 long; the window's rejected fraction still shows the filter wrong.
  FilterHealth health;
  Rng rng(15);
  ASSERT_EQ(trackConsistently(&health, rng, 0.0, 30.0), 0);
  double lost_at = -1.0;
  int i = 0;
  for (double t = 30.0; t < 40.0 && lost_at < 0; t += kScanPeriod, ++i) {
    const HealthState s = i % 3 == 0 ? health.report(t, UpdateStatus::kAccepted, 1.0, 3)
                                     : health.report(t, UpdateStatus::kGated, 500.0, 3);
    if (s == HealthState::kLost) lost_at = t;
  }
  ASSERT_GE(lost_at, 30.0);
  EXPECT_LT(lost_at - 30.0, 5.0);
  EXPECT_NE(health.reason().find("of the last"), std::string::npos) << health.reason();
}

TEST(FilterHealth, LostWhenUngatedMeasurementsAreFarOff) {
  // With the gates off every measurement is accepted, even after a kidnapping; the windowed NIS
  // test sees them ten times further off than their covariances say.
  FilterHealth health;
  Rng rng(19);
  ASSERT_EQ(trackConsistently(&health, rng, 0.0, 30.0), 0);
  double lost_at = -1.0;
  for (double t = 30.0; t < 40.0 && lost_at < 0; t += kScanPeriod) {
    if (health.report(t, UpdateStatus::kAccepted, 10.0 * chiSquareDraw(rng, 3), 3) ==
        HealthState::kLost) {
      lost_at = t;
    }
  }
  ASSERT_GE(lost_at, 30.0);
  EXPECT_LT(lost_at - 30.0, 5.0);
  EXPECT_NE(health.reason().find("windowed NIS"), std::string::npos) << health.reason();

  // Turned off, the same stream keeps it tracking.
  FilterHealthParams params;
  params.window_probability = 1.0;
  FilterHealth off(params);
  int lost = 0;
  for (double t = 0.0; t < 60.0; t += kScanPeriod) {
    if (off.report(t, UpdateStatus::kAccepted, 10.0 * chiSquareDraw(rng, 3), 3) ==
        HealthState::kLost) {
      ++lost;
    }
  }
  EXPECT_EQ(lost, 0);
}

TEST(FilterHealth, ToleratesSomewhatOverconfidentSources) {
  // A scan matcher whose covariance is half what it should be (NIS twice the dof), gated as the
  // EKF gates: ten minutes without a lost report.
  FilterHealth health;
  Rng rng(20);
  int lost = 0;
  for (double t = 0.0; t < 600.0; t += kScanPeriod) {
    if (reportNis(&health, t, 2.0 * chiSquareDraw(rng, 3), 3) == HealthState::kLost) ++lost;
  }
  EXPECT_EQ(lost, 0);
}

TEST(FilterHealth, LostIsStickyUntilARunOfAcceptedMeasurements) {
  FilterHealthParams params;
  params.recovery_accepted = 10;
  FilterHealth health(params);
  double t = 0.0;
  for (int i = 0; i < 25; ++i, t += kScanPeriod) health.report(t, UpdateStatus::kGated, 1e3, 3);
  ASSERT_FALSE(health.tracking());
  // Nine accepted, one gated, nine accepted: never ten in a row, still lost.
  for (int round = 0; round < 2; ++round) {
    for (int i = 0; i < 9; ++i, t += kScanPeriod) {
      EXPECT_EQ(health.report(t, UpdateStatus::kAccepted, 1.0, 3), HealthState::kLost);
    }
    health.report(t, UpdateStatus::kGated, 1e3, 3);
    t += kScanPeriod;
  }
  // Ten in a row: tracking, and the stale window does not throw it straight back.
  for (int i = 0; i < 9; ++i, t += kScanPeriod) health.report(t, UpdateStatus::kAccepted, 1.0, 3);
  EXPECT_EQ(health.report(t, UpdateStatus::kAccepted, 1.0, 3), HealthState::kTracking);
  EXPECT_TRUE(health.reason().empty());
  t += kScanPeriod;
  Rng rng(16);
  EXPECT_EQ(trackConsistently(&health, rng, t, 60.0), 0);
}

TEST(FilterHealth, RecoveryStartsFromAnEmptyWindow) {
  // Ten accepted straight after a gated streak at 20 Hz: the 2 s window still holds thirty
  // gated ones, which must not make the recovered filter lost again at once.
  FilterHealth health;
  constexpr double kPeriod = 0.05;
  double t = 0.0;
  for (int i = 0; i < 50; ++i, t += kPeriod) health.report(t, UpdateStatus::kGated, 1e3, 3);
  ASSERT_FALSE(health.tracking());
  for (int i = 0; i < 10; ++i, t += kPeriod) health.report(t, UpdateStatus::kAccepted, 3.0, 3);
  ASSERT_TRUE(health.tracking());
  for (int i = 0; i < 10; ++i, t += kPeriod) {
    EXPECT_EQ(health.report(t, UpdateStatus::kAccepted, 3.0, 3), HealthState::kTracking);
  }
}

TEST(FilterHealth, ASingleWildOutlierIsNotLost) {
  FilterHealth health;
  Rng rng(17);
  ASSERT_EQ(trackConsistently(&health, rng, 0.0, 10.0), 0);
  EXPECT_EQ(health.report(10.0, UpdateStatus::kGated, 1e9, 3), HealthState::kTracking);
  EXPECT_EQ(health.report(10.05, UpdateStatus::kGated, std::numeric_limits<double>::infinity(), 3),
            HealthState::kTracking);
  EXPECT_EQ(health.report(10.07, UpdateStatus::kAccepted, std::nan(""), 3), HealthState::kTracking);
  EXPECT_EQ(trackConsistently(&health, rng, 10.1, 10.0), 0);
}

TEST(FilterHealth, LostAfterTooLongWithoutAnAcceptedMeasurement) {
  FilterHealthParams params;
  params.max_time_without_acceptance = 4.0;
  FilterHealth health(params);
  Rng rng(18);
  ASSERT_EQ(trackConsistently(&health, rng, 0.0, 10.0), 0);
  // The measurements stop (the laser died): the clock alone makes the filter lost.
  EXPECT_EQ(health.tick(13.5), HealthState::kTracking);
  EXPECT_EQ(health.tick(14.5), HealthState::kLost);
  EXPECT_NE(health.reason().find("no accepted"), std::string::npos) << health.reason();

  params.max_time_without_acceptance = 0.0;  // off
  FilterHealth never(params);
  never.report(0.0, UpdateStatus::kAccepted, 1.0, 3);
  EXPECT_EQ(never.tick(1e6), HealthState::kTracking);
}

TEST(FilterHealth, TimeGoingBackwardsResetsTheMonitor) {
  FilterHealthParams params;
  params.min_window_measurements = 1000;  // only the streak rule, to see it restart
  FilterHealth health(params);
  double t = 100.0;
  for (int i = 0; i < 25; ++i, t += kScanPeriod) health.report(t, UpdateStatus::kGated, 1e3, 3);
  ASSERT_FALSE(health.tracking());
  // The simulation restarted: the old history says nothing about the new run.
  EXPECT_EQ(health.report(1.0, UpdateStatus::kAccepted, 1.0, 3), HealthState::kTracking);
  EXPECT_EQ(health.timeJumps(), 1u);
  EXPECT_EQ(health.consecutiveRejections(), 0);

  // Rejections on either side of a jump do not add up: 15 + 15 < 20.
  t = 2.0;
  for (int i = 0; i < 15; ++i, t += kScanPeriod) health.report(t, UpdateStatus::kGated, 1e3, 3);
  t = 0.5;
  for (int i = 0; i < 15; ++i, t += kScanPeriod) {
    EXPECT_EQ(health.report(t, UpdateStatus::kFailed, 0.0, 3), HealthState::kTracking);
  }
  EXPECT_EQ(health.timeJumps(), 2u);
  // Equal stamps are not a jump.
  health.report(t, UpdateStatus::kAccepted, 1.0, 3);
  health.report(t, UpdateStatus::kAccepted, 1.0, 2);
  EXPECT_EQ(health.timeJumps(), 2u);
}

TEST(FilterHealth, NonFiniteTimesAreIgnored) {
  FilterHealth health;
  health.report(1.0, UpdateStatus::kAccepted, 1.0, 3);
  EXPECT_EQ(health.report(std::nan(""), UpdateStatus::kGated, 1e3, 3), HealthState::kTracking);
  EXPECT_EQ(health.consecutiveRejections(), 0);
  EXPECT_EQ(health.timeJumps(), 0u);
}

TEST(FilterHealth, ReportTakesAnUpdateResult) {
  FilterHealth health;
  UpdateResult r;  // kFailed by default
  for (int i = 0; i < 5; ++i) health.report(0.1 * i, r);
  EXPECT_EQ(health.consecutiveRejections(), 5);
  r.status = UpdateStatus::kAccepted;
  r.nis = 2.0;
  r.dof = 2;
  health.report(0.6, r);
  EXPECT_EQ(health.consecutiveRejections(), 0);
  EXPECT_NEAR(health.windowNisPerDof(), 1.0, 1e-12);
}

TEST(FilterHealthParams, ValidationNamesTheParameter) {
  const auto expectNamed = [](const FilterHealthParams& p, const std::string& name) {
    try {
      validate(p);
      ADD_FAILURE() << name << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  };
  EXPECT_NO_THROW(validate(FilterHealthParams{}));
  FilterHealthParams p;
  p.max_consecutive_rejections = 0;
  expectNamed(p, "max_consecutive_rejections");
  p = {};
  p.window_duration = -1.0;
  expectNamed(p, "window_duration");
  p = {};
  p.min_window_measurements = 0;
  expectNamed(p, "min_window_measurements");
  p = {};
  p.window_probability = 0.0;
  expectNamed(p, "window_probability");
  p = {};
  p.max_rejected_fraction = 0.0;
  expectNamed(p, "max_rejected_fraction");
  p = {};
  p.window_nis_tolerance = 0.5;
  expectNamed(p, "window_nis_tolerance");
  p = {};
  p.max_time_without_acceptance = std::nan("");
  expectNamed(p, "max_time_without_acceptance");
  p = {};
  p.recovery_accepted = 0;
  expectNamed(p, "recovery_accepted");
  EXPECT_THROW(FilterHealth{p}, std::invalid_argument);
}
