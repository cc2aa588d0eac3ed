// The generic Kalman steps and chi-square quantiles (kalman.hpp). The incomplete gamma
// function follows the textbook split: its power series below x = a + 1, its continued
// fraction (evaluated by the modified Lentz method) above, each where it converges fast.
#include "whereami/ekf/kalman.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace whereami::ekf {

std::string toString(UpdateStatus status) {
  switch (status) {
    case UpdateStatus::kAccepted:
      return "accepted";
    case UpdateStatus::kGated:
      return "gated";
    case UpdateStatus::kFailed:
      return "failed";
  }
  return "?";
}

namespace {

// (m + m^T) / 2 into a fresh matrix: assigning it back onto m itself would alias the transpose.
Eigen::MatrixXd symmetrised(const Eigen::MatrixXd& m) {
  const Eigen::MatrixXd t = m.transpose();
  return 0.5 * (m + t);
}

}  // namespace

bool isSymmetricPositiveDefinite(const Eigen::MatrixXd& m) {
  if (m.rows() == 0 || m.rows() != m.cols() || !m.allFinite()) return false;
  const double scale = m.cwiseAbs().maxCoeff();
  if ((m - m.transpose()).cwiseAbs().maxCoeff() > 1e-9 * scale) return false;
  const Eigen::LLT<Eigen::MatrixXd> llt(symmetrised(m));
  return llt.info() == Eigen::Success;
}

void predictCovariance(const Eigen::MatrixXd& F, const Eigen::MatrixXd& Q,
                       Eigen::MatrixXd* covariance) {
  *covariance = symmetrised(F * (*covariance) * F.transpose() + Q);
}

void predict(const Eigen::MatrixXd& F, const Eigen::MatrixXd& B, const Eigen::VectorXd& u,
             const Eigen::MatrixXd& Q, Belief* belief) {
  belief->mean = F * belief->mean + B * u;
  predictCovariance(F, Q, &belief->covariance);
}

UpdateResult update(const Eigen::VectorXd& innovation, const Eigen::MatrixXd& H,
                    const Eigen::MatrixXd& R, double gate, Belief* belief) {
  UpdateResult result;
  result.dof = static_cast<int>(innovation.size());
  result.gate = gate;
  result.innovation = innovation;
  const Eigen::MatrixXd& P = belief->covariance;
  const Eigen::Index n = P.rows(), m = innovation.size();
  if (m == 0 || H.rows() != m || H.cols() != n || R.rows() != m || R.cols() != m ||
      belief->mean.size() != n || P.cols() != n) {
    result.reason = "dimensions do not agree";
    return result;
  }
  if (!innovation.allFinite() || !H.allFinite() || !R.allFinite() || std::isnan(gate)) {
    result.reason = "non-finite measurement";
    return result;
  }

  const Eigen::MatrixXd PHt = P * H.transpose();
  const Eigen::MatrixXd S = symmetrised(H * PHt + R);
  result.innovation_covariance = S;
  const Eigen::LLT<Eigen::MatrixXd> llt(S);
  if (llt.info() != Eigen::Success) {
    result.reason = "innovation covariance not positive definite";
    return result;
  }
  result.nis = innovation.dot(llt.solve(innovation));
  if (!std::isfinite(result.nis)) {
    result.reason = "non-finite innovation distance";
    return result;
  }
  if (result.nis > gate) {
    result.status = UpdateStatus::kGated;
    result.reason = "innovation outside the gate";
    return result;
  }

  // K = P H^T S^-1, solved through the Cholesky factor (S and P are symmetric).
  const Eigen::MatrixXd K = llt.solve(PHt.transpose()).transpose();
  const Eigen::MatrixXd IKH = Eigen::MatrixXd::Identity(n, n) - K * H;
  Eigen::VectorXd mean = belief->mean + K * innovation;
  Eigen::MatrixXd cov = symmetrised(IKH * P * IKH.transpose() + K * R * K.transpose());
  if (!mean.allFinite() || !cov.allFinite()) {
    result.reason = "non-finite posterior";
    return result;
  }
  belief->mean = std::move(mean);
  belief->covariance = std::move(cov);
  result.status = UpdateStatus::kAccepted;
  return result;
}

