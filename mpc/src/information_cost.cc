#include "insp/mpc/information_cost.h"

#include <cmath>
#include <stdexcept>

#include "insp/geometry/observability.h"

namespace insp::mpc {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

// The minimisation sigmoid S(z) = 1 / (1 + e^z) of (5-3), (5-7), evaluated without overflow,
// with dS/dz = −S(1 − S) and d²S/dz² = S(1 − S)(1 − 2S).
struct Sigmoid {
  double s, d1, d2;
};

Sigmoid S(double z) {
  double s;
  if (z > 0.0) {
    const double e = std::exp(-z);
    s = e / (1.0 + e);
  } else {
    s = 1.0 / (1.0 + std::exp(z));
  }
  const double q = s * (1.0 - s);
  return {s, -q, q * (1.0 - 2.0 * s)};
}

// S(z(P)) given ∇z and ∇²z: value, gradient, Hessian (chain rule).
Evaluation Compose(double z, const Vector3d& dz, const Matrix3d& ddz) {
  const Sigmoid s = S(z);
  Evaluation e;
  e.value = s.s;
  e.gradient = s.d1 * dz;
  e.hessian = s.d2 * dz * dz.transpose() + s.d1 * ddz;
  return e;
}

// Smooth positive part 0.5 (x + sqrt(x² + ε²)) and its derivatives: the guard of (5-20).
struct Smooth {
  double v, d1, d2;
};
Smooth SmoothPositive(double x, double eps) {
  const double r = std::sqrt(x * x + eps * eps);
  return {0.5 * (x + r), 0.5 * (1.0 + x / r), 0.5 * eps * eps / (r * r * r)};
}

}  // namespace

InformationCost::InformationCost(const std::vector<geometry::Triangle>& triangles,
                                 const std::vector<geometry::Ellipsoid>& obstacles,
                                 const MpcParameters& params)
    : params_(params) {
  std::string why;
  if (!params.IsValid(&why)) throw std::invalid_argument("MPC parameters: " + why);
  const double logit = params.LogitLevel();
  eta_min_ = logit / ((params.d_max - params.d_min) * params.d_opt);          // (5-11)
  eta_max_ = logit / ((params.d_max - params.d_min) * (1.0 - params.d_opt));  // (5-12)
  geometry::ObservabilityOptions o;
  o.d_min = params.d_min;
  o.d_max = params.d_max;
  o.max_incidence = params.max_incidence;
  for (size_t i = 0; i < triangles.size(); ++i) {
    const geometry::Triangle& t = triangles[i];
    if (!(t.area > 0.0))
      throw std::invalid_argument("triangle " + std::to_string(i) + " is degenerate");
    const geometry::ObservabilityPlanes planes = geometry::MakeObservabilityPlanes(t, o);
    Term term;
    term.area = t.area;
    term.normal = t.normal;
    term.a = t.a;
    term.centroid = t.centroid;
    term.height_min = {planes.normal[0], planes.offset[0], 0.0, 0.0};
    term.height_max = {planes.normal[1], planes.offset[1], 0.0, 0.0};
    const std::array<Vector3d, 3> v = {t.a, t.b, t.c};
    for (int k = 0; k < 3; ++k) {
      const double edge = (v[static_cast<size_t>((k + 1) % 3)] - v[static_cast<size_t>(k)]).norm();
      const double width = 2.0 * t.area / edge;  // L: distance of the opposite vertex to the edge
      // Plane through the edge: the centroid lies L/3 inside it (5-22); through the opposite
      // vertex: 2L/3 (5-21).
      term.incidence[static_cast<size_t>(2 * k)] = {planes.normal[static_cast<size_t>(2 + 2 * k)],
                                                    planes.offset[static_cast<size_t>(2 + 2 * k)],
                                                    1.0 / 3.0, width};
      term.incidence[static_cast<size_t>(2 * k + 1)] = {
          planes.normal[static_cast<size_t>(3 + 2 * k)],
          planes.offset[static_cast<size_t>(3 + 2 * k)], 2.0 / 3.0, width};
    }
    terms_.push_back(term);
  }
  for (const geometry::Ellipsoid& e : obstacles) {
    e.Validate();
    Obstacle ob;
    ob.to_unit = e.radii.cwiseInverse().asDiagonal() * e.rotation.transpose();
    ob.centre = e.centre;
    ob.slope = logit * e.radii.minCoeff() / params.occlusion_width;
    obstacles_.push_back(ob);
  }
}

