#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "problem_internal.h"

namespace insp::mpc::internal {

// The repulsive potential (4-25)/(4-27) φ(d) = ½ (1/d − 1/D)² for d < D, with d replaced by
// a smooth distance that never falls below kFloor: s(d) = kFloor + ½ ((d − kFloor) +
// √((d − kFloor)² + kEps²)), a soft-plus of d − kFloor. s is C∞ and increasing, ≈ d away
// from kFloor (0 < s − d < kEps² / (4 (d − kFloor)), 1.9 mm from contact of the drone sphere,
// d = r_drone, on) and → kFloor inside, so φ is C∞ for d < D, decreasing, and bounded by
// ½ (1/kFloor − 1/D)² (186 for D = 1.375 m) everywhere, inside an obstacle or the mesh too
// (SPEC §7): 125 at d = 0, 158 at 0.1 m and 181 at 1 m inside, where the thesis' form gave 771,
// 1.4e4 and 1.3e6. (A floor of 0.1 m, bound 43, leaves the static optimiser's obstacle-on-the-
// axis case in a local optimum 6 % worse than the feasible grid; 0.05 m does not.)
Potential RepulsivePotential(double d, double D) {
  constexpr double kEps = 0.05, kFloor = 0.05;  // m
  const double x = d - kFloor;
  const double r = std::sqrt(x * x + kEps * kEps);
  const double s = kFloor + 0.5 * (x + r), s1 = 0.5 * (1 + x / r),
               s2 = 0.5 * kEps * kEps / (r * r * r);
  if (s >= D) return {0, 0, 0};
  const double e = 1.0 / s - 1.0 / D;
  const double p1 = -e / (s * s);                                   // dφ/ds
  const double p2 = 1.0 / (s * s * s * s) + 2.0 * e / (s * s * s);  // d²φ/ds²
  return {0.5 * e * e, p1 * s1, p2 * s1 * s1 + p1 * s2};
}

namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
constexpr double kInf = 2e19;  // Ipopt's infinity

}  // namespace

void AddPotentials(const Vector3d& pos, const std::vector<geometry::Ellipsoid>& obstacles,
                   const MeshClearance* mesh, const MpcParameters& p, bool derivatives,
                   Evaluation* out) {
  const double D = p.activation + p.drone_radius;
  // Obstacle potential (4-25) with d = r_min (‖M(P − O_c)‖ − 1): smooth, exact for a sphere.
  for (const geometry::Ellipsoid& e : obstacles) {
    const Matrix3d M = e.radii.cwiseInverse().asDiagonal() * e.rotation.transpose();
    const Vector3d u = M * (pos - e.centre);
    const double nu = std::max(u.norm(), 1e-9);
    const double rmin = e.radii.minCoeff();
    const Potential f = RepulsivePotential(rmin * (nu - 1.0), D);
    out->value += p.w_obstacle * f.v;
    if (!derivatives || f.d1 == 0.0) continue;
    const Vector3d g = M.transpose() * u / nu;
    const Matrix3d H = M.transpose() * M / nu - g * g.transpose() / nu;
    out->gradient += p.w_obstacle * f.d1 * rmin * g;
    out->hessian += p.w_obstacle * (f.d2 * rmin * rmin * g * g.transpose() + f.d1 * rmin * H);
  }
  if (mesh) {  // mesh potential (4-27): ∇²φ(d) = φ'' ∇d ∇dᵀ + φ' ∇²d
    const Potential f = RepulsivePotential(mesh->distance, D);
    out->value += p.w_mesh * f.v;
    if (!derivatives) return;
    out->gradient += p.w_mesh * f.d1 * mesh->gradient;
    out->hessian +=
        p.w_mesh * (f.d2 * mesh->gradient * mesh->gradient.transpose() + f.d1 * mesh->hessian);
  }
}

Eigen::Matrix3d InflatedMetric(const geometry::Ellipsoid& e, double drone_radius) {
  const geometry::Ellipsoid big = e.Inflated(drone_radius);
  const Matrix3d M = big.radii.cwiseInverse().asDiagonal() * big.rotation.transpose();
  return M.transpose() * M;
}

