// The generic Kalman steps: equal to the seed paper's Algorithm 1 on random linear systems, the
// Joseph form's symmetry and positive semi-definiteness, gating and refused input, and the
// chi-square distribution against tables and closed forms.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "whereami/ekf/kalman.hpp"
#include "whereami/mcl/random.hpp"

using namespace whereami::ekf;
using whereami::mcl::gaussian;
using whereami::mcl::Rng;
using whereami::mcl::uniform;

namespace {

Eigen::MatrixXd randomMatrix(Rng& rng, int rows, int cols, double stddev) {
  Eigen::MatrixXd m(rows, cols);
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) m(i, j) = gaussian(rng, stddev);
  return m;
}

Eigen::VectorXd randomVector(Rng& rng, int n, double stddev) {
  return randomMatrix(rng, n, 1, stddev);
}

// A well-conditioned random covariance: L L^T plus a floor on the diagonal.
Eigen::MatrixXd randomCovariance(Rng& rng, int n, double scale) {
  const Eigen::MatrixXd l = randomMatrix(rng, n, n, std::sqrt(scale));
  return l * l.transpose() + 0.1 * scale * Eigen::MatrixXd::Identity(n, n);
}

// A draw from N(0, cov).
Eigen::VectorXd drawGaussian(Rng& rng, const Eigen::MatrixXd& cov) {
  const Eigen::MatrixXd l = Eigen::LLT<Eigen::MatrixXd>(cov).matrixL();
  return l * randomVector(rng, static_cast<int>(cov.rows()), 1.0);
}

double relativeDifference(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(b.cwiseAbs().maxCoeff(), 1e-300);
}

double minEigenvalue(const Eigen::MatrixXd& m) {
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(m).eigenvalues().minCoeff();
}

}  // namespace

// --- The generic steps are the paper's Algorithm 1. ---

TEST(Kalman, GenericStepsEqualAlgorithm1OnRandomLinearSystems) {
  struct Dims {
    int n, m, k;  // state, measurement, control
  };
  const Dims dims[] = {{1, 1, 1}, {2, 1, 1}, {3, 3, 2}, {4, 2, 2}, {6, 2, 3}};
  Rng rng(20240605);
  for (const Dims& d : dims) {
    for (int system = 0; system < 4; ++system) {
      // A near a rotation-like map with spectral radius about 1 (neither diverging nor
      // collapsing over the run), random B, H, noises and start.
      const Eigen::MatrixXd A =
          Eigen::MatrixXd::Identity(d.n, d.n) + randomMatrix(rng, d.n, d.n, 0.2);
      const Eigen::MatrixXd B = randomMatrix(rng, d.n, d.k, 1.0);
      const Eigen::MatrixXd H = randomMatrix(rng, d.m, d.n, 1.0);
      const Eigen::MatrixXd Q = randomCovariance(rng, d.n, 0.05);  // process noise (paper's Q)
      const Eigen::MatrixXd R = randomCovariance(rng, d.m, 0.2);   // measurement noise (paper's R)
      const Eigen::VectorXd x0 = randomVector(rng, d.n, 1.0);
      const Eigen::MatrixXd P0 = randomCovariance(rng, d.n, 1.0);

      LinearKalmanFilter reference(A, B, H, Q, R, x0, P0);
      Belief belief{x0, P0};
      Eigen::VectorXd truth = x0 + drawGaussian(rng, P0);
      for (int step = 0; step < 40; ++step) {
        const Eigen::VectorXd u = randomVector(rng, d.k, 1.0);
        truth = A * truth + B * u + drawGaussian(rng, Q);
        const Eigen::VectorXd z = H * truth + drawGaussian(rng, R);

        reference.predict(u);
        predict(A, B, u, Q, &belief);
        ASSERT_LE(relativeDifference(belief.mean, reference.state()), 1e-12) << "step " << step;
        ASSERT_LE(relativeDifference(belief.covariance, reference.covariance()), 1e-12);

        reference.correct(z);
        const UpdateResult r =
            update(z - H * belief.mean, H, R, std::numeric_limits<double>::infinity(), &belief);
        ASSERT_EQ(r.status, UpdateStatus::kAccepted);
        ASSERT_EQ(r.dof, d.m);
        ASSERT_LE(relativeDifference(r.innovation_covariance, reference.innovationCovariance()),
                  1e-12);
        ASSERT_LE(relativeDifference(belief.mean, reference.state()), 1e-12)
            << "n " << d.n << " m " << d.m << " step " << step;
        ASSERT_LE(relativeDifference(belief.covariance, reference.covariance()), 1e-12)
            << "n " << d.n << " m " << d.m << " step " << step;
      }
    }
  }
}

