#include "insp/mpc/information_cost.h"

#include <cmath>
#include <stdexcept>

#include <tbb/parallel_for.h>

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

// Beyond |z| = 30 the sigmoid is flat to e^-30 relative (S' = −S(1 − S), S'' likewise):
// its derivatives are skipped, and a product factor below e^-30 drops the whole term.
constexpr double kFlat = 30.0;
bool Flat(double z) { return std::abs(z) > kFlat; }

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
    : params_(params), triangles_(triangles), source_obstacles_(obstacles) {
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
  for (const Obstacle& ob : obstacles_) {
    for (const Term& t : terms_)
      centroid_to_obstacle_.push_back(-ob.to_unit * (t.centroid - ob.centre));
  }
}

template <bool kDerivatives>
void InformationCost::AddOcclusion(const Vector3d& p, double scale, size_t begin, size_t end,
                                   Evaluation* out) const {
  const size_t n_tri = terms_.size();
  for (size_t q = 0; q < obstacles_.size(); ++q) {
    const Obstacle& ob = obstacles_[q];
    const Vector3d pp = ob.to_unit * (p - ob.centre);  // O_c P in unit space
    const double pp2 = pp.squaredNorm();
    double value = 0.0;
    Vector3d g = Vector3d::Zero();  // unit-space sums, mapped to world space once per obstacle
    Matrix3d H = Matrix3d::Zero();
    for (size_t i = begin; i < end; ++i) {
      const double w = scale * terms_[i].area;
      const Vector3d& to = centroid_to_obstacle_[q * n_tri + i];
      const double tau2 = to.squaredNorm();
      if (tau2 <= 1.0 + 1e-9) {  // the centre of the triangle is inside the obstacle: hidden
        value += w;
        continue;
      }
      const double tau = std::sqrt(tau2);
      // Horizon plane (5-23)–(5-25): margin (P − h)·n = P'·n + 1/|TO|, > 0 behind the plane.
      const double pt = pp.dot(to);
      const double zh = -ob.slope * (pt / tau + 1.0 / tau);
      if (zh > kFlat) continue;  // far in front of the horizon: s_occl < e^-30
      // Occlusion cone (5-33)–(5-35), with ‖PW‖ = |O_cP × T_iO_c| / sqrt(|TO|² − 1) and the
      // norm smoothed on the axis: k = 1 + P'·TO/τ² − (s0/τ²) q, where
      // q² = |P' × TO|² + ε² = τ²|P'|² − (P'·TO)² + ε².
      constexpr double kAxisEps = 1e-3;
      const double q_norm = std::sqrt(std::max(tau2 * pp2 - pt * pt, 0.0) + kAxisEps * kAxisEps);
      const double s0 = std::sqrt(tau2 - 1.0);
      const double zc = -ob.slope * (1.0 + pt / tau2 - s0 / tau2 * q_norm);
      if (zc > kFlat) continue;  // far outside the cone
      const Sigmoid sh = S(zh), sc = S(zc);
      value += w * sh.s * sc.s;  // (5-36)
      if constexpr (kDerivatives) {
        if (Flat(zh) && Flat(zc)) continue;
        const Vector3d dzh = -ob.slope / tau * to;
        const Vector3d dq = (tau2 * pp - pt * to) / q_norm;  // KᵀK P' / q with KᵀK = τ²I − TO TOᵀ
        const Matrix3d ddq =
            (tau2 * Matrix3d::Identity() - to * to.transpose() - dq * dq.transpose()) / q_norm;
        const Vector3d dzc = -ob.slope * (to / tau2 - s0 / tau2 * dq);
        const Matrix3d ddzc = ob.slope * s0 / tau2 * ddq;
        const Vector3d gh = sh.d1 * dzh, gc = sc.d1 * dzc;
        g += w * (sh.s * gc + sc.s * gh);
        H += w * (sh.s * (sc.d2 * dzc * dzc.transpose() + sc.d1 * ddzc) +
                  sc.s * sh.d2 * dzh * dzh.transpose() + gh * gc.transpose() + gc * gh.transpose());
      }
    }
    out->value += value;
    if constexpr (kDerivatives) {  // ∇_P = Mᵀ ∇_P', ∇²_P = Mᵀ ∇²_P' M
      out->gradient += ob.to_unit.transpose() * g;
      out->hessian += ob.to_unit.transpose() * H * ob.to_unit;
    }
  }
}

