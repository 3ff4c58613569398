#include "insp/mpc/information_cost.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "insp/geometry/scenes.h"
#include "test_helpers.h"

namespace insp::mpc {
namespace {

using Eigen::Vector3d;
using test::GridMinimum;
using test::MakeTriangle;
using test::TopFace;

void ExpectDerivativesMatch(const InformationCost& cost, const Vector3d& p) {
  const Evaluation e = cost.Evaluate(p);
  const double step = 1e-5;
  for (int j = 0; j < 3; ++j) {
    Vector3d plus = p, minus = p;
    plus[j] += step;
    minus[j] -= step;
    const Evaluation ep = cost.Evaluate(plus), em = cost.Evaluate(minus);
    const double fd = (ep.value - em.value) / (2 * step);
    EXPECT_NEAR(fd, e.gradient[j], 1e-6 * (1 + std::abs(fd))) << "at " << p.transpose();
    const Vector3d fd2 = (ep.gradient - em.gradient) / (2 * step);
    EXPECT_LT((fd2 - e.hessian.col(j)).norm(), 1e-5 * (1 + fd2.norm())) << "at " << p.transpose();
  }
  EXPECT_TRUE(e.hessian.isApprox(e.hessian.transpose(), 1e-12));
}

TEST(InformationCost, DerivativesMatchFiniteDifferences) {
  geometry::Ellipsoid ob;
  ob.centre = Vector3d(0.5, -0.3, 6.5);
  ob.radii = Vector3d(0.6, 0.4, 0.8);
  ob.rotation = geometry::RotationFromRollPitchYaw(0.3, -0.2, 0.7);
  const InformationCost cost(TopFace(), {ob}, MpcParameters{});
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  // Reference: central finite differences (ExpectDerivativesMatch) at 40 points drawn above
  // the face and clear of the obstacle; a draw inside or near it is replaced, not skipped.
  int compared = 0;
  for (int draw = 0; draw < 1000 && compared < 40; ++draw) {
    const Vector3d p(4 * u(rng), 4 * u(rng), 5.0 + 0.4 + 4 * std::abs(u(rng)));
    if (ob.Level(p) < 1.2) continue;
    ExpectDerivativesMatch(cost, p);
    ++compared;
  }
  EXPECT_EQ(compared, 40);
}

TEST(InformationCost, FiniteAndSmoothWhereTheIncidenceSlopeIsSingular) {
  // (5-20) is singular at h tan δ = 2L/3 and changes sign below; the guarded slope is smooth.
  const geometry::Triangle t =
      MakeTriangle(Vector3d(0, 0, 0), Vector3d(3, 0, 0), Vector3d(0, 3, 0));
  const InformationCost cost({t}, {}, MpcParameters{});
  const double L = 3.0 / std::sqrt(2.0);  // height over the hypotenuse
  for (double h : {-1.0, -0.01, 0.0, 0.01, L / 3 / std::tan(M_PI / 3),
                   2 * L / 3 / std::tan(M_PI / 3), 1.3, 3.0}) {
    const Vector3d p(1.0, 1.0, h);
    const Evaluation e = cost.Evaluate(p);
    EXPECT_TRUE(std::isfinite(e.value) && e.gradient.allFinite() && e.hessian.allFinite()) << h;
    ExpectDerivativesMatch(cost, p + Vector3d(0.013, -0.007, 0.0));
  }
}

TEST(InformationCost, OneTriangleIsBestSeenFromJustAboveItsCentroid) {
  // §7-1: with d_min 1, d_max 6, d_opt 0.02 the optimum lies above the centroid ~1.1 m out.
  const geometry::Triangle t =
      MakeTriangle(Vector3d(0, 0, 0), Vector3d(1, 0, 0), Vector3d(0.3, 0.9, 0));
  const InformationCost cost({t}, {}, MpcParameters{});
  const Vector3d best = GridMinimum(cost, Vector3d(-2, -2, 0.2), Vector3d(3, 3, 7));
  EXPECT_LT((best.head<2>() - t.centroid.head<2>()).norm(), 0.05) << best.transpose();
  EXPECT_GT(best.z(), 1.0);
  EXPECT_LT(best.z(), 1.3) << best.transpose();
  RecordProperty("optimum_height_m", std::to_string(best.z()));
}

TEST(InformationCost, SquareFaceIsBestSeenFromItsAxis) {
  // Appendix C-1: 32 triangles of a square face; the optimum is on the axis through its centre.
  const InformationCost cost(TopFace(), {}, MpcParameters{});
  const Vector3d best = GridMinimum(cost, Vector3d(-4, -4, 5.2), Vector3d(4, 4, 12));
  EXPECT_LT(best.head<2>().norm(), 0.05) << best.transpose();
  EXPECT_GT(best.z(), 6.0);  // above d_min over the face
}

TEST(InformationCost, AnObstacleOnTheLineOfSightMovesTheOptimumAside) {
  // Appendix C-2: a ball between the face and its optimum pushes the optimum off the axis.
  const InformationCost free_cost(TopFace(), {}, MpcParameters{});
  const Vector3d free_best = GridMinimum(free_cost, Vector3d(-4, -4, 5.2), Vector3d(4, 4, 12));
  geometry::Ellipsoid ball;
  ball.centre = Vector3d(0, 0, 5.0 + 0.6 * (free_best.z() - 5.0));
  ball.radii = Vector3d::Constant(0.5);
  const InformationCost cost(TopFace(), {ball}, MpcParameters{});
  const Vector3d best = GridMinimum(cost, Vector3d(-4, -4, 5.2), Vector3d(4, 4, 12));
  // Off the axis by more than the ball's radius: the centre is no longer hidden.
  EXPECT_GT(best.head<2>().norm(), 0.5) << best.transpose();
  EXPECT_GT(cost.Occlusion(free_best).value, 10 * cost.Occlusion(best).value);
}

TEST(InformationCost, LargeSetsEqualTheSumOfTheirTriangles) {
  // Sets of 512+ triangles are reduced in parallel blocks, with negligible sigmoids skipped:
  // the result must equal the sum of one-triangle costs (each evaluated on its own), and the
  // value-only path must agree with the full one.
  const geometry::World world = geometry::MakeBuiltinScene("aircraft-tail");
  std::vector<geometry::Triangle> set;
  for (int t = 0; t < world.mesh->num_triangles() && set.size() < 700; t += 7)
    set.push_back(world.mesh->triangle(t));
  std::vector<geometry::Ellipsoid> obstacles(2);
  obstacles[0].centre = set[10].centroid + 3.0 * set[10].normal;
  obstacles[0].radii = Vector3d(0.5, 0.7, 0.4);
  obstacles[1].centre = set[300].centroid + 2.0 * set[300].normal;
  obstacles[1].radii = Vector3d::Constant(0.6);
  const MpcParameters params;
  const InformationCost cost(set, obstacles, params);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 4; ++trial) {
    const Vector3d p = set[static_cast<size_t>(100 * trial)].centroid +
                       set[static_cast<size_t>(100 * trial)].normal * 3.0 +
                       Vector3d(u(rng), u(rng), u(rng));
    Evaluation sum;
    for (const geometry::Triangle& t : set)
      sum += InformationCost({t}, obstacles, params).Evaluate(p);
    const Evaluation e = cost.Evaluate(p);
    EXPECT_NEAR(e.value, sum.value, 1e-9 * (1 + std::abs(sum.value)));
    EXPECT_LT((e.gradient - sum.gradient).norm(), 1e-9 * (1 + sum.gradient.norm()));
    EXPECT_LT((e.hessian - sum.hessian).norm(), 1e-9 * (1 + sum.hessian.norm()));
    EXPECT_NEAR(cost.Value(p), e.value, 1e-12 * (1 + std::abs(e.value)));
  }
}

TEST(InformationCost, BadParametersAreNamed) {
  MpcParameters p;
  p.d_opt = 1.5;
  try {
    InformationCost cost(TopFace(), {}, p);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "MPC parameters: d_opt (1.500000) must be in (0, 1)");
  }
  std::string why;
  EXPECT_TRUE(MpcParameters{}.IsValid(&why)) << why;
}