TEST(Kalman, NisIsTheSquaredMahalanobisDistanceOfTheInnovation) {
  Belief b{Eigen::Vector2d(1.0, -1.0), Eigen::Vector2d(4.0, 1.0).asDiagonal()};
  const Eigen::MatrixXd H = Eigen::Matrix2d::Identity();
  const Eigen::MatrixXd R = Eigen::Vector2d(1.0, 1.0).asDiagonal();
  const UpdateResult r = update(Eigen::Vector2d(5.0, 2.0), H, R, 100.0, &b);
  ASSERT_TRUE(r.accepted());
  // S = diag(5, 2): nis = 25 / 5 + 4 / 2.
  EXPECT_NEAR(r.nis, 7.0, 1e-12);
  EXPECT_NEAR(r.innovation_covariance(0, 0), 5.0, 1e-12);
  EXPECT_NEAR(r.innovation_covariance(1, 1), 2.0, 1e-12);
  // Scalar gains 4/5 and 1/2.
  EXPECT_NEAR(b.mean(0), 1.0 + 0.8 * 5.0, 1e-12);
  EXPECT_NEAR(b.mean(1), -1.0 + 0.5 * 2.0, 1e-12);
  EXPECT_NEAR(b.covariance(0, 0), 0.8, 1e-12);
  EXPECT_NEAR(b.covariance(1, 1), 0.5, 1e-12);
}

// --- Joseph form. ---

TEST(Kalman, JosephFormKeepsTheCovarianceSymmetricAndPositiveSemiDefinite) {
  Rng rng(77);
  Belief b{Eigen::VectorXd::Zero(3), Eigen::MatrixXd::Identity(3, 3)};
  for (int i = 0; i < 10000; ++i) {
    // Measurements from almost perfect (variance 1e-12: the textbook form's worst case) to
    // vague, of 1 to 3 dimensions, with an occasional prediction so it does not only shrink.
    const int m = 1 + static_cast<int>(uniform(rng, 0.0, 3.0));
    const Eigen::MatrixXd H = randomMatrix(rng, m, 3, 1.0);
    const double scale = std::pow(10.0, uniform(rng, -12.0, 2.0));
    const Eigen::MatrixXd R = randomCovariance(rng, m, scale);
    const Eigen::VectorXd nu = drawGaussian(rng, H * b.covariance * H.transpose() + R);
    const UpdateResult r = update(nu, H, R, std::numeric_limits<double>::infinity(), &b);
    ASSERT_EQ(r.status, UpdateStatus::kAccepted) << r.reason;
    if (i % 7 == 0) {
      const Eigen::MatrixXd F = Eigen::MatrixXd::Identity(3, 3) + randomMatrix(rng, 3, 3, 0.1);
      predictCovariance(F, randomCovariance(rng, 3, 1e-4), &b.covariance);
    }
    ASSERT_TRUE(b.covariance.allFinite()) << i;
    ASSERT_EQ((b.covariance - b.covariance.transpose()).cwiseAbs().maxCoeff(), 0.0) << i;
    const double largest = b.covariance.cwiseAbs().maxCoeff();
    ASSERT_GE(minEigenvalue(b.covariance), -1e-12 * largest) << "update " << i;
  }
}

// --- Gating and refused input: the belief is untouched. ---

TEST(Kalman, GatingRejectsAnOutlierAndLeavesTheBeliefUntouched) {
  const Belief before{Eigen::Vector2d(0.5, -0.5), Eigen::Matrix2d::Identity()};
  const Eigen::MatrixXd H = Eigen::Matrix2d::Identity(), R = Eigen::Matrix2d::Identity();
  const double gate = chiSquareQuantile(0.99, 2);  // 9.21

  Belief b = before;
  UpdateResult r = update(Eigen::Vector2d(6.0, 0.0), H, R, gate, &b);  // nis = 36 / 2 = 18
  EXPECT_EQ(r.status, UpdateStatus::kGated);
  EXPECT_NEAR(r.nis, 18.0, 1e-12);
  EXPECT_EQ(r.gate, gate);
  EXPECT_EQ(b.mean, before.mean);
  EXPECT_EQ(b.covariance, before.covariance);

  r = update(Eigen::Vector2d(4.0, 0.0), H, R, gate, &b);  // nis = 8 < 9.21
  EXPECT_EQ(r.status, UpdateStatus::kAccepted);
  EXPECT_NE(b.mean, before.mean);
}

