#pragma once
// Shared helpers for the tests: matrix comparisons with explicit tolerances and seeded samples.

#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <Eigen/Core>

namespace toolpose::test {

/// Asserts that two matrices agree entry by entry within `tolerance`, printing both otherwise.
template <typename A, typename B>
::testing::AssertionResult near(const Eigen::MatrixBase<A>& a, const Eigen::MatrixBase<B>& b,
                                double tolerance) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) {
    return ::testing::AssertionFailure() << "shapes differ";
  }
  const double diff = (a - b).cwiseAbs().maxCoeff();
  if (diff <= tolerance) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "max difference " << diff << " > " << tolerance << "\n"
                                       << a << "\nvs\n"
                                       << b;
}

/// A fixed-seed generator: the same samples on every run (never time-seeded).
inline std::mt19937_64& rng() {
  static std::mt19937_64 g(20251206);
  return g;
}

inline double uniform(double lo, double hi) {
  return std::uniform_real_distribution<>(lo, hi)(rng());
}

/// A unit vector uniformly on the sphere.
inline Eigen::Vector3d random_unit() {
  std::normal_distribution<> n;
  Eigen::Vector3d v(n(rng()), n(rng()), n(rng()));
  return v.normalized();
}

}  // namespace toolpose::test