MeshClearance MeasureMeshClearance(const geometry::MeshIndex& mesh, const Vector3d& pos) {
  // One exact AABB query (instead of a term per triangle); ∇d = n is the unit vector from the
  // closest point q (negative inside a closed component; open ones by their unsigned
  // distance). ∇²d from the feature q lies on: the distance to a face's plane is linear, to an
  // edge's line r = |(I − u uᵀ)(p − q)| has ∇²r = (I − u uᵀ − n nᵀ)/r, to a vertex
  // (I − n nᵀ)/r; the sign of a signed d carries over (/d).
  geometry::ClosestPoint c;
  MeshClearance out;
  out.distance = mesh.ObstacleDistance(pos, &c);
  if (c.distance <= 1e-12) return out;  // on the surface: ∇d is not defined
  const Vector3d n = (out.distance < 0 ? -1.0 : 1.0) * (pos - c.point) / c.distance;
  out.gradient = n;
  if (c.feature == geometry::ClosestFeature::kFace) return out;
  out.hessian = Matrix3d::Identity() - n * n.transpose();
  if (c.feature == geometry::ClosestFeature::kEdge)
    out.hessian -= c.edge_direction * c.edge_direction.transpose();
  out.hessian /= out.distance;
  return out;
}

MpcProblem::MpcProblem(const MpcOptions& options, const geometry::MeshIndex* mesh,
                       const std::vector<geometry::Ellipsoid>& obstacles,
                       const InformationCost* information, std::optional<Vector3d> target,
                       const State& x0, std::vector<MovingSphere> movers)
    : options_(options),
      mesh_(mesh),
      obstacles_(obstacles),
      information_(information),
      target_(target),
      x0_(x0) {
  N_ = options.horizon;
  n_ = 6 * (N_ + 1) + 3 * N_;
  // Per stage: obstacles, moving spheres, mesh clearance, speed.
  per_stage_ = static_cast<int>(obstacles_.size() + movers.size()) + (mesh_ ? 1 : 0) + 1;
  m_ = 6 * N_ + N_ * per_stage_;
  for (const geometry::Ellipsoid& e : obstacles_)
    inflated_metric_.push_back(InflatedMetric(e, options.params.drone_radius));
  stages_.resize(static_cast<size_t>(N_ + 1));
  accel_.resize(static_cast<size_t>(N_));
  BuildStructure();
  MoveSpheres(std::move(movers));
}

void MpcProblem::MoveSpheres(std::vector<MovingSphere> movers) {
  const size_t built = static_cast<size_t>(per_stage_ - (mesh_ ? 2 : 1)) - obstacles_.size();
  if (movers.size() != built)
    throw std::invalid_argument("moving spheres: " + std::to_string(movers.size()) +
                                " for a problem built with " + std::to_string(built));
  mover_scale_.clear();
  for (const MovingSphere& m : movers) {
    m.Validate(N_);
    const double r = options_.params.drone_radius + m.radius;
    mover_scale_.push_back(1.0 / (r * r));
  }
  movers_ = std::move(movers);
  z_cache_.clear();
}

void MpcProblem::Reset(const State& x0, std::optional<Vector3d> target,
                       const InformationCost* information) {
  x0_ = x0;
  target_ = target;
  information_ = information;
  z_cache_.clear();
}

void MpcProblem::BuildStructure() {
  for (int k = 0; k < N_; ++k) {
    const int r = 6 * k;
    for (int i = 0; i < 6; ++i) jac_rows_.push_back(r + i), jac_cols_.push_back(X(k + 1) + i);
    for (int i = 0; i < 6; ++i) jac_rows_.push_back(r + i), jac_cols_.push_back(X(k) + i);
    for (int i = 0; i < 3; ++i) jac_rows_.push_back(r + i), jac_cols_.push_back(X(k) + 3 + i);
    for (int i = 0; i < 6; ++i) {
      for (int j = 0; j < 3; ++j) jac_rows_.push_back(r + i), jac_cols_.push_back(U(k) + j);
    }
  }
  for (int k = 1; k <= N_; ++k) {
    const int r = 6 * N_ + (k - 1) * per_stage_;
    const int rows = per_stage_;
    for (int c = 0; c < rows; ++c) {
      const bool speed = c == rows - 1;
      for (int j = 0; j < 3; ++j)
        jac_rows_.push_back(r + c), jac_cols_.push_back(X(k) + (speed ? 3 : 0) + j);
    }
  }
  for (int k = 0; k <= N_; ++k) {
    for (int i = 0; i < 6; ++i) {
      for (int j = 0; j <= i; ++j) hess_rows_.push_back(X(k) + i), hess_cols_.push_back(X(k) + j);
    }
  }
  for (int k = 0; k < N_; ++k) {
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j <= i; ++j) hess_rows_.push_back(U(k) + i), hess_cols_.push_back(U(k) + j);
    }
  }
}