// ---------------------------------------------------------------------------------------------
// An independent reference for J (issue 18 item 5): the information cost written out here in
// plain scalar code from the thesis text (Chapters 4 and 5) and SPEC §7, one function per
// equation, and compared with InformationCost::Evaluate at points where none of SPEC §7's
// guards or clamps is needed (so the literal formulas apply). Written before reading
// mpc/src/information_cost.cc.
namespace reference {

// (5-8): the sigmoid exponent at the optimum, ln(c / (1 − c)) (ln 99 for c = 0.99).
double Eq5_8_Logit(double c) { return std::log(c / (1.0 - c)); }

// (5-1): s(x) = 1 / (1 + e^(−η x)).
double Eq5_1_Sigmoid(double eta, double x) { return 1.0 / (1.0 + std::exp(-eta * x)); }

// (5-3): maximising s(x) is minimising s(−x): the penalty of a constraint whose margin x is
// > 0 when satisfied.
double Eq5_3_Penalty(double eta, double margin) { return Eq5_1_Sigmoid(eta, -margin); }

// (5-4): the height of P over the triangle's plane (t any point of it, n unit).
double Eq5_4_Height(const Vector3d& p, const Vector3d& t, const Vector3d& n) {
  return (p - t).dot(n);
}

// (5-11), (5-12): the slopes of the d_min and d_max sigmoids.
double Eq5_11_EtaDMin(const MpcParameters& m) {
  return Eq5_8_Logit(m.sigmoid_level) / ((m.d_max - m.d_min) * m.d_opt);
}
double Eq5_12_EtaDMax(const MpcParameters& m) {
  return Eq5_8_Logit(m.sigmoid_level) / ((m.d_max - m.d_min) * (1.0 - m.d_opt));
}

// (5-13), (5-14) with (4-2) and (5-5): the penalties of d > d_min and −d > −d_max.
double Eq5_13_DMinPenalty(double d, const MpcParameters& m) {
  return Eq5_3_Penalty(Eq5_11_EtaDMin(m), d - m.d_min);
}
double Eq5_14_DMaxPenalty(double d, const MpcParameters& m) {
  return Eq5_3_Penalty(Eq5_12_EtaDMax(m), m.d_max - d);
}

// (4-3): Rodrigues' rotation of v by θ about the unit vector k.
Vector3d Eq4_3_Rodrigues(const Vector3d& v, const Vector3d& k, double theta) {
  return v * std::cos(theta) + k.cross(v) * std::sin(theta) +
         k * k.dot(v) * (1.0 - std::cos(theta));
}

// One edge's two incidence planes (4-4)…(4-7): the edge XY (unit direction e, cyclic order
// A→B→C) with opposite vertex Z. The plane rotated by +δ is anchored at Z (n_{Z,XY+}), the one
// rotated by −δ at X (n_{X,XY−}); each is a margin (P − anchor)·normal > 0.
struct IncidencePlane {
  Vector3d anchor, normal;
  double fraction;  // c of (5-20)/(5-22): 2/3 for the plane through Z, 1/3 for the one at X
  double width;     // L: the triangle's height over XY
};

// (4-6): n_{Z,XY+} = −XY × v_{XY+} and n_{X,XY−} = XY × v_{XY−}, v of (4-4)/(4-5).
std::array<IncidencePlane, 2> Eq4_6_EdgePlanes(const Vector3d& x, const Vector3d& y,
                                               const Vector3d& z, const Vector3d& n, double delta,
                                               double area) {
  const Vector3d e = (y - x).normalized();
  const double width = 2.0 * area / (y - x).norm();
  const Vector3d v_plus = Eq4_3_Rodrigues(n, e, delta);    // (4-4)
  const Vector3d v_minus = Eq4_3_Rodrigues(n, e, -delta);  // (4-4)
  return {IncidencePlane{z, -e.cross(v_plus), 2.0 / 3.0, width},
          IncidencePlane{x, e.cross(v_minus), 1.0 / 3.0, width}};
}

// (5-20) as corrected by SPEC §7: η = ln 99 / (cos δ (h tan δ − c L)), h = (P − A)·n (5-18).
double Eq5_20_IncidenceSlope(double h, double c, double width, const MpcParameters& m) {
  const double denominator = h * std::tan(m.max_incidence) - c * width;
  EXPECT_GT(denominator, 0.1) << "the (5-20) clamp would be active: not a literal point";
  return Eq5_8_Logit(m.sigmoid_level) / (std::cos(m.max_incidence) * denominator);
}

// (5-21) (anchored at the opposite vertex, SPEC §7) and (5-22): the incidence penalties.
double Eq5_21_IncidencePenalty(const Vector3d& p, const IncidencePlane& plane, double h,
                               const MpcParameters& m) {
  const double eta = Eq5_20_IncidenceSlope(h, plane.fraction, plane.width, m);
  return Eq5_3_Penalty(eta, (p - plane.anchor).dot(plane.normal));
}

// The eight visibility penalties of one triangle, weighted as SPEC §7 decides for (5-37):
// w_height (s_dmin + s_dmax) + w_incidence Σ_6 s_incidence.
double VisibilityPenalty(const geometry::Triangle& t, const Vector3d& p, const MpcParameters& m) {
  const Vector3d& a = t.a;
  const Vector3d& b = t.b;
  const Vector3d& c = t.c;
  const Vector3d cross = (b - a).cross(c - a);
  const double area = 0.5 * cross.norm();
  const Vector3d n = cross.normalized();
  const double d = Eq5_4_Height(p, a, n);  // (5-4); also h of (5-18)
  double incidence = 0.0;
  for (const auto& planes : {Eq4_6_EdgePlanes(a, b, c, n, m.max_incidence, area),
                             Eq4_6_EdgePlanes(b, c, a, n, m.max_incidence, area),
                             Eq4_6_EdgePlanes(c, a, b, n, m.max_incidence, area)}) {
    for (const IncidencePlane& plane : planes) incidence += Eq5_21_IncidencePenalty(p, plane, d, m);
  }
  return m.w_height * (Eq5_13_DMinPenalty(d, m) + Eq5_14_DMaxPenalty(d, m)) +
         m.w_incidence * incidence;
}

// A sphere obstacle (centre O_c, radius r): §4-3-2's unit space is (x − O_c) / r, where the
// obstacle is the unit sphere at the origin.
struct Sphere {
  Vector3d centre;
  double radius;
  Vector3d ToUnit(const Vector3d& x) const { return (x - centre) / radius; }
};

// The occlusion sigmoids rise over occlusion_width metres in the world: a slope of
// ln 99 / occlusion_width per metre, times r per unit-space unit.
double OcclusionSlopeInUnitSpace(const Sphere& o, const MpcParameters& m) {
  return Eq5_8_Logit(m.sigmoid_level) / m.occlusion_width * o.radius;
}

// (5-23): n_horizon = T_iO_c / ‖T_iO_c‖.
Vector3d Eq5_23_HorizonNormal(const Vector3d& t_oc) { return t_oc / t_oc.norm(); }
// (5-25): h_horizon = O_c − T_iO_c / ‖T_iO_c‖² (O_c the origin of unit space).
Vector3d Eq5_25_HorizonHook(const Vector3d& t_oc) { return -t_oc / t_oc.squaredNorm(); }
// (5-29): cos β = O_cP · T_iO_c / (‖O_cP‖ ‖T_iO_c‖).
double Eq5_29_CosBeta(const Vector3d& oc_p, const Vector3d& t_oc) {
  return oc_p.dot(t_oc) / (oc_p.norm() * t_oc.norm());
}
// (5-30): cos γ = ‖RO_c‖ = 1 / ‖T_iO_c‖.
double Eq5_30_CosGamma(const Vector3d& t_oc) { return 1.0 / t_oc.norm(); }
// (5-32)/(5-33): ‖PW‖ = sin β / sin γ · ‖O_cP‖.
double Eq5_33_PW(const Vector3d& oc_p, const Vector3d& t_oc) {
  const double cos_beta = Eq5_29_CosBeta(oc_p, t_oc), cos_gamma = Eq5_30_CosGamma(t_oc);
  EXPECT_GT(1.0 - cos_beta * cos_beta, 1e-3) << "P near the axis: the (5-33) guard";
  EXPECT_GT(1.0 - cos_gamma * cos_gamma, 1e-2) << "T_i near the obstacle: the (5-33) guard";
  return std::sqrt((1.0 - cos_beta * cos_beta) / (1.0 - cos_gamma * cos_gamma) *
                   oc_p.squaredNorm());
}
// (5-35): k_cone = 1 + (O_cP · T_iO_c + ‖PW‖ (1 − ‖T_iO_c‖²)) / ‖T_iO_c‖².
double Eq5_35_KCone(const Vector3d& oc_p, const Vector3d& t_oc) {
  return 1.0 +
         (oc_p.dot(t_oc) + Eq5_33_PW(oc_p, t_oc) * (1.0 - t_oc.squaredNorm())) / t_oc.squaredNorm();
}

// (5-36): s_occl = s(horizon plane) · s(k_cone), each rising towards the occluded side
// (behind the horizon plane (4-13) and inside the cone (4-17)). T_i is the centroid (§4-3-2).
double Eq5_36_Occlusion(const geometry::Triangle& t, const Sphere& o, const Vector3d& p,
                        const MpcParameters& m) {
  const Vector3d pu = o.ToUnit(p), tu = o.ToUnit((t.a + t.b + t.c) / 3.0);
  const Vector3d t_oc = -tu;  // T_iO_c, from the centroid to the origin
  const Vector3d oc_p = pu;   // O_cP
  const double eta = OcclusionSlopeInUnitSpace(o, m);
  const double horizon = (pu - Eq5_25_HorizonHook(t_oc)).dot(Eq5_23_HorizonNormal(t_oc));
  return Eq5_1_Sigmoid(eta, horizon) * Eq5_1_Sigmoid(eta, Eq5_35_KCone(oc_p, t_oc));
}

double TriangleArea(const geometry::Triangle& t) {
  return 0.5 * (t.b - t.a).cross(t.c - t.a).norm();
}

// (5-37) with SPEC §7's weights: J = w_I Σ_i A_i (w_height (…) + w_incidence Σ_6 (…) +
// w_occlusion Σ_q s_occl,q).
double Eq5_37_J(const std::vector<geometry::Triangle>& triangles,
                const std::vector<Sphere>& obstacles, const Vector3d& p, const MpcParameters& m) {
  double j = 0.0;
  for (const geometry::Triangle& t : triangles) {
    double occlusion = 0.0;
    for (const Sphere& o : obstacles) occlusion += Eq5_36_Occlusion(t, o, p, m);
    j += TriangleArea(t) * (VisibilityPenalty(t, p, m) + m.w_occlusion * occlusion);
  }
  return m.w_information * j;
}

// Σ_i A_i Σ_q s_occl (what InformationCost::Occlusion returns, unweighted).
double OcclusionSum(const std::vector<geometry::Triangle>& triangles,
                    const std::vector<Sphere>& obstacles, const Vector3d& p,
                    const MpcParameters& m) {
  double s = 0.0;
  for (const geometry::Triangle& t : triangles) {
    for (const Sphere& o : obstacles) s += TriangleArea(t) * Eq5_36_Occlusion(t, o, p, m);
  }
  return s;
}

}  // namespace reference

