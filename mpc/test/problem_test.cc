#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <tuple>

#include "insp/geometry/scenes.h"
#include "problem_internal.h"

namespace insp::mpc::internal {
namespace {

using Eigen::Vector3d;

// A cube's +x face in front of the drone with one obstacle: the mesh, its index, the face's
// triangles and the obstacle, shared by the derivative tests.
struct FaceScene {
  std::shared_ptr<const geometry::TriangleMesh> mesh = std::make_shared<geometry::TriangleMesh>(
      geometry::MakeCubeMesh(Vector3d(-2.5, -2.5, 0), 5.0, 4));
  geometry::MeshIndex index{mesh};
  std::vector<geometry::Triangle> face;
  geometry::Ellipsoid obstacle;

  explicit FaceScene(const Vector3d& obstacle_centre) {
    for (const auto& t : mesh->triangles()) {
      if (t.normal.x() > 0.99) face.push_back(t);
    }
    obstacle.centre = obstacle_centre;
    obstacle.radii = Vector3d(0.3, 0.4, 0.9);
  }
};

// (4-25) saturated (SPEC §7): bounded and smooth inside, the thesis' form outside, exact
// derivatives; D = activation + r_drone = 1.375 m as the MPC uses it.
TEST(RepulsivePotential, IsBoundedSmoothAndExactInside) {
  const double D = 1.375;
  // hand-worked: s(0) = 0.05 + (−0.05 + √(0.0025 + 0.0025)) / 2 = 0.06035534, φ = ½ (1/s − 1/D)².
  EXPECT_NEAR(RepulsivePotential(0.0, D).v, 0.5 * std::pow(1 / 0.06035534 - 1 / D, 2), 1e-4);
  EXPECT_NEAR(RepulsivePotential(0.0, D).v, 125.47, 0.01);  // was 771
  // analytic bound: s > 0.05 everywhere, so φ < ½ (1/0.05 − 1/D)² = 185.72.
  const double bound = 0.5 * std::pow(20.0 - 1.0 / D, 2);
  EXPECT_NEAR(bound, 185.719, 1e-3);
  int compared = 0;
  double previous = 0.0;
  for (int i = 0; i < 10188; ++i) {  // d from D + 0.5 down to −99.995: φ never falls
    const double d = D + 0.5 - 0.01 * i;
    const double v = RepulsivePotential(d, D).v;
    EXPECT_TRUE(std::isfinite(v)) << d;
    EXPECT_LT(v, bound) << d;
    EXPECT_GE(v, previous - 1e-12) << d;
    previous = v;
    ++compared;
  }
  EXPECT_EQ(compared, 10188);
  EXPECT_NEAR(RepulsivePotential(-1.0, D).v, 181.21, 0.01);  // saturated (thesis' form: 1.3e6)
  EXPECT_EQ(RepulsivePotential(D, D).v, 0.0);                // not active from D on
  // analytic: the thesis' ½ (1/d − 1/D)² outside, from contact of the drone sphere on.
  for (double d : {0.375, 0.5, 0.75, 1.0}) {
    const double thesis = 0.5 * std::pow(1 / d - 1 / D, 2);
    EXPECT_NEAR(RepulsivePotential(d, D).v / thesis, 1.0, 0.02) << d;
  }
  // brute force: central differences of φ and φ' at points outside, on the surface, inside and
  // deep inside (C²: φ'' is φ''s own derivative's limit, no jump across the floor).
  int checked = 0;
  for (double d : {1.2, 0.6, 0.375, 0.15, 0.05, 0.02, 0.0, -0.1, -0.5, -1.0, -5.0}) {
    const double h = 1e-6;
    const Potential f = RepulsivePotential(d, D);
    const Potential fp = RepulsivePotential(d + h, D), fm = RepulsivePotential(d - h, D);
    EXPECT_NEAR((fp.v - fm.v) / (2 * h), f.d1, 1e-5 * (1 + std::abs(f.d1))) << d;
    EXPECT_NEAR((fp.d1 - fm.d1) / (2 * h), f.d2, 1e-5 * (1 + std::abs(f.d2))) << d;
    EXPECT_LE(f.d1, 0.0) << d;
    ++checked;
  }
  EXPECT_EQ(checked, 11);
}

// Finite differences (central, step 1e-6) of f, of g and of the Lagrangian's gradient
// ∇L = σ ∇f + Jᵀ λ against GradF, the sparse Jacobian and the sparse Hessian at z, with λ drawn
// from rng. Returns the number of variables whose column was compared.
int CompareWithFiniteDifferences(MpcProblem& p, const std::vector<double>& z, std::mt19937& rng) {
  const int n = p.n(), m = p.m();
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<double> lambda(static_cast<size_t>(m));
  for (double& l : lambda) l = u(rng);
  const double sigma = 0.7;
  std::vector<double> grad(n), jac(p.JacobianNonZeros()), hess(p.HessianNonZeros());
  p.GradF(z.data(), grad.data());
  p.JacobianValues(z.data(), jac.data());
  p.HessianValues(z.data(), sigma, lambda.data(), hess.data());
  std::vector<int> jr(jac.size()), jc(jac.size()), hr(hess.size()), hc(hess.size());
  p.JacobianStructure(jr.data(), jc.data());
  p.HessianStructure(hr.data(), hc.data());
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(m, n), H = Eigen::MatrixXd::Zero(n, n);
  for (size_t i = 0; i < jac.size(); ++i) J(jr[i], jc[i]) += jac[i];
  for (size_t i = 0; i < hess.size(); ++i) {
    H(hr[i], hc[i]) += hess[i];
    if (hr[i] != hc[i]) H(hc[i], hr[i]) += hess[i];
  }
  auto lagrangian_gradient = [&](std::vector<double> zz) {
    std::vector<double> gf(n), jv(jac.size());
    p.GradF(zz.data(), gf.data());
    p.JacobianValues(zz.data(), jv.data());
    Eigen::VectorXd out = sigma * Eigen::Map<Eigen::VectorXd>(gf.data(), n);
    for (size_t i = 0; i < jv.size(); ++i) out[jc[i]] += lambda[static_cast<size_t>(jr[i])] * jv[i];
    return out;
  };
  const double step = 1e-6;
  int compared = 0;
  for (int j = 0; j < n; ++j) {
    std::vector<double> zp = z, zm = z;
    zp[j] += step;
    zm[j] -= step;
    const double dfd = (p.F(zp.data()) - p.F(zm.data())) / (2 * step);
    EXPECT_NEAR(dfd, grad[j], 1e-4 * (1 + std::abs(dfd))) << "variable " << j;
    std::vector<double> gp(m), gm(m);
    p.G(zp.data(), gp.data());
    p.G(zm.data(), gm.data());
    for (int i = 0; i < m; ++i) {
      const double d = (gp[i] - gm[i]) / (2 * step);
      EXPECT_NEAR(d, J(i, j), 1e-4 * (1 + std::abs(d))) << "constraint " << i << " variable " << j;
    }
    const Eigen::VectorXd dl = (lagrangian_gradient(zp) - lagrangian_gradient(zm)) / (2 * step);
    for (int i = 0; i < n; ++i) {
      EXPECT_NEAR(dl[i], H(i, j), 1e-3 * (1 + std::abs(dl[i]))) << "hessian " << i << "," << j;
    }
    ++compared;
  }
  return compared;
}

// Finite differences of f, g and of the Lagrangian's gradient against the exact sparse
// derivatives, at random points 3.1–3.9 m in front of a cube face with two obstacles between
// the drone and the face (their occlusion penalty (5-36) is a large share of J, so an error in
// it would show), one stage near the face (mesh potential active) and one inside an obstacle
// (saturated potential), the information cost of the face and a P2P target all active.
TEST(MpcProblem, ExactDerivativesMatchFiniteDifferences) {
  const FaceScene scene(Vector3d(4.0, -0.3, 2.0));
  const geometry::MeshIndex& index = scene.index;
  geometry::Ellipsoid upper;
  upper.centre = Vector3d(4.0, 0.5, 3.3);
  upper.radii = Vector3d(0.4, 0.6, 0.6);
  const std::vector<geometry::Ellipsoid> obstacles = {scene.obstacle, upper};
  MpcOptions o;
  o.horizon = 10;  // 8 stages behind the obstacles
  o.information_all_stages = true;
  o.velocity_weight = 0.7;
  o.params.q = 1.0;  // P2P active, not dominant
  const InformationCost info(scene.face, obstacles, o.params);
  State x0;
  x0 << 5.4, 0.1, 2.4, 0.2, -0.1, 0.05;
  MpcProblem p(o, &index, obstacles, &info, Vector3d(6.0, 0.0, 2.5), x0);
  const int n = p.n();
  std::mt19937 rng(31);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int compared = 0;
  for (int trial = 0; trial < 5; ++trial) {
    std::vector<double> z(static_cast<size_t>(n));
    for (int k = 0; k <= o.horizon; ++k) {
      // Behind the obstacles, as seen from the face (x = 2.5).
      z[p.X(k)] = 5.6 + 0.8 * std::abs(u(rng));
      z[p.X(k) + 1] = 0.6 * u(rng);
      z[p.X(k) + 2] = 2.6 + 0.6 * u(rng);
      for (int i = 3; i < 6; ++i) z[p.X(k) + i] = 0.5 * u(rng);
    }
    // Stage 1 0.9–1.3 m in front of the face, clear of the obstacles: the mesh potential.
    const Vector3d near_face(3.4 + 0.4 * std::abs(u(rng)), -1.7 + 0.2 * u(rng), 4.2 + 0.2 * u(rng));
    for (int i = 0; i < 3; ++i) z[p.X(1) + i] = near_face[i];
    ASSERT_LT(index.SignedDistance(near_face), o.params.activation + o.params.drone_radius);
    // Stage 2 inside the lower obstacle (radii 0.3, 0.4, 0.9): the saturated potential (SPEC §7).
    const geometry::Ellipsoid& ob = scene.obstacle;
    const Vector3d inside = ob.centre + Vector3d(0.1 * u(rng), 0.1 * u(rng), 0.3 * u(rng));
    for (int i = 0; i < 3; ++i) z[p.X(2) + i] = inside[i];
    ASSERT_LT(ob.SignedDistance(inside), 0.0);
    for (int k = 0; k < o.horizon; ++k) {
      z[p.U(k)] = 24.5 + 5 * u(rng);
      z[p.U(k) + 1] = 0.2 * u(rng);
      z[p.U(k) + 2] = 0.2 * u(rng);
    }
    // The occlusion part of J, w_I w_occl Σ_k Σ_i A_i Σ_q s_occl (5-36), (5-37).
    double occlusion = 0.0;
    for (int k = 1; k <= o.horizon; ++k) {
      const Vector3d pos(z[p.X(k)], z[p.X(k) + 1], z[p.X(k) + 2]);
      occlusion += o.params.w_information * o.params.w_occlusion * info.Occlusion(pos).value;
    }
    const double J = p.F(z.data());
    EXPECT_GT(occlusion / J, 0.2) << "occlusion " << occlusion << " of J = " << J;
    compared += CompareWithFiniteDifferences(p, z, rng);
  }
  EXPECT_EQ(compared, 5 * n);
}

// analytic: the distance to a line and to a point. Beyond the +x+y edge of the cube (outward
// quadrant) d = |(a, b)| with ∇²d = (I₂ − n nᵀ)/d in x, y and 0 along the edge; beyond the
// +x+y+z corner (octant) d = |w|, ∇²d = (I − n nᵀ)/d; in front of a face, 0. Finite
// differences of the gradient agree too.
TEST(MeasureMeshClearance, HessianIsTheCurvatureOfTheNearestFeature) {
  const FaceScene scene(Vector3d(9, 9, 9));
  std::mt19937 rng(41);
  std::uniform_real_distribution<double> u(0.1, 1.5), cell(0.1, 1.15);
  int edges = 0, vertices = 0, faces = 0;
  for (int i = 0; i < 60; ++i) {
    const double a = u(rng), b = u(rng), c = u(rng), z = 1.25 * (i % 4) + cell(rng);
    const Vector3d at_edge(2.5 + a, 2.5 + b, z), at_corner(2.5 + a, 2.5 + b, 5.0 + c),
        at_face(2.5 + a, 1.25 * (i % 4) - 2.5 + cell(rng), z);
    Eigen::Matrix3d edge_h = Eigen::Matrix3d::Zero();
    const Eigen::Vector2d n2 = Eigen::Vector2d(a, b).normalized();
    edge_h.topLeftCorner<2, 2>() =
        (Eigen::Matrix2d::Identity() - n2 * n2.transpose()) / std::hypot(a, b);
    const Vector3d w(a, b, c);
    const Eigen::Matrix3d corner_h =
        (Eigen::Matrix3d::Identity() - w * w.transpose() / w.squaredNorm()) / w.norm();
    for (const auto& [pos, expected, count] :
         {std::tuple{at_edge, edge_h, &edges}, std::tuple{at_corner, corner_h, &vertices},
          std::tuple{at_face, Eigen::Matrix3d::Zero().eval(), &faces}}) {
      const MeshClearance m = MeasureMeshClearance(scene.index, pos);
      EXPECT_LT((m.hessian - expected).norm(), 1e-9) << pos.transpose() << "\n" << m.hessian;
      const double step = 1e-6;
      for (int j = 0; j < 3; ++j) {
        Vector3d e = Vector3d::Zero();
        e[j] = step;
        const Vector3d fd = (MeasureMeshClearance(scene.index, pos + e).gradient -
                             MeasureMeshClearance(scene.index, pos - e).gradient) /
                            (2 * step);
        EXPECT_LT((fd - m.hessian.col(j)).norm(), 1e-6) << pos.transpose() << " column " << j;
      }
      ++*count;
    }
  }
  EXPECT_EQ(edges, 60);
  EXPECT_EQ(vertices, 60);
  EXPECT_EQ(faces, 60);
}

// In front of a face, exactly on its triangulation's inner edges and vertices (the 4 × 4 grid
// of the cube's x = 2.5 face: y, z multiples of 1.25): the distance is the plane's, x − 2.5,
// with no curvature, though the nearest point is an edge or a vertex of some triangle.
TEST(MeasureMeshClearance, FlatInnerEdgesAndVerticesHaveThePlanesZeroCurvature) {
  const FaceScene scene(Vector3d(9, 9, 9));
  int compared = 0;
  for (const double y : {-1.25, 0.0, 0.4, 1.25}) {
    for (const double z : {1.25, 2.5, 3.75}) {
      const Vector3d pos(4.3, y, z);
      const MeshClearance m = MeasureMeshClearance(scene.index, pos);
      EXPECT_NEAR(m.distance, 1.8, 1e-12) << pos.transpose();
      EXPECT_LT((m.gradient - Vector3d::UnitX()).norm(), 1e-12) << pos.transpose();
      EXPECT_LT(m.hessian.norm(), 1e-12) << pos.transpose() << "\n" << m.hessian;
      ++compared;
    }
  }
  EXPECT_EQ(compared, 12);
}

// Finite differences of the assembled problem where an edge or a vertex of the mesh is the
// nearest feature (the cube's +x+y edge and +x+y+z corner, within the potential's reach D):
// the mesh potential's Hessian φ'' n nᵀ + φ' ∇²d and the clearance constraint's λ ∇²d.
TEST(MpcProblem, ExactDerivativesWhereAnEdgeOrAVertexIsNearest) {
  const FaceScene scene(Vector3d(9, 9, 9));
  MpcOptions o;
  o.horizon = 6;
  State x0;
  x0 << 3.0, 3.0, 2.4, 0.2, -0.1, 0.05;
  MpcProblem p(o, &scene.index, {}, nullptr, Vector3d(3.2, 3.0, 3.0), x0);
  std::mt19937 rng(43);
  std::uniform_real_distribution<double> u(-1.0, 1.0), out(0.15, 0.75), cell(0.1, 1.15);
  int edges = 0, vertices = 0, compared = 0;
  const double D = o.params.activation + o.params.drone_radius;
  for (int trial = 0; trial < 4; ++trial) {
    std::vector<double> z(static_cast<size_t>(p.n()));
    for (int k = 0; k <= o.horizon; ++k) {
      // Odd stages beyond the edge (away from its grid vertices), even ones beyond the corner.
      const Vector3d pos =
          k % 2 == 1 ? Vector3d(2.5 + out(rng), 2.5 + out(rng), 1.25 * (k % 4) + cell(rng))
                     : Vector3d(2.5 + out(rng), 2.5 + out(rng), 5.0 + out(rng));
      const geometry::ClosestPoint c = scene.index.Closest(pos);
      ASSERT_LT(c.distance, D) << pos.transpose();
      if (k > 0) {
        edges += c.feature == geometry::ClosestFeature::kEdge;
        vertices += c.feature == geometry::ClosestFeature::kVertex;
      }
      for (int i = 0; i < 3; ++i) z[p.X(k) + i] = pos[i];
      for (int i = 3; i < 6; ++i) z[p.X(k) + i] = 0.5 * u(rng);
    }
    for (int k = 0; k < o.horizon; ++k) {
      z[p.U(k)] = 24.5 + 5 * u(rng);
      z[p.U(k) + 1] = 0.2 * u(rng);
      z[p.U(k) + 2] = 0.2 * u(rng);
    }
    compared += CompareWithFiniteDifferences(p, z, rng);
  }
  EXPECT_EQ(edges, 4 * 3);
  EXPECT_EQ(vertices, 4 * 3);
  EXPECT_EQ(compared, 4 * p.n());
}

// Ipopt's own second-order derivative checker on a full problem (obstacle with one stage
// inside it, mesh, the face's information cost on every stage, P2P target) at a point where the
// closest mesh features are faces (edges and vertices: the finite-difference tests above).
// Inputs near hover for every stage: thrust 24.5 ± 4 N, roll and pitch ±0.15 rad.
void FillInputs(const MpcProblem& p, int horizon, std::mt19937& rng, std::vector<double>* z) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < horizon; ++k) {
    (*z)[static_cast<size_t>(p.U(k))] = 24.5 + 4 * u(rng);
    (*z)[static_cast<size_t>(p.U(k) + 1)] = 0.15 * u(rng);
    (*z)[static_cast<size_t>(p.U(k) + 2)] = 0.15 * u(rng);
  }
}