int MpcProblem::HessState(int k, int i, int j) const {
  if (i < j) std::swap(i, j);
  return 21 * k + i * (i + 1) / 2 + j;
}
int MpcProblem::HessInput(int k, int i, int j) const {
  if (i < j) std::swap(i, j);
  return 21 * (N_ + 1) + 6 * k + i * (i + 1) / 2 + j;
}

void MpcProblem::Bounds(double* x_l, double* x_u, double* g_l, double* g_u) const {
  const MpcParameters& p = options_.params;
  for (int k = 0; k <= N_; ++k) {
    for (int i = 0; i < 3; ++i) {
      const bool box = !options_.workspace.IsEmpty();
      x_l[X(k) + i] = box ? options_.workspace.min[i] : -kInf;
      x_u[X(k) + i] = box ? options_.workspace.max[i] : kInf;
      x_l[X(k) + 3 + i] = i < 2 ? -p.max_speed : -p.max_descent;
      x_u[X(k) + 3 + i] = i < 2 ? p.max_speed : p.max_climb;
    }
  }
  for (int i = 0; i < 6; ++i) x_l[X(0) + i] = x_u[X(0) + i] = x0_[i];  // (4-31)
  for (int k = 0; k < N_; ++k) {
    x_l[U(k)] = 0.0;
    x_u[U(k)] = p.max_thrust;
    for (int j = 1; j < 3; ++j) x_l[U(k) + j] = -p.max_tilt, x_u[U(k) + j] = p.max_tilt;
  }
  for (int i = 0; i < 6 * N_; ++i) g_l[i] = g_u[i] = 0.0;
  // Tightened by the violation an accepted iterate may have, so that it still keeps the
  // drone sphere outside (level ≥ 1) and r_drone + mesh_margin_m from the mesh.
  const double slack = options_.acceptable_violation;
  // An obstacle that appears around the drone (a sensed obstacle's refit grows towards it, or
  // one is reported late) has it inside its inflated level set already: level ≥ 1 would make
  // every solve infeasible and the drone drift on its hover fallback, straight on. Its bound
  // then lets the momentum carry it at most halfway deeper at the first stage and asks it to
  // be no deeper than now at the horizon's end; the obstacle potential of the cost pushes it
  // out, and the bound returns to 1 once it is out.
  std::vector<double> start_level(obstacles_.size());
  for (size_t q = 0; q < obstacles_.size(); ++q) {
    const Vector3d w = x0_.head<3>() - obstacles_[q].centre;
    start_level[q] = w.dot(inflated_metric_[q] * w);
  }
  for (int k = 1; k <= N_; ++k) {
    const int r = 6 * N_ + (k - 1) * per_stage_;
    int c = 0;
    const double ramp = 0.5 + 0.5 * static_cast<double>(k) / N_;
    for (size_t q = 0; q < obstacles_.size(); ++q, ++c) {
      const bool inside = start_level[q] < 1.0 + slack;
      g_l[r + c] = inside ? ramp * start_level[q] : 1.0 + slack, g_u[r + c] = kInf;
    }
    for (size_t j = 0; j < movers_.size(); ++j, ++c) g_l[r + c] = 1.0 + slack, g_u[r + c] = kInf;
    if (mesh_) g_l[r + c] = p.drone_radius + options_.mesh_margin_m + slack, g_u[r + c] = kInf, ++c;
    g_l[r + c] = -kInf, g_u[r + c] = p.max_speed * p.max_speed;
  }
}

void MpcProblem::Update(const double* z, Need need) {
  if (z_cache_.empty() || !std::equal(z_cache_.begin(), z_cache_.end(), z)) {
    z_cache_.assign(z, z + n_);
    have_ = Need::kConstraints;
    UpdateConstraints(z);
  }
  if (need <= have_) return;
  UpdateObjective(z, need == Need::kDerivatives);
  have_ = need;
}

void MpcProblem::UpdateConstraints(const double* z) {
  const MpcParameters& p = options_.params;
  for (int k = 0; k < N_; ++k) {
    accel_[static_cast<size_t>(k)] = ComputeAcceleration(Input(z[U(k)], z[U(k) + 1], z[U(k) + 2]),
                                                         options_.yaw, p.mass, p.gravity);
  }
  for (int k = 1; k <= N_; ++k) {
    StageCache& s = stages_[static_cast<size_t>(k)];
    const Vector3d pos(z[X(k)], z[X(k) + 1], z[X(k) + 2]);
    s.obstacle_level.clear();
    s.obstacle_grad.clear();
    for (size_t q = 0; q < obstacles_.size(); ++q) {
      const Vector3d w = pos - obstacles_[q].centre;
      s.obstacle_level.push_back(w.dot(inflated_metric_[q] * w));
      s.obstacle_grad.push_back(2.0 * inflated_metric_[q] * w);
    }
    s.mover_level.clear();
    s.mover_grad.clear();
    for (size_t j = 0; j < movers_.size(); ++j) {
      const Vector3d w = pos - movers_[j].centres[static_cast<size_t>(k)];
      s.mover_level.push_back(mover_scale_[j] * w.squaredNorm());
      s.mover_grad.push_back(2.0 * mover_scale_[j] * w);
    }
    if (mesh_) {
      s.mesh = MeasureMeshClearance(*mesh_, pos);
    }
  }
}