// Whether every formula above applies literally at p (none of the guards SPEC §7 asks for is
// needed there, with a margin): h tan δ − 2L/3 ≥ 0.3 m for every triangle and edge ((5-20)), the
// centroids and P well outside every obstacle and P off every occlusion axis ((5-33)…(5-35)).
bool LiteralAt(const std::vector<geometry::Triangle>& triangles,
               const std::vector<reference::Sphere>& obstacles, const Vector3d& p,
               const MpcParameters& m) {
  for (const geometry::Triangle& t : triangles) {
    const Vector3d n = (t.b - t.a).cross(t.c - t.a).normalized();
    const double h = (p - t.a).dot(n);
    const double twice_area = (t.b - t.a).cross(t.c - t.a).norm();
    for (double edge : {(t.b - t.a).norm(), (t.c - t.b).norm(), (t.a - t.c).norm()}) {
      if (h * std::tan(m.max_incidence) - 2.0 / 3.0 * twice_area / edge < 0.3) return false;
    }
    for (const reference::Sphere& o : obstacles) {
      const Vector3d pu = o.ToUnit(p), t_oc = -o.ToUnit(t.centroid);
      if (pu.norm() < 1.2 || t_oc.squaredNorm() < 1.2) return false;
      const double cos_beta = reference::Eq5_29_CosBeta(pu, t_oc);
      if (1.0 - cos_beta * cos_beta < 0.01) return false;
    }
  }
  return true;
}