Evaluation InformationCost::TriangleOcclusion(const Term& t, const Vector3d& p) const {
  Evaluation total;
  for (const Obstacle& ob : obstacles_) {
    const Matrix3d& M = ob.to_unit;
    const Vector3d to = -M * (t.centroid - ob.centre);  // T_i O_c in unit space (O_c at 0)
    const Vector3d pp = M * (p - ob.centre);            // O_c P in unit space
    const double tau2 = to.squaredNorm();
    if (tau2 <= 1.0 + 1e-9) {  // the centre of the triangle is inside the obstacle: hidden
      total.value += 1.0;
      continue;
    }
    const double tau = std::sqrt(tau2);
    // Horizon plane (5-23)–(5-25): margin (P − h)·n = P'·n + 1/|TO|, > 0 behind the plane.
    const Vector3d n = to / tau;
    const double horizon = pp.dot(n) + 1.0 / tau;
    const Evaluation sh = Compose(-ob.slope * horizon, -ob.slope * n, Matrix3d::Zero());
    // Occlusion cone (5-33)–(5-35), with ‖PW‖ = |O_cP × T_iO_c| / sqrt(|TO|² − 1) and the
    // norm smoothed on the axis: k = 1 + P'·TO/τ² − (s0/τ²) q.
    Matrix3d K;  // w = P' × TO = K P'
    K << 0, to.z(), -to.y(), -to.z(), 0, to.x(), to.y(), -to.x(), 0;
    const Matrix3d KtK = K.transpose() * K;
    constexpr double kAxisEps = 1e-3;
    const Vector3d ktkp = KtK * pp;
    const double q = std::sqrt(pp.dot(ktkp) + kAxisEps * kAxisEps);
    const Vector3d dq = ktkp / q;
    const Matrix3d ddq = KtK / q - dq * dq.transpose() / q;
    const double s0 = std::sqrt(tau2 - 1.0);
    const double k = 1.0 + pp.dot(to) / tau2 - s0 / tau2 * q;
    const Vector3d dk = to / tau2 - s0 / tau2 * dq;
    const Matrix3d ddk = -s0 / tau2 * ddq;
    const Evaluation sc = Compose(-ob.slope * k, -ob.slope * dk, -ob.slope * ddk);
    // (5-36): the product, then back to world space (∇_P = Mᵀ ∇_P', ∇²_P = Mᵀ ∇² M).
    const Vector3d g = sh.value * sc.gradient + sc.value * sh.gradient;
    const Matrix3d H = sh.value * sc.hessian + sc.value * sh.hessian +
                       sh.gradient * sc.gradient.transpose() +
                       sc.gradient * sh.gradient.transpose();
    total.value += sh.value * sc.value;
    total.gradient += M.transpose() * g;
    total.hessian += M.transpose() * H * M;
  }
  return total;
}

Evaluation InformationCost::Occlusion(const Vector3d& p) const {
  Evaluation total;
  for (const Term& t : terms_) {
    Evaluation e = TriangleOcclusion(t, p);
    total.value += t.area * e.value;
    total.gradient += t.area * e.gradient;
    total.hessian += t.area * e.hessian;
  }
  return total;
}

Evaluation InformationCost::Evaluate(const Vector3d& p) const {
  const double logit = params_.LogitLevel();
  const double tan_d = std::tan(params_.max_incidence), cos_d = std::cos(params_.max_incidence);
  Evaluation total;
  for (const Term& t : terms_) {
    Evaluation tri;
    // Height (5-13), (5-14): z = η · margin.
    for (const auto& [plane, eta] :
         {std::pair{&t.height_min, eta_min_}, std::pair{&t.height_max, eta_max_}}) {
      const double m = plane->normal.dot(p) - plane->offset;
      Evaluation e = Compose(eta * m, eta * plane->normal, Matrix3d::Zero());
      tri.value += params_.w_height * e.value;
      tri.gradient += params_.w_height * e.gradient;
      tri.hessian += params_.w_height * e.hessian;
    }
    // Incidence (5-20)–(5-22): the slope depends on the height h = (P − A)·n so that the
    // sigmoid is at its optimum level directly above the centroid at any height:
    //   η(h) = ln99 / (cos δ · D(h tan δ − c L)), D the smooth positive part (SPEC §7).
    const double h = (p - t.a).dot(t.normal);
    for (const Plane& plane : t.incidence) {
      const double eps = 0.05 * plane.width + 1e-3;
      const Smooth d = SmoothPositive(h * tan_d - plane.fraction * plane.width, eps);
      const double eta = logit / (cos_d * d.v);
      const double deta = -logit / cos_d * d.d1 * tan_d / (d.v * d.v);
      const double ddeta = -logit / cos_d * tan_d * tan_d *
                           (d.d2 / (d.v * d.v) - 2.0 * d.d1 * d.d1 / (d.v * d.v * d.v));
      const double m = plane.normal.dot(p) - plane.offset;
      const Vector3d dz = deta * m * t.normal + eta * plane.normal;
      const Matrix3d ddz =
          ddeta * m * t.normal * t.normal.transpose() +
          deta * (t.normal * plane.normal.transpose() + plane.normal * t.normal.transpose());
      Evaluation e = Compose(eta * m, dz, ddz);
      tri.value += params_.w_incidence * e.value;
      tri.gradient += params_.w_incidence * e.gradient;
      tri.hessian += params_.w_incidence * e.hessian;
    }
    if (!obstacles_.empty()) {
      const Evaluation occ = TriangleOcclusion(t, p);
      tri.value += params_.w_occlusion * occ.value;
      tri.gradient += params_.w_occlusion * occ.gradient;
      tri.hessian += params_.w_occlusion * occ.hessian;
    }
    const double w = params_.w_information * t.area;
    total.value += w * tri.value;
    total.gradient += w * tri.gradient;
    total.hessian += w * tri.hessian;
  }
  return total;
}

}  // namespace insp::mpc
