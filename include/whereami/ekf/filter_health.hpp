// Is the EKF still tracking? A Kalman filter cannot localise globally, so it must say when its
// estimate no longer explains what the sensors see (after a kidnapping, say). The monitor is fed
// every measurement update's outcome with its time and applies this rule:
//
//   lost when any of
//   (a) `max_consecutive_rejections` measurements in a row were gated or failed;
//   (b) of the measurements in the last `window_duration` seconds (at least
//       `min_window_measurements` of them), `max_rejected_fraction` or more were gated or
//       failed (a kidnapped filter whose measurements now and then pass the gate by chance);
//   (c) the accepted measurements of that window (at least `min_window_measurements`) have a
//       summed NIS above `window_nis_tolerance` times the chi-square quantile at
//       `window_probability` for their summed dof (the windowed NIS test of consistency, with
//       room for sources whose covariances are somewhat overconfident; it is what notices a
//       kidnapping when the gates are off);
//   (d) no measurement has been accepted for `max_time_without_acceptance` seconds.
//   Lost is sticky: the monitor reports tracking again only after `recovery_accepted`
//   accepted measurements in a row, and then starts from an empty window.
//
// With consistent measurements (NIS ~ chi-square, gated at 0.999) none of the rules fires in
// practice, nor with sources overconfident by a factor 2 in variance (NIS twice the dof) or 5 %
// outliers; a kidnapped filter at 10 Hz is lost within about 2 s. A time earlier than the
// last one (a restarted simulation, a looped bag) resets the monitor: its history no longer
// describes the filter. After construction or reset() it reports tracking: the filter was just
// told where it is.
#pragma once

#include <cstddef>
#include <deque>
#include <string>

#include "whereami/ekf/kalman.hpp"

namespace whereami::ekf {

struct FilterHealthParams {
  /// Gated or failed measurements in a row that mean lost [count].
  int max_consecutive_rejections = 20;
  /// Length of the window of rules (b) and (c) [s].
  double window_duration = 2.0;
  /// Fewest measurements in the window for rules (b) and (c) to judge [count].
  int min_window_measurements = 10;
  /// Lost when at least this fraction of the window was gated or failed [0..1].
  double max_rejected_fraction = 0.5;
  /// Rule (c)'s chi-square quantile [probability]; 1: rule (c) off.
  double window_probability = 0.99999;
  /// Rule (c)'s bound is this many times that quantile [ratio, >= 1].
  double window_nis_tolerance = 2.0;
  /// Lost after this long without an accepted measurement [s]; 0: rule (d) off.
  double max_time_without_acceptance = 10.0;
  /// Accepted measurements in a row that end a lost spell [count].
  int recovery_accepted = 10;
};

/// Throws std::invalid_argument naming the offending parameter.
void validate(const FilterHealthParams& params);

enum class HealthState { kTracking, kLost };
std::string toString(HealthState state);  ///< "tracking" or "lost"

class FilterHealth {
 public:
  explicit FilterHealth(const FilterHealthParams& params = {});

  /// Forget all history; reports tracking.
  void reset();

  /// One measurement's outcome at `time` [s]: its status, NIS and dof (NIS and dof only matter
  /// when accepted). Returns the state after it.
  HealthState report(double time, UpdateStatus status, double nis, int dof);
  HealthState report(double time, const UpdateResult& result) {
    return report(time, result.status, result.nis, result.dof);
  }
  /// Advance the clock without a measurement (rule (d) when measurements stop coming).
  HealthState tick(double time);

  HealthState state() const { return state_; }
  bool tracking() const { return state_ == HealthState::kTracking; }
  /// Which rule made the filter lost; empty while tracking.
  const std::string& reason() const { return reason_; }
  /// The window's accepted NIS sum per degree of freedom (about 1 when consistent; NaN when
  /// the window holds no accepted measurement).
  double windowNisPerDof() const;
  /// The fraction of the window's measurements that were gated or failed (0 when empty).
  double windowRejectedFraction() const;
  int consecutiveRejections() const { return consecutive_rejections_; }
  /// How many times time went backwards (each one reset the monitor).
  std::size_t timeJumps() const { return time_jumps_; }

 private:
  struct Entry {
    double time;
    bool accepted;
    double nis;  ///< accepted ones only
    int dof;     ///< accepted ones only
  };
  /// Resets on a backwards jump; false if `time` is not finite (then ignored).
  bool advanceClock(double time);
  void dropOld(double time);
  void evaluate(double time);
  void becomeLost(const std::string& why);
  void clearWindow();

  FilterHealthParams params_;
  HealthState state_ = HealthState::kTracking;
  std::string reason_;
  std::deque<Entry> window_;
  int window_rejected_ = 0;  ///< gated or failed entries in the window
  int window_accepted_ = 0;
  double window_nis_ = 0.0;  ///< summed over the accepted entries
  int window_dof_ = 0;       ///< summed over the accepted entries
  int bound_dof_ = 0;        ///< the summed dof bound_ was computed for
  double bound_ = 0.0;       ///< chi-square quantile of window_probability for bound_dof_
  int consecutive_rejections_ = 0;
  int consecutive_accepted_ = 0;
  bool have_time_ = false;
  double last_time_ = 0.0;
  double last_accepted_time_ = 0.0;
  std::size_t time_jumps_ = 0;
};

}  // namespace whereami::ekf
