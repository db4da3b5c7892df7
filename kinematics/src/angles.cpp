#include "toolpose/kinematics/angles.hpp"

#include <cmath>

namespace toolpose::kinematics {

namespace {

// sin and cos of r, |r| ≤ π/4, by the minimax polynomials of fdlibm's __kernel_sin and
// __kernel_cos (coefficients: Copyright (C) 1993 by Sun Microsystems, Inc.; "Permission to use,
// copy, modify, and distribute this software is freely granted, provided that this notice is
// preserved"). Their error on this interval is below one ulp. With the reduction below being exact,
// this is all a full std::sin/std::cos would still do, without its own range checks and reduction.
constexpr double S1 = -1.66666666666666324348e-01;
constexpr double S2 = 8.33333333332248946124e-03;
constexpr double S3 = -1.98412698298579493134e-04;
constexpr double S4 = 2.75573137070700676789e-06;
constexpr double S5 = -2.50507602534068634195e-08;
constexpr double S6 = 1.58969099521155010221e-10;
constexpr double C1 = 4.16666666666666019037e-02;
constexpr double C2 = -1.38888888888741095749e-03;
constexpr double C3 = 2.48015872894767294178e-05;
constexpr double C4 = -2.75573143513906633035e-07;
constexpr double C5 = 2.08757232129817482790e-09;
constexpr double C6 = -1.13596475577881948265e-11;

inline double kernel_sin(double x) {
  const double z = x * x;
  const double r = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
  return x + (z * x) * (S1 + z * r);
}

inline double kernel_cos(double x) {
  const double z = x * x;
  const double w = z * z;
  const double r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
  // 1 − z/2 + z·r, summed so that the rounding error of 1 − z/2 is recovered.
  const double hz = 0.5 * z;
  const double one_minus_hz = 1.0 - hz;
  return one_minus_hz + (((1.0 - one_minus_hz) - hz) + z * r);
}

}  // namespace

double wrap_deg(double angle_deg) {
  // Within ±180° the remainder is the angle itself (also at ±180, a tie that rounds to the even
  // quotient 0), so the library call is skipped for the common case.
  if (std::abs(angle_deg) <= 180) return angle_deg;
  return std::remainder(angle_deg, 360.0);
}

double wrap_rad(double angle_rad) {
  // remainder against the double 2π is not exact, but within an ulp of the true wrap.
  return std::remainder(angle_rad, 2 * kPi);
}

double unwrap_near(double angle_rad, double reference_rad) {
  return reference_rad + wrap_rad(angle_rad - reference_rad);
}

SinCos sin_cos(double angle_rad) {
  if (!(std::abs(angle_rad) <= 2 * kPi)) {
    return {std::sin(angle_rad), std::cos(angle_rad)};
  }
  // Reduce by the nearest whole quarter turn q, |q| ≤ 4 (any nearby q would do for sin and cos;
  // the nearest one matters only for exactness). The reduction r = x − q·(π/2) is exact: q·(π/2)
  // is exact for q = 0, ±1, ±2, ±4 (powers of two), and for ±3 it is taken as π then π/2; each
  // subtraction has its operands within a factor of two of each other, so Sterbenz's lemma makes
  // it exact. Hence the doubles nearest the quarter turns reduce to exactly 0 and give exact 0/±1.
  // (No nearbyint or fma: without SSE4.1/FMA in the target both are slow library calls.) |r| is
  // then at most π/4 plus an ulp, where the kernels hold.
  const double t = angle_rad * (2 / kPi);
  const int q = static_cast<int>(t < 0 ? t - 0.5 : t + 0.5);
  const int first = (q == 3 || q == -3) ? q / 3 * 2 : q;
  const double r = (angle_rad - first * kHalfPi) - (q - first) * kHalfPi;
  const double s = kernel_sin(r);
  const double c = kernel_cos(r);
  switch (q & 3) {
    case 0:
      return {s, c};
    case 1:
      return {c, -s};
    case 2:
      return {-s, -c};
    default:
      return {-c, s};
  }
}

}  // namespace toolpose::kinematics
