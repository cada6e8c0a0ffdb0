#include "estimators/geometry_util.h"

#include <algorithm>
#include <limits>

namespace mvr::internal {

int SolveCubicReal(double c3, double c2, double c1, double c0, double roots[3]) {
  const double scale = std::max({std::abs(c3), std::abs(c2), std::abs(c1), std::abs(c0)});
  if (!(scale > 0) || !std::isfinite(scale)) return 0;
  int n = 0;
  if (std::abs(c3) < 1e-12 * scale) {
    if (std::abs(c2) < 1e-12 * scale) {
      if (std::abs(c1) < 1e-12 * scale) return 0;
      roots[0] = -c0 / c1;
      return 1;
    }
    const double disc = c1 * c1 - 4 * c2 * c0;
    if (disc < 0) return 0;
    const double sq = std::sqrt(disc);
    // Numerically stable form of the two roots.
    const double q = -0.5 * (c1 + (c1 >= 0 ? sq : -sq));
    roots[n++] = q / c2;
    if (q != 0) roots[n++] = c0 / q;
    return n;
  }
  // Monic x^3 + a x^2 + b x + c, depressed by x = t - a/3: t^3 + p t + q.
  const double a = c2 / c3, b = c1 / c3, c = c0 / c3;
  const double p = b - a * a / 3.0;
  const double q = 2.0 * a * a * a / 27.0 - a * b / 3.0 + c;
  const double disc = q * q / 4.0 + p * p * p / 27.0;
  if (disc > 0) {
    const double sq = std::sqrt(disc);
    const double u = std::cbrt(-q / 2.0 + sq);
    const double v = std::cbrt(-q / 2.0 - sq);
    roots[n++] = u + v - a / 3.0;
  } else if (p == 0) {
    roots[n++] = -a / 3.0;
  } else {
    // Three real roots (trigonometric form).
    const double r = 2.0 * std::sqrt(-p / 3.0);
    const double arg = std::clamp(3.0 * q / (p * r), -1.0, 1.0);
    const double phi = std::acos(arg) / 3.0;
    for (int k = 0; k < 3; ++k) roots[n++] = r * std::cos(phi - 2.0 * M_PI * k / 3.0) - a / 3.0;
  }
  // Newton polish on the monic polynomial.
  for (int k = 0; k < n; ++k) {
    double x = roots[k];
    for (int it = 0; it < 3; ++it) {
      const double f = ((x + a) * x + b) * x + c;
      const double df = (3 * x + 2 * a) * x + b;
      if (!(std::abs(df) > std::numeric_limits<double>::min())) break;
      const double step = f / df;
      x -= step;
      if (std::abs(step) <= 1e-16 * std::abs(x)) break;
    }
    roots[k] = x;
  }
  return n;
}

}  // namespace mvr::internal