Evaluation InformationCost::Occlusion(const Vector3d& p) const {
  Evaluation total;
  AddOcclusion<true>(p, 1.0, 0, terms_.size(), &total);
  return total;
}

template <bool kDerivatives>
void InformationCost::AddSurface(const Vector3d& p, size_t begin, size_t end,
                                 Evaluation* out) const {
  const double logit = params_.LogitLevel();
  const double tan_d = std::tan(params_.max_incidence), cos_d = std::cos(params_.max_incidence);
  Evaluation& total = *out;
  // Adds weight · S(z) with ∇z = dz and ∇²z = ddz() (computed only when it matters).
  auto add = [&total](double weight, double z, const Vector3d& dz, auto&& ddz) {
    const Sigmoid s = S(z);
    total.value += weight * s.s;
    if constexpr (kDerivatives) {
      if (Flat(z)) return;
      total.gradient += weight * s.d1 * dz;
      total.hessian += weight * (s.d2 * dz * dz.transpose() + s.d1 * ddz());
    }
  };
  for (size_t i = begin; i < end; ++i) {
    const Term& t = terms_[i];
    const double w = params_.w_information * t.area;
    // Height (5-13), (5-14): z = η · margin.
    for (const auto& [plane, eta] :
         {std::pair{&t.height_min, eta_min_}, std::pair{&t.height_max, eta_max_}}) {
      const double m = plane->normal.dot(p) - plane->offset;
      add(w * params_.w_height, eta * m, eta * plane->normal, [] { return Matrix3d::Zero(); });
    }
    // Incidence (5-20)–(5-22): the slope depends on the height h = (P − A)·n so that the
    // sigmoid is at its optimum level directly above the centroid at any height:
    //   η(h) = ln99 / (cos δ · D(h tan δ − c L)), D the smooth positive part (SPEC §7).
    const double h = (p - t.a).dot(t.normal);
    for (const Plane& plane : t.incidence) {
      const double eps = 0.05 * plane.width + 1e-3;
      const Smooth d = SmoothPositive(h * tan_d - plane.fraction * plane.width, eps);
      const double eta = logit / (cos_d * d.v);
      const double m = plane.normal.dot(p) - plane.offset;
      if constexpr (!kDerivatives) {
        add(w * params_.w_incidence, eta * m, Vector3d::Zero(), [] { return Matrix3d::Zero(); });
      } else {
        const double deta = -logit / cos_d * d.d1 * tan_d / (d.v * d.v);
        const Vector3d dz = deta * m * t.normal + eta * plane.normal;
        add(w * params_.w_incidence, eta * m, dz, [&] {
          const double ddeta = -logit / cos_d * tan_d * tan_d *
                               (d.d2 / (d.v * d.v) - 2.0 * d.d1 * d.d1 / (d.v * d.v * d.v));
          return Matrix3d(
              ddeta * m * t.normal * t.normal.transpose() +
              deta * (t.normal * plane.normal.transpose() + plane.normal * t.normal.transpose()));
        });
      }
    }
  }
}

template <bool kDerivatives>
Evaluation InformationCost::Sum(const Vector3d& p) const {
  auto range = [&](size_t begin, size_t end) {
    Evaluation e;
    AddSurface<kDerivatives>(p, begin, end, &e);
    AddOcclusion<kDerivatives>(p, params_.w_information * params_.w_occlusion, begin, end, &e);
    return e;
  };
  // Large sets are split in blocks over TBB's shared pool (deterministic: fixed blocks, summed
  // in block order); small ones stay on the calling thread.
  constexpr size_t kBlock = 256;
  const size_t n = terms_.size();
  if (n < 2 * kBlock) return range(0, n);
  const size_t blocks = (n + kBlock - 1) / kBlock;
  std::vector<Evaluation> parts(blocks);
  tbb::parallel_for(size_t{0}, blocks,
                    [&](size_t b) { parts[b] = range(b * kBlock, std::min(n, (b + 1) * kBlock)); });
  Evaluation total;
  for (const Evaluation& e : parts) total += e;
  return total;
}

Evaluation InformationCost::Evaluate(const Vector3d& p) const { return Sum<true>(p); }

double InformationCost::Value(const Vector3d& p) const { return Sum<false>(p).value; }

}  // namespace insp::mpc
