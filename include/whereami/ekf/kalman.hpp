// Generic Kalman filter steps on a Gaussian belief (mean, covariance) of any dimension: the
// covariance prediction F P F^T + Q, the measurement update in Joseph form with Mahalanobis
// gating, and the chi-square quantiles the gates are set from. The extended filter
// (pose_ekf.hpp) linearises its models and calls these; LinearKalmanFilter is the seed paper's
// Algorithm 1 written literally, kept as the reference the generic steps are tested against.
//
// Notation of the paper (§2.1, eqs. 8-16, Algorithm 1), which is Welch & Bishop's rather than
// Probabilistic Robotics': A the state transition, B the control matrix, H the measurement
// matrix, Q the *process* (movement) noise, R the *measurement* noise, S the innovation
// covariance, K the gain. (Probabilistic Robotics swaps Q and R and writes C for H.)
#pragma once

#include <Eigen/Core>
#include <limits>
#include <string>

namespace whereami::ekf {

/// A Gaussian belief: the filter's state estimate and its covariance.
struct Belief {
  Eigen::VectorXd mean;
  Eigen::MatrixXd covariance;
};

/// The outcome of one measurement update.
enum class UpdateStatus {
  kAccepted,  ///< applied to the belief
  kGated,     ///< NIS above the gate: an outlier, the belief is untouched
  kFailed,    ///< unusable input (non-finite, covariance not positive definite, ...): untouched
};
std::string toString(UpdateStatus status);

struct UpdateResult {
  UpdateStatus status = UpdateStatus::kFailed;
  /// Normalised innovation squared nu^T S^-1 nu (the squared Mahalanobis distance); NaN when
  /// the update failed before it could be computed.
  double nis = std::numeric_limits<double>::quiet_NaN();
  int dof = 0;                                            ///< the measurement's dimension
  double gate = std::numeric_limits<double>::infinity();  ///< the NIS bound it was held to
  Eigen::VectorXd innovation;                             ///< nu = z - h(x), angles wrapped
  Eigen::MatrixXd innovation_covariance;                  ///< S = H P H^T + R
  const char* reason = "";                                ///< why it was gated or failed

  bool accepted() const { return status == UpdateStatus::kAccepted; }
};

/// True when `m` is square, finite, symmetric to a relative 1e-9 and Cholesky-decomposable.
bool isSymmetricPositiveDefinite(const Eigen::MatrixXd& m);

/// P <- F P F^T + Q, symmetrised. The mean is the caller's: an EKF moves it with its
/// non-linear model, a linear filter with predict() below.
void predictCovariance(const Eigen::MatrixXd& F, const Eigen::MatrixXd& Q,
                       Eigen::MatrixXd* covariance);

/// Linear prediction x <- F x + B u, P <- F P F^T + Q.
void predict(const Eigen::MatrixXd& F, const Eigen::MatrixXd& B, const Eigen::VectorXd& u,
             const Eigen::MatrixXd& Q, Belief* belief);

/// The measurement update for innovation nu = z - h(x) (the caller wraps angles), measurement
/// Jacobian H and measurement noise R. Computes S = H P H^T + R and the NIS; when the NIS
/// exceeds `gate` (use chiSquareQuantile; +infinity: never gated) the result is kGated and the
/// belief untouched. Otherwise K = P H^T S^-1, x <- x + K nu and, in Joseph form,
/// P <- (I - K H) P (I - K H)^T + K R K^T, symmetrised: it stays symmetric positive
/// semi-definite under rounding where the textbook (I - K H) P does not. Non-finite input, an
/// S that is not positive definite or a non-finite result give kFailed with the belief
/// untouched.
UpdateResult update(const Eigen::VectorXd& innovation, const Eigen::MatrixXd& H,
                    const Eigen::MatrixXd& R, double gate, Belief* belief);

/// The chi-square distribution function P(X <= x) for `dof` degrees of freedom (the
/// regularised lower incomplete gamma function P(dof / 2, x / 2)). Throws
/// std::invalid_argument when dof < 1.
double chiSquareCdf(double x, int dof);

/// The x with chiSquareCdf(x, dof) = p, to a relative 1e-12: a gate that keeps a fraction p of
/// consistent measurements. p = 1 gives +infinity (no gate), p = 0 gives 0. Throws
/// std::invalid_argument when p is outside [0, 1] or dof < 1.
double chiSquareQuantile(double p, int dof);

/// The seed paper's Algorithm 1 (§2.1) line by line, in its notation: the reference the generic
/// steps are checked against, not meant for use in the localiser (the covariance update
/// (I - K H) P' loses symmetry under rounding).
class LinearKalmanFilter {
 public:
  /// A the state transition, B the control matrix, H the measurement matrix, Q the process
  /// noise, R the measurement noise; x0, P0 the initial estimate.
  LinearKalmanFilter(Eigen::MatrixXd A, Eigen::MatrixXd B, Eigen::MatrixXd H, Eigen::MatrixXd Q,
                     Eigen::MatrixXd R, Eigen::VectorXd x0, Eigen::MatrixXd P0);

  /// Lines 1-2: the a priori estimate x' = A x + B u, P' = A P A^T + Q.
  void predict(const Eigen::VectorXd& u);
  /// Lines 3-6: S = H P' H^T + R, K = P' H^T S^-1, x = x' + K (z - H x'), P = (I - K H) P'.
  void correct(const Eigen::VectorXd& z);

  const Eigen::VectorXd& state() const { return x_; }
  const Eigen::MatrixXd& covariance() const { return P_; }
  const Eigen::MatrixXd& innovationCovariance() const { return S_; }  ///< of the last correct()
  const Eigen::MatrixXd& gain() const { return K_; }                  ///< of the last correct()

 private:
  Eigen::MatrixXd A_, B_, H_, Q_, R_;
  Eigen::VectorXd x_;
  Eigen::MatrixXd P_, S_, K_;
};

}  // namespace whereami::ekf