struct Scene {
  std::string name;
  std::vector<geometry::Triangle> triangles;
  std::vector<reference::Sphere> spheres;
  std::vector<Vector3d> hand_points;
  Vector3d seed_centre, seed_axis;  // seeded points: centre + axis · [1, 7] + lateral ±2.5
};

std::vector<geometry::Ellipsoid> Ellipsoids(const std::vector<reference::Sphere>& spheres) {
  std::vector<geometry::Ellipsoid> out;
  for (const reference::Sphere& s : spheres) {
    geometry::Ellipsoid e;
    e.centre = s.centre;
    e.radii = Vector3d::Constant(s.radius);
    out.push_back(e);
  }
  return out;
}

// Compares Evaluate(p).value (and Occlusion(p).value) with the reference at the scene's hand
// points and at `seeded` literal points drawn with `seed`; returns how many were compared and
// counts in *occluded those where the occlusion term is ≥ 10 % of J.
// `tolerance`: relative, for J and for the occlusion sum; *worst (if given) gets the largest
// relative difference of J seen.
struct Tolerance {
  double j = 1e-9, occlusion = 1e-9;
};
int CompareWithReference(const Scene& scene, const MpcParameters& m, unsigned seed, int seeded,
                         int* occluded, const Tolerance& tolerance = {}, double* worst = nullptr) {
  const InformationCost cost(scene.triangles, Ellipsoids(scene.spheres), m);
  int compared = 0;
  auto compare = [&](const Vector3d& p) {
    const double expected = reference::Eq5_37_J(scene.triangles, scene.spheres, p, m);
    const double actual = cost.Evaluate(p).value;
    EXPECT_NEAR(actual, expected, tolerance.j * std::abs(expected))
        << scene.name << " at " << p.transpose() << " (relative error "
        << (actual - expected) / expected << ")";
    if (worst != nullptr) *worst = std::max(*worst, std::abs(actual - expected) / expected);
    const double occlusion = reference::OcclusionSum(scene.triangles, scene.spheres, p, m);
    EXPECT_NEAR(cost.Occlusion(p).value, occlusion,
                tolerance.occlusion * std::abs(occlusion) + 1e-12)
        << scene.name << " at " << p.transpose();
    if (m.w_information * m.w_occlusion * occlusion >= 0.1 * expected) ++*occluded;
    ++compared;
  };
  for (const Vector3d& p : scene.hand_points) {
    EXPECT_TRUE(LiteralAt(scene.triangles, scene.spheres, p, m))
        << scene.name << ": hand point " << p.transpose() << " is not literal";
    compare(p);
  }
  const Vector3d axis = scene.seed_axis.normalized();
  const Vector3d side1 = axis.unitOrthogonal(), side2 = axis.cross(side1);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int drawn = 0;
  for (int draw = 0; draw < 10000 && drawn < seeded; ++draw) {
    const Vector3d p =
        scene.seed_centre + axis * (4.0 + 3.0 * u(rng)) + 2.5 * (side1 * u(rng) + side2 * u(rng));
    if (!LiteralAt(scene.triangles, scene.spheres, p, m)) continue;  // replaced, not skipped
    compare(p);
    ++drawn;
  }
  EXPECT_EQ(drawn, seeded) << scene.name;
  return compared;
}

