// Helpers shared by the geometry tests: independent references (analytic box geometry).
#pragma once

#include <algorithm>
#include <cmath>

#include "insp/geometry/types.h"

namespace insp::geometry::testing {

/// Exact signed distance from p to an axis-aligned box (negative inside).
inline double BoxSignedDistance(const Box& box, const Vec3& p) {
  const Vec3 c = box.Centre(), h = 0.5 * box.Size();
  const Vec3 q = (p - c).cwiseAbs() - h;
  const double outside = q.cwiseMax(0.0).norm();
  const double inside = std::min(q.maxCoeff(), 0.0);
  return outside + inside;
}

/// Slab test: the parameter interval of the segment a + s(b − a), s in [0, 1], inside the box.
inline bool SegmentHitsBox(const Box& box, const Vec3& a, const Vec3& b) {
  double lo = 0.0, hi = 1.0;
  const Vec3 d = b - a;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(d[i]) < 1e-15) {
      if (a[i] < box.min[i] || a[i] > box.max[i]) return false;
      continue;
    }
    double t0 = (box.min[i] - a[i]) / d[i], t1 = (box.max[i] - a[i]) / d[i];
    if (t0 > t1) std::swap(t0, t1);
    lo = std::max(lo, t0);
    hi = std::min(hi, t1);
    if (lo > hi) return false;
  }
  return true;
}

/// Minimum of the (convex) box distance along a segment, by golden-section search.
inline double SegmentBoxDistance(const Box& box, const Vec3& a, const Vec3& b) {
  auto f = [&](double s) { return std::max(0.0, BoxSignedDistance(box, a + s * (b - a))); };
  const double phi = 0.5 * (std::sqrt(5.0) - 1.0);
  double lo = 0.0, hi = 1.0;
  for (int i = 0; i < 200; ++i) {
    const double x1 = hi - phi * (hi - lo), x2 = lo + phi * (hi - lo);
    (f(x1) < f(x2) ? hi : lo) = (f(x1) < f(x2) ? x2 : x1);
  }
  return std::min({f(0.0), f(1.0), f(0.5 * (lo + hi))});
}

}  // namespace insp::geometry::testing
