#include "insp/geometry/ellipsoid.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace insp::geometry {
namespace {

// Closest point on the axis-aligned ellipsoid with semi-axes e to the point y, both in the
// ellipsoid's frame. The closest point is x_i = e_i² y_i / (t + e_i²) where t is the unique
// root of f(t) = Σ (e_i y_i / (t + e_i²))² − 1 on t > −min e_i² (f decreases strictly there).
// Zero components are nudged off the axis planes so that the root is always bracketed; the
// distance is continuous, so the nudge changes it by far less than the nudge itself.
Vec3 ClosestOnAxisAligned(const Vec3& e, const Vec3& y_in) {
  const double scale = e.maxCoeff();
  Vec3 sign, y;
  for (int i = 0; i < 3; ++i) {
    sign[i] = y_in[i] < 0.0 ? -1.0 : 1.0;
    y[i] = std::max(std::abs(y_in[i]), 1e-14 * scale);
  }
  const Vec3 e2 = e.cwiseProduct(e);
  auto f = [&](double t) {
    double s = 0.0;
    for (int i = 0; i < 3; ++i) {
      const double q = e[i] * y[i] / (t + e2[i]);
      s += q * q;
    }
    return s - 1.0;
  };
  double lo = -e2.minCoeff();
  double hi = scale * y.norm() + scale * scale;  // f(hi) < 0
  for (int it = 0; it < 200 && hi - lo > 0.0; ++it) {
    const double mid = 0.5 * (lo + hi);
    if (mid <= lo || mid >= hi) break;
    (f(mid) > 0.0 ? lo : hi) = mid;
  }
  const double t = 0.5 * (lo + hi);
  Vec3 x;
  for (int i = 0; i < 3; ++i) x[i] = sign[i] * e2[i] * y[i] / (t + e2[i]);
  return x;
}

}  // namespace

void Ellipsoid::Validate() const {
  const std::string who = name.empty() ? std::string("ellipsoid") : "ellipsoid '" + name + "'";
  if (!IsFinite(centre)) throw std::invalid_argument(who + ": centre " + ToString(centre) + " is not finite");
  if (!IsFinite(radii) || (radii.array() <= 0.0).any()) {
    throw std::invalid_argument(who + ": radii " + ToString(radii) + " must be finite and > 0");
  }
  if (!rotation.allFinite() || (rotation.transpose() * rotation - Mat3::Identity()).norm() > 1e-6 ||
      rotation.determinant() < 0.0) {
    throw std::invalid_argument(who + ": rotation is not a proper rotation matrix");
  }
}

Vec3 Ellipsoid::ToUnitSpace(const Vec3& p) const {
  return (rotation.transpose() * (p - centre)).cwiseQuotient(radii);
}

Vec3 Ellipsoid::ClosestPoint(const Vec3& p) const {
  const Vec3 local = rotation.transpose() * (p - centre);
  return centre + rotation * ClosestOnAxisAligned(radii, local);
}

double Ellipsoid::SignedDistance(const Vec3& p) const {
  const double d = (ClosestPoint(p) - p).norm();
  return Contains(p) ? -d : d;
}

double Ellipsoid::SegmentSignedDistance(const Vec3& a, const Vec3& b, double tol) const {
  const double length = (b - a).norm();
  if (length <= tol) return SignedDistance(a);
  auto g = [&](double s) { return SignedDistance(a + s * (b - a)); };
  const double phi = 0.5 * (std::sqrt(5.0) - 1.0);
  double lo = 0.0, hi = 1.0;
  double x1 = hi - phi * (hi - lo), x2 = lo + phi * (hi - lo);
  double g1 = g(x1), g2 = g(x2);
  while ((hi - lo) * length > tol) {
    if (g1 < g2) {
      hi = x2;
      x2 = x1;
      g2 = g1;
      x1 = hi - phi * (hi - lo);
      g1 = g(x1);
    } else {
      lo = x1;
      x1 = x2;
      g1 = g2;
      x2 = lo + phi * (hi - lo);
      g2 = g(x2);
    }
  }
  return std::min({g(0.0), g(1.0), g(0.5 * (lo + hi))});
}

bool Ellipsoid::SegmentIntersects(const Vec3& a, const Vec3& b) const {
  const Vec3 p = ToUnitSpace(a);
  const Vec3 d = ToUnitSpace(b) - p;
  // |p + s d|² = 1, s in [0, 1]: the minimum of the quadratic over [0, 1] below 1.
  const double dd = d.squaredNorm();
  double s = dd > 0.0 ? std::clamp(-p.dot(d) / dd, 0.0, 1.0) : 0.0;
  return (p + s * d).squaredNorm() <= 1.0;
}

Box Ellipsoid::BoundingBox() const {
  // Half-extent along world axis i: sqrt(Σ_j (R_ij r_j)²).
  Vec3 half;
  for (int i = 0; i < 3; ++i) half[i] = rotation.row(i).cwiseProduct(radii.transpose()).norm();
  return Box{centre - half, centre + half};
}

Ellipsoid Ellipsoid::Inflated(double margin) const {
  Ellipsoid e = *this;
  e.radii = radii + Vec3::Constant(margin);
  return e;
}

Mat3 RotationFromRollPitchYaw(double roll, double pitch, double yaw) {
  return (Eigen::AngleAxisd(yaw, Vec3::UnitZ()) * Eigen::AngleAxisd(pitch, Vec3::UnitY()) *
          Eigen::AngleAxisd(roll, Vec3::UnitX()))
      .toRotationMatrix();
}

}  // namespace insp::geometry