// Parameters away from the defaults, so that every field the reference reads takes part.
MpcParameters OtherParameters() {
  MpcParameters m;
  m.d_min = 0.8;
  m.d_max = 5.0;
  m.d_opt = 0.4;  // the mission default (SPEC §7)
  m.max_incidence = 50.0 * M_PI / 180.0;
  m.sigmoid_level = 0.95;
  m.occlusion_width = 0.4;
  m.w_height = 3.0;
  m.w_incidence = 1.5;
  m.w_occlusion = 2.0;
  m.w_information = 2.0;
  return m;
}

geometry::Triangle OneTriangle() {
  return MakeTriangle(Vector3d(0.2, -0.1, 0.3), Vector3d(1.9, 0.4, 0.1), Vector3d(0.6, 1.5, 0.7));
}

std::vector<geometry::Triangle> SmallSet() {
  return {MakeTriangle(Vector3d(0, 0, 0), Vector3d(2, 0, 0), Vector3d(0, 2, 0.3)),
          MakeTriangle(Vector3d(2, 0, 0), Vector3d(2.5, 2, 0.5), Vector3d(0, 2, 0.3)),
          MakeTriangle(Vector3d(-1, -1, 0.2), Vector3d(0, -1.5, -0.1), Vector3d(0, 0, 0)),
          MakeTriangle(Vector3d(1, 1, 1), Vector3d(1.4, 1.1, 1.05), Vector3d(1.1, 1.5, 0.9))};
}