TEST(MpcProblem, IpoptDerivativeCheckerFindsNoErrors) {
  const FaceScene scene(Vector3d(5.6, 0.8, 2.6));
  const geometry::MeshIndex& index = scene.index;
  const geometry::Ellipsoid& ob = scene.obstacle;
  MpcOptions o;
  o.horizon = 6;
  o.information_all_stages = true;
  const InformationCost info(scene.face, {ob}, o.params);
  State x0;
  x0 << 4.0, 0.1, 2.4, 0.2, -0.1, 0.05;
  MpcProblem p(o, &index, {ob}, &info, Vector3d(4.5, -0.5, 2.0), x0);
  std::vector<double> z(static_cast<size_t>(p.n()));
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k <= o.horizon; ++k) {
    Vector3d pos(3.6 + 0.3 * std::abs(u(rng)), 0.8 * u(rng), 2.5 + 0.8 * u(rng));
    if (k == 3) pos = ob.centre + Vector3d(0.05, -0.1, 0.2);  // inside the obstacle
    for (int i = 0; i < 3; ++i) z[p.X(k) + i] = k == 0 ? x0[i] : pos[i];
    for (int i = 3; i < 6; ++i) z[p.X(k) + i] = k == 0 ? x0[i] : 0.4 * u(rng);
  }
  FillInputs(p, o.horizon, rng, &z);
  std::string log;
  EXPECT_EQ(IpoptDerivativeCheck(&p, z, &log), 0) << log;
  EXPECT_NE(log.find("Starting derivative checker"), std::string::npos) << log;
}

}  // namespace
}  // namespace insp::mpc::internal

