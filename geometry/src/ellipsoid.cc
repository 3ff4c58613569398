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
// We solve for s = t + min e_i² > 0, so that small s (points deep inside) keep full relative
// precision. Zero components are nudged off the axis planes so that the root is always
// bracketed; the distance is continuous, so the nudge changes it by less than the nudge.
Vec3 ClosestOnAxisAligned(const Vec3& e, const Vec3& y_in) {
  const double scale = e.maxCoeff();
  Vec3 sign, y;
  for (int i = 0; i < 3; ++i) {
    sign[i] = y_in[i] < 0.0 ? -1.0 : 1.0;
    y[i] = std::max(std::abs(y_in[i]), 1e-14 * scale);
  }
  const Vec3 e2 = e.cwiseProduct(e);
  const double e2_min = e2.minCoeff();
  const Vec3 shift = e2 - Vec3::Constant(e2_min);  // t + e_i² = s + shift_i, exactly
  auto f = [&](double s) {
    double sum = 0.0;
    for (int i = 0; i < 3; ++i) {
      const double q = e[i] * y[i] / (s + shift[i]);
      sum += q * q;
    }
    return sum - 1.0;
  };
  double lo = 0.0;
  double hi = scale * y.norm() + scale * scale;  // f(hi) < 0
  for (int it = 0; it < 2100; ++it) {
    const double mid = 0.5 * (lo + hi);
    if (mid <= lo || mid >= hi) break;
    (f(mid) > 0.0 ? lo : hi) = mid;
  }
  const double s = 0.5 * (lo + hi);
  Vec3 x;
  for (int i = 0; i < 3; ++i) x[i] = sign[i] * e2[i] * y[i] / (s + shift[i]);
  return x;
}

}  // namespace

void Ellipsoid::Validate() const {
  const std::string who = name.empty() ? std::string("ellipsoid") : "ellipsoid '" + name + "'";
  if (!IsFinite(centre))
    throw std::invalid_argument(who + ": centre " + ToString(centre) + " is not finite");
  if (!IsFinite(radii) || (radii.array() <= 0.0).any() || (radii.array() > 1e6).any()) {
    throw std::invalid_argument(who + ": radii " + ToString(radii) +
                                " must be finite, > 0 and at most 1e6 m");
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
  if (!IsFinite(p))
    throw std::invalid_argument("ellipsoid distance: point " + ToString(p) + " is not finite");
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
  if (!IsFinite(a) || !IsFinite(b)) {
    throw std::invalid_argument("ellipsoid segment test: " + ToString(a) + " .. " + ToString(b) +
                                " is not finite");
  }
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
  if (!std::isfinite(margin) || margin < 0.0) {
    throw std::invalid_argument("inflation margin " + std::to_string(margin) +
                                " must be finite and >= 0");
  }
  if (margin == 0.0) return *this;
  // Containment of convex sets is an inequality of support functions: E' ⊇ E ⊕ B(m) iff
  // h_E'(u) ≥ h_E(u) + m for every unit u. With w_i = (Rᵀu)_i² on the simplex,
  // h_E(u) = sqrt(Σ r_i² w_i) =: φ(w), which is concave; any tangent plane of φ lies above it:
  // φ(w) ≤ Σ g_i w_i with g_i = (r_i² + s²) / (2s), s in [r_min, r_max]. Radii
  // r'_i = sqrt(r_i² + 2 m g_i + m²) then give h_E'(u)² ≥ (φ + m)². Adding m to every radius
  // is NOT enough for an elongated ellipsoid. We pick the s of least volume (exact for a sphere).
  const double r_min = radii.minCoeff(), r_max = radii.maxCoeff();
  Ellipsoid best = *this;
  double best_volume = kInfinity;
  constexpr int kSteps = 64;
  for (int k = 0; k <= kSteps; ++k) {
    const double s = r_min + (r_max - r_min) * k / kSteps;
    Vec3 r;
    for (int i = 0; i < 3; ++i) {
      const double g = (radii[i] * radii[i] + s * s) / (2.0 * s);
      r[i] = std::sqrt(radii[i] * radii[i] + 2.0 * margin * g + margin * margin);
    }
    const double volume = r.prod();
    if (volume < best_volume) {
      best_volume = volume;
      best.radii = r;
    }
  }
  return best;
}

Mat3 RotationFromRollPitchYaw(double roll, double pitch, double yaw) {
  return (Eigen::AngleAxisd(yaw, Vec3::UnitZ()) * Eigen::AngleAxisd(pitch, Vec3::UnitY()) *
          Eigen::AngleAxisd(roll, Vec3::UnitX()))
      .toRotationMatrix();
}

Vec3 RollPitchYawFromRotation(const Mat3& r) {
  // R = Rz(ψ) Ry(θ) Rx(φ): r20 = −sin θ, r21 = cos θ sin φ, r22 = cos θ cos φ,
  // r10 = cos θ sin ψ, r00 = cos θ cos ψ.
  const double pitch = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  if (std::abs(r(2, 0)) > 1.0 - 1e-12) {  // gimbal lock: roll folded into yaw
    return Vec3(0.0, pitch, std::atan2(-r(0, 1), r(1, 1)));
  }
  return Vec3(std::atan2(r(2, 1), r(2, 2)), pitch, std::atan2(r(1, 0), r(0, 0)));
}

}  // namespace insp::geometry