TEST(InformationCost, ReferenceSelfCheckStraightAboveTheCentroid) {
  // SPEC §7 on (5-20): with the corrected slope every incidence sigmoid is at the 0.99 level
  // straight above the centroid, i.e. each of the six penalties is 1/(1 + 99) there.
  const MpcParameters m;
  const geometry::Triangle t = OneTriangle();
  const Vector3d n = (t.b - t.a).cross(t.c - t.a).normalized();
  for (double h : {1.1, 2.5, 4.0}) {
    const Vector3d p = t.centroid + h * n;
    const double d = reference::Eq5_4_Height(p, t.a, n);
    const double heights =
        m.w_height * (reference::Eq5_13_DMinPenalty(d, m) + reference::Eq5_14_DMaxPenalty(d, m));
    EXPECT_NEAR(reference::VisibilityPenalty(t, p, m) - heights, 6 * m.w_incidence / 100.0, 1e-12)
        << h;
  }
}

// The scenes of the comparison: one tilted triangle and a small set of four, first without
// obstacles (height and incidence sigmoids), then with one ball (occlusion term); hand points
// (above the centroid, beside it, above a vertex, behind the ball and beside it) plus seeded ones.
std::vector<Scene> ComparisonScenes() {
  const geometry::Triangle t = OneTriangle();
  const Vector3d n = t.normal;
  const Vector3d side = (t.b - t.a).normalized(), side2 = n.cross(side);
  const Vector3d box_centre(0.8, 0.5, 0.2), up(0, 0, 1);
  const reference::Sphere ball1{t.centroid + 2.5 * n, 0.6};
  const reference::Sphere ball2{Vector3d(1.0, 0.8, 2.4), 0.5};
  return {
      {"one triangle",
       {t},
       {},
       {t.centroid + 1.4 * n, t.centroid + 2.5 * n, t.centroid + 4.0 * n, t.centroid + 6.5 * n,
        t.centroid + 3.0 * n + 1.0 * side, t.centroid + 3.0 * n - 1.2 * side2,
        t.a + 2.0 * n + 0.4 * side2, t.c + 5.0 * n + 2.0 * side},
       t.centroid,
       n},
      {"small set",
       SmallSet(),
       {},
       {box_centre + 1.8 * up, box_centre + 3.0 * up, box_centre + Vector3d(1.5, -1.0, 4.5),
        box_centre + Vector3d(-2.0, 1.0, 6.5)},
       box_centre,
       up},
      {"one triangle, one ball",
       {t},
       {ball1},
       {t.centroid + 5.0 * n + 0.3 * side, t.centroid + 5.0 * n + 0.7 * side2,
        t.centroid + 4.0 * n + 1.5 * side, t.centroid + 6.5 * n - 0.6 * side2,
        t.centroid + 3.0 * n + 2.0 * side2, t.centroid + 1.5 * n + 0.8 * side},
       t.centroid,
       n},
      {"small set, one ball",
       SmallSet(),
       {ball2},
       {box_centre + Vector3d(0.4, 0.2, 4.5), box_centre + Vector3d(-0.3, 0.5, 5.5),
        box_centre + Vector3d(1.5, 1.5, 3.5), box_centre + Vector3d(-1.5, -0.5, 2.0)},
       box_centre,
       up},
  };
}