namespace {

// log(x^a e^-x / Gamma(a)), the factor both expansions share.
double logGammaPrefactor(double a, double x) { return a * std::log(x) - x - std::lgamma(a); }

// P(a, x) by its power series sum_n x^n / (a (a+1) ... (a+n)); for x < a + 1.
double lowerGammaSeries(double a, double x) {
  double term = 1.0 / a, sum = term;
  for (int n = 1; n < 10000; ++n) {
    term *= x / (a + n);
    sum += term;
    if (term < sum * 1e-17) break;
  }
  return sum * std::exp(logGammaPrefactor(a, x));
}

// Q(a, x) by its continued fraction 1 / (x + 1 - a - 1 (1 - a) / (x + 3 - a - 2 (2 - a) / ...));
// for x >= a + 1, where the first denominator is at least 2.
double upperGammaFraction(double a, double x) {
  constexpr double kTiny = 1e-300;
  double b = x + 1.0 - a;
  double c = 1.0 / kTiny, d = 1.0 / b, h = d;
  for (int i = 1; i < 10000; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::fabs(d) < kTiny) d = kTiny;
    c = b + an / c;
    if (std::fabs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    const double delta = d * c;
    h *= delta;
    if (std::fabs(delta - 1.0) < 1e-16) break;
  }
  return std::exp(logGammaPrefactor(a, x)) * h;
}

// The regularised incomplete gammas P(a, x) (lower) and Q = 1 - P (upper), each computed
// directly on the side where it is small so tail probabilities keep their relative precision.
double gammaP(double a, double x) {
  if (x <= 0.0) return 0.0;
  if (std::isinf(x)) return 1.0;
  return x < a + 1.0 ? lowerGammaSeries(a, x) : 1.0 - upperGammaFraction(a, x);
}
double gammaQ(double a, double x) {
  if (x <= 0.0) return 1.0;
  if (std::isinf(x)) return 0.0;
  return x < a + 1.0 ? 1.0 - lowerGammaSeries(a, x) : upperGammaFraction(a, x);
}

// A rough standard normal quantile (Tukey's lambda approximation, about 1 % off), only to
// start Newton's iteration near the root.
double roughNormalQuantile(double p) { return 4.91 * (std::pow(p, 0.14) - std::pow(1 - p, 0.14)); }

void checkDof(int dof) {
  if (dof < 1) throw std::invalid_argument("chi-square dof must be >= 1");
}

}  // namespace

double chiSquareCdf(double x, int dof) {
  checkDof(dof);
  if (std::isnan(x)) return x;
  return gammaP(0.5 * dof, 0.5 * x);
}

double chiSquareQuantile(double p, int dof) {
  checkDof(dof);
  if (!(p >= 0.0 && p <= 1.0)) {
    throw std::invalid_argument("chi-square probability must be in [0, 1]");
  }
  if (p == 0.0) return 0.0;
  if (p == 1.0) return std::numeric_limits<double>::infinity();
  const double a = 0.5 * dof, k = dof;
  // f(x) = cdf(x) - p, increasing in x, written through the smaller tail.
  const bool upper = p > 0.5;
  const auto f = [&](double x) {
    return upper ? (1.0 - p) - gammaQ(a, 0.5 * x) : gammaP(a, 0.5 * x) - p;
  };
  const auto density = [&](double x) {
    return 0.5 * std::exp((a - 1.0) * std::log(0.5 * x) - 0.5 * x - std::lgamma(a));
  };

  // Wilson-Hilferty: (X / k)^(1/3) is close to normal with mean 1 - 2 / (9k), variance 2 / (9k).
  const double v = 2.0 / (9.0 * k);
  double x = k * std::pow(1.0 - v + roughNormalQuantile(p) * std::sqrt(v), 3);
  if (!(x > 0.0)) {
    // Far in the lower tail cdf(x) ~ (x / 2)^a / Gamma(a + 1).
    x = 2.0 * std::exp((std::log(p) + std::lgamma(a + 1.0)) / a);
  }

  // Newton on f, kept inside the bracket [lo, hi] that the evaluations establish (bisection
  // where a step would leave it), so a poor start cannot diverge.
  double lo = 0.0, hi = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 200; ++i) {
    const double fx = f(x);
    if (fx == 0.0) return x;
    (fx < 0.0 ? lo : hi) = x;
    double next = x - fx / density(x);
    if (!(next > lo && next < hi)) next = std::isinf(hi) ? 2.0 * x : 0.5 * (lo + hi);
    if (std::fabs(next - x) <= 1e-15 * x || (std::isfinite(hi) && hi - lo <= 1e-15 * hi)) {
      return next;
    }
    x = next;
  }
  return x;
}

LinearKalmanFilter::LinearKalmanFilter(Eigen::MatrixXd A, Eigen::MatrixXd B, Eigen::MatrixXd H,
                                       Eigen::MatrixXd Q, Eigen::MatrixXd R, Eigen::VectorXd x0,
                                       Eigen::MatrixXd P0)
    : A_(std::move(A)),
      B_(std::move(B)),
      H_(std::move(H)),
      Q_(std::move(Q)),
      R_(std::move(R)),
      x_(std::move(x0)),
      P_(std::move(P0)) {}

void LinearKalmanFilter::predict(const Eigen::VectorXd& u) {
  x_ = A_ * x_ + B_ * u;               // line 1
  P_ = A_ * P_ * A_.transpose() + Q_;  // line 2
}

void LinearKalmanFilter::correct(const Eigen::VectorXd& z) {
  S_ = H_ * P_ * H_.transpose() + R_;                                     // line 3
  K_ = P_ * H_.transpose() * S_.inverse();                                // line 4
  x_ = x_ + K_ * (z - H_ * x_);                                           // line 5
  P_ = (Eigen::MatrixXd::Identity(P_.rows(), P_.cols()) - K_ * H_) * P_;  // line 6
}

}  // namespace whereami::ekf