namespace insp::mpc::internal {
namespace {

// Two moving spheres (other drones' predictions) next to an obstacle and the mesh: the rows
// are |p_k − c_k|² / (r_drone + r)² (hand-computed at one stage), their derivatives exact by
// finite differences and by Ipopt's checker, and new centres for the same count keep the
// structure.
TEST(MpcProblem, MovingSpheresAreExactHardConstraints) {
  const FaceScene scene(Vector3d(5.6, 0.8, 2.6));
  MpcOptions o;
  o.horizon = 6;
  std::vector<MovingSphere> movers(2);
  for (int k = 0; k <= o.horizon; ++k) {
    movers[0].centres.emplace_back(4.0 + 0.1 * k, -0.5, 2.5);  // crossing in x
    movers[1].centres.emplace_back(4.2, 0.5 - 0.05 * k, 3.0);  // crossing in y
  }
  movers[0].radius = 0.875;  // another drone's 0.375 m + 0.5 m separation margin
  movers[1].radius = 0.5;
  State x0;
  x0 << 4.0, 0.1, 2.4, 0.2, -0.1, 0.05;
  MpcProblem p(o, &scene.index, {scene.obstacle}, nullptr, Vector3d(4.5, -0.5, 2.0), x0, movers);
  // Per stage: 1 obstacle, 2 movers, mesh, speed.
  EXPECT_EQ(p.m(), 6 * o.horizon + o.horizon * 5);
  std::vector<double> z(static_cast<size_t>(p.n()));
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k <= o.horizon; ++k) {
    const Vector3d pos(3.7 + 0.3 * std::abs(u(rng)), 0.6 * u(rng), 2.5 + 0.6 * u(rng));
    for (int i = 0; i < 3; ++i) z[p.X(k) + i] = k == 0 ? x0[i] : pos[i];
    for (int i = 3; i < 6; ++i) z[p.X(k) + i] = k == 0 ? x0[i] : 0.4 * u(rng);
  }
  FillInputs(p, o.horizon, rng, &z);
  // Stage 3 at (4.3, 0.0, 2.5), hand-worked: mover 0 is at (4.3, −0.5, 2.5), 0.5 m away,
  // (0.5 / 1.25)² = 0.16; mover 1 at (4.2, 0.35, 3.0): 0.01 + 0.1225 + 0.25 = 0.3825 m², over
  // 0.875² = 0.765625.
  z[p.X(3)] = 4.3, z[p.X(3) + 1] = 0.0, z[p.X(3) + 2] = 2.5;
  std::vector<double> g(static_cast<size_t>(p.m()));
  p.G(z.data(), g.data());
  const int row = 6 * o.horizon + 2 * 5;  // stage 3's rows start after stages 1 and 2
  EXPECT_NEAR(g[static_cast<size_t>(row + 1)], 0.16, 1e-12);
  EXPECT_NEAR(g[static_cast<size_t>(row + 2)], 0.3825 / 0.765625, 1e-12);
  std::vector<double> lower(static_cast<size_t>(p.n())), upper(lower), g_l(g), g_u(g);
  p.Bounds(lower.data(), upper.data(), g_l.data(), g_u.data());
  EXPECT_DOUBLE_EQ(g_l[static_cast<size_t>(row + 1)], 1.0 + o.acceptable_violation);
  EXPECT_EQ(CompareWithFiniteDifferences(p, z, rng), p.n());
  std::string log;
  EXPECT_EQ(IpoptDerivativeCheck(&p, z, &log), 0) << log;
  // New centres, same count: the same structure; another count is refused by name.
  for (Vector3d& c : movers[0].centres) c.y() += 0.25;
  p.MoveSpheres(movers);
  p.G(z.data(), g.data());
  EXPECT_NEAR(g[static_cast<size_t>(row + 1)], (0.25 * 0.25) / (1.25 * 1.25), 1e-12);
  movers.pop_back();
  EXPECT_THROW(p.MoveSpheres(movers), std::invalid_argument);
}

}  // namespace
}  // namespace insp::mpc::internal