TEST(InformationCost, HeightSigmoidsMatchAnIndependentReference) {
  // Issue 18 item 5, the part of J that agrees to 1e-9 today: w_height (s_dmin + s_dmax) of
  // (5-4), (5-11)…(5-14), (5-37) (w_incidence = 0, no obstacles) against the reference above.
  const std::vector<Scene> scenes = ComparisonScenes();
  int compared = 0, occluded = 0;
  unsigned seed = 18;
  for (MpcParameters m : {MpcParameters{}, OtherParameters()}) {
    m.w_incidence = 0.0;
    for (const Scene& scene : scenes) {
      if (scene.spheres.empty()) compared += CompareWithReference(scene, m, seed++, 30, &occluded);
    }
  }
  // 2 parameter sets × (8 + 4 hand points + 2 × 30 seeded points).
  EXPECT_EQ(compared, 2 * (12 + 2 * 30));
  RecordProperty("points_compared", std::to_string(compared));
}

// Issue 18 item 5: J = Evaluate(p).value (and Occlusion(p).value) against the whole reference
// above (thesis (4-3)…(4-7), (5-1)…(5-37) with SPEC §7's corrected (5-20), (5-21) at C and
// weights) at 284 points, 51 or more with occlusion ≥ 10 % of J. Not to 1e-9: the product's
// guards are always on. (1) The (5-20) denominator x = h tan δ − cL is the smooth positive
// part 0.5 (x + √(x² + ε²)), ε = 0.05 L + 1e-3, which adds ≈ ε²/(4x) everywhere (straight above
// the centroid of OneTriangle at h = 1.1 m each incidence penalty is 0.010061, not SPEC's 0.01;
// J 0.23 % high there, 1.2e-6 at 6.5 m; at most 0.23 % at these points, x ≥ 0.3 m). (2) The
// (5-33) axis guard (ε = 1e-3 in unit space) and the cut of terms below e^-30 put the
// occlusion sum 2e-9…9e-8 low. Tolerances: J 0.5 %, occlusion 1e-6 relative (+1e-12).
TEST(InformationCost, ValueMatchesAnIndependentReference) {
  const std::vector<Scene> scenes = ComparisonScenes();
  int compared = 0, occluded = 0;
  unsigned seed = 18;
  double worst = 0.0;
  for (const MpcParameters& m : {MpcParameters{}, OtherParameters()}) {
    for (const Scene& scene : scenes)
      compared += CompareWithReference(scene, m, seed++, 30, &occluded, {0.005, 1e-6}, &worst);
  }
  RecordProperty("worst_relative_difference_of_J", std::to_string(worst));
  // 2 parameter sets × (8 + 4 + 6 + 4 hand points + 4 × 30 seeded points).
  EXPECT_EQ(compared, 2 * (22 + 4 * 30));
  EXPECT_GE(occluded, 10);  // the occlusion term really takes part
  RecordProperty("points_compared", std::to_string(compared));
  RecordProperty("points_occluded", std::to_string(occluded));
}

}  // namespace
}  // namespace insp::mpc