void MpcProblem::UpdateObjective(const double* z, bool derivatives) {
  const MpcParameters& p = options_.params;
  for (int k = 1; k <= N_; ++k) {
    StageCache& s = stages_[static_cast<size_t>(k)];
    const Vector3d pos(z[X(k)], z[X(k) + 1], z[X(k) + 2]);
    s.objective = Evaluation{};
    if (information_ && (options_.information_all_stages || k == N_)) {
      if (derivatives) {
        s.objective += information_->Evaluate(pos);
      } else {
        s.objective.value += information_->Value(pos);
      }
    }
    AddPotentials(pos, obstacles_, mesh_ ? &s.mesh : nullptr, p, derivatives, &s.objective);
  }
}

double MpcProblem::F(const double* z) {
  Update(z, Need::kValue);
  const MpcParameters& p = options_.params;
  const double hover = HoverThrust(p.mass, p.gravity);
  double f = 0.0;
  for (int k = 1; k <= N_; ++k) {
    f += stages_[static_cast<size_t>(k)].objective.value;
    for (int i = 3; i < 6; ++i) f += options_.velocity_weight * z[X(k) + i] * z[X(k) + i];
    if (target_) {
      for (int i = 0; i < 6; ++i) {
        const double ref = i < 3 ? (*target_)[i] : 0.0;
        f += p.q * (z[X(k) + i] - ref) * (z[X(k) + i] - ref);
      }
    }
  }
  for (int k = 0; k < N_; ++k) {  // (6-4): roll, pitch, thrust deviation from hover
    const double dF = z[U(k)] - hover;
    f += p.r_diag[2] * dF * dF + p.r_diag[0] * z[U(k) + 1] * z[U(k) + 1] +
         p.r_diag[1] * z[U(k) + 2] * z[U(k) + 2];
  }
  return f;
}

void MpcProblem::GradF(const double* z, double* grad) {
  Update(z, Need::kDerivatives);
  const MpcParameters& p = options_.params;
  std::fill(grad, grad + n_, 0.0);
  for (int k = 1; k <= N_; ++k) {
    for (int i = 0; i < 3; ++i)
      grad[X(k) + i] += stages_[static_cast<size_t>(k)].objective.gradient[i];
    for (int i = 3; i < 6; ++i) grad[X(k) + i] += 2.0 * options_.velocity_weight * z[X(k) + i];
    if (target_) {
      for (int i = 0; i < 6; ++i)
        grad[X(k) + i] += 2.0 * p.q * (z[X(k) + i] - (i < 3 ? (*target_)[i] : 0.0));
    }
  }
  const double hover = HoverThrust(p.mass, p.gravity);
  for (int k = 0; k < N_; ++k) {
    grad[U(k)] += 2.0 * p.r_diag[2] * (z[U(k)] - hover);
    grad[U(k) + 1] += 2.0 * p.r_diag[0] * z[U(k) + 1];
    grad[U(k) + 2] += 2.0 * p.r_diag[1] * z[U(k) + 2];
  }
}

void MpcProblem::G(const double* z, double* g) {
  Update(z, Need::kConstraints);
  const double h = options_.params.h;
  for (int k = 0; k < N_; ++k) {  // (4-32): x_{k+1} − f(x_k, u_k) = 0
    const Vector3d& a = accel_[static_cast<size_t>(k)].value;
    for (int i = 0; i < 3; ++i) {
      g[6 * k + i] = z[X(k + 1) + i] - (z[X(k) + i] + h * z[X(k) + 3 + i] + 0.5 * h * h * a[i]);
      g[6 * k + 3 + i] = z[X(k + 1) + 3 + i] - (z[X(k) + 3 + i] + h * a[i]);
    }
  }
  for (int k = 1; k <= N_; ++k) {
    const StageCache& s = stages_[static_cast<size_t>(k)];
    const int r = 6 * N_ + (k - 1) * per_stage_;
    int c = 0;
    for (double level : s.obstacle_level) g[r + c++] = level;
    for (double level : s.mover_level) g[r + c++] = level;
    if (mesh_) g[r + c++] = s.mesh.distance;
    double v2 = 0.0;
    for (int i = 3; i < 6; ++i) v2 += z[X(k) + i] * z[X(k) + i];
    g[r + c] = v2;
  }
}