TEST(Kalman, RefusesNonFiniteOrInconsistentInputAndLeavesTheBeliefUntouched) {
  const Belief before{Eigen::Vector2d(0.5, -0.5), Eigen::Matrix2d::Identity()};
  const Eigen::MatrixXd H = Eigen::Matrix2d::Identity(), R = Eigen::Matrix2d::Identity();
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Belief b = before;

  EXPECT_EQ(update(Eigen::Vector2d(nan, 0.0), H, R, inf, &b).status, UpdateStatus::kFailed);
  EXPECT_EQ(update(Eigen::Vector2d(inf, 0.0), H, R, inf, &b).status, UpdateStatus::kFailed);
  Eigen::MatrixXd bad_h = H;
  bad_h(1, 0) = nan;
  EXPECT_EQ(update(Eigen::Vector2d(1.0, 0.0), bad_h, R, inf, &b).status, UpdateStatus::kFailed);
  // S = P + R = diag(1 - 3, 2) is not positive definite.
  const Eigen::MatrixXd negative_r = Eigen::Vector2d(-3.0, 1.0).asDiagonal();
  const UpdateResult r = update(Eigen::Vector2d(1.0, 0.0), H, negative_r, inf, &b);
  EXPECT_EQ(r.status, UpdateStatus::kFailed);
  EXPECT_STRNE(r.reason, "");
  // A 3-dimensional H for a 2-dimensional state.
  EXPECT_EQ(update(Eigen::Vector2d(1.0, 0.0), Eigen::MatrixXd::Identity(2, 3), R, inf, &b).status,
            UpdateStatus::kFailed);
  EXPECT_EQ(update(Eigen::Vector2d(1.0, 0.0), H, R, nan, &b).status, UpdateStatus::kFailed);

  EXPECT_EQ(b.mean, before.mean);
  EXPECT_EQ(b.covariance, before.covariance);
}

TEST(Kalman, SymmetricPositiveDefiniteCheck) {
  EXPECT_TRUE(isSymmetricPositiveDefinite(Eigen::Matrix3d::Identity()));
  Eigen::Matrix2d m;
  m << 2.0, 1.0, 1.0, 2.0;
  EXPECT_TRUE(isSymmetricPositiveDefinite(m));
  m << 1.0, 2.0, 2.0, 1.0;  // eigenvalues 3 and -1
  EXPECT_FALSE(isSymmetricPositiveDefinite(m));
  m << 2.0, 1.0, 0.9, 2.0;  // not symmetric
  EXPECT_FALSE(isSymmetricPositiveDefinite(m));
  m << 1.0, 0.0, 0.0, 0.0;  // singular
  EXPECT_FALSE(isSymmetricPositiveDefinite(m));
  m << 1.0, 0.0, 0.0, std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(isSymmetricPositiveDefinite(m));
  EXPECT_FALSE(isSymmetricPositiveDefinite(Eigen::MatrixXd::Identity(2, 3)));
}

// --- Chi-square. ---

TEST(ChiSquare, QuantilesMatchTheTables) {
  // The usual 3-decimal table.
  EXPECT_NEAR(chiSquareQuantile(0.95, 1), 3.841, 5e-4);
  EXPECT_NEAR(chiSquareQuantile(0.95, 2), 5.991, 5e-4);
  EXPECT_NEAR(chiSquareQuantile(0.95, 3), 7.815, 5e-4);
  EXPECT_NEAR(chiSquareQuantile(0.99, 1), 6.635, 5e-4);
  EXPECT_NEAR(chiSquareQuantile(0.99, 2), 9.210, 5e-4);
  EXPECT_NEAR(chiSquareQuantile(0.99, 3), 11.345, 5e-4);
  // Higher dof and further tails, to 1e-12 relative (values from a 30-digit evaluation).
  const struct {
    double p;
    int dof;
    double x;
  } cases[] = {
      {0.95, 10, 18.307038053275144},   {0.95, 100, 124.34211340400407},
      {0.99, 60, 88.379418901449318},   {0.999, 1, 10.827566170662731},
      {0.999, 3, 16.266236196238129},   {0.99999, 1, 19.511420964666266},
      {0.99999, 3, 25.901749745671492}, {0.99999, 100, 172.09894203615856},
  };
  for (const auto& c : cases) {
    EXPECT_NEAR(chiSquareQuantile(c.p, c.dof), c.x, 1e-12 * c.x) << c.p << " " << c.dof;
  }
}

