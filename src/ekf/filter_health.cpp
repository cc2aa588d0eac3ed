// The tracking / lost monitor (filter_health.hpp).
#include "whereami/ekf/filter_health.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace whereami::ekf {

void validate(const FilterHealthParams& p) {
  if (p.max_consecutive_rejections < 1) {
    throw std::invalid_argument("max_consecutive_rejections must be >= 1");
  }
  if (!(p.window_duration > 0.0) || !std::isfinite(p.window_duration)) {
    throw std::invalid_argument("window_duration must be a finite number > 0");
  }
  if (p.min_window_measurements < 1) {
    throw std::invalid_argument("min_window_measurements must be >= 1");
  }
  if (!(p.window_probability > 0.0 && p.window_probability <= 1.0)) {
    throw std::invalid_argument("window_probability must be in (0, 1]");
  }
  if (!(p.max_rejected_fraction > 0.0 && p.max_rejected_fraction <= 1.0)) {
    throw std::invalid_argument("max_rejected_fraction must be in (0, 1]");
  }
  if (!(p.window_nis_tolerance >= 1.0) || !std::isfinite(p.window_nis_tolerance)) {
    throw std::invalid_argument("window_nis_tolerance must be a finite number >= 1");
  }
  if (!(p.max_time_without_acceptance >= 0.0) || !std::isfinite(p.max_time_without_acceptance)) {
    throw std::invalid_argument("max_time_without_acceptance must be a finite number >= 0");
  }
  if (p.recovery_accepted < 1) throw std::invalid_argument("recovery_accepted must be >= 1");
}

std::string toString(HealthState state) {
  return state == HealthState::kTracking ? "tracking" : "lost";
}

FilterHealth::FilterHealth(const FilterHealthParams& params) : params_(params) {
  validate(params_);
}

void FilterHealth::clearWindow() {
  window_.clear();
  window_rejected_ = window_accepted_ = 0;
  window_nis_ = 0.0;
  window_dof_ = 0;
}

void FilterHealth::reset() {
  state_ = HealthState::kTracking;
  reason_.clear();
  clearWindow();
  consecutive_rejections_ = 0;
  consecutive_accepted_ = 0;
  have_time_ = false;
}

bool FilterHealth::advanceClock(double time) {
  if (!std::isfinite(time)) return false;
  if (have_time_ && time < last_time_) {
    reset();
    ++time_jumps_;
  }
  if (!have_time_) {
    have_time_ = true;
    last_accepted_time_ = time;  // the silence of rule (d) is counted from here
  }
  last_time_ = time;
  return true;
}

void FilterHealth::dropOld(double time) {
  const double oldest = time - params_.window_duration;
  if (window_.empty() || window_.front().time >= oldest) return;
  while (!window_.empty() && window_.front().time < oldest) window_.pop_front();
  // Re-summed rather than subtracted, so rounding cannot accumulate over hours.
  window_rejected_ = window_accepted_ = 0;
  window_nis_ = 0.0;
  window_dof_ = 0;
  for (const Entry& e : window_) {
    if (!e.accepted) {
      ++window_rejected_;
      continue;
    }
    ++window_accepted_;
    window_nis_ += e.nis;
    window_dof_ += e.dof;
  }
}

HealthState FilterHealth::report(double time, UpdateStatus status, double nis, int dof) {
  if (!advanceClock(time)) return state_;
  dropOld(time);
  // An accepted measurement without a usable NIS still counts as accepted, outside rule (c).
  const bool accepted = status == UpdateStatus::kAccepted;
  const bool usable_nis = accepted && std::isfinite(nis) && nis >= 0.0 && dof >= 1;
  window_.push_back({time, accepted, usable_nis ? nis : 0.0, usable_nis ? dof : 0});
  if (accepted) {
    ++window_accepted_;
    window_nis_ += window_.back().nis;
    window_dof_ += window_.back().dof;
    consecutive_rejections_ = 0;
    ++consecutive_accepted_;
    last_accepted_time_ = time;
  } else {
    ++window_rejected_;
    ++consecutive_rejections_;
    consecutive_accepted_ = 0;
  }

  if (state_ == HealthState::kLost) {
    if (consecutive_accepted_ >= params_.recovery_accepted) {
      state_ = HealthState::kTracking;
      reason_.clear();
      clearWindow();
    }
    return state_;
  }
  evaluate(time);
  return state_;
}

HealthState FilterHealth::tick(double time) {
  if (!advanceClock(time)) return state_;
  dropOld(time);
  if (state_ == HealthState::kTracking) evaluate(time);
  return state_;
}

double FilterHealth::windowNisPerDof() const {
  return window_dof_ > 0 ? window_nis_ / window_dof_ : std::numeric_limits<double>::quiet_NaN();
}

double FilterHealth::windowRejectedFraction() const {
  return window_.empty() ? 0.0 : static_cast<double>(window_rejected_) / window_.size();
}

void FilterHealth::becomeLost(const std::string& why) {
  state_ = HealthState::kLost;
  reason_ = why;
  consecutive_accepted_ = 0;
}

void FilterHealth::evaluate(double time) {
  if (consecutive_rejections_ >= params_.max_consecutive_rejections) {
    becomeLost(std::to_string(consecutive_rejections_) + " measurements in a row gated or failed");
    return;
  }
  const int n = static_cast<int>(window_.size());
  if (n >= params_.min_window_measurements &&
      window_rejected_ >= params_.max_rejected_fraction * n) {
    std::ostringstream why;
    why << window_rejected_ << " of the last " << n << " measurements gated or failed";
    becomeLost(why.str());
    return;
  }
  if (window_accepted_ >= params_.min_window_measurements && window_dof_ > 0) {
    if (window_dof_ != bound_dof_) {
      bound_dof_ = window_dof_;
      bound_ =
          params_.window_nis_tolerance * chiSquareQuantile(params_.window_probability, window_dof_);
    }
    if (window_nis_ > bound_) {
      std::ostringstream why;
      why << "windowed NIS " << window_nis_ << " above " << bound_ << " (" << window_accepted_
          << " accepted measurements, " << window_dof_ << " dof)";
      becomeLost(why.str());
      return;
    }
  }
  if (params_.max_time_without_acceptance > 0.0 &&
      time - last_accepted_time_ > params_.max_time_without_acceptance) {
    std::ostringstream why;
    why << "no accepted measurement for " << time - last_accepted_time_ << " s";
    becomeLost(why.str());
  }
}

}  // namespace whereami::ekf