void MpcProblem::JacobianStructure(int* rows, int* cols) const {
  std::copy(jac_rows_.begin(), jac_rows_.end(), rows);
  std::copy(jac_cols_.begin(), jac_cols_.end(), cols);
}

void MpcProblem::JacobianValues(const double* z, double* v) {
  Update(z, Need::kConstraints);
  const double h = options_.params.h;
  int idx = 0;
  for (int k = 0; k < N_; ++k) {
    const Matrix3d& J = accel_[static_cast<size_t>(k)].jacobian;
    for (int i = 0; i < 6; ++i) v[idx++] = 1.0;
    for (int i = 0; i < 6; ++i) v[idx++] = -1.0;
    for (int i = 0; i < 3; ++i) v[idx++] = -h;
    for (int i = 0; i < 6; ++i) {
      const double c = i < 3 ? 0.5 * h * h : h;
      for (int j = 0; j < 3; ++j) v[idx++] = -c * J(i % 3, j);
    }
  }
  for (int k = 1; k <= N_; ++k) {
    const StageCache& s = stages_[static_cast<size_t>(k)];
    for (const Vector3d& g : s.obstacle_grad) {
      for (int j = 0; j < 3; ++j) v[idx++] = g[j];
    }
    for (const Vector3d& g : s.mover_grad) {
      for (int j = 0; j < 3; ++j) v[idx++] = g[j];
    }
    if (mesh_) {
      for (int j = 0; j < 3; ++j) v[idx++] = s.mesh.gradient[j];
    }
    for (int j = 0; j < 3; ++j) v[idx++] = 2.0 * z[X(k) + 3 + j];
  }
}

void MpcProblem::HessianStructure(int* rows, int* cols) const {
  std::copy(hess_rows_.begin(), hess_rows_.end(), rows);
  std::copy(hess_cols_.begin(), hess_cols_.end(), cols);
}

void MpcProblem::HessianValues(const double* z, double sigma, const double* lambda, double* v) {
  Update(z, Need::kDerivatives);
  const MpcParameters& p = options_.params;
  std::fill(v, v + HessianNonZeros(), 0.0);
  const double h = p.h;
  for (int k = 1; k <= N_; ++k) {
    const StageCache& s = stages_[static_cast<size_t>(k)];
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j <= i; ++j) v[HessState(k, i, j)] += sigma * s.objective.hessian(i, j);
    }
    for (int i = 3; i < 6; ++i) v[HessState(k, i, i)] += sigma * 2.0 * options_.velocity_weight;
    if (target_) {
      for (int i = 0; i < 6; ++i) v[HessState(k, i, i)] += sigma * 2.0 * p.q;
    }
    const int r = 6 * N_ + (k - 1) * per_stage_;
    int c = 0;
    for (size_t q = 0; q < obstacles_.size(); ++q, ++c) {
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j <= i; ++j)
          v[HessState(k, i, j)] += lambda[r + c] * 2.0 * inflated_metric_[q](i, j);
      }
    }
    for (size_t j = 0; j < movers_.size(); ++j, ++c) {
      for (int i = 0; i < 3; ++i) v[HessState(k, i, i)] += lambda[r + c] * 2.0 * mover_scale_[j];
    }
    if (mesh_) {  // ∇²d of the clearance (0 where a face is nearest)
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j <= i; ++j) v[HessState(k, i, j)] += lambda[r + c] * s.mesh.hessian(i, j);
      }
      ++c;
    }
    for (int i = 3; i < 6; ++i) v[HessState(k, i, i)] += lambda[r + c] * 2.0;
  }
  for (int k = 0; k < N_; ++k) {
    v[HessInput(k, 0, 0)] += sigma * 2.0 * p.r_diag[2];
    v[HessInput(k, 1, 1)] += sigma * 2.0 * p.r_diag[0];
    v[HessInput(k, 2, 2)] += sigma * 2.0 * p.r_diag[1];
    const Acceleration& a = accel_[static_cast<size_t>(k)];
    for (int row = 0; row < 6; ++row) {
      const double c = -(row < 3 ? 0.5 * h * h : h) * lambda[6 * k + row];
      const Matrix3d& H = a.hessian[static_cast<size_t>(row % 3)];
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j <= i; ++j) v[HessInput(k, i, j)] += c * H(i, j);
      }
    }
  }
}

}  // namespace insp::mpc::internal