TEST(ChiSquare, QuantileInvertsTheClosedFormDistributions) {
  // dof 2: cdf = 1 - exp(-x / 2), so the quantile is -2 log(1 - p) exactly.
  for (double p : {1e-9, 1e-3, 0.1, 0.5, 0.9, 0.999, 1.0 - 1e-9}) {
    const double exact = -2.0 * std::log1p(-p);
    EXPECT_NEAR(chiSquareQuantile(p, 2), exact, 1e-12 * exact) << p;
  }
  // dof 1 and 3 through the error function.
  const auto cdf1 = [](double x) { return std::erf(std::sqrt(0.5 * x)); };
  const auto cdf3 = [](double x) {
    return std::erf(std::sqrt(0.5 * x)) - std::sqrt(2.0 * x / M_PI) * std::exp(-0.5 * x);
  };
  for (double p : {1e-6, 0.01, 0.3, 0.5, 0.7, 0.95, 0.99}) {
    EXPECT_NEAR(cdf1(chiSquareQuantile(p, 1)), p, 1e-12 * std::max(p, 1e-3)) << p;
    EXPECT_NEAR(cdf3(chiSquareQuantile(p, 3)), p, 1e-12 * std::max(p, 1e-3)) << p;
  }
}

TEST(ChiSquare, CdfMatchesClosedForms) {
  // Even dof 2m: the upper tail is the Poisson sum exp(-x/2) sum_{j<m} (x/2)^j / j!.
  const auto upper_even = [](double x, int dof) {
    double term = std::exp(-0.5 * x), sum = 0.0;
    for (int j = 0; j < dof / 2; ++j) {
      sum += term;
      term *= 0.5 * x / (j + 1);
    }
    return sum;
  };
  for (int dof : {2, 4, 10, 60}) {
    for (double x : {0.01, 0.5, 2.0, 9.0, 30.0, 80.0}) {
      const double expected = 1.0 - upper_even(x, dof);
      EXPECT_NEAR(chiSquareCdf(x, dof), expected, 1e-13) << dof << " " << x;
    }
  }
  for (double x : {1e-4, 0.5, 3.0, 20.0}) {
    EXPECT_NEAR(chiSquareCdf(x, 1), std::erf(std::sqrt(0.5 * x)), 1e-14) << x;
  }
  EXPECT_EQ(chiSquareCdf(0.0, 3), 0.0);
  EXPECT_EQ(chiSquareCdf(-1.0, 3), 0.0);
  EXPECT_EQ(chiSquareCdf(std::numeric_limits<double>::infinity(), 3), 1.0);
}

TEST(ChiSquare, EdgesAndInvalidArguments) {
  EXPECT_EQ(chiSquareQuantile(0.0, 3), 0.0);
  EXPECT_TRUE(std::isinf(chiSquareQuantile(1.0, 3)));
  EXPECT_THROW(chiSquareQuantile(-0.1, 3), std::invalid_argument);
  EXPECT_THROW(chiSquareQuantile(1.1, 3), std::invalid_argument);
  EXPECT_THROW(chiSquareQuantile(std::numeric_limits<double>::quiet_NaN(), 3),
               std::invalid_argument);
  EXPECT_THROW(chiSquareQuantile(0.5, 0), std::invalid_argument);
  EXPECT_THROW(chiSquareCdf(1.0, 0), std::invalid_argument);
  // Monotone in p and in dof.
  double last = 0.0;
  for (double p = 0.01; p < 1.0; p += 0.01) {
    const double x = chiSquareQuantile(p, 4);
    EXPECT_GT(x, last);
    last = x;
  }
  EXPECT_LT(chiSquareQuantile(0.95, 2), chiSquareQuantile(0.95, 3));
}
