#include "insp/geometry/observability.h"

#include <algorithm>
#include <cmath>

namespace insp::geometry {

bool ObservabilityOptions::IsValid(std::string* why) const {
  if (!std::isfinite(d_min) || d_min < 0.0) {
    *why = "d_min (" + std::to_string(d_min) + ") must be finite and >= 0";
    return false;
  }
  if (!std::isfinite(d_max) || d_max <= d_min) {
    *why =
        "d_min (" + std::to_string(d_min) + ") must be below d_max (" + std::to_string(d_max) + ")";
    return false;
  }
  if (!std::isfinite(max_incidence) || max_incidence <= 0.0 || max_incidence >= M_PI / 2) {
    *why = "max_incidence (" + std::to_string(max_incidence * 180.0 / M_PI) +
           " deg) must be in (0, 90) deg";
    return false;
  }
  return true;
}

double ObservabilityPlanes::MinMargin(const Vec3& p) const {
  double m = Margin(0, p);
  for (int j = 1; j < 8; ++j) m = std::min(m, Margin(j, p));
  return m;
}

ObservabilityPlanes MakeObservabilityPlanes(const Triangle& t, const ObservabilityOptions& o) {
  ObservabilityPlanes planes;
  const Vec3& n = t.normal;
  // (4-2): d_min < (P − A)·n < d_max.
  planes.normal[0] = n;
  planes.offset[0] = n.dot(t.a) + o.d_min;
  planes.normal[1] = -n;
  planes.offset[1] = -(n.dot(t.a) + o.d_max);
  const double c = std::cos(o.max_incidence), s = std::sin(o.max_incidence);
  const std::array<const Vec3*, 3> v = {&t.a, &t.b, &t.c};
  for (int k = 0; k < 3; ++k) {
    const Vec3& a = *v[static_cast<size_t>(k)];
    const Vec3& b = *v[static_cast<size_t>((k + 1) % 3)];
    const Vec3& opposite = *v[static_cast<size_t>((k + 2) % 3)];
    const Vec3 e = (b - a).normalized();
    // (4-5): the normal rotated by ±δ about the edge (e ⊥ n, so the last term of (4-3) vanishes).
    const Vec3 v_plus = n * c + e.cross(n) * s;
    const Vec3 v_minus = n * c - e.cross(n) * s;
    // (4-6): plane normals; n_{A,AB−} through the edge, n_{C,AB+} through the opposite vertex.
    const Vec3 n_edge = e.cross(v_minus);
    const Vec3 n_opposite = -e.cross(v_plus);
    planes.normal[static_cast<size_t>(2 + 2 * k)] = n_edge;
    planes.offset[static_cast<size_t>(2 + 2 * k)] = n_edge.dot(a);
    planes.normal[static_cast<size_t>(3 + 2 * k)] = n_opposite;
    planes.offset[static_cast<size_t>(3 + 2 * k)] = n_opposite.dot(opposite);
  }
  return planes;
}

bool IsObservable(const Triangle& t, const Vec3& p, const ObservabilityOptions& o) {
  return MakeObservabilityPlanes(t, o).Contains(p);
}

bool IsObservableStrict(const Triangle& t, const Vec3& p, const ObservabilityOptions& o) {
  const double h = (p - t.a).dot(t.normal);
  if (!(h > o.d_min && h < o.d_max)) return false;
  const double reach = h * std::tan(o.max_incidence);
  for (const Vec3* v : {&t.a, &t.b, &t.c}) {
    const Vec3 d = p - *v;
    const Vec3 lateral = d - d.dot(t.normal) * t.normal;
    if (lateral.norm() > reach) return false;
  }
  return true;
}

bool OccludedByEllipsoid(const Vec3& target, const Vec3& viewer, const Ellipsoid& e) {
  // Unit-sphere space of the obstacle, origin moved to the target: T O_c = −T', T P = P' − T'.
  const Vec3 t = e.ToUnitSpace(target);
  const Vec3 tp = e.ToUnitSpace(viewer) - t;
  const Vec3 to = -t;
  const double to2 = to.squaredNorm();
  if (to2 <= 1.0) return true;                     // the target is inside the obstacle
  if ((tp - to).squaredNorm() < 1.0) return true;  // the viewer is inside the obstacle
  const double dot = tp.dot(to);
  const bool before_horizon = dot < to2 - 1.0;  // (4-13)
  if (before_horizon) return false;
  const double tp2 = tp.squaredNorm();
  return dot > 0.0 && dot * dot > (to2 - 1.0) * tp2;  // (4-17), multiplied by ‖T P‖²
}

}  // namespace insp::geometry
